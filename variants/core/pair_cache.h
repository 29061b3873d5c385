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

#endif
