/* The WCSPH scheme's pair terms (docs/design.md section 2b), their flops
 * and its per-particle hooks; included by core/kernel.h through
 * schemes/pairs.h (see reference/pair.h). */
#ifndef SPH_WCSPH_PAIR_H
#define SPH_WCSPH_PAIR_H

/* wcsph: the Tait exponent gamma and the regulariser eta^2 = 0.01 l^2. */
#define SPH_TAIT_GAMMA 7
#define SPH_ETA2_OVER_L2 0.01

/* Its constants of sph_kernel_constants (wcsph/fields.h). */
void sph_wcsph_constants(const sph_state *s, sph_kernel_constants *c);

/* The generalized walls' hooks (core/generalized_walls.h): a fluid
 * particle's pressure, Tait's p from its rho with pb; and a boundary
 * particle's density from its extrapolated pressure, Tait's equation
 * inverted (Adami et al. 2012, eq. 28), p kept at or above pb (a wall
 * pushes, it never pulls fluid onto itself). */
double sph_wcsph_fluid_pressure(const sph_params *params, const sph_particle *f);
void sph_wcsph_wall_pressure(const sph_params *params, sph_particle *wall, double pressure);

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
    sph_pair_term t = {0};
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

/* At the start of a force evaluation: drho/dt = 0, and p/rho^2 with the
 * Tait equation of state, once per particle for all its pairs. */
SPH_INLINE void sph_wcsph_particle_start(const sph_kernel_constants *c, sph_particle *p)
{
    p->drho = 0;
    p->pressure_term = sph_tait_pressure_term(c, p->rho);
}

/* Its flops as written (the rules of core/kernel.h, SPH_FLOPS_DISTANCE;
 * its row lists them, wcsph/wcsph.c): fall = 1 - sqrt(r2)*inv_h (3);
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

/* wcsph: Tait p/rho^2 (9: rho/rho0, ^2, ^7 by 3 products, * B, - (B - pb),
 * rho^2, /); the sums into the record (3); leapfrog of v and x (14) and of rho
 * (rhoh += drho*kick, rho = rhoh + drho*dt/2: 5). A boundary particle does
 * the Tait term, the sums and the rho leapfrog only. */
#define SPH_FLOPS_WCSPH_PARTICLE 31
#define SPH_FLOPS_WCSPH_BOUNDARY_PARTICLE 17
/* Its one divide per particle, fluid or boundary: the Tait term's /rho^2. */
#define SPH_DIVIDES_WCSPH_PARTICLE 1

#endif
