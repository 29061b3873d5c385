/* naive: the O(n^2) reference and oracle, of both schemes. Every pair i < j is visited once
 * and applied to both particles, exactly as in Bindel's reference code. */
#include "core/kernel.h"
#include "core/variant.h"
#include "core/traffic.h"

/* rho_i = 4m/(pi h^2) + sum_{j != i, r < h} 4m/(pi h^8) (h^2 - r^2)^3 (the
 * scheme's summation density, its bit terms: core/kernel.h) */
SPH_INLINE void naive_density_pairs(const unsigned terms, sph_state *s,
                                    const sph_kernel_constants *c)
{
    sph_particle *p = s->particles;
    const size_t n = s->n;
    long long interactions = 0;
    for (size_t i = 0; i < n; ++i) {
        const real xi = p[i].x, yi = p[i].y;
        real rho_i = 0;
        for (size_t j = i + 1; j < n; ++j) {
            const real dx = xi - p[j].x, dy = yi - p[j].y;
            const real r2 = dx * dx + dy * dy;
            if (r2 < c->h2) {
                const real rho_ij = sph_density_pair(terms, c, r2);
                rho_i += rho_ij;
                p[j].rho += rho_ij;
                ++interactions;
            }
        }
        p[i].rho += rho_i;
    }
    const sph_pair_counts counts = {.candidates = (long long)(n * (n - 1) / 2),
                                     .interactions = interactions};
    sph_add_pair_counts(s, &counts);
}

SPH_DENSITY_FUNCTIONS(naive_density_terms, naive_density_pairs,
                      (sph_state *s, sph_kernel_constants c), (s, &c))

static void naive_density(sph_state *s, void *workspace)
{
    (void)workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_density_start(s, &c, 0);
    SPH_DISPATCH_DENSITY(s, naive_density_terms, s, c);
}

/* a_i = g + sum_{j != i, r < h} f_ij with f_ji = -f_ij, and in the wcsph
 * scheme drho_i/dt (the pair terms of core/kernel.h). */
SPH_INLINE void naive_accel_pairs(const unsigned terms, sph_state *s,
                                  const sph_kernel_constants *c)
{
    sph_particle *p = s->particles;
    const size_t n = s->n;
    long long interactions = 0;
    sph_pair_sums all = {0};
    for (size_t i = 0; i < n; ++i) {
        const real xi = p[i].x, yi = p[i].y;
        const sph_pair_self self = sph_pair_self_of(terms, &p[i]);
        sph_pair_sums sums = {.max_mu = all.max_mu};
        for (size_t j = i + 1; j < n; ++j) {
            const real dx = xi - p[j].x, dy = yi - p[j].y;
            const real r2 = dx * dx + dy * dy;
            if (r2 < c->h2) {
                sph_pair_both(terms, c, &self, &p[j], dx, dy, r2, &sums);
                ++interactions;
            }
        }
        sph_pair_sums_add(terms, &p[i], &sums);
        all.coincident += sums.coincident;
        all.max_mu = sums.max_mu;
    }
    const sph_pair_counts counts = {.candidates = (long long)(n * (n - 1) / 2),
                                     .interactions = interactions, .coincident = all.coincident,
                                     .max_mu = all.max_mu};
    sph_add_pair_counts(s, &counts);
}

SPH_PAIR_TERM_FUNCTIONS(naive_accel_terms, naive_accel_pairs,
                        (sph_state *s, sph_kernel_constants c),
                        (s, &c))

static void naive_accel(sph_state *s, void *workspace)
{
    (void)workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_accel_start(s, &c, 0);
    SPH_DISPATCH_PAIR_TERMS(s, naive_accel_terms, s, c);
}

/* All pairs i < j: the j loop re-reads the array from cache (it fits the
 * last-level cache at every n the sweeps run it). */
static const sph_memory_model memory = {
    .layout = "array of structs",
    .note = "all pairs i < j: the j loop re-reads the array from cache (it fits the last-level "
            "cache at every n the sweeps run it)",
    .passes = {SPH_PASS_DENSITY_START, SPH_PASS_DENSITY, SPH_PASS_ACCEL_START, SPH_PASS_ACCEL,
               SPH_PASS_INTEGRATE},
};

const sph_variant sph_variant_naive = {
    .name = "naive",
    .description = "all pairs i<j, each applied to both particles: O(n^2) reference and oracle",
    .pair_visits = 1,
    .cost_exponent = 2,
    .oracle = 1,
    .memory = &memory,
    .density = naive_density,
    .accel = naive_accel,
};
