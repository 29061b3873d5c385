/* The physics schemes, one row each of SPH_SCHEMES: (NAME, name), NAME its
 * upper-case name in the identifiers it owns (SPH_SCHEME_<NAME>,
 * SPH_TERMS_<NAME>, SPH_<NAME>_*) and name its folder, its row
 * (sph_scheme_<name>, in <name>/<name>.c) and its lower-case identifiers.
 * Every X of SPH_SCHEMES takes (NAME, name, ...).
 * Everything the core and the variants know of a scheme is generated from
 * these rows and from what its folder declares (docs/adding-a-scheme.md):
 *   <name>/fields.h  its effects, term effects, whether it sums its
 *                    density, record fields, kernel constants and pair
 *                    fields, as macros (this file's includes: nothing here
 *                    may need a type);
 *   <name>/pair.h    its pair terms, their flops and its per-particle hooks
 *                    (the includes of schemes/pairs.h);
 *   <name>/<name>.c  its row (core/scheme.h) and its set-up.
 * A loop in a variant never names a scheme or a scheme's field: it asks the
 * generated helpers (core/kernel.h, core/pair_cache.h). */
#ifndef SPH_SCHEMES_H
#define SPH_SCHEMES_H

#define SPH_SCHEMES(X, ...)                                                               \
    X(REFERENCE, reference, __VA_ARGS__)                                                  \
    X(WCSPH, wcsph, __VA_ARGS__)                                                          \
    X(EDAC, edac, __VA_ARGS__)

/* X(NAME, name, ...) once per row: X takes the row and whatever SPH_SCHEMES
 * passes on after X (here nothing). */
#define SPH_EACH_SCHEME(X) SPH_SCHEMES(X, )

#include "reference/fields.h"
#include "wcsph/fields.h"
#include "edac/fields.h"

#endif
