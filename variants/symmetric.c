/* symmetric: sorted plus each pair computed once and applied to both
 * particles (see symmetric.h), halving the pair work. */
#include <string.h>

#include "core/variant.h"
#include "symmetric.h"
#include "core/traffic.h"

SPH_INLINE void symmetric_density_pairs(const unsigned terms, sph_state *s,
                                        sph_cell_workspace *w, const sph_kernel_constants *c)
{
    memset(w->seen, 0, s->n);
    sph_pair_counts counts = {0};
    for (uint32_t i = 0; i < s->n; ++i)
        sph_symmetric_density_of(terms, s, &w->bins, w->seen, i, c, &counts);
    sph_add_pair_counts(s, &counts);
}

SPH_DENSITY_FUNCTIONS(symmetric_density_terms, symmetric_density_pairs,
                      (sph_state *s, sph_cell_workspace *w, sph_kernel_constants c), (s, w, &c))

static void symmetric_density(sph_state *s, void *workspace)
{
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_density_start(s, &c, 0);
    SPH_DISPATCH_DENSITY(s, symmetric_density_terms, s, workspace, c);
}

SPH_INLINE void symmetric_accel_pairs(const unsigned terms, sph_state *s,
                                      sph_cell_workspace *w, const sph_kernel_constants *c)
{
    sph_pair_counts counts = {0};
    memset(w->seen, 0, s->n);
    for (uint32_t i = 0; i < s->n; ++i)
        sph_symmetric_accel_of(terms, s, &w->bins, w->seen, i, c, &counts);
    sph_add_pair_counts(s, &counts);
}

SPH_PAIR_TERM_FUNCTIONS(symmetric_accel_terms, symmetric_accel_pairs,
                        (sph_state *s, sph_cell_workspace *w, sph_kernel_constants c),
                        (s, w, &c))

static void symmetric_accel(sph_state *s, void *workspace)
{
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_accel_start(s, &c, 0);
    SPH_DISPATCH_PAIR_TERMS(s, symmetric_accel_terms, s, workspace, c);
}

static const sph_memory_model memory = {
    .layout = "array of structs",
    .lookup_flops = SPH_CELL_LOOKUP_FLOPS,
    .prepare_flops = SPH_CELL_PREPARE_FLOPS,
    .note = "sorted + the density start pass and the seen flags; pairs once",
    .passes = {SPH_PASS_BOUNDING_BOX, SPH_PASS_BIN_INSERT, SPH_PASS_DENSITY_START,
               SPH_PASS_SEEN_DENSITY, SPH_PASS_DENSITY, SPH_PASS_ACCEL_START, SPH_PASS_SEEN_ACCEL,
               SPH_PASS_ACCEL, SPH_PASS_INTEGRATE, SPH_PASS_CELL_SORT},
};

const sph_variant sph_variant_symmetric = {
    .name = "symmetric",
    .description = "sorted plus each pair computed once (seen flag) and applied to both "
                   "particles",
    .pair_visits = 1,
    SPH_SORTED_CELL_LIST,
    .memory = &memory,
    .density = symmetric_density,
    .accel = symmetric_accel,
};
