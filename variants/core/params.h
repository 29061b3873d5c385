/* Physical and numerical parameters of both schemes: the reference scheme
 * with the defaults of Bindel's teaching code (CS 5220), and the WCSPH
 * scheme (docs/design.md section 2b). */
#ifndef SPH_PARAMS_H
#define SPH_PARAMS_H

typedef enum { SPH_SCHEME_REFERENCE = 0, SPH_SCHEME_WCSPH = 1, SPH_SCHEME_COUNT } sph_scheme;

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
} sph_params;

/* Walls of the damped-reflection box, used only when the walls effect is on;
 * the boundary particles of the wcsph scheme are laid outside the same box. */
#define SPH_BOX_MIN 0.0
#define SPH_BOX_MAX 1.0
/* Coefficient of restitution of the walls. */
#define SPH_WALL_DAMP 0.75

sph_params sph_default_params(void);

/* The scheme's name ("reference", "wcsph"), and the scheme of a name
 * (-1 when unknown). */
const char *sph_scheme_name(sph_scheme scheme);
int sph_scheme_of(const char *name);

/* base at kernel radius h with the time step scaled with it,
 *   dt = base.dt * h / base.h,
 * the rule of the harness's sweeps (harness/scene.py, scene_at_h): at a fixed
 * geometry the pair accelerations grow like 1/h, so dt ~ h keeps a dt^2 / h,
 * a step's displacement in units of h, the same at every resolution. */
sph_params sph_params_at_h(sph_params base, double h);

#endif
