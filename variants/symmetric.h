/* Pair-once kernels of the symmetric variants (the seed study's "seen"
 * flag): particle i visits the <= 4 bins its h-circle touches and takes
 * only the neighbours j not yet seen; each pair found is applied to both
 * particles. As the bin search is symmetric (if j is within h of i, the
 * query from i finds j and the query from j finds i), every pair within h is
 * computed exactly once, by whichever particle comes first.
 * Why the seen flag rather than a half stencil of bins: it keeps the same
 * <= 4-bin search as binned and sorted, so this step of the study changes
 * one thing only, the pair symmetry. Shared by symmetric and parallel3. */
#ifndef SPH_SYMMETRIC_H
#define SPH_SYMMETRIC_H

#include "core/bins.h"
#include "core/kernel.h"

/* Marks i seen, then visits every unseen neighbour j of i with r < h:
 * with accel == 0 it adds 4m/(pi h^8) (h^2 - r^2)^3 to rho_i and rho_j;
 * with accel == 1 it adds the pair terms of core/kernel.h to both (f_ij to
 * a_i, -f_ij to a_j, and the density rates in the wcsph scheme).
 * accel and terms are literal constants at every call, so each call site
 * compiles to one loop with only its own arithmetic. */
SPH_INLINE void sph_symmetric_visit(const int accel, const unsigned terms, sph_state *s,
                                    const sph_bins *bins, unsigned char *seen, uint32_t i,
                                    const sph_kernel_constants *c, sph_pair_counts *counts)
{
    sph_particle *p = s->particles;
    uint32_t nearby[SPH_MAX_NEIGHBOR_BINS];
    const int count = sph_bins_neighbors(bins, p[i].x, p[i].y, s->params.h, nearby);
    const real xi = p[i].x, yi = p[i].y;
    const sph_pair_self self = sph_pair_self_of(terms, &p[i]);
    real rho = 0;
    sph_pair_sums sums = {.max_mu = (real)counts->max_mu};
    /* Counted in locals: seen is a char array, which may alias *counts. */
    long long candidates = 0, interactions = 0;
    seen[i] = 1;
    for (int b = 0; b < count; ++b) {
        for (uint32_t j = bins->head[nearby[b]]; j != SPH_NO_PARTICLE; j = p[j].next) {
            if (seen[j])
                continue;
            const real dx = xi - p[j].x, dy = yi - p[j].y;
            const real r2 = dx * dx + dy * dy;
            ++candidates;
            if (!(r2 < c->h2))
                continue;
            ++interactions;
            if (accel) {
                sph_pair_both(terms, c, &self, &p[j], dx, dy, r2, &sums);
            } else {
                const real rho_ij = sph_density_pair(terms, c, r2);
                rho += rho_ij;
                p[j].rho += rho_ij;
            }
        }
    }
    if (accel)
        sph_pair_sums_add(terms, &p[i], &sums);
    else
        p[i].rho += rho;
    counts->candidates += candidates;
    counts->interactions += interactions;
    counts->coincident += sums.coincident;
    counts->max_mu = sums.max_mu;
}

/* The density half of sph_symmetric_visit (terms: the scheme's bit, a
 * literal constant at every call: SPH_DENSITY_FUNCTIONS). */
SPH_INLINE void sph_symmetric_density_of(const unsigned terms, sph_state *s,
                                         const sph_bins *bins, unsigned char *seen, uint32_t i,
                                         const sph_kernel_constants *c, sph_pair_counts *counts)
{
    sph_symmetric_visit(0, terms, s, bins, seen, i, c, counts);
}

/* The acceleration half of sph_symmetric_visit. */
SPH_INLINE void sph_symmetric_accel_of(const unsigned terms, sph_state *s, const sph_bins *bins,
                                       unsigned char *seen, uint32_t i,
                                       const sph_kernel_constants *c, sph_pair_counts *counts)
{
    sph_symmetric_visit(1, terms, s, bins, seen, i, c, counts);
}

#endif
