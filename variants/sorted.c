/* sorted: binned plus a linear-time counting sort of the particle array by
 * bin every --sort-every steps (by default the seed study's schedule), so that a
 * bin's particles are adjacent in memory. Same gather kernels as binned. */
#include "binned.h"
#include "core/bins.h"
#include "core/variant.h"
#include "core/traffic.h"

static const sph_memory_model memory = {
    .layout = "array of structs",
    .lookup_flops = SPH_CELL_LOOKUP_FLOPS,
    .prepare_flops = SPH_CELL_PREPARE_FLOPS,
    .note = "binned + the counting sort every --sort-every steps",
    .passes = {SPH_PASS_BOUNDING_BOX, SPH_PASS_BIN_INSERT, SPH_PASS_DENSITY, SPH_PASS_ACCEL_START,
               SPH_PASS_ACCEL, SPH_PASS_INTEGRATE, SPH_PASS_CELL_SORT},
};

const sph_variant sph_variant_sorted = {
    .name = "sorted",
    .description = "binned plus a counting sort of the particles by bin every --sort-every "
                   "steps, for locality",
    .pair_visits = 2,
    SPH_SORTED_CELL_LIST,
    .memory = &memory,
    .density = sph_binned_density,
    .accel = sph_binned_accel,
};
