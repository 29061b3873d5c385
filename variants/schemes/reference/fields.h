/* The reference scheme (Bindel's teaching code, CS 5220; docs/design.md
 * section 2): what the core generates from, as macros (schemes/schemes.h). */
#ifndef SPH_REFERENCE_FIELDS_H
#define SPH_REFERENCE_FIELDS_H

/* The effects it defines (core/effects.def); "all" is all four. */
#define SPH_REFERENCE_EFFECTS (SPH_GRAVITY | SPH_PRESSURE | SPH_VISCOSITY | SPH_WALLS)
#define SPH_REFERENCE_ALL SPH_REFERENCE_EFFECTS

/* Its term effects, those that change its pair term: every subset of them
 * is a pair loop of its own (core/effects.h, SPH_SUBSETS_<count>: its name,
 * its bit, then each term effect's bit and name). */
#define SPH_REFERENCE_TERMS (SPH_PRESSURE | SPH_VISCOSITY)
#define SPH_REFERENCE_TERM_SUBSETS(X, name, ...)                                          \
    SPH_SUBSETS_2(X, name##__reference, SPH_TERMS_REFERENCE, SPH_PRESSURE, pressure,      \
                  SPH_VISCOSITY, viscosity, __VA_ARGS__)

/* The density is a sum over neighbours, rho_i = sum_j m W_ij, a pass of its
 * own before the accelerations: 1, and its one density case, X(its bit, its
 * name, ...), for the density passes (core/effects.h,
 * SPH_DENSITY_FUNCTIONS), which its pair.h's sph_reference_density_pair
 * and sph_reference_density_self serve. */
#define SPH_REFERENCE_SUMS_DENSITY 1
#define SPH_REFERENCE_DENSITY_CASES(X, ...) X(SPH_TERMS_REFERENCE, reference, __VA_ARGS__)

/* Its fields of the particle record beyond the core's (core/state.h), as an
 * anonymous struct: none. */
#define SPH_REFERENCE_RECORD

/* The field it integrates in time from the core's rate drho, as X(the full
 * step's field, its half step's, ...) (core/integrate.c): none. */
#define SPH_REFERENCE_INTEGRATED(X, ...)

/* The effect that advects its particles with a transport velocity (the
 * core's shift_ax, shift_ay): none. */
#define SPH_REFERENCE_SHIFT_EFFECT 0u

/* Its case of the generalized walls (core/generalized_walls.c), X(NAME,
 * name, ...) where its pair.h declares their hooks: none (it has no
 * boundary particles). */
#define SPH_REFERENCE_WALL_CASES(X, ...)

/* Its kernel constants (core/kernel.h, sph_kernel_constants), set by
 * sph_reference_constants (reference/reference.c). */
#define SPH_REFERENCE_CONSTANTS                                                           \
    real density_self;    /* 4m/(pi h^2): the particle's own contribution */              \
    real density_scale;   /* 4m/(pi h^8) */                                               \
    real w0_scale;        /* m/(pi h^4) */                                                \
    real pressure_scale;  /* 15k */                                                       \
    real viscosity_scale; /* -40 mu */                                                    \
    real coincident_r2;   /* (SPH_COINCIDENT_Q h)^2 */

/* The record fields its pair term reads of both particles beyond the
 * core's x, y, vx, vy and rho, as X(field, ...), passing on what follows
 * X: none. */
#define SPH_REFERENCE_PAIR_FIELDS(X, ...)

#endif
