/* Effects a scene can ask for. The mask is read once per step and turned
 * into a compile-time constant by SPH_DISPATCH_PAIR_EFFECTS, so a disabled
 * effect costs no loads and no flops inside a pair loop. */
#ifndef SPH_EFFECTS_H
#define SPH_EFFECTS_H

enum {
    SPH_GRAVITY = 1u << 0,
    SPH_PRESSURE = 1u << 1,
    SPH_VISCOSITY = 1u << 2,
    SPH_WALLS = 1u << 3,
    SPH_ALL_EFFECTS = SPH_GRAVITY | SPH_PRESSURE | SPH_VISCOSITY | SPH_WALLS,
    SPH_PAIR_EFFECTS = SPH_PRESSURE | SPH_VISCOSITY
};

/* Parses "gravity,pressure" (or "none", or "all") into a mask. Returns 0 on
 * success; on failure writes the offending name into bad (size bad_size). */
int sph_parse_effects(const char *list, unsigned *mask, char *bad, unsigned long bad_size);

/* Name of one effect bit, or NULL. */
const char *sph_effect_name(unsigned bit);

/* Calls loop(EFFECTS, ...) with EFFECTS the pair effects of mask as a literal
 * constant; loop must be an always-inline function so that each case is a
 * separately compiled pair loop with the dead terms removed. */
#define SPH_DISPATCH_PAIR_EFFECTS(mask, loop, ...)                                  \
    do {                                                                           \
        switch ((mask) & SPH_PAIR_EFFECTS) {                                       \
        case SPH_PRESSURE | SPH_VISCOSITY:                                         \
            loop(SPH_PRESSURE | SPH_VISCOSITY, __VA_ARGS__);                       \
            break;                                                                 \
        case SPH_PRESSURE:                                                         \
            loop(SPH_PRESSURE, __VA_ARGS__);                                       \
            break;                                                                 \
        case SPH_VISCOSITY:                                                        \
            loop(SPH_VISCOSITY, __VA_ARGS__);                                      \
            break;                                                                 \
        default:                                                                   \
            loop(0u, __VA_ARGS__);                                                 \
            break;                                                                 \
        }                                                                          \
    } while (0)

#endif
