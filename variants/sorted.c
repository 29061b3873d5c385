/* sorted: binned plus a linear-time counting sort of the particle array by
 * bin every --sort-every steps (by default the seed study's schedule), so that a
 * bin's particles are adjacent in memory. Same gather kernels as binned. */
#include "binned.h"
#include "core/bins.h"
#include "core/variant.h"

const sph_variant sph_variant_sorted = {
    .name = "sorted",
    .description = "binned plus a counting sort of the particles by bin every --sort-every "
                   "steps, for locality",
    .pair_visits = 2,
    SPH_SORTED_CELL_LIST,
    .density = sph_binned_density,
    .accel = sph_binned_accel,
};
