/* The pair terms of both schemes, shared by every variant so that they all
 * compute exactly the same physics: the reference scheme (Bindel, CS 5220;
 * docs/design.md section 2) and the WCSPH scheme (section 2b). All
 * functions are always-inline: a variant's pair loop compiles them in place,
 * with the terms argument a literal constant (SPH_DISPATCH_PAIR_TERMS), so
 * each scheme and each set of effects is its own loop with nothing dead. */
#ifndef SPH_KERNEL_H
#define SPH_KERNEL_H

#include "effects.h"
#include "state.h"

#define SPH_INLINE static inline __attribute__((always_inline))

/* A pair closer than this fraction of h counts as coincident: the reference
 * pressure term's direction (x_i - x_j)/r is undefined there (and r^2 may
 * underflow to 0 in float), so that term is dropped for the pair and the pair
 * is counted. Density and viscosity stay, as both are finite at r = 0. The
 * wcsph terms never divide by r and need no such rule. */
#define SPH_COINCIDENT_Q 1e-6

/* wcsph: the Tait exponent gamma and the regulariser eta^2 = 0.01 l^2. */
#define SPH_TAIT_GAMMA 7
#define SPH_ETA2_OVER_L2 0.01

typedef struct sph_kernel_constants {
    real h2;              /* h^2 */
    real inv_h;           /* 1/h */
    real rho0;
    real gravity_y;       /* -g with gravity on, else 0 */
    /* reference scheme */
    real density_self;    /* 4m/(pi h^2): the particle's own contribution */
    real density_scale;   /* 4m/(pi h^8) */
    real w0_scale;        /* m/(pi h^4) */
    real pressure_scale;  /* 15k */
    real viscosity_scale; /* -40 mu */
    real coincident_r2;   /* (SPH_COINCIDENT_Q h)^2 */
    /* wcsph scheme, with the smoothing length l = h/2 */
    real mass;             /* m */
    real gradient_scale;   /* -5 aD / l^2, aD = 7/(4 pi l^2): F_ij = gradient_scale (1 - r/h)^3 */
    real eta2;             /* 0.01 l^2 */
    real smoothing_length; /* l */
    real viscosity_wcsph;  /* alpha c0 */
    real diffusion_scale;  /* 2 delta l c0 */
    real laminar_scale;    /* 4 nu m */
    real tait_b;           /* B = c0^2 rho0 / gamma */
    real tait_offset;      /* B - pb */
    real inv_rho0;
} sph_kernel_constants;

sph_kernel_constants sph_kernel_constants_of(const sph_state *s);

/* Reference density contribution of a pair at squared distance r2 < h^2:
 *   4m/(pi h^8) (h^2 - r^2)^3 */
SPH_INLINE real sph_density_pair(const sph_kernel_constants *c, real r2)
{
    const real z = c->h2 - r2;
    return c->density_scale * z * z * z;
}

/* wcsph: p / rho^2 with the Tait equation p = B ((rho/rho0)^7 - 1) + pb,
 * the power by multiplications, written B ratio^7 - (B - pb): a background
 * pressure pb costs no flop. pb (0 by default) is the remedy of Morris, Fox
 * & Zhu (1997) and Adami, Hu & Adams (2013) for the tensile instability
 * where p < 0: a uniform pressure cancels in a perfect lattice and pushes
 * a disordered one back towards order. */
SPH_INLINE real sph_tait_pressure_term(const sph_kernel_constants *c, real rho)
{
    const real ratio = rho * c->inv_rho0;
    const real ratio2 = ratio * ratio;
    const real ratio7 = ratio2 * ratio2 * ratio2 * ratio;
    return (c->tait_b * ratio7 - c->tait_offset) / (rho * rho);
}

/* What a pair term reads of one particle: loaded once per i from its record,
 * and for j from its record (sph_pair_self_of) or from a variant's arrays. */
typedef struct sph_pair_self {
    real vx, vy, rho, pressure_term;
} sph_pair_self;

SPH_INLINE sph_pair_self sph_pair_self_of(const sph_particle *p)
{
    const sph_pair_self self = {p->vx, p->vy, p->rho, p->pressure_term};
    return self;
}

