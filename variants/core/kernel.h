/* The pair terms every variant computes, the same physics in all of them:
 * each scheme's own (its pair.h, schemes/pairs.h) behind one interface.
 * All functions are always-inline: a variant's pair loop compiles them in
 * place, with the terms argument a literal constant (SPH_DISPATCH_PAIR_TERMS),
 * so each scheme and each set of effects is its own loop with nothing dead.
 * Nothing here names a scheme: what differs between them is generated from
 * their rows (schemes/schemes.h). */
#ifndef SPH_KERNEL_H
#define SPH_KERNEL_H

#include "effects.h"
#include "state.h"

#define SPH_INLINE static inline __attribute__((always_inline))

#define SPH_REAL_MEMBER(field, ...) real field;
#define SPH_SCHEME_CONSTANTS_MEMBERS(NAME, name, ...) SPH_##NAME##_CONSTANTS

/* What the pair terms read besides the particles: the shared constants,
 * then each scheme's own (its fields.h, SPH_<NAME>_CONSTANTS). */
typedef struct sph_kernel_constants {
    real h2;        /* h^2 */
    real inv_h;     /* 1/h */
    real rho0;
    real gravity_y; /* -g with gravity on, else 0 */
    real mass;      /* m */
    SPH_EACH_SCHEME(SPH_SCHEME_CONSTANTS_MEMBERS)
} sph_kernel_constants;

sph_kernel_constants sph_kernel_constants_of(const sph_state *s);

#define SPH_SCHEME_PAIR_MEMBERS(NAME, name, ...) SPH_##NAME##_PAIR_FIELDS(SPH_REAL_MEMBER, NAME)

/* What a pair term reads of one particle besides its position: loaded once
 * per i, and for j, from its record (sph_pair_self_of) or from a variant's
 * arrays (core/pair_cache.h); each scheme's pair fields follow the core's. */
typedef struct sph_pair_self {
    real vx, vy, rho;
    SPH_EACH_SCHEME(SPH_SCHEME_PAIR_MEMBERS)
} sph_pair_self;

/* Particle i's running sums over its pairs. */
typedef struct sph_pair_sums {
    real ax, ay, drho;
    real shift_x, shift_y; /* a scheme with its shift effect on: the transport acceleration */
    real max_mu;          /* wcsph with viscosity: the largest |mu_ij| */
    long long coincident; /* reference: pairs whose pressure term was dropped */
} sph_pair_sums;

/* What one pair gives: f is i's acceleration (j's is -f in every scheme);
 * drho_i and drho_j the rates of the integrated field (a scheme that
 * integrates one: wcsph's density, edac's pressure); shift i's transport
 * acceleration (j's is -shift; a scheme with its shift effect on); abs_mu = |mu_ij| (wcsph with viscosity); coincident = 1 when
 * the reference pressure term was dropped.
 * The terms are written without branches: a dropped term is computed with
 * safe operands and then multiplied by 0 or 1. A select of the term itself
 * is not enough: GCC sinks the term's division into a branch on the
 * condition and, under -ftrapping-math, cannot turn a branch around a
 * division back into a select, so no vector loop over j survives it. The
 * mask products stand for selects and are not counted as flops. */
typedef struct sph_pair_term {
    real fx, fy, drho_i, drho_j, abs_mu;
    int coincident;
    real shift_x, shift_y;
} sph_pair_term;

/* The flops of the schemes' terms as written, for the roofline
 * (docs/roofline.md; each scheme's row lists its own): every + - * / and
 * sqrt is one flop; comparisons, selects, abs and max none; a product of
 * constants only is hoisted out of the loop and not counted; a
 * subexpression written twice in one term counts once. Each is i's share
 * of a pair; _ONCE is what applying it to j as well adds (pair-once
 * variants, sph_pair_both). */
#define SPH_FLOPS_DISTANCE 5 /* per candidate: dx, dy, dx*dx, dy*dy, their sum */
/* With the walls on, each particle's escape test (core/observe.h): |vx| +
 * |vy|, times dt, and the box widened by that slack on both sides. */
#define SPH_FLOPS_ESCAPE_TEST 4

#include "../schemes/pairs.h"

/* Whether the scheme that terms selects integrates a field in time (its
 * SPH_<NAME>_INTEGRATED lists one; its drho sums are kept): a constant
 * wherever terms is. */
