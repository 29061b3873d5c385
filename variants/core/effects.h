/* Effects a scene can ask for, per scheme. The mask is read once per step
 * and turned into a compile-time constant by SPH_DISPATCH_PAIR_TERMS, so a
 * disabled effect costs no loads and no flops inside a pair loop; with no
 * pair effect at all no pair loop runs (core/variant.c). */
#ifndef SPH_EFFECTS_H
#define SPH_EFFECTS_H

#include "params.h"
#include "scheme.h"

enum {
    SPH_GRAVITY = 1u << 0,
    SPH_PRESSURE = 1u << 1,
    SPH_VISCOSITY = 1u << 2,
    SPH_WALLS = 1u << 3,
    SPH_DENSITY_DIFFUSION = 1u << 4,    /* wcsph: delta-SPH */
    SPH_BOUNDARY_PARTICLES = 1u << 5,   /* wcsph: fixed particles outside the box */
    SPH_KNOWN_EFFECTS = (1u << 6) - 1,
    /* What each scheme defines ("all" of the reference is all four). */
    SPH_REFERENCE_EFFECTS = SPH_GRAVITY | SPH_PRESSURE | SPH_VISCOSITY | SPH_WALLS,
    SPH_WCSPH_EFFECTS = SPH_GRAVITY | SPH_PRESSURE | SPH_VISCOSITY | SPH_WALLS |
                        SPH_DENSITY_DIFFUSION | SPH_BOUNDARY_PARTICLES,
    /* "all" in wcsph: boundary particles are its walls. */
    SPH_WCSPH_ALL = SPH_WCSPH_EFFECTS & ~SPH_WALLS,
    /* The effects computed in the pair loops: with none of them on, there is
     * no binning, no density and no neighbour loop. Boundary particles only
     * act through the pair terms, so they count as one too. */
    SPH_PAIR_EFFECTS = SPH_PRESSURE | SPH_VISCOSITY | SPH_DENSITY_DIFFUSION | SPH_BOUNDARY_PARTICLES,
    /* Stands for "all" until the scheme is known (sph_resolve_effects). */
    SPH_ALL_PENDING = 1u << 30,
};

/* Parses "gravity,pressure" (or "none", or "all") into a mask. Returns 0 on
 * success; on failure writes the offending name into bad (size bad_size). */
int sph_parse_effects(const char *list, unsigned *mask, char *bad, unsigned long bad_size);

/* Replaces "all" by the scheme's and checks the mask against the scheme
 * (an effect it does not define; walls together with boundary particles).
 * Returns 0, or -1 with one line in err. */
int sph_resolve_effects(sph_scheme scheme, unsigned *mask, char *err, unsigned long err_size);

/* Name of one effect bit, or NULL. */
const char *sph_effect_name(unsigned bit);

/* The scheme bit of a pair-term constant: SPH_DISPATCH_PAIR_TERMS passes
 * loop(TERMS, ...) with TERMS = the pair effects | SPH_TERMS_WCSPH for the
 * wcsph scheme, so one constant picks the scheme and its terms. */
#define SPH_TERMS_WCSPH (1u << 16)

/* Calls loop(TERMS, ...) with TERMS a literal constant naming the scheme and
 * its pair effects; loop must be an always-inline function so that each
 * case is a separately compiled pair loop with the dead terms removed.
 * Boundary particles change no pair term, so they select no case. */
#define SPH_DISPATCH_PAIR_TERMS(s, loop, ...)                                              \
    do {                                                                                   \
        const unsigned dispatch_terms_ =                                                   \
            ((s)->effects & (SPH_PRESSURE | SPH_VISCOSITY | SPH_DENSITY_DIFFUSION)) |      \
            sph_scheme_of_state((s))->terms;                                               \
        switch (dispatch_terms_) {                                                         \
        case SPH_PRESSURE | SPH_VISCOSITY:                                                 \
            loop(SPH_PRESSURE | SPH_VISCOSITY, __VA_ARGS__);                               \
            break;                                                                         \
        case SPH_PRESSURE:                                                                 \
            loop(SPH_PRESSURE, __VA_ARGS__);                                               \
            break;                                                                         \
        case SPH_VISCOSITY:                                                                \
            loop(SPH_VISCOSITY, __VA_ARGS__);                                              \
            break;                                                                         \
        case SPH_TERMS_WCSPH | SPH_PRESSURE | SPH_VISCOSITY | SPH_DENSITY_DIFFUSION:       \
            loop(SPH_TERMS_WCSPH | SPH_PRESSURE | SPH_VISCOSITY | SPH_DENSITY_DIFFUSION,    \
                 __VA_ARGS__);                                                             \
            break;                                                                         \
        case SPH_TERMS_WCSPH | SPH_PRESSURE | SPH_VISCOSITY:                               \
            loop(SPH_TERMS_WCSPH | SPH_PRESSURE | SPH_VISCOSITY, __VA_ARGS__);             \
            break;                                                                         \
        case SPH_TERMS_WCSPH | SPH_PRESSURE | SPH_DENSITY_DIFFUSION:                       \
            loop(SPH_TERMS_WCSPH | SPH_PRESSURE | SPH_DENSITY_DIFFUSION, __VA_ARGS__);     \
            break;                                                                         \
        case SPH_TERMS_WCSPH | SPH_VISCOSITY | SPH_DENSITY_DIFFUSION:                      \
            loop(SPH_TERMS_WCSPH | SPH_VISCOSITY | SPH_DENSITY_DIFFUSION, __VA_ARGS__);    \
            break;                                                                         \
        case SPH_TERMS_WCSPH | SPH_PRESSURE:                                               \
            loop(SPH_TERMS_WCSPH | SPH_PRESSURE, __VA_ARGS__);                             \
            break;                                                                         \
        case SPH_TERMS_WCSPH | SPH_VISCOSITY:                                              \
            loop(SPH_TERMS_WCSPH | SPH_VISCOSITY, __VA_ARGS__);                            \
            break;                                                                         \
        case SPH_TERMS_WCSPH | SPH_DENSITY_DIFFUSION:                                      \
            loop(SPH_TERMS_WCSPH | SPH_DENSITY_DIFFUSION, __VA_ARGS__);                    \
            break;                                                                         \
        case SPH_TERMS_WCSPH:                                                              \
            loop(SPH_TERMS_WCSPH, __VA_ARGS__);                                            \
            break;                                                                         \
        default:                                                                           \
            loop(0u, __VA_ARGS__);                                                         \
            break;                                                                         \
        }                                                                                  \
    } while (0)

#endif