/* Particle i's running sums over its pairs. */
typedef struct sph_pair_sums {
    real ax, ay, drho;
    real max_mu;          /* wcsph with viscosity: the largest |mu_ij| */
    long long coincident; /* reference: pairs whose pressure term was dropped */
} sph_pair_sums;

/* What one pair gives: f is i's acceleration (j's is -f in both schemes);
 * drho_i and drho_j the density rates (wcsph); abs_mu = |mu_ij| (wcsph with
 * viscosity); coincident = 1 when the reference pressure term was dropped.
 * The terms are written without branches: a dropped term is computed with
 * safe operands and then multiplied by 0 or 1. A select of the term itself
 * is not enough: GCC sinks the term's division into a branch on the
 * condition and, under -ftrapping-math, cannot turn a branch around a
 * division back into a select, so no vector loop over j survives it. The
 * mask products stand for selects and are not counted as flops. */
typedef struct sph_pair_term {
    real fx, fy, drho_i, drho_j, abs_mu;
    int coincident;
} sph_pair_term;

/* Reference acceleration of i due to j (r2 < h^2). With q = r/h, u = 1 - q,
 * w0 = m/(pi h^4) u/(rho_i rho_j):
 *   f_ij = w0 (15k (rho_i + rho_j - 2 rho0) (u/q) (x_i - x_j) - 40 mu (v_i - v_j)) */
SPH_INLINE sph_pair_term sph_reference_pair(const unsigned terms, const sph_kernel_constants *c,
                                            const sph_pair_self *i, const sph_pair_self *j,
                                            real dx, real dy, real r2)
{
    sph_pair_term t = {0, 0, 0, 0, 0, 0};
    const real q = real_sqrt(r2) * c->inv_h;
    const real u = 1 - q;
    const real w0 = c->w0_scale * u / (i->rho * j->rho);
    if (terms & SPH_PRESSURE) {
        const int apart = r2 > c->coincident_r2;
        /* A coincident pair divides by 1, not by q (0 at r = 0). */
        const real divisor = apart ? q : 1;
        const real wp = w0 * c->pressure_scale * (i->rho + j->rho - 2 * c->rho0) * u / divisor;
        const real kept = (real)apart;
        t.fx += kept * (wp * dx);
        t.fy += kept * (wp * dy);
        t.coincident = !apart;
    }
    if (terms & SPH_VISCOSITY) {
        const real wv = w0 * c->viscosity_scale;
        t.fx += wv * (i->vx - j->vx);
        t.fy += wv * (i->vy - j->vy);
    }
    return t;
}

/* The flops of the terms above and below as written, for the roofline
 * (docs/roofline.md; the scheme rows of core/scheme.c list them): every
 * + - * / and sqrt is one flop; comparisons, selects, abs and max none; a
 * product of constants only is hoisted out of the loop and not counted; a
 * subexpression written twice in one term counts once. Each is i's share
 * of a pair; _ONCE is what applying it to j as well adds (pair-once
 * variants, sph_pair_both). */
#define SPH_FLOPS_DISTANCE 5 /* per candidate: dx, dy, dx*dx, dy*dy, their sum */
/* Reference: z = h^2 - r^2; scale*z*z*z; rho_i += (rho_j += once). */
#define SPH_FLOPS_REFERENCE_DENSITY 5
#define SPH_FLOPS_REFERENCE_DENSITY_ONCE 1
/* q = sqrt(r2)*inv_h; u = 1 - q; w0 = scale*u/(rho_i*rho_j) */
#define SPH_FLOPS_REFERENCE_COMMON 6
/* wp = w0*15k*(rho_i + rho_j - 2rho0)*u/q (6); fx, fy += wp*dx, wp*dy (4) */
#define SPH_FLOPS_REFERENCE_PRESSURE 10
/* wv = w0*(-40mu) (1); fx, fy += wv*(v_i - v_j) (6) */
#define SPH_FLOPS_REFERENCE_VISCOSITY 7
/* the sums ax, ay += (a_j -= f once) */
#define SPH_FLOPS_REFERENCE_ACCUMULATE 2
#define SPH_FLOPS_REFERENCE_ACCUMULATE_ONCE 2
/* The square roots and divides among those flops, for the roofline's
 * instruction-mix roof: a divider computes them, far slower than the FMA
 * pipes (bin/sph-bench's peak_vsqrt and peak_vdiv measure it). Reference:
 * sqrt(r2) and u/(rho_i*rho_j) in the common part, u/q in the pressure. */
