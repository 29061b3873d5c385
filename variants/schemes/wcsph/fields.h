/* The WCSPH scheme (docs/design.md section 2b): what the core generates
 * from, as macros (schemes/schemes.h). */
#ifndef SPH_WCSPH_FIELDS_H
#define SPH_WCSPH_FIELDS_H

#define SPH_WCSPH_EFFECTS                                                                 \
    (SPH_GRAVITY | SPH_PRESSURE | SPH_VISCOSITY | SPH_WALLS | SPH_DENSITY_DIFFUSION |     \
     SPH_BOUNDARY_PARTICLES | SPH_LAMINAR_VISCOSITY | SPH_GENERALIZED_WALLS)
/* "all": boundary particles are its walls, the dynamic ones; the laminar
 * viscosity (it needs its nu: a dam break has none) and the generalized
 * walls are asked for by name. */
#define SPH_WCSPH_ALL                                                                     \
    (SPH_WCSPH_EFFECTS & ~(SPH_WALLS | SPH_LAMINAR_VISCOSITY | SPH_GENERALIZED_WALLS))

/* Its term effects (see reference/fields.h). */
#define SPH_WCSPH_TERMS                                                                   \
    (SPH_PRESSURE | SPH_VISCOSITY | SPH_DENSITY_DIFFUSION | SPH_LAMINAR_VISCOSITY)
#define SPH_WCSPH_TERM_SUBSETS(X, name, ...)                                              \
    SPH_SUBSETS_4(X, name##__wcsph, SPH_TERMS_WCSPH, SPH_PRESSURE, pressure, SPH_VISCOSITY, \
                  viscosity, SPH_DENSITY_DIFFUSION, density_diffusion,                    \
                  SPH_LAMINAR_VISCOSITY, laminar_viscosity, __VA_ARGS__)

/* The density is integrated from drho/dt, which the acceleration's pair
 * loop computes (the core's rhoh and drho fields): 0, and no density case. */
#define SPH_WCSPH_SUMS_DENSITY 0
#define SPH_WCSPH_DENSITY_CASES(X, ...)

/* Its fields of the particle record, as an anonymous struct (core/state.h):
 * the density at the half step (the leapfrog's) and p / rho^2 with Tait's
 * p, set at the start of each force evaluation (sph_wcsph_particle_start). */
#define SPH_WCSPH_RECORD                                                                  \
    struct {                                                                              \
        real rhoh;                                                                        \
        real pressure_term;                                                               \
    };

/* The field it integrates in time from the core's rate drho, as X(the full
 * step's field, its half step's, ...) (core/integrate.c): the density. */
#define SPH_WCSPH_INTEGRATED(X, ...) X(rho, rhoh, __VA_ARGS__)

/* The effect that advects its particles with a transport velocity (the
 * core's shift_ax, shift_ay): none. */
#define SPH_WCSPH_SHIFT_EFFECT 0u

/* Its case of the generalized walls (core/generalized_walls.c): its pair.h
 * declares sph_wcsph_fluid_pressure and sph_wcsph_wall_pressure. */
#define SPH_WCSPH_WALL_CASES(X, ...) X(WCSPH, wcsph, __VA_ARGS__)

/* Its kernel constants, with the smoothing length l = h/2, set by
 * sph_wcsph_constants (wcsph/wcsph.c). */
#define SPH_WCSPH_CONSTANTS                                                               \
    real gradient_scale;   /* -5 aD / l^2, aD = 7/(4 pi l^2): F_ij = gradient_scale (1 - r/h)^3 */ \
    real eta2;             /* 0.01 l^2 */                                                 \
    real smoothing_length; /* l */                                                        \
    real viscosity_wcsph;  /* alpha c0 */                                                 \
    real diffusion_scale;  /* 2 delta l c0 */                                             \
    real laminar_scale;    /* 4 nu m */                                                   \
    real tait_b;           /* B = c0^2 rho0 / gamma */                                    \
    real tait_offset;      /* B - pb */                                                   \
    real inv_rho0;

/* What its pair term reads of both particles beyond x, y, vx, vy and rho. */
#define SPH_WCSPH_PAIR_FIELDS(X, ...) X(pressure_term, __VA_ARGS__)

#endif
