/* Observables of a state (the driver's self-check) and the stability check. */
#ifndef SPH_OBSERVE_H
#define SPH_OBSERVE_H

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

/* A particle with a non-finite position, velocity or density, or, with the
 * walls on, a fluid particle still outside the box after the walls have
 * acted (beyond the slack a corner bounce leaves, see observe.c), or, with
 * boundary particles, one more than h outside the box (through the layers). Returns
 * SPH_STABLE, or the problem and the first offending particle's id. */
sph_stability sph_check_stability(const sph_state *s, uint32_t *particle_id);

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
