/* Physical and numerical parameters, with the defaults of Bindel's
 * reference code (CS 5220). */
#ifndef SPH_PARAMS_H
#define SPH_PARAMS_H

typedef struct sph_params {
    double h;    /* kernel radius */
    double dt;   /* time step */
    double rho0; /* reference density */
    double k;    /* bulk modulus */
    double mu;   /* viscosity */
    double g;    /* gravity, acting along -y */
} sph_params;

/* Walls of the damped-reflection box, used only when the walls effect is on. */
#define SPH_BOX_MIN 0.0
#define SPH_BOX_MAX 1.0
/* Coefficient of restitution of the walls. */
#define SPH_WALL_DAMP 0.75

sph_params sph_default_params(void);

/* base at kernel radius h with the time step scaled with it,
 *   dt = base.dt * h / base.h,
 * the rule of the harness's sweeps (harness/scene.py, scene_at_h): at a fixed
 * geometry the pair accelerations grow like 1/h, so dt ~ h keeps a dt^2 / h,
 * a step's displacement in units of h, the same at every resolution. */
sph_params sph_params_at_h(sph_params base, double h);

#endif
