/* parallel3: symmetric with OpenMP. Bin columns are split over threads in
 * three passes, every third column per pass: a column's particles write to
 * their own column and the two beside it, so two columns of one pass (three
 * or more apart) never write the same particle, and the pair loops need no
 * locks and no atomics. Within a pass each particle is written by one column
 * only, in a fixed order, so the result does not depend on the thread count.
 * Binning and the re-sort run in parallel too (a stable parallel counting
 * sort, core/counting_sort.h), making the same bins and order as the serial
 * ones; the integrator loop runs as `omp for` (core/integrate.c). */
#include "core/variant.h"
#include "symmetric.h"
#include "core/traffic.h"

static void clear_seen(sph_state *s, unsigned char *seen)
{
    const long long n = (long long)s->n;
#pragma omp parallel for schedule(static)
    for (long long i = 0; i < n; ++i)
        seen[i] = 0;
}

/* Calls visit(i) for every particle of bin column `column`, bin by bin. */
#define FOR_EACH_IN_COLUMN(bins, particles, column, i)                                          \
    for (uint32_t bin_ = (uint32_t)(column) * (uint32_t)(bins)->ny,                             \
                  end_ = bin_ + (uint32_t)(bins)->ny;                                           \
         bin_ < end_; ++bin_)                                                                   \
        for (uint32_t i = (bins)->head[bin_]; i != SPH_NO_PARTICLE; i = (particles)[i].next)

/* One pass over the pairs (accel set: the acceleration's, else the
 * density's), called by every thread of a parallel region with terms a
 * literal constant: the region is outside the dispatch (an `omp parallel`
 * inside it would be outlined once, before inlining, with terms a run-time
 * value), so each case is compiled with its own terms. The three column
 * passes end in the `omp for` barriers; each thread counts its own pairs
 * and adds them to *total at the end. */
SPH_INLINE void parallel3_pairs(const int accel, const unsigned terms, sph_state *s,
                                sph_cell_workspace *w, const sph_kernel_constants *c,
                                sph_pair_counts *total)
{
    const sph_bins *bins = &w->bins;
    sph_pair_counts counts = {0};
    for (int pass = 0; pass < 3; ++pass) {
#pragma omp for schedule(dynamic, 1)
        for (int column = pass; column < bins->nx; column += 3) {
            FOR_EACH_IN_COLUMN(bins, s->particles, column, i)
            sph_symmetric_visit(accel, terms, s, bins, w->seen, i, c, &counts);
        }
    }
#pragma omp critical(parallel3_counts)
    {
        total->candidates += counts.candidates;
        total->interactions += counts.interactions;
        total->coincident += counts.coincident;
        total->max_mu = counts.max_mu > total->max_mu ? counts.max_mu : total->max_mu;
    }
}

SPH_INLINE void parallel3_density_pairs(const unsigned terms, sph_state *s,
                                        sph_cell_workspace *w, const sph_kernel_constants *c,
                                        sph_pair_counts *total)
{
    parallel3_pairs(0, terms, s, w, c, total);
}

SPH_DENSITY_FUNCTIONS(parallel3_density_terms, parallel3_density_pairs,
                      (sph_state *s, sph_cell_workspace *w, sph_kernel_constants c,
                       sph_pair_counts *total),
                      (s, w, &c, total))

static void parallel3_density(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_pair_counts total = {0};
    sph_density_start(s, &c, 1);
    clear_seen(s, w->seen);
#pragma omp parallel
    SPH_DISPATCH_DENSITY(s, parallel3_density_terms, s, w, c, &total);
    sph_add_pair_counts(s, &total);
}

SPH_INLINE void parallel3_accel_pairs(const unsigned terms, sph_state *s,
                                      sph_cell_workspace *w, const sph_kernel_constants *c,
                                      sph_pair_counts *total)
{
    parallel3_pairs(1, terms, s, w, c, total);
}

SPH_PAIR_TERM_FUNCTIONS(parallel3_accel_terms, parallel3_accel_pairs,
                        (sph_state *s, sph_cell_workspace *w, sph_kernel_constants c,
                         sph_pair_counts *total),
                        (s, w, &c, total))

static void parallel3_accel(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_pair_counts total = {0};
    sph_accel_start(s, &c, 1);
    clear_seen(s, w->seen);
#pragma omp parallel
    SPH_DISPATCH_PAIR_TERMS(s, parallel3_accel_terms, s, w, c, &total);
    sph_add_pair_counts(s, &total);
}

/* symmetric's pair loops, its bins built and sorted in parallel through
 * index arrays (core/bins.c). */
static const sph_memory_model memory = {
    .layout = "array of structs",
    .lookup_flops = SPH_CELL_LOOKUP_FLOPS,
    .prepare_flops = SPH_CELL_PREPARE_FLOPS,
    .note = "symmetric's pair loops, its bins built and sorted in parallel through index arrays",
    .passes = {
        SPH_PASS_BOUNDING_BOX,
        /* each particle's bin, a counting sort of the indices by bin (order,
         * cell starts), the lists threaded through order, the heads */
        {"bin of each particle", {1, 0, 1, 0}, {0, 0, 1, 0}, SPH_PASS_PAIRS, 0},
        {"count", {0, 0, 2, 0}, {0, 0, 1, 0}, SPH_PASS_PAIRS, 0},
        {"place indices", {0, 0, 2, 0}, {0, 0, 1, 0}, SPH_PASS_PAIRS, 0},
        {"thread the lists", {1, 0, 3, 0}, {1, 0, 0, 0}, SPH_PASS_PAIRS, 0},
        {"bin heads", {0, 0, 3, 0}, {0, 0, 1, 0}, SPH_PASS_PAIRS, 0},
        SPH_PASS_DENSITY_START,
        SPH_PASS_SEEN_DENSITY,
        SPH_PASS_DENSITY,
        SPH_PASS_ACCEL_START,
        SPH_PASS_SEEN_ACCEL,
        SPH_PASS_ACCEL,
        SPH_PASS_INTEGRATE,
        /* the parallel sort: records gathered through order into the spare
         * array, lists renumbered */
        {"parallel counting sort", {3, 0, 3, 0}, {2, 0, 1, 0}, SPH_PASS_PAIRS, 1},
    },
};

const sph_variant sph_variant_parallel3 = {
    .name = "parallel3",
    .description = "symmetric with OpenMP: bin columns in three passes, every third column per "
                   "pass, no locks",
    .parallel = 1,
    .pair_visits = 1,
    SPH_PARALLEL_SORTED_CELL_LIST,
    .memory = &memory,
    .density = parallel3_density,
    .accel = parallel3_accel,
};
