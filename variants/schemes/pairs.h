/* Each scheme's pair terms (its <name>/pair.h), one include per row of
 * SPH_SCHEMES (schemes/schemes.h); core/kernel.h includes this after the
 * types they use. */
#ifndef SPH_PAIRS_H
#define SPH_PAIRS_H

#include "reference/pair.h"
#include "wcsph/pair.h"
#include "edac/pair.h"

#endif
