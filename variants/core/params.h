/* Physical and numerical parameters of both schemes: the reference scheme
 * with the defaults of Bindel's teaching code (CS 5220), and the WCSPH
 * scheme (docs/design.md section 2b). */
#ifndef SPH_PARAMS_H
#define SPH_PARAMS_H

#include "../schemes/schemes.h"

/* A scheme is an index into the table of core/scheme.h: SPH_SCHEME_<NAME>,
 * one per row of SPH_SCHEMES (schemes/schemes.h), in its order. */
#define SPH_SCHEME_ENUM(NAME, name, ...) SPH_SCHEME_##NAME,
typedef enum { SPH_EACH_SCHEME(SPH_SCHEME_ENUM) SPH_SCHEME_COUNT } sph_scheme;
#undef SPH_SCHEME_ENUM

/* How a scheme fills its fluid regions (core/init.h): the seed's lattice
 * points (i dx, j dx), or the centres ((i + 1/2) dx, (j + 1/2) dx) of the
 * cells that tile the regions' bounding box from its low corner, as PySPH
 * and DualSPHysics fill, so that a box of side L holds round(L/dx) cells a
 * side and its particles, each standing for its cell, span exactly their
 * count times dx. */
typedef enum { SPH_FILL_LATTICE = 0, SPH_FILL_CELLS = 1 } sph_fill;

/* A fill point within this many spacings of a region's edge counts as on
 * it: a box of side L = k dx then holds the same k lines whichever way k dx
 * rounds (without it, 26 * 0.01923... can fall just below 0.5 and the
 * half-open box takes a 27th line). */
#define SPH_FILL_TOLERANCE 1e-6

typedef struct sph_params {
    sph_scheme scheme;
    double h;    /* cut-off radius in both schemes: pairs closer than h interact */
    double dt;   /* time step (the first one with cfl set) */
    double rho0; /* reference density */
    double k;    /* bulk modulus (reference) */
    double mu;   /* viscosity (reference) */
    double g;    /* gravity, acting along -y */
    double c0;    /* speed of sound (wcsph); 0 until the driver resolves its default */
    double alpha; /* artificial viscosity (wcsph) */
    double delta; /* density diffusion (wcsph) */
    double cfl;   /* Courant number of the adaptive dt (wcsph); 0: fixed dt */
    double nu;    /* kinematic viscosity of the laminar viscosity (wcsph) */
    double pb;    /* background pressure added to Tait's (wcsph); 0: none */
    /* The box's periodic axes, SPH_PERIODIC_X | SPH_PERIODIC_Y (core/periodic.h);
     * 0: none. */
    unsigned periodic;
} sph_params;

enum { SPH_PERIODIC_X = 1u, SPH_PERIODIC_Y = 2u, SPH_PERIODIC_AXES = 3u };

/* Walls of the damped-reflection box, used only when the walls effect is on;
 * the boundary particles of the wcsph scheme are laid outside the same box,
 * and a periodic axis wraps at its sides. */
#define SPH_BOX_MIN 0.0
#define SPH_BOX_MAX 1.0
/* Coefficient of restitution of the walls. */
#define SPH_WALL_DAMP 0.75

sph_params sph_default_params(void);

/* A fill's name ("lattice", "cells"). A scheme's name, fill and traits
 * are its row (core/scheme.h). */
const char *sph_fill_name(sph_fill fill);

/* base at kernel radius h with the time step scaled with it,
 *   dt = base.dt * h / base.h,
 * the rule of the harness's sweeps (harness/scene.py, scene_at_h): at a fixed
 * geometry the pair accelerations grow like 1/h, so dt ~ h keeps a dt^2 / h,
 * a step's displacement in units of h, the same at every resolution. */
sph_params sph_params_at_h(sph_params base, double h);

#endif
