/* Effects a scene can ask for, per scheme. The mask is read once per step
 * and turned into a compile-time constant by SPH_DISPATCH_PAIR_TERMS (a
 * function per case, SPH_PAIR_TERM_FUNCTIONS), so a
 * disabled effect costs no loads and no flops inside a pair loop; with no
 * pair effect at all no pair loop runs (core/variant.c). */
#ifndef SPH_EFFECTS_H
#define SPH_EFFECTS_H

#include "../schemes/schemes.h"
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

/* Each scheme's bit in a pair-term constant: each case of
 * SPH_PAIR_TERM_FUNCTIONS calls loop(TERMS, ...) with TERMS = the pair
 * effects | the scheme's SPH_TERMS_<NAME>, so one constant picks the scheme
 * and its terms. */
#define SPH_TERMS_BIT(NAME, name, ...) SPH_TERMS_##NAME = 1u << (16 + SPH_SCHEME_##NAME),
enum { SPH_EACH_SCHEME(SPH_TERMS_BIT) };
#undef SPH_TERMS_BIT

/* Every scheme's cases: its fields.h's SPH_<NAME>_TERM_SUBSETS, which
 * lists its term effects, the effects that change its pair term (its
 * pair.h): SPH_SUBSETS_<count>(X, its name, its bit, then each term
 * effect's bit and name, ...) gives a case for every subset of them. A new
 * term effect is one more pair of arguments in its schemes' lines (and
 * SPH_SUBSETS_<count + 1> where none has as many yet); the masks are the
 * schemes' rows' too (terms_mask). */
#define SPH_SCHEME_TERM_SUBSETS_OF(NAME, name, X, function, ...)                          \
    SPH_##NAME##_TERM_SUBSETS(X, function, __VA_ARGS__)
#define SPH_SCHEME_TERM_CASES(X, function, ...)                                           \
    SPH_SCHEMES(SPH_SCHEME_TERM_SUBSETS_OF, X, function, __VA_ARGS__)

/* X(TERMS, NAME, ...) once per subset of the term bits t1..tk over base;
 * NAME is name followed by __<effect> for each term effect of the subset,
 * in the order the scheme's line gives them
 * (gather_accel_terms__wcsph__pressure__viscosity): the symbol a disassembly or
 * a profile shows for that case, and what tests/test_vector_code.py
 * reads. */
