#include "kernel.h"

#include <math.h>

sph_kernel_constants sph_kernel_constants_of(const sph_state *s)
{
    const double h = s->params.h;
    const double h2 = h * h;
    const double m = s->mass;
    sph_kernel_constants c = {
        .h2 = (real)h2,
        .inv_h = (real)(1 / h),
        .rho0 = (real)s->params.rho0,
        .density_self = (real)(4 * m / (M_PI * h2)),
        .density_scale = (real)(4 * m / (M_PI * h2 * h2 * h2 * h2)),
        .w0_scale = (real)(m / (M_PI * h2 * h2)),
        .pressure_scale = (real)(15 * s->params.k),
        .viscosity_scale = (real)(-40 * s->params.mu),
        .coincident_r2 = (real)(SPH_COINCIDENT_Q * SPH_COINCIDENT_Q * h2),
        .gravity_y = (real)((s->effects & SPH_GRAVITY) ? -s->params.g : 0),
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
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        p[i].ax = 0;
        p[i].ay = c->gravity_y;
    }
}
