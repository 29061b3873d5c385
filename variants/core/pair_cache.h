/* The one place a variant's records are read into its pair arrays and its
 * sums written back (after SWIFT's cache.h): a variant that evaluates its
 * pairs from arrays (core/kernel.h, sph_pair_arrays) fills them here and
 * never names a field of a scheme. The values are those of the record as
 * at the start of a force evaluation: the fields the scheme's particle
 * start sets (its pair.h, wcsph's p/rho^2) are computed here, once per
 * particle, and written back into the record with the sums. */
#ifndef SPH_PAIR_CACHE_H
#define SPH_PAIR_CACHE_H

#include <stddef.h>
#include <stdint.h>

#include "kernel.h"

/* Allocates every array of a for n particles and `spare` entries past them
 * (a vector loop may read up to a group past n), every entry 1: an entry
 * read before it is loaded (a spare one, a pad copied from a slot the
 * density pass has not reached) is never a denormal, never 0 to divide
 * by. Returns 0, or -1 when out of memory (the arrays then all freed). */
int sph_pair_arrays_create(sph_pair_arrays *a, size_t n, size_t spare);
void sph_pair_arrays_free(sph_pair_arrays *a);

#define SPH_STORE_STARTED_FIELD(field, ...) a->field[k] = started.field;
#define SPH_SCHEME_STORE_STARTED(NAME, name, ...)                                         \
    if (scheme & SPH_TERMS_##NAME) {                                                      \
        if (!SPH_##NAME##_SUMS_DENSITY)                                                   \
            a->rho[k] = p->rho;                                                           \
        sph_##name##_particle_start(c, &started);                                         \
        SPH_##NAME##_PAIR_FIELDS(SPH_STORE_STARTED_FIELD, NAME)                           \
    }

/* Record p into index k of the arrays: its position and velocity, its
 * density where its scheme integrates it (a scheme that sums it writes it
 * in its density pass, which the roofline's passes count there), and the
 * pair fields of its scheme (scheme: its bit, sph_scheme_terms_bit) as the
 * scheme's particle start sets them. */
SPH_INLINE void sph_pair_arrays_load(const unsigned scheme, const sph_kernel_constants *c,
                                     const sph_pair_arrays *a, size_t k, const sph_particle *p)
{
    a->x[k] = p->x;
    a->y[k] = p->y;
    a->vx[k] = p->vx;
    a->vy[k] = p->vy;
    sph_particle started = *p;
    SPH_EACH_SCHEME(SPH_SCHEME_STORE_STARTED)
    (void)started;
}
#undef SPH_SCHEME_STORE_STARTED
#undef SPH_STORE_STARTED_FIELD

#define SPH_STORE_BACK_FIELD(field, ...) p->field = a->field[k];
#define SPH_SCHEME_STORE_BACK(NAME, name, ...)                                            \
    if (terms & SPH_TERMS_##NAME) {                                                       \
        SPH_##NAME##_PAIR_FIELDS(SPH_STORE_BACK_FIELD, NAME)                              \
    }

/* Index k's acceleration sums into its record p, with the body force, the
 * rate of the field its scheme integrates (if any), its transport
 * acceleration where its shift effect is on (else 0), and its scheme's
 * pair fields as the arrays hold them (the record's start values). terms
 * is a literal constant wherever the sums are. */
SPH_INLINE void sph_pair_sums_store(const unsigned terms, const sph_kernel_constants *c,
                                    const sph_pair_arrays *a, size_t k, sph_particle *p,
                                    real ax, real ay, real drho, real shift_x, real shift_y)
{
    p->ax = ax;
    p->ay = c->gravity_y + ay;
    if (sph_terms_integrate_field(terms))
        p->drho = drho;
    p->shift_ax = sph_terms_shift(terms) ? shift_x : 0;
    p->shift_ay = sph_terms_shift(terms) ? shift_y : 0;
    SPH_EACH_SCHEME(SPH_SCHEME_STORE_BACK)
}
#undef SPH_SCHEME_STORE_BACK
#undef SPH_STORE_BACK_FIELD

/* Copies index `from` of every array to index `to` (a variant's padding). */
void sph_pair_arrays_copy(const sph_pair_arrays *a, size_t to, size_t from);

/* Packed pair records (issue 39), in a float build with AVX2: each
 * particle's position and pair fields also as one record of 8 floats, 32
 * bytes aligned, so that a pair loop over neighbour lists loads lane l's j
 * with one vector load and transposes 8 of them into the fields' vectors
 * (8 loads and 24 shuffles) instead of gathering each field lane by lane
 * (GCC emulates the gathers with a scalar load and an insert per lane and
 * field: six fields in wcsph). The records are x, y, vx, vy, rho, then each
 * scheme's pair fields (fields.h), in the order of sph_pair_lanes. */
#if defined(__AVX2__) && !defined(SPH_DOUBLE)
#include <immintrin.h>

#define SPH_PAIR_RECORDS 1
/* Floats in a record, and lanes in one transpose. */
#define SPH_RECORD_FLOATS 8

#define SPH_LANE_MEMBER(field, ...) real field[SPH_RECORD_FLOATS];
#define SPH_SCHEME_LANE_MEMBERS(NAME, name, ...) SPH_##NAME##_PAIR_FIELDS(SPH_LANE_MEMBER, NAME)
/* Eight neighbours' records transposed: field f of lane l at field[f][l],
 * by name as the arrays' (SPH_PAIR_SELF_AT(&lanes.f, l) reads them). */
typedef union sph_pair_lanes {
    struct {
        real x[SPH_RECORD_FLOATS], y[SPH_RECORD_FLOATS], vx[SPH_RECORD_FLOATS];
        real vy[SPH_RECORD_FLOATS], rho[SPH_RECORD_FLOATS];
        SPH_EACH_SCHEME(SPH_SCHEME_LANE_MEMBERS)
    } f;
    __m256 field[SPH_RECORD_FLOATS];
} sph_pair_lanes;
#undef SPH_SCHEME_LANE_MEMBERS
#undef SPH_LANE_MEMBER

_Static_assert(sizeof(((sph_pair_lanes *)0)->f) <= sizeof(((sph_pair_lanes *)0)->field),
               "a pair record holds at most 8 fields");
/* rho's place in a record: the density pass writes it there too. */
#define SPH_RECORD_RHO (offsetof(sph_pair_lanes, f.rho) / sizeof(__m256))

/* Records of n particles and `spare` past them, every float 1 (as the
 * arrays' spare entries); NULL when out of memory. */
float *sph_pair_records_create(size_t n, size_t spare);

#define SPH_RECORD_STORE_FIELD(field, ...) record[f++] = a->field[k];
#define SPH_SCHEME_RECORD_STORE(NAME, name, ...) SPH_##NAME##_PAIR_FIELDS(SPH_RECORD_STORE_FIELD, NAME)
/* Index k of the arrays into its record. */
SPH_INLINE void sph_pair_record_store(const sph_pair_arrays *a, float *records, size_t k)
{
    float *record = records + SPH_RECORD_FLOATS * k;
    int f = 0;
    record[f++] = a->x[k];
    record[f++] = a->y[k];
    record[f++] = a->vx[k];
    record[f++] = a->vy[k];
    record[f++] = a->rho[k];
    SPH_EACH_SCHEME(SPH_SCHEME_RECORD_STORE)
}
#undef SPH_SCHEME_RECORD_STORE
#undef SPH_RECORD_STORE_FIELD

/* The records of j[0..8) into lanes, transposed: the unpack, shuffle and
 * 128-bit permute of an 8 x 8 transpose. */
SPH_INLINE void sph_pair_records_gather(const float *records, const uint32_t *j,
                                        sph_pair_lanes *lanes)
{
    __m256 r[SPH_RECORD_FLOATS], t[SPH_RECORD_FLOATS], u[SPH_RECORD_FLOATS];
    for (int l = 0; l < SPH_RECORD_FLOATS; ++l)
        r[l] = _mm256_load_ps(records + SPH_RECORD_FLOATS * (size_t)j[l]);
    for (int l = 0; l < SPH_RECORD_FLOATS; l += 2) {
        t[l] = _mm256_unpacklo_ps(r[l], r[l + 1]);
        t[l + 1] = _mm256_unpackhi_ps(r[l], r[l + 1]);
    }
    for (int l = 0; l < SPH_RECORD_FLOATS; l += 4) {
        u[l] = _mm256_shuffle_ps(t[l], t[l + 2], 0x44);
        u[l + 1] = _mm256_shuffle_ps(t[l], t[l + 2], 0xEE);
        u[l + 2] = _mm256_shuffle_ps(t[l + 1], t[l + 3], 0x44);
        u[l + 3] = _mm256_shuffle_ps(t[l + 1], t[l + 3], 0xEE);
    }
    for (int f = 0; f < 4; ++f) {
        lanes->field[f] = _mm256_permute2f128_ps(u[f], u[f + 4], 0x20);
        lanes->field[f + 4] = _mm256_permute2f128_ps(u[f], u[f + 4], 0x31);
    }
}
#endif

#endif
