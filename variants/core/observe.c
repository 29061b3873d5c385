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

/* How far outside the box a particle may be after the walls have acted.
 * A particle that crosses two walls in one step (a corner) is mirrored in the
 * first and then pulled back along its path by v (1 - DAMP) tb for the
 * second, which can leave it just across the first wall again, by at most
 * about |v| dt / 3; the next step's walls bring it back. Anything beyond
 * min(|v| dt, h) is a lost particle. */
static int outside_box(const sph_particle *p, double dt, double h)
{
    const double slack = fmin((fabs((double)p->vx) + fabs((double)p->vy)) * dt, h);
    return p->x < SPH_BOX_MIN - slack || p->x > SPH_BOX_MAX + slack ||
           p->y < SPH_BOX_MIN - slack || p->y > SPH_BOX_MAX + slack;
}

/* Boundary particles stand in K >= h/dx layers outside the box: a fluid
 * particle beyond h outside it has gone through them. */
static int through_boundary(const sph_particle *p, double h)
{
    return p->x < SPH_BOX_MIN - h || p->x > SPH_BOX_MAX + h || p->y < SPH_BOX_MIN - h ||
           p->y > SPH_BOX_MAX + h;
}

sph_stability sph_check_stability(const sph_state *s, uint32_t *particle_id)
{
    const int walls = (s->effects & SPH_WALLS) != 0;
    const int boundary = (s->effects & SPH_BOUNDARY_PARTICLES) != 0;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        if (!isfinite(p->x) || !isfinite(p->y) || !isfinite(p->vx) || !isfinite(p->vy) ||
            !isfinite(p->rho)) {
            *particle_id = p->id;
            return SPH_NON_FINITE;
        }
        if (p->id >= s->fluid_count)
            continue;
        if ((walls && outside_box(p, s->params.dt, s->params.h)) ||
            (boundary && through_boundary(p, s->params.h))) {
            *particle_id = p->id;
            return SPH_ESCAPED;
        }
    }
    return SPH_STABLE;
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
    const int elastic = s->params.scheme == SPH_SCHEME_WCSPH && (s->effects & SPH_PRESSURE);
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
