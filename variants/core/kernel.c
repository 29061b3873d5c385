#include "kernel.h"

#include <math.h>

sph_kernel_constants sph_kernel_constants_of(const sph_state *s)
{
    const sph_params *p = &s->params;
    const double h = p->h;
    const double h2 = h * h;
    const double m = s->mass;
    const double l = h / 2;
    const double wendland_norm = 7 / (4 * M_PI * l * l);
    sph_kernel_constants c = {
        .h2 = (real)h2,
        .inv_h = (real)(1 / h),
        .rho0 = (real)p->rho0,
        .gravity_y = (real)((s->effects & SPH_GRAVITY) ? -p->g : 0),
        .density_self = (real)(4 * m / (M_PI * h2)),
        .density_scale = (real)(4 * m / (M_PI * h2 * h2 * h2 * h2)),
        .w0_scale = (real)(m / (M_PI * h2 * h2)),
        .pressure_scale = (real)(15 * p->k),
        .viscosity_scale = (real)(-40 * p->mu),
        .coincident_r2 = (real)(SPH_COINCIDENT_Q * SPH_COINCIDENT_Q * h2),
        .mass = (real)m,
        .gradient_scale = (real)(-5 * wendland_norm / (l * l)),
        .eta2 = (real)(SPH_ETA2_OVER_L2 * l * l),
        .smoothing_length = (real)l,
        .viscosity_wcsph = (real)(p->alpha * p->c0),
        .diffusion_scale = (real)(2 * p->delta * l * p->c0),
        .laminar_scale = (real)(4 * p->nu * m),
        .tait_b = (real)(p->c0 * p->c0 * p->rho0 / SPH_TAIT_GAMMA),
        .tait_offset = (real)(p->c0 * p->c0 * p->rho0 / SPH_TAIT_GAMMA - p->pb),
        .inv_rho0 = (real)(1 / p->rho0),
    };
    return c;
}

void sph_density_start(sph_state *s, const sph_kernel_constants *c, int parallel)
{
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i)
        p[i].rho = c->density_self;
}

void sph_accel_start(sph_state *s, const sph_kernel_constants *c, int parallel)
{
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
    const int tait = sph_scheme_of_state(s)->tait;
    s->max_mu = 0;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        p[i].ax = 0;
        p[i].ay = c->gravity_y;
        if (tait) {
            p[i].drho = 0;
            p[i].pressure_term = sph_tait_pressure_term(c, p[i].rho);
        }
    }
}