#define SPH_SQRTS_REFERENCE_COMMON 1
#define SPH_DIVIDES_REFERENCE_COMMON 1
#define SPH_DIVIDES_REFERENCE_PRESSURE 1

/* wcsph pair (r2 < h^2), with the Wendland C2 gradient grad_i W_ij = F_ij x_ij,
 * F_ij = -5 aD (1 - r/h)^3 / l^2, x_ij = x_i - x_j, v_ij = v_i - v_j:
 *   continuity  drho_i += m v_ij . x_ij F_ij (the same for j)
 *   diffusion   drho_i += 2 delta l c0 (m/rho_j) (rho_i - rho_j) F_ij r^2/(r^2 + eta^2)
 *   momentum    a_i -= m (p_i/rho_i^2 + p_j/rho_j^2 + Pi_ij) F_ij x_ij   (a_j gets the negative)
 *   viscosity   Pi_ij = -alpha c0 mu_ij / rho_bar when v_ij . x_ij < 0,
 *               mu_ij = l v_ij . x_ij / (r^2 + eta^2), rho_bar = (rho_i + rho_j)/2
 *   laminar     a_i += 4 nu m (x_ij . grad_i W_ij) / ((rho_i + rho_j)(r^2 + eta^2)) v_ij,
 *               x_ij . grad_i W_ij = F_ij r^2 (a_j gets the negative): the Newtonian
 *               viscosity of Morris, Fox & Zhu (J. Comput. Phys. 136, 1997) as PySPH 1.0b2
 *               writes it (pysph/sph/wc/viscosity.py, LaminarViscosity), with its
 *               regulariser 0.01 l^2 */
SPH_INLINE sph_pair_term sph_wcsph_pair(const unsigned terms, const sph_kernel_constants *c,
                                        const sph_pair_self *i, const sph_pair_self *j, real dx,
                                        real dy, real r2)
{
    sph_pair_term t = {0, 0, 0, 0, 0, 0};
    const real fall = 1 - real_sqrt(r2) * c->inv_h;
    const real gradient = c->gradient_scale * fall * fall * fall;
    const real vx = i->vx - j->vx, vy = i->vy - j->vy;
    const real v_dot_x = vx * dx + vy * dy;
    t.drho_i = t.drho_j = c->mass * v_dot_x * gradient;
    if (terms & SPH_DENSITY_DIFFUSION) {
        const real psi = c->diffusion_scale * c->mass * gradient * r2 / (r2 + c->eta2);
        const real difference = i->rho - j->rho;
        t.drho_i += psi * difference / j->rho;
        t.drho_j -= psi * difference / i->rho;
    }
    real scalar = 0;
    if (terms & SPH_PRESSURE)
        scalar += i->pressure_term + j->pressure_term;
    if (terms & SPH_VISCOSITY) {
        const real mu = c->smoothing_length * v_dot_x / (r2 + c->eta2);
        /* Only an approaching pair is viscous: the select picks mu (0
         * otherwise) before the division, which then always runs. */
        const real approaching = v_dot_x < 0 ? mu : 0;
        scalar -= 2 * c->viscosity_wcsph * approaching / (i->rho + j->rho);
        t.abs_mu = real_fabs(mu);
    }
    const real w = -c->mass * scalar * gradient;
    t.fx = w * dx;
    t.fy = w * dy;
    if (terms & SPH_LAMINAR_VISCOSITY) {
        const real wl = c->laminar_scale * gradient * r2 / ((i->rho + j->rho) * (r2 + c->eta2));
        t.fx += wl * vx;
        t.fy += wl * vy;
    }
    return t;
}

/* wcsph flops (see the reference's above): fall = 1 - sqrt(r2)*inv_h (3);
 * F = scale*fall^3 (3); v_ij (2); v.x (3); drho = m*v.x*F (2) */
