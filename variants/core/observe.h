/* Observables of a state (the driver's self-check) and the stability check. */
#ifndef SPH_OBSERVE_H
#define SPH_OBSERVE_H

#include <math.h>

#include "effects.h"
#include "params.h"
#include "state.h"

typedef struct sph_observables {
    double kinetic_energy;            /* sum m |v|^2 / 2 */
    double potential_energy;          /* sum m g y (0 with gravity off) */
    double momentum[2];               /* sum m v */
    double centre_of_mass[2];         /* sum x / n (equal masses) */
    double max_abs_density_deviation; /* max |rho - rho0| / rho0 */
} sph_observables;

/* Of the fluid particles (boundary particles are the walls). */
sph_observables sph_observe(const sph_state *s);

/* SPH_DT_COLLAPSE: the adaptive dt fell below SPH_DT_COLLAPSE_RATIO of the
 * first step's (the driver's check; a run that would crawl instead). */
/* SPH_ENERGY_GROWTH: the total energy passed the driver's --energy-limit
 * times its start (sph_guard_energy). */
typedef enum {
    SPH_STABLE = 0,
    SPH_NON_FINITE,
    SPH_ESCAPED,
    SPH_DT_COLLAPSE,
    SPH_ENERGY_GROWTH
} sph_stability;
#define SPH_DT_COLLAPSE_RATIO 1e-3

/* How far outside the box a particle may be after the walls have acted.
 * A particle that crosses two walls in one step (a corner) is mirrored in the
 * first and then pulled back along its path by v (1 - DAMP) tb for the
 * second, which can leave it just across the first wall again, by at most
 * about |v| dt / 3; the next step's walls bring it back. Anything beyond
 * min(|v| dt, h) is a lost particle. */
static inline int sph_outside_box(const sph_particle *p, double dt, double h)
{
    const double speed = fabs((double)p->vx) + fabs((double)p->vy);
    const double slack = speed * dt < h ? speed * dt : h;
    return p->x < SPH_BOX_MIN - slack || p->x > SPH_BOX_MAX + slack ||
           p->y < SPH_BOX_MIN - slack || p->y > SPH_BOX_MAX + slack;
}

/* Boundary particles stand in K >= h/dx layers outside the box: a fluid
 * particle beyond h outside it has gone through them. */
static inline int sph_through_boundary(const sph_particle *p, double h)
{
    return p->x < SPH_BOX_MIN - h || p->x > SPH_BOX_MAX + h || p->y < SPH_BOX_MIN - h ||
           p->y > SPH_BOX_MAX + h;
}

/* One particle's verdict: SPH_NON_FINITE for a non-finite position,
 * velocity or density; SPH_ESCAPED, with the walls on, for a fluid particle
 * still outside the box after the walls have acted (beyond the slack a
 * corner bounce leaves), or, with boundary particles, for one more than h
 * outside the box (through the layers); else SPH_STABLE. Inline: the
 * leapfrog checks each particle in the pass that moves it. */
static inline sph_stability sph_particle_stability(const sph_state *s, const sph_particle *p)
{
    if (!isfinite(p->x) || !isfinite(p->y) || !isfinite(p->vx) || !isfinite(p->vy) ||
        !isfinite(p->rho))
        return SPH_NON_FINITE;
    if (p->id >= s->fluid_count)
        return SPH_STABLE;
    if (((s->effects & SPH_WALLS) && sph_outside_box(p, s->params.dt, s->params.h)) ||
        ((s->effects & SPH_BOUNDARY_PARTICLES) && sph_through_boundary(p, s->params.h)))
        return SPH_ESCAPED;
    return SPH_STABLE;
}

/* The first particle in array order whose verdict is not SPH_STABLE (the
 * driver's checks of a whole state; each step's check is fused into the
 * leapfrog). Returns SPH_STABLE, or the problem and that particle's id. */
sph_stability sph_check_stability(const sph_state *s, uint32_t *particle_id);

/* The verdict of the particle at array index first (SPH_STABLE when first
 * >= n), its id into *particle_id: the end of a search for the first. */
sph_stability sph_stability_of(const sph_state *s, long long first, uint32_t *particle_id);

const char *sph_stability_name(sph_stability stability);

/* What the energy guard watches, of the fluid particles: kinetic energy,
 * gravitational energy m g (y - floor_y), and under the wcsph scheme with
 * pressure on the elastic energy the Tait fluid stores in compression,
 * sum m e(rho), e = B/rho0^7 (rho^6 - rho0^6)/6 + B (1/rho - 1/rho0). In
 * exact physics this sum only falls (viscosity and walls take energy out).
 * The reference scheme's summation density is short by up to half at a free
 * surface, so an elastic energy of it would be that deficit, not a stored
 * energy: it counts kinetic and gravitational energy only. */
double sph_guard_energy(const sph_state *s, double floor_y);

/* Whether every observable of the JSON line is finite (the kinetic energy
 * of finite speeds near the float range is not). */
int sph_observables_finite(const sph_observables *o);

/* The fluid particle with the largest speed: the one named when a sum
 * over all of them (the energy) goes wrong. */
uint32_t sph_fastest_particle(const sph_state *s);

#endif
