/* What the wcsph scheme needs beyond its pair terms (docs/design.md section
 * 2b): the fluid's height and the speed of sound it sets, the hydrostatic
 * initial density, the mass, the boundary particles and the adaptive time
 * step. */
#ifndef SPH_WCSPH_H
#define SPH_WCSPH_H

#include "state.h"

/* The fluid's extent in y, counting half a fill spacing above the top row
 * and below the bottom one: top = max y + spacing/2, height = top - (min y
 * - spacing/2). */
typedef struct sph_fluid_column {
    double top, height;
} sph_fluid_column;

sph_fluid_column sph_fluid_column_of(const sph_state *s, double spacing);

/* c0 = 10 sqrt(g H), H the fluid's initial height, 10x the fastest flow a
 * fall from H gives (density varies ~1%); 0 without gravity. */
double sph_default_sound_speed(const sph_state *s, double spacing);

/* rho = rho0 (1 + rho0 g (top - y) / B)^(1/7), B = c0^2 rho0 / 7, below the
 * top (rho0 above it and without gravity), for the particles with ids from
 * first_id on (0: all; fluid_count: the boundary particles only). */
void sph_hydrostatic_density(sph_state *s, double top, uint32_t first_id);

/* The box's walls as fixed particles (the dynamic boundary condition,
 * Crespo et al. 2007): the centres ((i + 1/2) spacing, (j + 1/2) spacing)
 * of the cells outside the box, K = ceil(h / spacing) layers on each side,
 * corners filled, the box being M = round(1 / spacing) cells a side from
 * SPH_BOX_MIN. The walls lie on the cells' faces, at SPH_BOX_MIN and
 * SPH_BOX_MIN + M spacing (1 when the spacing divides it): a cell fill of a
 * box from the floor sits half a spacing from the wall, as its first layer
 * does on the other side, and sees a full kernel. At rest, ids from
 * fluid_count on, appended to the particle array (which is reallocated).
 * Returns 0, or -1 when out of memory or past 32-bit ids. */
int sph_add_boundary_particles(sph_state *s, double spacing);

/* The positions of the first boundary layers along each axis (low = -spacing/2,
 * high = (M + 1/2) spacing): a fluid particle must lie strictly between them. */
void sph_boundary_limits(double spacing, double *low, double *high);

/* The CFL time step of the last force evaluation,
 *   dt = C min( min_i sqrt(l / |a_i|), l / (c0 + max_ij |mu_ij|) ),
 * over the fluid particles, l = h/2, C = params.cfl. */
double sph_cfl_dt(const sph_state *s, int parallel);

#endif