#define SPH_FLOPS_WCSPH_COMMON 13
#define SPH_FLOPS_WCSPH_DENOMINATOR 1 /* r2 + eta2, shared by diffusion and viscosity */
/* psi = (2 delta l c0 m)*F*r2/(r2 + eta2) (3); rho_i - rho_j (1); drho_i +=
 * psi*diff/rho_j (3); drho_j -= psi*diff/rho_i once (2) */
#define SPH_FLOPS_WCSPH_DIFFUSION 7
#define SPH_FLOPS_WCSPH_DIFFUSION_ONCE 2
#define SPH_FLOPS_WCSPH_PRESSURE 2 /* scalar += p_i/rho_i^2 + p_j/rho_j^2 */
/* mu = l*v.x/(r2 + eta2) (2); scalar -= (2 alpha c0)*mu/(rho_i + rho_j) (4) */
#define SPH_FLOPS_WCSPH_VISCOSITY 6
#define SPH_FLOPS_WCSPH_FORCE 4 /* w = -m*scalar*F (2); fx, fy = w*dx, w*dy (2) */
/* wl = (4 nu m)*F*r2/((rho_i + rho_j)*(r2 + eta2)) (5); fx, fy += wl*vx, wl*vy (4) */
#define SPH_FLOPS_WCSPH_LAMINAR 9
/* the sums ax, ay, drho += (a_j, drho_j once) */
#define SPH_FLOPS_WCSPH_ACCUMULATE 3
#define SPH_FLOPS_WCSPH_ACCUMULATE_ONCE 3
/* wcsph's square root and divides: sqrt(r2) in the common part; r2/(r2 +
 * eta2) and diff/rho_j in the diffusion (diff/rho_i once); v.x/(r2 + eta2)
 * and mu/(rho_i + rho_j) in the viscosity (the compiler may not share a
 * divisor between two quotients without -ffast-math). */
#define SPH_SQRTS_WCSPH_COMMON 1
#define SPH_DIVIDES_WCSPH_DIFFUSION 2
#define SPH_DIVIDES_WCSPH_DIFFUSION_ONCE 1
#define SPH_DIVIDES_WCSPH_VISCOSITY 2
#define SPH_DIVIDES_WCSPH_LAMINAR 1

/* Per particle and step, the shared code (core/integrate.c, core/kernel.c).
 * Reference: leapfrog vh += a*kick (2 x 2), v = vh + a*dt/2 (2 x 3),
 * x += vh*dt (2 x 2); the acceleration sums added to the record (2). The
 * walls only compare (a reflection is rare). */
#define SPH_FLOPS_REFERENCE_PARTICLE 16
/* wcsph: Tait p/rho^2 (9: rho/rho0, ^2, ^7 by 3 products, * B, - (B - pb),
 * rho^2, /); the sums into the record (3); leapfrog of v and x (14) and of rho
 * (rhoh += drho*kick, rho = rhoh + drho*dt/2: 5). A boundary particle does
 * the Tait term, the sums and the rho leapfrog only. */
#define SPH_FLOPS_WCSPH_PARTICLE 31
#define SPH_FLOPS_WCSPH_BOUNDARY_PARTICLE 17
/* Its one divide per particle, fluid or boundary: the Tait term's /rho^2. */
#define SPH_DIVIDES_WCSPH_PARTICLE 1
/* With the walls on, each particle's escape test (core/observe.h): |vx| +
 * |vy|, times dt, and the box widened by that slack on both sides. */
#define SPH_FLOPS_ESCAPE_TEST 4

SPH_INLINE sph_pair_term sph_pair(const unsigned terms, const sph_kernel_constants *c,
                                  const sph_pair_self *i, const sph_pair_self *j, real dx,
                                  real dy, real r2)
{
    if (terms & SPH_TERMS_WCSPH)
        return sph_wcsph_pair(terms, c, i, j, dx, dy, r2);
    return sph_reference_pair(terms, c, i, j, dx, dy, r2);
}

/* A variant's fields of its particles as arrays (structure of arrays), the
 * same index in each: the lists of verlet and cluster index them. */
