/* The reference SPH pair terms (Bindel, CS 5220), shared by every variant so
 * that they all compute exactly the same physics. All functions are
 * always-inline: a variant's pair loop compiles them in place, with the
 * effects argument a literal constant. */
#ifndef SPH_KERNEL_H
#define SPH_KERNEL_H

#include "effects.h"
#include "state.h"

#define SPH_INLINE static inline __attribute__((always_inline))

/* A pair closer than this fraction of h counts as coincident: the pressure
 * term's direction (x_i - x_j)/r is undefined there (and r^2 may underflow to
 * 0 in float), so that term is dropped for the pair and the pair is counted.
 * Density and viscosity stay, as both are finite at r = 0. */
#define SPH_COINCIDENT_Q 1e-6

typedef struct sph_kernel_constants {
    real h2;              /* h^2 */
    real inv_h;           /* 1/h */
    real rho0;
    real density_self;    /* 4m/(pi h^2): the particle's own contribution */
    real density_scale;   /* 4m/(pi h^8) */
    real w0_scale;        /* m/(pi h^4) */
    real pressure_scale;  /* 15k */
    real viscosity_scale; /* -40 mu */
    real coincident_r2;   /* (SPH_COINCIDENT_Q h)^2 */
    real gravity_y;       /* -g with gravity on, else 0 */
} sph_kernel_constants;

sph_kernel_constants sph_kernel_constants_of(const sph_state *s);

/* Density contribution of a pair at squared distance r2 < h^2:
 *   4m/(pi h^8) (h^2 - r^2)^3 */
SPH_INLINE real sph_density_pair(const sph_kernel_constants *c, real r2)
{
    const real z = c->h2 - r2;
    return c->density_scale * z * z * z;
}

/* Acceleration of i due to j (r2 < h^2), added to (*fx, *fy); j receives the
 * negative. With q = r/h, u = 1 - q, w0 = m/(pi h^4) u/(rho_i rho_j):
 *   f_ij = w0 (15k (rho_i + rho_j - 2 rho0) (u/q) (x_i - x_j) - 40 mu (v_i - v_j))
 * Only the terms named in effects are computed. */
SPH_INLINE void sph_accel_pair(const unsigned effects, const sph_kernel_constants *c, real dx,
                               real dy, real dvx, real dvy, real r2, real rho_i, real rho_j,
                               real *fx, real *fy, long long *coincident)
{
    if (!(effects & SPH_PAIR_EFFECTS))
        return;
    const real q = real_sqrt(r2) * c->inv_h;
    const real u = 1 - q;
    const real w0 = c->w0_scale * u / (rho_i * rho_j);
    if (effects & SPH_PRESSURE) {
        if (r2 > c->coincident_r2) {
            const real wp = w0 * c->pressure_scale * (rho_i + rho_j - 2 * c->rho0) * u / q;
            *fx += wp * dx;
            *fy += wp * dy;
        } else {
            ++*coincident;
        }
    }
    if (effects & SPH_VISCOSITY) {
        const real wv = w0 * c->viscosity_scale;
        *fx += wv * dvx;
        *fy += wv * dvy;
    }
}

/* The pair (i, j) applied to both particles at once, f_ji = -f_ij: adds f_ij
 * to i's running sums (*ax, *ay) and subtracts it from j's acceleration. */
SPH_INLINE void sph_accel_pair_both(const unsigned effects, const sph_kernel_constants *c, real dx,
                                    real dy, real r2, real vxi, real vyi, real rho_i,
                                    sph_particle *pj, real *ax, real *ay, long long *coincident)
{
    real fx = 0, fy = 0;
    sph_accel_pair(effects, c, dx, dy, vxi - pj->vx, vyi - pj->vy, r2, rho_i, pj->rho, &fx, &fy,
                   coincident);
    *ax += fx;
    *ay += fy;
    pj->ax -= fx;
    pj->ay -= fy;
}

/* Adds one force evaluation's pair counts to the run's. */
static inline void sph_add_pair_counts(sph_state *s, const sph_pair_counts *counts)
{
    s->pairs.candidates += counts->candidates;
    s->pairs.interactions += counts->interactions;
    s->pairs.coincident += counts->coincident;
}

/* The starting values the pair sums add to; with parallel set, the loop runs
 * as `omp parallel for` (the parallel variants).
 * Density, for the variants that add each pair to both particles: rho_i = 4m/(pi h^2). */
void sph_density_start(sph_state *s, const sph_kernel_constants *c, int parallel);

/* Acceleration: the body force, a_i = (0, -g) with gravity, else 0. */
void sph_accel_start(sph_state *s, const sph_kernel_constants *c, int parallel);

#endif