#define SPH_INTEGRATED_FIELD_SEEN(full, half, ...) integrates = 1;
#define SPH_INTEGRATES_FIELD_OF(NAME, name, ...)                                          \
    if (terms & SPH_TERMS_##NAME) {                                                       \
        int integrates = 0;                                                               \
        SPH_##NAME##_INTEGRATED(SPH_INTEGRATED_FIELD_SEEN, )                              \
        return integrates;                                                                \
    }
SPH_INLINE int sph_terms_integrate_field(const unsigned terms)
{
    SPH_EACH_SCHEME(SPH_INTEGRATES_FIELD_OF)
    return 0;
}
#undef SPH_INTEGRATES_FIELD_OF
#undef SPH_INTEGRATED_FIELD_SEEN

/* Whether terms holds its scheme's shift effect (its fields.h,
 * SPH_<NAME>_SHIFT_EFFECT): the pair terms' shift is then summed into the
 * core's shift_ax, shift_ay. A constant wherever terms is. */
#define SPH_SHIFTS_OF(NAME, name, ...)                                                    \
    if (terms & SPH_TERMS_##NAME)                                                         \
        return (terms & SPH_##NAME##_SHIFT_EFFECT) != 0;
SPH_INLINE int sph_terms_shift(const unsigned terms)
{
    SPH_EACH_SCHEME(SPH_SHIFTS_OF)
    return 0;
}
#undef SPH_SHIFTS_OF

/* The pair term of the scheme that terms selects. */
#define SPH_PAIR_OF(NAME, name, ...)                                                      \
    if (terms & SPH_TERMS_##NAME)                                                         \
        return sph_##name##_pair(terms, c, i, j, dx, dy, r2);
SPH_INLINE sph_pair_term sph_pair(const unsigned terms, const sph_kernel_constants *c,
                                  const sph_pair_self *i, const sph_pair_self *j, real dx,
                                  real dy, real r2)
{
    SPH_EACH_SCHEME(SPH_PAIR_OF)
    const sph_pair_term none = {0};
    return none;
}
#undef SPH_PAIR_OF

/* The summation density's pair term (r2 < h^2) and a particle's own share,
 * of the scheme that terms selects among those that sum their density
 * (their SPH_<NAME>_DENSITY_CASES): the reference's 4m/(pi h^8) (h^2 -
 * r^2)^3 and 4m/(pi h^2). */
#define SPH_DENSITY_PAIR_OF(bit, name, ...)                                               \
    if (terms & (bit))                                                                    \
        return sph_##name##_density_pair(c, r2);
#define SPH_SCHEME_DENSITY_PAIR_OF(NAME, name, ...) SPH_##NAME##_DENSITY_CASES(SPH_DENSITY_PAIR_OF, )
SPH_INLINE real sph_density_pair(const unsigned terms, const sph_kernel_constants *c, real r2)
{
    SPH_EACH_SCHEME(SPH_SCHEME_DENSITY_PAIR_OF)
    return 0;
}
#undef SPH_SCHEME_DENSITY_PAIR_OF
#undef SPH_DENSITY_PAIR_OF

#define SPH_DENSITY_SELF_OF(bit, name, ...)                                               \
    if (terms & (bit))                                                                    \
        return sph_##name##_density_self(c);
#define SPH_SCHEME_DENSITY_SELF_OF(NAME, name, ...) SPH_##NAME##_DENSITY_CASES(SPH_DENSITY_SELF_OF, )
SPH_INLINE real sph_density_self(const unsigned terms, const sph_kernel_constants *c)
{
    SPH_EACH_SCHEME(SPH_SCHEME_DENSITY_SELF_OF)
    return 0;
}
#undef SPH_SCHEME_DENSITY_SELF_OF
#undef SPH_DENSITY_SELF_OF

/* A scheme's pair field in an initializer: loaded only under its own
 * terms (0 otherwise). An initializer, not stores into a zeroed struct:
 * inside an `omp simd` loop GCC vectorises only the first. */
#define SPH_FIELD_FROM_RECORD(field, NAME) .field = (terms & SPH_TERMS_##NAME) ? p->field : 0,
#define SPH_SCHEME_FIELDS_FROM_RECORD(NAME, name, ...)                                    \
    SPH_##NAME##_PAIR_FIELDS(SPH_FIELD_FROM_RECORD, NAME)

/* A particle's pair fields from its record. */
SPH_INLINE sph_pair_self sph_pair_self_of(const unsigned terms, const sph_particle *p)
{
    const sph_pair_self self = {
        .vx = p->vx, .vy = p->vy, .rho = p->rho,
        SPH_EACH_SCHEME(SPH_SCHEME_FIELDS_FROM_RECORD)};
    return self;
}
#undef SPH_SCHEME_FIELDS_FROM_RECORD
#undef SPH_FIELD_FROM_RECORD

#define SPH_SCHEME_ARRAY_MEMBERS(NAME, name, ...) SPH_##NAME##_PAIR_FIELDS(SPH_ARRAY_MEMBER, NAME)
#define SPH_ARRAY_MEMBER(field, ...) real *field;

/* A variant's fields of its particles as arrays (structure of arrays), the
 * same index in each: the positions and every pair field of every scheme.
 * core/pair_cache.h fills them from the records and stores the sums back. */
typedef struct sph_pair_arrays {
    real *x, *y, *vx, *vy, *rho;
    SPH_EACH_SCHEME(SPH_SCHEME_ARRAY_MEMBERS)
} sph_pair_arrays;

#undef SPH_ARRAY_MEMBER
#undef SPH_SCHEME_ARRAY_MEMBERS

/* Index j's pair fields from the arrays a, as a compound literal (as
 * sph_pair_self_of, each scheme's only under its own terms). A macro, so
 * that j keeps its type: GCC vectorises a 16-lane float loop of loads at
 * 32-bit indices, not at size_t ones. terms must be in scope as the
 * pair-term constant; a and j are expanded more than once. */
#define SPH_FIELD_FROM_ARRAYS(field, NAME, a, j) .field = (terms & SPH_TERMS_##NAME) ? (a)->field[j] : 0,
#define SPH_SCHEME_FIELDS_FROM_ARRAYS(NAME, name, a, j)                                   \
    SPH_##NAME##_PAIR_FIELDS(SPH_FIELD_FROM_ARRAYS, NAME, a, j)
#define SPH_PAIR_SELF_AT(a, j)                                                            \
    ((sph_pair_self){.vx = (a)->vx[j], .vy = (a)->vy[j], .rho = (a)->rho[j],              \
                     SPH_SCHEMES(SPH_SCHEME_FIELDS_FROM_ARRAYS, a, j)})

/* What index j of the arrays adds to index i's sums, kept only within h and
 * j != i: the summation density term (density set) or the acceleration and
 * drho/dt terms above, with the pair counts. density and terms are literal
 * constants at every call. A product, not a select, keeps the pair: the
 * terms are finite for every pair a list holds (a coincident pair's
 * reference pressure term is dropped above), and GCC keeps a select of them
 * as a branch under -ftrapping-math, which no vector loop survives. */
typedef struct sph_kept_pair {
    real rho, ax, ay, drho, abs_mu;
    int close, coincident;
    real shift_x, shift_y;
} sph_kept_pair;

/* The same from j's position and pair fields as given (a variant that
 * holds them elsewhere than in the arrays: verlet's packed records);
 * distinct is j != i. */
SPH_INLINE sph_kept_pair sph_kept_pair_with(const int density, const unsigned terms,
                                            const sph_kernel_constants *c,
                                            const sph_pair_arrays *a, size_t i, real xj,
                                            real yj, const sph_pair_self *other, int distinct)
{
    const real dx = a->x[i] - xj, dy = a->y[i] - yj;
    const real r2 = dx * dx + dy * dy;
    const int close = (r2 < c->h2) & distinct;
    const real keep = (real)close;
    sph_kept_pair out = {.close = close};
    if (density) {
        out.rho = keep * sph_density_pair(terms, c, r2);
        return out;
    }
    const sph_pair_self self = SPH_PAIR_SELF_AT(a, i);
    const sph_pair_term t = sph_pair(terms, c, &self, other, dx, dy, r2);
    out.ax = keep * t.fx;
    out.ay = keep * t.fy;
    out.drho = keep * t.drho_i;
    out.abs_mu = keep * t.abs_mu;
    out.coincident = close & t.coincident;
    if (sph_terms_shift(terms)) {
        out.shift_x = keep * t.shift_x;
        out.shift_y = keep * t.shift_y;
    }
    return out;
}

SPH_INLINE sph_kept_pair sph_kept_pair_of(const int density, const unsigned terms,
                                          const sph_kernel_constants *c,
                                          const sph_pair_arrays *a, size_t i, size_t j)
{
    const sph_pair_self other = SPH_PAIR_SELF_AT(a, j);
    return sph_kept_pair_with(density, terms, c, a, i, a->x[j], a->y[j], &other, j != i);
}

/* A pair's counts into i's sums. */
SPH_INLINE void sph_pair_count(const sph_pair_term *t, sph_pair_sums *sums)
{
    sums->coincident += t->coincident;
    sums->max_mu = t->abs_mu > sums->max_mu ? t->abs_mu : sums->max_mu;
}

/* i's share of the pair (i, j), for the gather variants that meet every pair
 * from both of its particles. */
SPH_INLINE void sph_pair_gather(const unsigned terms, const sph_kernel_constants *c,
                                const sph_pair_self *i, const sph_particle *pj, real dx, real dy,
                                real r2, sph_pair_sums *sums)
{
    const sph_pair_self j = sph_pair_self_of(terms, pj);
    const sph_pair_term t = sph_pair(terms, c, i, &j, dx, dy, r2);
    sph_pair_count(&t, sums);
    sums->ax += t.fx;
    sums->ay += t.fy;
    if (sph_terms_integrate_field(terms))
        sums->drho += t.drho_i;
    if (sph_terms_shift(terms)) {
        sums->shift_x += t.shift_x;
        sums->shift_y += t.shift_y;
    }
}

/* The pair (i, j) applied to both particles at once: i's share to its sums,
 * j's (-f, drho_j) straight to j. */
SPH_INLINE void sph_pair_both(const unsigned terms, const sph_kernel_constants *c,
                              const sph_pair_self *i, sph_particle *pj, real dx, real dy,
                              real r2, sph_pair_sums *sums)
{
    const sph_pair_self j = sph_pair_self_of(terms, pj);
    const sph_pair_term t = sph_pair(terms, c, i, &j, dx, dy, r2);
    sph_pair_count(&t, sums);
    sums->ax += t.fx;
    sums->ay += t.fy;
    pj->ax -= t.fx;
    pj->ay -= t.fy;
    if (sph_terms_integrate_field(terms)) {
        sums->drho += t.drho_i;
        pj->drho += t.drho_j;
    }
    if (sph_terms_shift(terms)) {
        sums->shift_x += t.shift_x;
        sums->shift_y += t.shift_y;
        pj->shift_ax -= t.shift_x;
        pj->shift_ay -= t.shift_y;
    }
}

/* Adds i's sums to its particle. */
SPH_INLINE void sph_pair_sums_add(const unsigned terms, sph_particle *p, const sph_pair_sums *sums)
{
    p->ax += sums->ax;
    p->ay += sums->ay;
    if (sph_terms_integrate_field(terms))
        p->drho += sums->drho;
    if (sph_terms_shift(terms)) {
        p->shift_ax += sums->shift_x;
        p->shift_ay += sums->shift_y;
    }
}

/* Adds one force evaluation's pair counts to the run's. */
static inline void sph_add_pair_counts(sph_state *s, const sph_pair_counts *counts)
{
    s->pairs.candidates += counts->candidates;
    s->pairs.interactions += counts->interactions;
    s->pairs.coincident += counts->coincident;
    s->pairs.list_builds += counts->list_builds;
    s->pairs.list_candidates += counts->list_candidates;
    if (counts->max_mu > s->max_mu)
        s->max_mu = counts->max_mu;
}

/* The starting values the pair sums add to; with parallel set, the loop runs
 * as `omp parallel for` (the parallel variants).
 * Density, for the reference variants that add each pair to both particles:
 * rho_i = 4m/(pi h^2). */
void sph_density_start(sph_state *s, const sph_kernel_constants *c, int parallel);

/* Acceleration: the body force, a_i = (0, -g) with gravity, else 0, the
 * transport acceleration 0, then the scheme's start of each particle (its
 * pair.h, sph_<name>_particle_start: wcsph's drho_i = 0 and p_i/rho_i^2),
 * and max_mu = 0. */
void sph_accel_start(sph_state *s, const sph_kernel_constants *c, int parallel);

#endif
