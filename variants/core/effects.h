/* Effects a scene can ask for, per scheme. The mask is read once per step
 * and turned into a compile-time constant by SPH_DISPATCH_PAIR_TERMS, so a
 * disabled effect costs no loads and no flops inside a pair loop; with no
 * pair effect at all no pair loop runs (core/variant.c). */
#ifndef SPH_EFFECTS_H
#define SPH_EFFECTS_H

#include "params.h"
#include "scheme.h"

/* The effects' indices and bits, one per row of effects.def. */
enum {
#define SPH_EFFECT(NAME, name, pairs) SPH_EFFECT_INDEX_##NAME,
#include "effects.def"
#undef SPH_EFFECT
    SPH_EFFECT_COUNT
};

enum {
#define SPH_EFFECT(NAME, name, pairs) SPH_##NAME = 1u << SPH_EFFECT_INDEX_##NAME,
#include "effects.def"
#undef SPH_EFFECT
    SPH_KNOWN_EFFECTS = (1u << SPH_EFFECT_COUNT) - 1,
    /* The effects computed in the pair loops: with none of them on, there is
     * no binning, no density and no neighbour loop. */
    SPH_PAIR_EFFECTS = 0u
#define SPH_EFFECT(NAME, name, pairs) | ((pairs) ? SPH_##NAME : 0u)
#include "effects.def"
#undef SPH_EFFECT
    ,
    /* What each scheme defines ("all" of the reference is all four). */
    SPH_REFERENCE_EFFECTS = SPH_GRAVITY | SPH_PRESSURE | SPH_VISCOSITY | SPH_WALLS,
    SPH_WCSPH_EFFECTS = SPH_GRAVITY | SPH_PRESSURE | SPH_VISCOSITY | SPH_WALLS |
                        SPH_DENSITY_DIFFUSION | SPH_BOUNDARY_PARTICLES | SPH_LAMINAR_VISCOSITY |
                        SPH_GENERALIZED_WALLS,
    /* "all" in wcsph: boundary particles are its walls, the dynamic ones;
     * the laminar viscosity (it needs its nu: a dam break has none) and the
     * generalized walls are asked for by name. */
    SPH_WCSPH_ALL = SPH_WCSPH_EFFECTS &
                    ~(SPH_WALLS | SPH_LAMINAR_VISCOSITY | SPH_GENERALIZED_WALLS),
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

/* Each scheme's pair-term effects, the effects that change a pair term
 * (core/kernel.h): SPH_SUBSETS_<count>(its bit in TERMS, its term effects,
 * loop, ...) gives a case for every subset of them. A new term effect is one
 * more argument in its schemes' lines (and SPH_SUBSETS_<count + 1> where
 * none has as many yet); the masks are the schemes' rows' too
 * (core/scheme.c, terms_mask). */
#define SPH_REFERENCE_TERMS (SPH_PRESSURE | SPH_VISCOSITY)
#define SPH_WCSPH_TERMS                                                                   \
    (SPH_PRESSURE | SPH_VISCOSITY | SPH_DENSITY_DIFFUSION | SPH_LAMINAR_VISCOSITY)
#define SPH_SCHEME_TERM_CASES(loop, ...)                                                  \
    SPH_SUBSETS_2(0u, SPH_PRESSURE, SPH_VISCOSITY, loop, __VA_ARGS__)                     \
    SPH_SUBSETS_4(SPH_TERMS_WCSPH, SPH_PRESSURE, SPH_VISCOSITY, SPH_DENSITY_DIFFUSION,    \
                  SPH_LAMINAR_VISCOSITY, loop, __VA_ARGS__)

/* A case per subset of the term bits t1..tk over base, each calling loop
 * with its constant. */
#define SPH_TERMS_CASE(terms, loop, ...)                                                  \
    case (terms):                                                                         \
        loop((terms), __VA_ARGS__);                                                       \
        break;
#define SPH_SUBSETS_0(base, loop, ...) SPH_TERMS_CASE(base, loop, __VA_ARGS__)
#define SPH_SUBSETS_1(base, t1, loop, ...)                                                \
    SPH_SUBSETS_0(base, loop, __VA_ARGS__) SPH_SUBSETS_0((base) | (t1), loop, __VA_ARGS__)
#define SPH_SUBSETS_2(base, t1, t2, loop, ...)                                            \
    SPH_SUBSETS_1(base, t1, loop, __VA_ARGS__)                                            \
    SPH_SUBSETS_1((base) | (t2), t1, loop, __VA_ARGS__)
#define SPH_SUBSETS_3(base, t1, t2, t3, loop, ...)                                        \
    SPH_SUBSETS_2(base, t1, t2, loop, __VA_ARGS__)                                        \
    SPH_SUBSETS_2((base) | (t3), t1, t2, loop, __VA_ARGS__)
#define SPH_SUBSETS_4(base, t1, t2, t3, t4, loop, ...)                                    \
    SPH_SUBSETS_3(base, t1, t2, t3, loop, __VA_ARGS__)                                    \
    SPH_SUBSETS_3((base) | (t4), t1, t2, t3, loop, __VA_ARGS__)

/* Calls loop(TERMS, ...) with TERMS a constant naming the scheme and its
 * pair-term effects on; loop must be an always-inline function so that each
 * case is a separately compiled pair loop with the dead terms removed. The
 * switch's value is the state's effects within its scheme's term effects,
 * plus its scheme's bit: always one of the generated cases. */
#define SPH_DISPATCH_PAIR_TERMS(s, loop, ...)                                              \
    do {                                                                                   \
        const sph_scheme_row *dispatch_scheme_ = sph_scheme_of_state((s));                 \
        const unsigned dispatch_terms_ =                                                   \
            ((s)->effects & dispatch_scheme_->terms_mask) | dispatch_scheme_->terms;       \
        switch (dispatch_terms_) {                                                         \
            SPH_SCHEME_TERM_CASES(loop, __VA_ARGS__)                                       \
        default:                                                                           \
            __builtin_unreachable();                                                       \
        }                                                                                  \
    } while (0)

#endif
