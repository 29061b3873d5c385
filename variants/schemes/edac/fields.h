/* The EDAC scheme (entropically damped artificial compressibility,
 * Ramachandran & Puri 2019, Computers & Fluids 179, 579-594; docs/physics.md)
 * with the transport velocity of Adami, Hu & Adams (2013), as PySPH 1.0b2's
 * EDACScheme writes it for internal flows: what the core generates from, as
 * macros (schemes/schemes.h). */
#ifndef SPH_EDAC_FIELDS_H
#define SPH_EDAC_FIELDS_H

#define SPH_EDAC_EFFECTS                                                                  \
    (SPH_GRAVITY | SPH_PRESSURE | SPH_WALLS | SPH_LAMINAR_VISCOSITY |                     \
     SPH_PRESSURE_EVOLUTION | SPH_PRESSURE_DAMPING | SPH_TRANSPORT_VELOCITY |              \
     SPH_BOUNDARY_PARTICLES | SPH_GENERALIZED_WALLS | SPH_AVERAGE_PRESSURE |              \
     SPH_ARTIFICIAL_STRESS)
/* "all": the pressure with its equation and damping, gravity, and boundary
 * particles with the generalized walls (PySPH's EDAC walls; dynamic ones
 * let the still tank's motion grow 5x more by t = 3); the laminar
 * viscosity (it needs its nu), the transport velocity (its pb, and an
 * internal flow: PySPH turns it off at a free surface) with its average
 * pressure and artificial stress, and the damped-reflection walls are asked for by name. */
#define SPH_EDAC_ALL                                                                      \
    (SPH_GRAVITY | SPH_PRESSURE | SPH_PRESSURE_EVOLUTION | SPH_PRESSURE_DAMPING |         \
     SPH_BOUNDARY_PARTICLES | SPH_GENERALIZED_WALLS)

/* Its term effects (see reference/fields.h). */
#define SPH_EDAC_TERMS                                                                    \
    (SPH_PRESSURE | SPH_PRESSURE_EVOLUTION | SPH_PRESSURE_DAMPING | SPH_TRANSPORT_VELOCITY | \
     SPH_LAMINAR_VISCOSITY)
#define SPH_EDAC_TERM_SUBSETS(X, name, ...)                                               \
    SPH_SUBSETS_5(X, name##__edac, SPH_TERMS_EDAC, SPH_PRESSURE, pressure,                \
                  SPH_PRESSURE_EVOLUTION, pressure_evolution, SPH_PRESSURE_DAMPING,       \
                  pressure_damping, SPH_TRANSPORT_VELOCITY, transport_velocity,           \
                  SPH_LAMINAR_VISCOSITY, laminar_viscosity, __VA_ARGS__)

/* The density is a sum over neighbours, rho_i = m sum_j W_ij (PySPH's
 * SummationDensity), a pass of its own: 1, and its density case. */
#define SPH_EDAC_SUMS_DENSITY 1
#define SPH_EDAC_DENSITY_CASES(X, ...) X(SPH_TERMS_EDAC, edac, __VA_ARGS__)

/* Its fields of the particle record, as an anonymous struct (core/state.h):
 * the pressure at the full step (predicted like v) and at the half step. */
#define SPH_EDAC_RECORD                                                                   \
    struct {                                                                              \
        real pressure;                                                                    \
        real pressure_half;                                                               \
    };

/* The field it integrates in time from the core's rate drho (here dp/dt),
 * as X(full step, half step, ...) (core/integrate.c): the pressure. */
#define SPH_EDAC_INTEGRATED(X, ...) X(pressure, pressure_half, __VA_ARGS__)

/* The effect that advects its particles with the transport velocity (the
 * core's shift_ax, shift_ay: the background pressure's acceleration). */
#define SPH_EDAC_SHIFT_EFFECT SPH_TRANSPORT_VELOCITY

/* Its case of the generalized walls (core/generalized_walls.c): its pair.h
 * declares sph_edac_fluid_pressure and sph_edac_wall_pressure. */
#define SPH_EDAC_WALL_CASES(X, ...) X(EDAC, edac, __VA_ARGS__)

/* Its kernel constants, with the smoothing length l = h/2 of the Wendland
 * C2 kernel, set by sph_edac_constants (edac/edac.c). */
#define SPH_EDAC_CONSTANTS                                                                \
    real edac_density_scale;    /* m aD, aD = 7/(4 pi l^2): m W_ij = m aD (1 - s)^4 (1 + 4s), s = r/h */ \
    real edac_gradient_scale;   /* -5 aD / l^2: grad_i W_ij = edac_gradient_scale (1 - s)^3 x_ij */ \
    real edac_eta2;             /* 0.01 l^2 */                                            \
    real edac_sound_mass;       /* c0^2 m */                                              \
    real edac_viscous_scale;    /* 2 nu m */                                              \
    real edac_damping_scale;    /* 2 nu_edac m, nu_edac = alpha_edac l c0 / 8 */          \
    real edac_background_scale; /* pb m */

/* What its pair term reads of both particles beyond x, y, vx, vy and rho. */
#define SPH_EDAC_PAIR_FIELDS(X, ...) X(pressure, __VA_ARGS__)

#endif
