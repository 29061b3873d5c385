#include "observe.h"

#include <math.h>

#include "effects.h"
#include "kernel.h"

sph_observables sph_observe(const sph_state *s)
{
    sph_observables o = {0};
    const double m = s->mass;
    const double g = (s->effects & SPH_GRAVITY) ? s->params.g : 0;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        if (p->id >= s->fluid_count)
            continue;
        o.kinetic_energy += 0.5 * m * ((double)p->vx * p->vx + (double)p->vy * p->vy);
        o.potential_energy += m * g * p->y;
        o.momentum[0] += m * p->vx;
        o.momentum[1] += m * p->vy;
        o.centre_of_mass[0] += p->x;
        o.centre_of_mass[1] += p->y;
        const double deviation = fabs(p->rho - s->params.rho0) / s->params.rho0;
        if (deviation > o.max_abs_density_deviation || isnan(deviation))
            o.max_abs_density_deviation = deviation;
    }
    if (s->fluid_count) {
        o.centre_of_mass[0] /= (double)s->fluid_count;
        o.centre_of_mass[1] /= (double)s->fluid_count;
    }
    return o;
}

sph_stability sph_check_stability(const sph_state *s, uint32_t *particle_id)
{
    long long first = 0;
    while (first < (long long)s->n && sph_particle_stability(s, &s->particles[first]) == SPH_STABLE)
        ++first;
    return sph_stability_of(s, first, particle_id);
}

sph_stability sph_stability_of(const sph_state *s, long long first, uint32_t *particle_id)
{
    if (first >= (long long)s->n)
        return SPH_STABLE;
    *particle_id = s->particles[first].id;
    return sph_particle_stability(s, &s->particles[first]);
}

const char *sph_stability_name(sph_stability stability)
{
    switch (stability) {
    case SPH_STABLE:
        return "ok";
    case SPH_NON_FINITE:
        return "non_finite";
    case SPH_ESCAPED:
        return "escaped";
    case SPH_DT_COLLAPSE:
        return "dt_collapse";
    case SPH_ENERGY_GROWTH:
        return "energy_growth";
    }
    return "unknown";
}

double sph_guard_energy(const sph_state *s, double floor_y)
{
    const double m = s->mass;
    const double g = (s->effects & SPH_GRAVITY) ? s->params.g : 0;
    const int elastic = sph_scheme_of_state(s)->tait && (s->effects & SPH_PRESSURE);
    const double rho0 = s->params.rho0;
    const double b = s->params.c0 * s->params.c0 * rho0 / SPH_TAIT_GAMMA;
    const double rho0_power = pow(rho0, SPH_TAIT_GAMMA - 1);
    double energy = 0;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        if (p->id >= s->fluid_count)
            continue;
        energy += 0.5 * m * ((double)p->vx * p->vx + (double)p->vy * p->vy) + m * g * (p->y - floor_y);
        if (elastic) {
            const double rho = p->rho;
            energy += m * (b / (rho0_power * rho0) * (pow(rho, SPH_TAIT_GAMMA - 1) - rho0_power) /
                               (SPH_TAIT_GAMMA - 1) +
                           b * (1 / rho - 1 / rho0));
        }
    }
    return energy;
}

int sph_observables_finite(const sph_observables *o)
{
    return isfinite(o->kinetic_energy) && isfinite(o->potential_energy) &&
           isfinite(o->momentum[0]) && isfinite(o->momentum[1]) &&
           isfinite(o->centre_of_mass[0]) && isfinite(o->centre_of_mass[1]) &&
           isfinite(o->max_abs_density_deviation);
}

uint32_t sph_fastest_particle(const sph_state *s)
{
    double fastest = -1;
    uint32_t id = 0;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        const double speed = fabs((double)p->vx) + fabs((double)p->vy);
        if (p->id < s->fluid_count && (speed > fastest || !isfinite(speed))) {
            fastest = isfinite(speed) ? speed : INFINITY;
            id = p->id;
            if (!isfinite(speed))
                break;
        }
    }
    return id;
}
