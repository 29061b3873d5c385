/* binned: each particle gathers from the <= 4 bins its h-circle touches.
 * Every pair is computed from both sides (twice in all); the bins are
 * rebuilt every step from linked lists threaded through the particles. */
#include "binned.h"

#include "core/bins.h"
#include "core/kernel.h"
#include "core/variant.h"
#include "core/traffic.h"

/* rho_i = 4m/(pi h^2) + sum_{j in nearby bins, j != i, r < h} 4m/(pi h^8) (h^2 - r^2)^3
 * (the scheme's summation density, its bit terms: core/kernel.h) */
SPH_INLINE void binned_density_gather(const unsigned terms, sph_state *s, const sph_bins *bins,
                                      const sph_kernel_constants *c)
{
    sph_particle *p = s->particles;
    long long candidates = 0, interactions = 0;
    for (size_t i = 0; i < s->n; ++i) {
        uint32_t nearby[SPH_MAX_NEIGHBOR_BINS];
        const int count = sph_bins_neighbors(bins, p[i].x, p[i].y, s->params.h, nearby);
        const real xi = p[i].x, yi = p[i].y;
        real rho = sph_density_self(terms, c);
        for (int b = 0; b < count; ++b) {
            for (uint32_t j = bins->head[nearby[b]]; j != SPH_NO_PARTICLE; j = p[j].next) {
                const real dx = xi - p[j].x, dy = yi - p[j].y;
                const real r2 = dx * dx + dy * dy;
                ++candidates;
                if (r2 < c->h2 && j != i) {
                    rho += sph_density_pair(terms, c, r2);
                    ++interactions;
                }
            }
        }
        p[i].rho = rho;
    }
    const sph_pair_counts counts = {.candidates = candidates, .interactions = interactions};
    sph_add_pair_counts(s, &counts);
}

SPH_DENSITY_FUNCTIONS(binned_density_terms, binned_density_gather,
                      (sph_state *s, const sph_bins *bins, sph_kernel_constants c), (s, bins, &c))

void sph_binned_density(sph_state *s, void *workspace)
{
    const sph_bins *bins = &((sph_cell_workspace *)workspace)->bins;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    SPH_DISPATCH_DENSITY(s, binned_density_terms, s, bins, c);
}

/* a_i = g + sum_{j in nearby bins, j != i, r < h} f_ij, and in the wcsph
 * scheme drho_i/dt (the pair terms of core/kernel.h). */
SPH_INLINE void binned_accel_gather(const unsigned terms, sph_state *s, const sph_bins *bins,
                                    const sph_kernel_constants *c)
{
    sph_particle *p = s->particles;
    long long candidates = 0, interactions = 0;
    sph_pair_sums all = {0};
    for (size_t i = 0; i < s->n; ++i) {
        uint32_t nearby[SPH_MAX_NEIGHBOR_BINS];
        const int count = sph_bins_neighbors(bins, p[i].x, p[i].y, s->params.h, nearby);
        const real xi = p[i].x, yi = p[i].y;
        const sph_pair_self self = sph_pair_self_of(terms, &p[i]);
        sph_pair_sums sums = {.max_mu = all.max_mu};
        for (int b = 0; b < count; ++b) {
            for (uint32_t j = bins->head[nearby[b]]; j != SPH_NO_PARTICLE; j = p[j].next) {
                const real dx = xi - p[j].x, dy = yi - p[j].y;
                const real r2 = dx * dx + dy * dy;
                ++candidates;
                if (r2 < c->h2 && j != i) {
                    sph_pair_gather(terms, c, &self, &p[j], dx, dy, r2, &sums);
                    ++interactions;
                }
            }
        }
        sph_pair_sums_add(terms, &p[i], &sums);
        all.coincident += sums.coincident;
        all.max_mu = sums.max_mu;
    }
    const sph_pair_counts counts = {.candidates = candidates, .interactions = interactions,
                                     .coincident = all.coincident, .max_mu = all.max_mu};
    sph_add_pair_counts(s, &counts);
}

SPH_PAIR_TERM_FUNCTIONS(binned_accel_terms, binned_accel_gather,
                        (sph_state *s, const sph_bins *bins, sph_kernel_constants c),
                        (s, bins, &c))

void sph_binned_accel(sph_state *s, void *workspace)
{
    const sph_bins *bins = &((sph_cell_workspace *)workspace)->bins;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_accel_start(s, &c, 0);
    SPH_DISPATCH_PAIR_TERMS(s, binned_accel_terms, s, bins, c);
}

static const sph_memory_model memory = {
    .layout = "array of structs",
    .lookup_flops = SPH_CELL_LOOKUP_FLOPS,
    .prepare_flops = SPH_CELL_PREPARE_FLOPS,
    .note = "linked-list bins rebuilt every step",
    .passes = {SPH_PASS_BOUNDING_BOX, SPH_PASS_BIN_INSERT, SPH_PASS_DENSITY, SPH_PASS_ACCEL_START,
               SPH_PASS_ACCEL, SPH_PASS_INTEGRATE},
};

const sph_variant sph_variant_binned = {
    .name = "binned",
    .description = "bins of width >= 2h as linked lists; each particle gathers from the <= 4 "
                   "bins its h-circle touches",
    .pair_visits = 2,
    SPH_CELL_LIST,
    .memory = &memory,
    .density = sph_binned_density,
    .accel = sph_binned_accel,
};