#define SPH_SUBSETS_0(X, name, base, ...) X(base, name, __VA_ARGS__)
#define SPH_SUBSETS_1(X, name, base, t1, n1, ...)                                         \
    SPH_SUBSETS_0(X, name, base, __VA_ARGS__)                                             \
    SPH_SUBSETS_0(X, name##__##n1, (base) | (t1), __VA_ARGS__)
#define SPH_SUBSETS_2(X, name, base, t1, n1, t2, n2, ...)                                 \
    SPH_SUBSETS_1(X, name, base, t2, n2, __VA_ARGS__)                                     \
    SPH_SUBSETS_1(X, name##__##n1, (base) | (t1), t2, n2, __VA_ARGS__)
#define SPH_SUBSETS_3(X, name, base, t1, n1, t2, n2, t3, n3, ...)                         \
    SPH_SUBSETS_2(X, name, base, t2, n2, t3, n3, __VA_ARGS__)                             \
    SPH_SUBSETS_2(X, name##__##n1, (base) | (t1), t2, n2, t3, n3, __VA_ARGS__)
#define SPH_SUBSETS_4(X, name, base, t1, n1, t2, n2, t3, n3, t4, n4, ...)                 \
    SPH_SUBSETS_3(X, name, base, t2, n2, t3, n3, t4, n4, __VA_ARGS__)                     \
    SPH_SUBSETS_3(X, name##__##n1, (base) | (t1), t2, n2, t3, n3, t4, n4, __VA_ARGS__)
#define SPH_SUBSETS_5(X, name, base, t1, n1, t2, n2, t3, n3, t4, n4, t5, n5, ...)         \
    SPH_SUBSETS_4(X, name, base, t2, n2, t3, n3, t4, n4, t5, n5, __VA_ARGS__)             \
    SPH_SUBSETS_4(X, name##__##n1, (base) | (t1), t2, n2, t3, n3, t4, n4, t5, n5, __VA_ARGS__)

#define SPH_UNPARENTHESIZE(...) __VA_ARGS__
/* One function of its own per case: a pair loop compiled inside one
 * function with all the others is allocated registers as part of
 * a function too large for GCC to treat each inner loop as a region of its
 * own, and its loop invariants (x_i, y_i, h^2, the array bases) are then
 * reloaded from the stack at every candidate. noinline, since a static
 * function called once would be inlined straight back into the dispatch. */
#define SPH_TERMS_FUNCTION(terms, name, loop, params, args)                               \
    static __attribute__((noinline)) void name params                                     \
    {                                                                                     \
        loop((terms), SPH_UNPARENTHESIZE args);                                           \
    }
#define SPH_TERMS_CASE(terms, name, ...)                                                  \
    case (terms):                                                                         \
        name(__VA_ARGS__);                                                                \
        break;

/* At file scope: defines name__<scheme>[__<effect>...](params), one
 * function per case, each calling loop(TERMS, args) with TERMS its literal
 * constant; loop must be an always-inline function so that each case is a
 * separately compiled pair loop with the dead terms removed. params and
 * args are parenthesised lists. A parameter the loop reads in its inner
 * loops is best passed by value (the kernel constants): through a pointer
 * the compiler must assume a store to a particle's fields may change it.
 * The functions may run inside an `omp parallel` region of their caller and
 * hold orphaned `omp for` loops: a region inside them would be outlined
 * before the constant reaches it. */
#define SPH_PAIR_TERM_FUNCTIONS(name, loop, params, args)                                 \
    SPH_SCHEME_TERM_CASES(SPH_TERMS_FUNCTION, name, loop, params, args)

/* Calls the case of SPH_PAIR_TERM_FUNCTIONS(name, ...) that s's scheme and
 * effects select, with the arguments given. The switch's value is the
 * state's effects within its scheme's term effects, plus its scheme's bit:
 * always one of the generated cases. */
#define SPH_DISPATCH_PAIR_TERMS(s, name, ...)                                              \
    do {                                                                                   \
        const sph_scheme_row *dispatch_scheme_ = sph_scheme_of_state((s));                 \
        const unsigned dispatch_terms_ =                                                   \
            ((s)->effects & dispatch_scheme_->terms_mask) | dispatch_scheme_->terms;       \
        switch (dispatch_terms_) {                                                         \
            SPH_SCHEME_TERM_CASES(SPH_TERMS_CASE, name, __VA_ARGS__)                       \
        default:                                                                           \
            __builtin_unreachable();                                                       \
        }                                                                                  \
    } while (0)

/* The bit of scheme in a pair-term constant, for code that holds the
 * scheme as a value (SPH_TERMS_BIT above). */
static inline unsigned sph_scheme_terms_bit(sph_scheme scheme)
{
    return 1u << (16 + (unsigned)scheme);
}

/* The density passes' cases, one per scheme that sums its density (its
 * SPH_<NAME>_DENSITY_CASES): at file scope SPH_DENSITY_FUNCTIONS(name,
 * loop, (params), (args)) defines name__<scheme>(params), each calling
 * loop(its bit, args) as SPH_PAIR_TERM_FUNCTIONS does, and
 * SPH_DISPATCH_DENSITY(s, name, args...) calls the state's (none under a
 * scheme that does not sum its density, whose density pass is never run:
 * core/variant.c). */
#define SPH_DENSITY_FUNCTION(bit, scheme, name, loop, params, args)                       \
    SPH_TERMS_FUNCTION(bit, name##__##scheme, loop, params, args)
#define SPH_SCHEME_DENSITY_FUNCTIONS(NAME, name, ...)                                     \
    SPH_##NAME##_DENSITY_CASES(SPH_DENSITY_FUNCTION, __VA_ARGS__)
#define SPH_DENSITY_FUNCTIONS(name, loop, params, args)                                   \
    SPH_SCHEMES(SPH_SCHEME_DENSITY_FUNCTIONS, name, loop, params, args)

#define SPH_DENSITY_CASE(bit, scheme, name, ...)                                          \
    case (bit):                                                                           \
        name##__##scheme(__VA_ARGS__);                                                    \
        break;
#define SPH_SCHEME_DENSITY_CASES(NAME, name, ...)                                         \
    SPH_##NAME##_DENSITY_CASES(SPH_DENSITY_CASE, __VA_ARGS__)
#define SPH_DISPATCH_DENSITY(s, name, ...)                                                 \
    do {                                                                                   \
        switch (sph_scheme_terms_bit((s)->params.scheme)) {                                \
            SPH_SCHEMES(SPH_SCHEME_DENSITY_CASES, name, __VA_ARGS__)                       \
        default:                                                                           \
            break;                                                                         \
        }                                                                                  \
    } while (0)

#endif
