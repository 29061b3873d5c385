/* Leapfrog time integration, the damped-reflection walls and the stability
 * check, one pass over the particles. With parallel set, the pass runs as
 * `omp parallel for` (the parallel variants on more than one thread,
 * sph_variant_integrates_in_parallel). */
#ifndef SPH_INTEGRATE_H
#define SPH_INTEGRATE_H

#include "observe.h"
#include "state.h"

/* First step, from full-step velocities, with dt = s->params.dt:
 *   vh = v + a dt/2;  v += a dt;  x += vh dt;  then the walls.
 * In the wcsph scheme rho moves the same way with drho/dt, and boundary
 * particles keep their place. Each particle is moved, reflected and checked
 * (sph_particle_stability) in one pass over the records; returns the verdict
 * of sph_check_stability on the moved state, the failing id in
 * *failed_particle. */
sph_stability sph_leapfrog_start(sph_state *s, int parallel, uint32_t *failed_particle);

/* Every later step (kick-drift-kick, which takes a varying dt):
 *   vh += a (dt_previous + dt)/2;  v = vh + a dt/2;  x += vh dt;  then the walls
 * and the check, as sph_leapfrog_start. With a fixed dt the kick is a dt,
 * the reference code's step. */
sph_stability sph_leapfrog_step(sph_state *s, int parallel, uint32_t *failed_particle);

#endif