typedef struct sph_pair_arrays {
    real *x, *y, *vx, *vy, *rho, *pressure_term;
} sph_pair_arrays;

/* What index j of the arrays adds to index i's sums, kept only within h and
 * j != i: the reference density term (density set) or the acceleration and
 * drho/dt terms above, with the pair counts. density and terms are literal
 * constants at every call. A product, not a select, keeps the pair: the
 * terms are finite for every pair a list holds (a coincident pair's
 * reference pressure term is dropped above), and GCC keeps a select of them
 * as a branch under -ftrapping-math, which no vector loop survives. */
typedef struct sph_kept_pair {
    real rho, ax, ay, drho, abs_mu;
    int close, coincident;
} sph_kept_pair;

SPH_INLINE sph_kept_pair sph_kept_pair_of(const int density, const unsigned terms,
                                          const sph_kernel_constants *c,
                                          const sph_pair_arrays *a, size_t i, size_t j)
{
    const int wcsph = (terms & SPH_TERMS_WCSPH) != 0;
    const real dx = a->x[i] - a->x[j], dy = a->y[i] - a->y[j];
    const real r2 = dx * dx + dy * dy;
    const int close = (r2 < c->h2) & (j != i);
    const real keep = (real)close;
    sph_kept_pair out = {0, 0, 0, 0, 0, close, 0};
    if (density) {
        out.rho = keep * sph_density_pair(c, r2);
        return out;
    }
    const sph_pair_self self = {a->vx[i], a->vy[i], a->rho[i], wcsph ? a->pressure_term[i] : 0};
    const sph_pair_self other = {a->vx[j], a->vy[j], a->rho[j], wcsph ? a->pressure_term[j] : 0};
    const sph_pair_term t = sph_pair(terms, c, &self, &other, dx, dy, r2);
    out.ax = keep * t.fx;
    out.ay = keep * t.fy;
    out.drho = keep * t.drho_i;
    out.abs_mu = keep * t.abs_mu;
    out.coincident = close & t.coincident;
    return out;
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
    if (!(terms & (SPH_PAIR_EFFECTS | SPH_TERMS_WCSPH)))
        return;
    const sph_pair_self j = sph_pair_self_of(pj);
    const sph_pair_term t = sph_pair(terms, c, i, &j, dx, dy, r2);
    sph_pair_count(&t, sums);
    sums->ax += t.fx;
    sums->ay += t.fy;
    if (terms & SPH_TERMS_WCSPH)
        sums->drho += t.drho_i;
}

/* The pair (i, j) applied to both particles at once: i's share to its sums,
 * j's (-f, drho_j) straight to j. */
SPH_INLINE void sph_pair_both(const unsigned terms, const sph_kernel_constants *c,
                              const sph_pair_self *i, sph_particle *pj, real dx, real dy,
                              real r2, sph_pair_sums *sums)
{
    if (!(terms & (SPH_PAIR_EFFECTS | SPH_TERMS_WCSPH)))
        return;
    const sph_pair_self j = sph_pair_self_of(pj);
    const sph_pair_term t = sph_pair(terms, c, i, &j, dx, dy, r2);
    sph_pair_count(&t, sums);
    sums->ax += t.fx;
    sums->ay += t.fy;
    pj->ax -= t.fx;
    pj->ay -= t.fy;
    if (terms & SPH_TERMS_WCSPH) {
        sums->drho += t.drho_i;
        pj->drho += t.drho_j;
    }
}

/* Adds i's sums to its particle. */
SPH_INLINE void sph_pair_sums_add(const unsigned terms, sph_particle *p, const sph_pair_sums *sums)
{
    p->ax += sums->ax;
    p->ay += sums->ay;
    if (terms & SPH_TERMS_WCSPH)
        p->drho += sums->drho;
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

/* Acceleration: the body force, a_i = (0, -g) with gravity, else 0; in the
 * wcsph scheme also drho_i = 0, the pressure term p_i/rho_i^2 with the Tait
 * equation of state p = B ((rho/rho0)^7 - 1), and max_mu = 0. */
void sph_accel_start(sph_state *s, const sph_kernel_constants *c, int parallel);

#endif
