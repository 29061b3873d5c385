/* The EDAC scheme's pair terms (Ramachandran & Puri 2019; the transport
 * velocity of Adami, Hu & Adams 2013), their flops and its per-particle
 * hooks; included by core/kernel.h through schemes/pairs.h (see
 * reference/pair.h). */
#ifndef SPH_EDAC_PAIR_H
#define SPH_EDAC_PAIR_H

/* nu_edac = alpha_edac l c0 / 8, PySPH's EDACScheme edac_alpha = 0.5
 * (Ramachandran & Puri 2019, eq. 11). */
#define SPH_EDAC_ALPHA 0.5
/* The regulariser of r^2 in the viscous and damping terms, eta^2 = 0.01 l^2. */
#define SPH_EDAC_ETA2_OVER_L2 0.01

/* Its constants of sph_kernel_constants (edac/fields.h). */
void sph_edac_constants(const sph_state *s, sph_kernel_constants *c);

/* The generalized walls' hooks (core/generalized_walls.h): a fluid
 * particle's pressure is its own field; a boundary particle takes the
 * extrapolated pressure (PySPH's SolidWallPressureBC), kept at or above 0
 * as PySPH's dam break clamps it (clamp_p: below 0 the wall would pull the
 * fluid onto itself, and the still tank's motion at its side walls grows
 * 6x faster), and keeps the density its summation gives. */
double sph_edac_fluid_pressure(const sph_params *params, const sph_particle *f);
void sph_edac_wall_pressure(const sph_params *params, sph_particle *wall, double pressure);

/* The summation density's pair term (r2 < h^2), PySPH's SummationDensity
 * with the Wendland C2 kernel of support h = 2l:
 *   m W_ij = m aD (1 - s)^4 (1 + 4s),  s = r/h,  aD = 7/(4 pi l^2) */
SPH_INLINE real sph_edac_density_pair(const sph_kernel_constants *c, real r2)
{
    const real s = real_sqrt(r2) * c->inv_h;
    const real fall = 1 - s;
    const real fall2 = fall * fall;
    return c->edac_density_scale * fall2 * fall2 * (1 + 4 * s);
}

/* A particle's own share of its summed density, m W(0) = m aD. */
SPH_INLINE real sph_edac_density_self(const sph_kernel_constants *c)
{
    return c->edac_density_scale;
}

/* edac pair (r2 < h^2), with grad_i W_ij = F_ij x_ij, F_ij = -5 aD (1 - r/h)^3 / l^2,
 * x_ij = x_i - x_j, v_ij = v_i - v_j, the volumes V = m/rho (PySPH's
 * V = sum_j W_ij times m, equal masses) and so (V_i^2 + V_j^2)/m = m (1/rho_i^2 + 1/rho_j^2) = m S_ij:
 *   momentum    a_i -= m S_ij p~_ij F_ij x_ij,  p~_ij = (rho_j p_i + rho_i p_j)/(rho_i + rho_j)
 *               (PySPH's edac MomentumEquationPressureGradient, Adami et al. 2013 eq. 8,
 *               without Basa, Quinlan & Lastiwka's average pressure)
 *   transport   shift_i -= pb m S_ij F_ij x_ij  (the background pressure, eq. 13)
 *   laminar     a_i += m S_ij eta_ij F_ij r^2 / (r^2 + eta^2) v_ij,  eta_ij = 2 nu rho_i rho_j/(rho_i + rho_j)
 *               (PySPH's transport_velocity MomentumEquationViscosity)
 *   evolution   dp_i += (rho_i/rho_j) c0^2 m F_ij v_ij . x_ij  (PySPH's EDACEquation)
 *   damping     dp_i += m S_ij eta'_ij F_ij r^2 / (r^2 + eta^2) (p_i - p_j),
 *               eta'_ij = 2 nu_edac rho_i rho_j/(rho_i + rho_j)
 * j gets -a, -shift, and dp_j = (rho_j/rho_i) c0^2 m F v_ij . x_ij - damping. The
 * artificial stress of Adami et al. (their A = rho v (v~ - v)) is left out. */
