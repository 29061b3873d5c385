/* The reference scheme's pair terms (Bindel, CS 5220; docs/design.md
 * section 2), their flops and its per-particle hooks; included by
 * core/kernel.h through schemes/pairs.h. Every function is always-inline:
 * a variant's pair loop compiles it in place with terms a literal constant. */
#ifndef SPH_REFERENCE_PAIR_H
#define SPH_REFERENCE_PAIR_H

/* A pair closer than this fraction of h counts as coincident: the reference
 * pressure term's direction (x_i - x_j)/r is undefined there (and r^2 may
 * underflow to 0 in float), so that term is dropped for the pair and the pair
 * is counted. Density and viscosity stay, as both are finite at r = 0. The
 * wcsph terms never divide by r and need no such rule. */
#define SPH_COINCIDENT_Q 1e-6

/* Its constants of sph_kernel_constants (reference/fields.h). */
void sph_reference_constants(const sph_state *s, sph_kernel_constants *c);

/* Reference density contribution of a pair at squared distance r2 < h^2:
 *   4m/(pi h^8) (h^2 - r^2)^3 */
SPH_INLINE real sph_reference_density_pair(const sph_kernel_constants *c, real r2)
{
    const real z = c->h2 - r2;
    return c->density_scale * z * z * z;
}

/* A particle's own share of its summed density, 4m/(pi h^2). */
SPH_INLINE real sph_reference_density_self(const sph_kernel_constants *c)
{
    return c->density_self;
}

/* Reference acceleration of i due to j (r2 < h^2). With q = r/h, u = 1 - q,
 * w0 = m/(pi h^4) u/(rho_i rho_j):
 *   f_ij = w0 (15k (rho_i + rho_j - 2 rho0) (u/q) (x_i - x_j) - 40 mu (v_i - v_j)) */
SPH_INLINE sph_pair_term sph_reference_pair(const unsigned terms, const sph_kernel_constants *c,
                                            const sph_pair_self *i, const sph_pair_self *j,
                                            real dx, real dy, real r2)
{
    sph_pair_term t = {0};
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

/* At the start of a force evaluation: nothing of its own (core/kernel.h,
 * sph_accel_start, sets the acceleration). */
SPH_INLINE void sph_reference_particle_start(const sph_kernel_constants *c, sph_particle *p)
{
    (void)c;
    (void)p;
}

/* The flops of the terms above as written, counted by the rules of
 * core/kernel.h (SPH_FLOPS_DISTANCE); its row lists them
 * (reference/reference.c). */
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

/* Per particle and step, the shared code (core/integrate.c, core/kernel.c).
 * Reference: leapfrog vh += a*kick (2 x 2), v = vh + a*dt/2 (2 x 3),
 * x += vh*dt (2 x 2); the acceleration sums added to the record (2). The
 * walls only compare (a reflection is rare). */
#define SPH_FLOPS_REFERENCE_PARTICLE 16

#endif
