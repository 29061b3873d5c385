#include "kernel.h"

#define SPH_SCHEME_CONSTANTS_OF(NAME, name, ...) sph_##name##_constants(s, &c);

sph_kernel_constants sph_kernel_constants_of(const sph_state *s)
{
    const sph_params *p = &s->params;
    sph_kernel_constants c = {
        .h2 = (real)(p->h * p->h),
        .inv_h = (real)(1 / p->h),
        .rho0 = (real)p->rho0,
        .gravity_y = (real)((s->effects & SPH_GRAVITY) ? -p->g : 0),
        .mass = s->mass,
    };
    SPH_EACH_SCHEME(SPH_SCHEME_CONSTANTS_OF)
    return c;
}

void sph_density_start(sph_state *s, const sph_kernel_constants *c, int parallel)
{
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
    const real self = sph_density_self(sph_scheme_terms_bit(s->params.scheme), c);
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i)
        p[i].rho = self;
}

/* One loop per scheme, its particle start compiled in place. */
#define SPH_ACCEL_START_CASE(NAME, name, ...)                                             \
    case SPH_SCHEME_##NAME:                                                               \
        _Pragma("omp parallel for schedule(static) if (parallel)")                        \
        for (long long i = 0; i < n; ++i) {                                               \
            p[i].ax = 0;                                                                  \
            p[i].ay = c->gravity_y;                                                       \
            p[i].shift_ax = p[i].shift_ay = 0;                                            \
            sph_##name##_particle_start(c, &p[i]);                                        \
        }                                                                                 \
        break;

void sph_accel_start(sph_state *s, const sph_kernel_constants *c, int parallel)
{
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
    s->max_mu = 0;
    switch (s->params.scheme) {
        SPH_EACH_SCHEME(SPH_ACCEL_START_CASE)
    default:
        break;
    }
}