SPH_INLINE sph_pair_term sph_edac_pair(const unsigned terms, const sph_kernel_constants *c,
                                       const sph_pair_self *i, const sph_pair_self *j, real dx,
                                       real dy, real r2)
{
    sph_pair_term t = {0};
    const real fall = 1 - real_sqrt(r2) * c->inv_h;
    const real gradient = c->edac_gradient_scale * fall * fall * fall;
    const real inv_rho_i = 1 / i->rho, inv_rho_j = 1 / j->rho;
    /* S_ij F_ij, the volumes' factor of every term but the evolution's. */
    const real volumes = (inv_rho_i * inv_rho_i + inv_rho_j * inv_rho_j) * gradient;
    const real rho_sum = i->rho + j->rho;
    const real vx = i->vx - j->vx, vy = i->vy - j->vy;
    /* rho_i rho_j/(rho_i + rho_j) r^2/(r^2 + eta^2) S_ij F_ij, the viscous
     * terms' common factor. */
    const real viscous = i->rho * j->rho / rho_sum * r2 / (r2 + c->edac_eta2) * volumes;
    real scalar = 0;
    if (terms & SPH_PRESSURE)
        scalar += (j->rho * i->pressure + i->rho * j->pressure) / rho_sum;
    const real w = -c->mass * scalar * volumes;
    t.fx = w * dx;
    t.fy = w * dy;
    if (terms & SPH_LAMINAR_VISCOSITY) {
        const real wl = c->edac_viscous_scale * viscous;
        t.fx += wl * vx;
        t.fy += wl * vy;
    }
    if (terms & SPH_TRANSPORT_VELOCITY) {
        const real ws = -c->edac_background_scale * volumes;
        t.shift_x = ws * dx;
        t.shift_y = ws * dy;
    }
    if (terms & SPH_PRESSURE_EVOLUTION) {
        const real divergence = c->edac_sound_mass * gradient * (vx * dx + vy * dy);
        t.drho_i = i->rho * inv_rho_j * divergence;
        t.drho_j = j->rho * inv_rho_i * divergence;
    }
    if (terms & SPH_PRESSURE_DAMPING) {
        const real damping = c->edac_damping_scale * viscous * (i->pressure - j->pressure);
        t.drho_i += damping;
        t.drho_j -= damping;
    }
    return t;
}

/* At the start of a force evaluation: dp/dt = 0. */
SPH_INLINE void sph_edac_particle_start(const sph_kernel_constants *c, sph_particle *p)
{
    (void)c;
    p->drho = 0;
}

/* Its flops as written (the rules of core/kernel.h, SPH_FLOPS_DISTANCE;
 * its row lists them, edac/edac.c): fall = 1 - sqrt(r2)*inv_h (3); F =
 * scale*fall^3 (3); 1/rho_i, 1/rho_j (2); S F = (1/rho_i^2 + 1/rho_j^2) F
 * (4); rho_i + rho_j (1); v_ij (2); w = -m*scalar*S F (2); fx, fy = w*dx,
 * w*dy (2) */
#define SPH_FLOPS_EDAC_COMMON 19
/* the viscous factor rho_i rho_j/(rho_i + rho_j) r2/(r2 + eta2) S F (6),
 * shared by the laminar viscosity and the damping */
#define SPH_FLOPS_EDAC_VISCOUS 6
/* scalar = (rho_j p_i + rho_i p_j)/(rho_i + rho_j) (4) */
#define SPH_FLOPS_EDAC_PRESSURE 4
/* wl = (2 nu m)*viscous (1); fx, fy += wl*vx, wl*vy (4) */
#define SPH_FLOPS_EDAC_LAMINAR 5
/* ws = -(pb m)*S F (1); shift = ws*dx, ws*dy (2); their sums (2) and j's (2) */
#define SPH_FLOPS_EDAC_TRANSPORT 5
#define SPH_FLOPS_EDAC_TRANSPORT_ONCE 2
/* div = (c0^2 m)*F*(v.x) (5); drho_i = rho_i*(1/rho_j)*div (2); j's (2) */
#define SPH_FLOPS_EDAC_EVOLUTION 7
#define SPH_FLOPS_EDAC_EVOLUTION_ONCE 2
/* damping = (2 nu_e m)*viscous*(p_i - p_j) (3); drho_i += (1); j's (1) */
#define SPH_FLOPS_EDAC_DAMPING 4
#define SPH_FLOPS_EDAC_DAMPING_ONCE 1
/* the sums ax, ay, dp += (a_j, dp_j once) */
#define SPH_FLOPS_EDAC_ACCUMULATE 3
#define SPH_FLOPS_EDAC_ACCUMULATE_ONCE 3
/* the density pass: s = sqrt(r2)*inv_h (2), fall (1), fall^4 (2), (1 + 4s)
 * (2), the products (2), the sum (1) */
#define SPH_FLOPS_EDAC_DENSITY 10
#define SPH_FLOPS_EDAC_DENSITY_ONCE 1 /* j's sum */
/* Its square roots and divides: sqrt(r2) in the common part and the density
 * pass; 1/rho_i and 1/rho_j in the common part; the viscous factor's
 * /(rho_i + rho_j) and /(r2 + eta2); the pressure's /(rho_i + rho_j). */
#define SPH_SQRTS_EDAC_COMMON 1
#define SPH_DIVIDES_EDAC_COMMON 2
#define SPH_DIVIDES_EDAC_VISCOUS 2
#define SPH_DIVIDES_EDAC_PRESSURE 1

/* edac: the sums into the record (3, the transport's 2 more); leapfrog of
 * v and x (14, the transport velocity's 6 more) and of p (5). A boundary
 * particle does the sums and the p leapfrog only. */
#define SPH_FLOPS_EDAC_PARTICLE 22
#define SPH_FLOPS_EDAC_BOUNDARY_PARTICLE 8
#define SPH_DIVIDES_EDAC_PARTICLE 0

#endif
