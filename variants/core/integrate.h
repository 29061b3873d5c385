/* Leapfrog time integration and the damped-reflection walls. With parallel
 * set, each loop runs as `omp parallel for` (the parallel variants on more
 * than one thread, sph_variant_integrates_in_parallel). */
#ifndef SPH_INTEGRATE_H
#define SPH_INTEGRATE_H

#include "state.h"

/* First step, from full-step velocities, with dt = s->params.dt:
 *   vh = v + a dt/2;  v += a dt;  x += vh dt;  then the walls.
 * In the wcsph scheme rho moves the same way with drho/dt, and boundary
 * particles keep their place. */
void sph_leapfrog_start(sph_state *s, int parallel);

/* Every later step (kick-drift-kick, which takes a varying dt):
 *   vh += a (dt_previous + dt)/2;  v = vh + a dt/2;  x += vh dt;  then the walls.
 * With a fixed dt the kick is a dt, the reference code's step. */
void sph_leapfrog_step(sph_state *s, int parallel);

/* Damped reflection off the box [SPH_BOX_MIN, SPH_BOX_MAX]^2, per axis and
 * per wall crossed. Does nothing unless the walls effect is on. */
void sph_apply_walls(sph_state *s, int parallel);

#endif
