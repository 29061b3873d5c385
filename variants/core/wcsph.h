/* What the wcsph scheme needs beyond its pair terms (docs/design.md section
 * 2b): the fluid's height and the speed of sound it sets, the hydrostatic
 * initial density, the mass, the boundary particles and the adaptive time
 * step. */
#ifndef SPH_WCSPH_H
#define SPH_WCSPH_H

#include "npy.h"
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

/* The exact hydrostatic column of Tait's fluid, dp/dD = rho g at depth D
 * below the surface, p = B ((rho/rho0)^7 - 1), B = c0^2 rho0 / 7, a = rho0 g
 * / B: p = rho0 g d and rho = rho0 (1 + a d)^(1/7) at mass depth d (the
 * depth the fluid above would fill at rest density: p is its weight), at
 * geometric depth D(d) = (7/(6a)) ((1 + a d)^(6/7) - 1).
 *
 * A fill puts its rows at rest-density spacing, each standing for its
 * cell's mass (m = rho0 dx^2); sph_hydrostatic_heights moves each fluid row
 * from lattice depth d = top - y to D(d) below the new surface, keeping the
 * column's bottom face (the floor): the rows then stand rho0/rho apart, so
 * m n = rho wherever rho is hydrostatic and the pressure force a row feels
 * is the weight of the rows above. Returns the new surface (column.top
 * without gravity). */
double sph_hydrostatic_heights(sph_state *s, sph_fluid_column column);

/* rho = rho0 (1 + (6/7) a (top - y))^(1/6), the exact column's density at
 * geometric depth top - y (rho0 above the top and without gravity), for the
 * particles with ids from first_id on (0: all; fluid_count: the boundary
 * particles only). */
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
 * Returns 0, or -1 when out of memory, past 32-bit ids or past
 * SPH_MAX_BOUNDARY_PARTICLES. */
int sph_add_boundary_particles(sph_state *s, double spacing);

/* The boundary particles of a scheme's set-up, checked first: a fill
 * spacing below h, at most SPH_MAX_BOUNDARY_PARTICLES of them. Returns 0,
 * or -1 with one line in err. */
int sph_set_up_boundary_particles(sph_state *s, double spacing, char err[SPH_ERROR_SIZE]);

/* The most boundary particles a run adds: 2^24, about 1 GB of particles in
 * float (1.7 GB in double) before any workspace; the layers of the unit box
 * at a fill spacing of about K 2^-22 = K 2.4e-7 (K layers). The walls cost
 * one particle per wall cell whatever the fluid, so past it the spacing, not
 * the fluid, would decide the run's size. */
#define SPH_MAX_BOUNDARY_PARTICLES 16777216.0

/* How many boundary particles sph_add_boundary_particles adds for h and the
 * fill spacing: 4 K M + 4 K^2 (K = ceil(h / spacing) layers round a box of
 * M cells a side), in double so that it never overflows. */
double sph_boundary_particle_count(double h, double spacing);

/* The positions of the first boundary layers along each axis (low = -spacing/2,
 * high = (M + 1/2) spacing): a fluid particle must lie strictly between them. */
void sph_boundary_limits(double spacing, double *low, double *high);

/* The CFL time step of the last force evaluation,
 *   dt = min( C min( min_i sqrt(l / |a_i|), l / (c0 + max_ij |mu_ij|) ), 0.125 l^2 / nu ),
 * over the fluid particles, l = h/2, C = params.cfl; the last, the laminar
 * viscosity's diffusion limit (Morris et al. 1997), with that effect on and
 * nu > 0 only, as PySPH's examples take it (taylor_green.py: dt_viscous). */
#define SPH_VISCOUS_DT 0.125
double sph_cfl_dt(const sph_state *s, int parallel);

#endif
