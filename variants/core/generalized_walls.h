/* The generalized wall boundary condition of Adami, Hu & Adams, "A
 * generalized wall boundary condition for smoothed particle hydrodynamics",
 * J. Comput. Phys. 231 (2012) 7057-7075 (docs/physics.md, "Generalized
 * walls"), on the wcsph scheme's boundary particles (effect
 * generalized_walls, with boundary_particles).
 *
 * Before each force evaluation every boundary particle w takes from the
 * fluid particles f within h (W the scheme's Wendland kernel, x_wf = x_w -
 * x_f, g the body force; a fixed wall has no acceleration of its own):
 *   pressure  p_w = (sum_f p_f W_wf + g . sum_f rho_f x_wf W_wf) / sum_f W_wf   (eq. 27)
 *   density   rho_w from p_w by Tait's equation inverted (eq. 28), so that
 *             the pair terms read p_w / rho_w^2 as they read any particle's
 *   velocity  the wall's own, 0.
 * Decisions: p_w is kept at or above the background pressure (a wall pushes,
 * it never pulls fluid onto itself); a wall particle with no fluid within h
 * has p = pb and rho = rho0. The pair loops read one velocity per particle,
 * in every term: Adami keeps the wall's own velocity in the continuity
 * equation and puts 2 v_wall - v~_w, v~_w = sum_f v_f W_wf / sum_f W_wf
 * (eqs. 22-23), into the viscous terms only. That velocity in every term
 * let the still tank's fluid through the side walls (escaped at step 880 at
 * 40 cells across), as did v~_w (free slip; step 1976) and v~_w along the
 * wall only (step 7299 at 60 cells; the dam break at step 2825 at 50): so
 * the wall keeps its own velocity everywhere, a no-slip wall as the dynamic
 * boundary particles are, and free slip is not offered. Every variant reads
 * the boundary particles as they are, so the condition is the same in all of
 * them. */
#ifndef SPH_GENERALIZED_WALLS_H
#define SPH_GENERALIZED_WALLS_H

#include "state.h"

typedef struct sph_walls sph_walls;

/* The workspace of a state with generalized walls, NULL without them (the
 * call below then does nothing) or when memory runs out (*ok = 0). */
sph_walls *sph_walls_create(const sph_state *s, int *ok);
void sph_walls_free(sph_walls *walls);

/* Sets every boundary particle's rho and velocity from the fluid round it;
 * with parallel set, in an OpenMP loop. */
void sph_walls_extrapolate(sph_walls *walls, sph_state *s, int parallel);

#endif
