/* The generalized wall boundary condition of Adami, Hu & Adams, "A
 * generalized wall boundary condition for smoothed particle hydrodynamics",
 * J. Comput. Phys. 231 (2012) 7057-7075 (docs/physics.md, "Generalized
 * walls"), on the boundary particles of a scheme with a wall case (its
 * fields.h, SPH_<NAME>_WALL_CASES: wcsph, edac; effect generalized_walls,
 * with boundary_particles).
 *
 * Before each force evaluation every boundary particle w takes from the
 * fluid particles f within h (W the schemes' Wendland kernel, x_wf = x_w -
 * x_f, g the body force; a fixed wall has no acceleration of its own):
 *   pressure  p_w = (sum_f p_f W_wf + g . sum_f rho_f x_wf W_wf) / sum_f W_wf   (eq. 27),
 *             p_f the scheme's (sph_<name>_fluid_pressure: wcsph's Tait p,
 *             edac's own field)
 *   its fields from p_w by the scheme (sph_<name>_wall_pressure): wcsph's
 *             density by Tait's equation inverted (eq. 28), so that the pair
 *             terms read p_w / rho_w^2 as they read any particle's, p_w kept
 *             at or above pb; edac's pressure, kept at or above 0
 *   velocity  the wall's own, 0.
 * Decisions: a wall never pulls fluid onto itself (the floors above); a
 * wall particle with no fluid within h takes the pressure of fluid at rest
 * (wcsph's pb, edac's 0). The pair loops read one velocity per particle,
 * in every term, where Adami keeps the wall's own velocity in the continuity
 * equation and puts 2 v_wall - v~_w, v~_w = sum_f v_f W_wf / sum_f W_wf
 * (eqs. 22-23), into the viscous terms only. Measured with verlet under
 * wcsph (still tank at 40 and 60 cells across to t = 3, dam break at 50 to
 * T = 3):
 *   the wall at rest (this code): tank corners at most 4.3%, 4.3%; residual
 *     height RMS 0.031;
 *   -v~_w in every term (Adami's no-slip): corners 7.3%, 6.8%; height 0.029;
 *   -v~_w along the wall, 0 across it: corners 4.8%, 4.7%; height 0.035;
 *   v~_w in every term (free slip): fluid through the walls (escaped) in
 *     all three runs; v~_w along the wall only: the dam break's at step 2586.
 * So the wall keeps its own velocity, a no-slip wall as the dynamic boundary
 * particles are, and free slip is not offered. Every variant reads the
 * boundary particles as they are, so the condition is the same in all of
 * them. */
#ifndef SPH_GENERALIZED_WALLS_H
#define SPH_GENERALIZED_WALLS_H

#include "state.h"

typedef struct sph_walls sph_walls;

/* The workspace of a state with generalized walls, NULL without them (the
 * call below then does nothing) or when memory runs out (*ok = 0). */
sph_walls *sph_walls_create(const sph_state *s, int *ok);
void sph_walls_free(sph_walls *walls);

/* The pressure of the state's scheme at a particle, as its pair terms read
 * it (its sph_<name>_fluid_pressure: wcsph's Tait p, edac's own field); 0
 * under a scheme without a wall case. */
double sph_walls_fluid_pressure(const sph_params *params, const sph_particle *f);

/* Sets every boundary particle's rho and velocity from the fluid round it;
 * with parallel set, in an OpenMP loop. */
void sph_walls_extrapolate(sph_walls *walls, sph_state *s, int parallel);

#endif
