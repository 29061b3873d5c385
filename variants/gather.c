/* gather: structure of arrays, re-sorted by cell every step, each particle
 * gathering its own sums (issue 12, beyond the seed).
 * - Cells of width h (just over), numbered row by row, so the 3 x 3 stencil
 *   around a cell is three contiguous index ranges, one per cell row, and
 *   the inner loops run over plain arrays without a seen flag or a linked
 *   list.
 * - Every step a parallel, stable counting sort by cell (core/counting_sort.h)
 *   reorders the particle records (ids travel with them; files are written
 *   in id order) and fills the arrays x, y, vx, vy, rho and p/rho^2 the pair
 *   loops read, the Tait equation of state fused into that pass.
 * - Each particle writes only its own sums, so OpenMP runs over cell rows
 *   with no colouring and no atomics, and the result does not depend on the
 *   thread count; the start values (body force, drho = 0) are fused into
 *   the pair loop's write-back.
 * - Neighbours are listed first, branch-free, then the pair terms are
 *   evaluated over the list only (a reference particle has ~4 neighbours
 *   among ~17 candidates). The reference density keeps each particle's list
 *   for the acceleration of the same step; the acceleration runs over the
 *   lists eight particles at a time. The pair terms (core/kernel.h) are
 *   branch-free, and the wcsph acceleration's loop over a list (~21 long) is
 *   `omp simd`; which loops GCC vectorises is in docs/variants.md.
 * The grid of a step is chosen from the bounding box the previous step's
 * sort measured (the box is taken in the same pass as the cell keys); a
 * particle outside it is clamped into an edge cell, which keeps every pair
 * within h in neighbouring cells, so the stale box costs at most a few
 * fuller edge cells and no missed pair. */
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "core/counting_sort.h"
#include "core/grid.h"
#include "core/kernel.h"
#include "core/pair_cache.h"
#include "core/variant.h"
#include "core/traffic.h"

/* Cells are this much wider than h, so that rounding in the cell
 * coordinates can never put a pair within h two cells apart. */
#define WIDTH_MARGIN 1e-5
/* The pair loops list i's neighbours first (a branch-free compaction of the
 * stencil's candidates), then evaluate the pair terms over the list only:
 * in the reference scheme a particle has ~4 neighbours among ~17
 * candidates, so evaluating every candidate in vector lanes wastes most of
 * them. Candidates are listed in blocks of at most NEAR_BLOCK, the list
 * evaluated and emptied before it could overflow. */
#define NEAR_BLOCK 256u
#define NEAR_CAPACITY (2 * NEAR_BLOCK)
/* Neighbours kept per particle from the density for the acceleration. */
#define NEIGHBOUR_SLOTS 16u
/* The acceleration over those lists runs across LANES particles at a time
 * (one 256-bit vector of floats). */
#define LANES 8u

typedef struct gather_workspace {
    sph_grid grid;
    int grid_ready;
    double low[2], high[2]; /* the bounding box measured by the last sort */
    sph_counting_sort sort;
    uint32_t *key;          /* cell of each particle, in array order before the sort */
    uint32_t *start;        /* first sorted index of each cell (cells + 1) */
    sph_particle *spare;    /* target of the sort */
    /* The particles' pair fields in sorted order, which is the array's
     * order after prepare (core/pair_cache.h). */
    sph_pair_arrays a;
    /* The reference density's neighbour lists, reused by the acceleration
     * of the same step (positions do not move between them): up to
     * NEIGHBOUR_SLOTS per particle, count[i] > NEIGHBOUR_SLOTS when i had
     * more (the acceleration then searches the stencil again). */
    uint32_t *neighbours, *count;
    size_t n;        /* particles: slot k of particle i is neighbours[k n + i] */
    int lists_ready; /* set by the density, cleared by the sort */
} gather_workspace;

static void gather_destroy(void *workspace)
{
    gather_workspace *w = workspace;
    if (!w)
        return;
    sph_counting_sort_free(&w->sort);
    free(w->key);
    free(w->start);
    free(w->neighbours);
    free(w->count);
    free(w->spare);
    sph_pair_arrays_free(&w->a);
    free(w);
}

static void *gather_create(const sph_state *s, const sph_run_config *config, int *ok)
{
    gather_workspace *w = calloc(1, sizeof *w);
    const size_t n = s->n ? s->n : 1;
    *ok = 0;
    if (!w)
        return NULL;
    w->key = malloc(n * sizeof *w->key);
    w->start = malloc((n + 1) * sizeof *w->start);
    w->spare = malloc(n * sizeof *w->spare);
    /* LANES spare entries past n in every array the grouped acceleration
     * reads, so a group at the end may run past it: counts of 0, fields of 1
     * (sph_pair_arrays_create). */
    w->neighbours = calloc(n * NEIGHBOUR_SLOTS + LANES, sizeof *w->neighbours);
    w->count = calloc(n + LANES, sizeof *w->count);
    w->n = n;
    int failed = !w->key || !w->start || !w->spare || !w->neighbours || !w->count ||
                 sph_counting_sort_init(&w->sort, n, config->threads) != 0;
    failed |= sph_pair_arrays_create(&w->a, n, LANES) != 0;
    if (failed) {
        gather_destroy(w);
        return NULL;
    }
    *ok = 1;
    return w;
}

/* The sort: cell keys and the bounding box in one pass, the counting sort,
 * then each record to its place with its pair fields into the arrays
 * (core/pair_cache.h). */
static void gather_prepare(sph_state *s, void *workspace)
{
    gather_workspace *w = workspace;
    const double min_width = s->params.h * (1 + WIDTH_MARGIN);
    if (!w->grid_ready) {
        sph_grid_bounds(s, 1, w->low, w->high);
        w->grid_ready = 1;
    }
    w->grid = sph_grid_choose(w->low, w->high, s->n, min_width);
    const sph_grid *g = &w->grid;
    const uint32_t cells = (uint32_t)g->nx * (uint32_t)g->ny;
    const long long n = (long long)s->n;
    const unsigned scheme = sph_scheme_terms_bit(s->params.scheme);
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    const sph_particle *p = s->particles;
    sph_particle *target = w->spare;
    double low_x = p[0].x, low_y = p[0].y, high_x = p[0].x, high_y = p[0].y;
#pragma omp parallel num_threads(w->sort.threads)
    {
#pragma omp for schedule(static) reduction(min : low_x, low_y) reduction(max : high_x, high_y)
        for (long long i = 0; i < n; ++i) {
            w->key[i] = sph_grid_cell(g, p[i].x, p[i].y);
            low_x = p[i].x < low_x ? p[i].x : low_x;
            low_y = p[i].y < low_y ? p[i].y : low_y;
            high_x = p[i].x > high_x ? p[i].x : high_x;
            high_y = p[i].y > high_y ? p[i].y : high_y;
        }
        sph_counting_sort_count(&w->sort, w->key, (size_t)n, cells, w->start);
        const int thread = omp_get_thread_num();
        size_t first, end;
        sph_counting_sort_chunk((size_t)n, thread, omp_get_num_threads(), &first, &end);
        for (size_t i = first; i < end; ++i) {
            const uint32_t k = sph_counting_sort_place(&w->sort, thread, w->key[i]);
            target[k] = p[i];
            sph_pair_arrays_load(scheme, &c, &w->a, k, &p[i]);
        }
    }
    w->low[0] = low_x;
    w->low[1] = low_y;
    w->high[0] = high_x;
    w->high[1] = high_y;
    w->spare = s->particles;
    s->particles = target;
    w->lists_ready = 0;
    ++s->pairs.list_builds;
}

/* The candidates j of [low, high) within h of i (j != i): appended to
 * near[] from position count, branch-free (every j is written, the count
 * moves only for a neighbour); returns the new count. size_t indices: a
 * wrapping 32-bit j would not be a contiguous access to the vectoriser. */
static inline size_t near_of(const real *x, const real *y, real xi, real yi, real h2, size_t i,
                             size_t low, size_t high, uint32_t *near, size_t count)
{
    for (size_t j = low; j < high; ++j) {
        const real dx = xi - x[j], dy = yi - y[j];
        near[count] = (uint32_t)j;
        count += (dx * dx + dy * dy < h2) & (j != i);
    }
    return count;
}

/* One particle's sums over its neighbours. */
typedef struct gather_sums {
    real rho, ax, ay, drho, max_mu, shift_x, shift_y;
    long long interactions, coincident;
} gather_sums;

/* The acceleration (and drho/dt) terms of core/kernel.h of i over its
 * neighbours near[0..count), added to its sums. `omp simd` over the list:
 * the loads of j's fields are gathers (which GCC emulates with scalar loads
 * on this CPU), the arithmetic is vector. terms is a literal constant at
 * every call. */
SPH_INLINE void gather_list(const unsigned terms, const sph_kernel_constants *c,
                            const gather_workspace *w, size_t i, const uint32_t *near,
                            size_t count, gather_sums *sums)
{
    const sph_pair_arrays *a = &w->a;
    const real xi = a->x[i], yi = a->y[i];
    const sph_pair_self self = SPH_PAIR_SELF_AT(a, i);
    real ax = 0, ay = 0, drho = 0, shift_x = 0, shift_y = 0, max_mu = sums->max_mu;
    int coincident = 0;
#pragma omp simd reduction(+ : ax, ay, drho, shift_x, shift_y, coincident) reduction(max : max_mu)
    for (size_t k = 0; k < count; ++k) {
        const uint32_t j = near[k];
        const real dx = xi - a->x[j], dy = yi - a->y[j];
        const real r2 = dx * dx + dy * dy;
        const sph_pair_self other = SPH_PAIR_SELF_AT(a, j);
        const sph_pair_term t = sph_pair(terms, c, &self, &other, dx, dy, r2);
        ax += t.fx;
        ay += t.fy;
        drho += t.drho_i;
        if (sph_terms_shift(terms)) {
            shift_x += t.shift_x;
            shift_y += t.shift_y;
        }
        coincident += t.coincident;
        max_mu = t.abs_mu > max_mu ? t.abs_mu : max_mu;
    }
    sums->ax += ax;
    sums->ay += ay;
    sums->drho += drho;
    sums->shift_x += shift_x;
    sums->shift_y += shift_y;
    sums->max_mu = max_mu;
    sums->coincident += coincident;
    sums->interactions += (long long)count;
}

/* The reference density of i over the stencil in one pass per candidate:
 * the density term summed branch-free (4m/(pi h^8) (h^2 - r^2)^3, or 0
 * beyond h), the neighbours listed as they are met (a list past
 * NEIGHBOUR_SLOTS keeps overwriting its last entry and is marked overflowed
 * in w->count[i]), the list kept for the acceleration, column by column. */
static inline void density_of(const unsigned terms, const sph_kernel_constants *c,
                              gather_workspace *w, size_t i, const sph_stencil *st,
                              gather_sums *sums, long long *candidates)
{
    const real *x = w->a.x, *y = w->a.y;
    const real xi = x[i], yi = y[i];
    uint32_t near[NEIGHBOUR_SLOTS + 1];
    size_t count = 0;
    real rho = 0;
    for (int r = 0; r < st->rows; ++r) {
        const size_t low = st->low[r], high = st->high[r];
        *candidates += (long long)(high - low);
        for (size_t j = low; j < high; ++j) {
            const real dx = xi - x[j], dy = yi - y[j];
            const real r2 = dx * dx + dy * dy;
            const int close = (r2 < c->h2) & (j != i);
            const real term = sph_density_pair(terms, c, r2);
            rho += close ? term : 0;
            near[count < NEIGHBOUR_SLOTS ? count : NEIGHBOUR_SLOTS] = (uint32_t)j;
            count += (size_t)close;
        }
    }
    sums->rho = rho;
    sums->interactions = (long long)count;
    w->count[i] = count <= NEIGHBOUR_SLOTS ? (uint32_t)count : NEIGHBOUR_SLOTS + 1;
    for (size_t k = 0; count <= NEIGHBOUR_SLOTS && k < count; ++k)
        w->neighbours[k * w->n + i] = near[k];
}

/* i's acceleration sums over the stencil: the neighbours listed block by
 * block (at most NEAR_BLOCK candidates at a time, the list evaluated and
 * emptied before it could overflow), then evaluated (gather_list). Adds the
 * candidates met to *candidates. */
SPH_INLINE void gather_stencil(const unsigned terms, const sph_kernel_constants *c,
                               const gather_workspace *w, size_t i, const sph_stencil *st,
                               gather_sums *sums, long long *candidates)
{
    uint32_t near[NEAR_CAPACITY];
    size_t count = 0;
    const real xi = w->a.x[i], yi = w->a.y[i];
    for (int r = 0; r < st->rows; ++r) {
        const size_t low = st->low[r], high = st->high[r];
        *candidates += (long long)(high - low);
        for (size_t block = low; block < high; block += NEAR_BLOCK) {
            const size_t end = block + NEAR_BLOCK < high ? block + NEAR_BLOCK : high;
            if (count + (end - block) > NEAR_CAPACITY) {
                gather_list(terms, c, w, i, near, count, sums);
                count = 0;
            }
            count = near_of(w->a.x, w->a.y, xi, yi, c->h2, i, block, end, near, count);
        }
    }
    gather_list(terms, c, w, i, near, count, sums);
}

/* i's acceleration (and drho/dt) from its sums, into its record. */
SPH_INLINE void store_accel(const unsigned terms, const sph_kernel_constants *c,
                            const gather_workspace *w, sph_particle *p, size_t i,
                            const gather_sums *sums)
{
    sph_pair_sums_store(terms, c, &w->a, i, &p[i], sums->ax, sums->ay, sums->drho, sums->shift_x,
                        sums->shift_y);
}

/* The acceleration of the particles first..first+lanes-1 (lanes <=
 * LANES) over the density's lists, across the particles: lane l takes
 * particle first + l, and step k of the loop the k-th neighbour of every
 * lane (a lane with fewer is masked), so the ~4 neighbours of the reference
 * scheme make eight independent chains of work rather than one short loop
 * per particle. Written for vector lanes; GCC 12 does not vectorise it
 * ("control flow in loop") and runs it as scalar code over the eight lanes,
 * still 1.3-1.5x faster than one list loop per particle in runs side by
 * side (docs/variants.md). Slot k of particle i is neighbours[k n + i],
 * so a step's indices are one contiguous load. A particle whose list
 * overflowed has count 0 here and is left to the caller. */
SPH_INLINE void gather_group(const unsigned terms, const sph_kernel_constants *c,
                             const gather_workspace *w, size_t first, size_t lanes,
                             gather_sums sums[LANES])
{
    const sph_pair_arrays *a = &w->a;
    const real *x = a->x, *y = a->y;
    uint32_t count[LANES], steps = 0;
    /* Lanes past the group (the next row's particles, or the arrays' spare
     * entries past n) are read, with nothing to do. */
    for (size_t l = 0; l < LANES; ++l) {
        const uint32_t listed = w->count[first + l];
        count[l] = l < lanes && listed <= NEIGHBOUR_SLOTS ? listed : 0;
        steps = count[l] > steps ? count[l] : steps;
    }
    real ax[LANES] = {0}, ay[LANES] = {0}, drho[LANES] = {0}, mu[LANES] = {0};
    real shift_x[LANES] = {0}, shift_y[LANES] = {0};
    int dropped[LANES] = {0};
    for (uint32_t k = 0; k < steps; ++k) {
        const uint32_t *slot = &w->neighbours[(size_t)k * w->n];
#pragma omp simd
        for (size_t l = 0; l < LANES; ++l) {
            const size_t i = first + l;
            const int valid = k < count[l];
            /* A slot past a lane's count holds an older index, still < n:
             * read, its pair masked out. */
            const uint32_t j = slot[i];
            const real dx = x[i] - x[j], dy = y[i] - y[j];
            const real r2 = dx * dx + dy * dy;
            const sph_pair_self self = SPH_PAIR_SELF_AT(a, i);
            const sph_pair_self other = SPH_PAIR_SELF_AT(a, j);
            const sph_pair_term t = sph_pair(terms, c, &self, &other, dx, dy, r2);
            ax[l] += valid ? t.fx : 0;
            ay[l] += valid ? t.fy : 0;
            drho[l] += valid ? t.drho_i : 0;
            if (sph_terms_shift(terms)) {
                shift_x[l] += valid ? t.shift_x : 0;
                shift_y[l] += valid ? t.shift_y : 0;
            }
            dropped[l] += valid & t.coincident;
            const real abs_mu = valid ? t.abs_mu : 0;
            mu[l] = abs_mu > mu[l] ? abs_mu : mu[l];
        }
    }
    for (size_t l = 0; l < lanes; ++l) {
        sums[l].ax = ax[l];
        sums[l].ay = ay[l];
        sums[l].drho = drho[l];
        sums[l].shift_x = shift_x[l];
        sums[l].shift_y = shift_y[l];
        sums[l].max_mu = mu[l];
        sums[l].coincident = dropped[l];
        sums[l].interactions = count[l];
    }
}

/* The acceleration from the density's lists: every cell row in parallel,
 * its particles in groups of LANES (gather_group), a particle whose list
 * overflowed from its stencil. */
SPH_INLINE void gather_rows_listed(const unsigned terms, sph_state *s, gather_workspace *w,
                                   const sph_kernel_constants *c, sph_pair_counts *totals)
{
    const sph_grid *g = &w->grid;
    sph_particle *p = s->particles;
    long long candidates = 0, interactions = 0, coincident = 0;
    real max_mu = 0;
#pragma omp for schedule(dynamic, 1) nowait
    for (int cy = 0; cy < g->ny; ++cy) {
        const size_t row_end = w->start[(uint32_t)(cy + 1) * (uint32_t)g->nx];
        for (size_t first = w->start[(uint32_t)cy * (uint32_t)g->nx]; first < row_end;
             first += LANES) {
            const size_t lanes = row_end - first < LANES ? row_end - first : LANES;
            gather_sums sums[LANES] = {{0}};
            gather_group(terms, c, w, first, lanes, sums);
            for (size_t l = 0; l < lanes; ++l) {
                const size_t i = first + l;
                if (w->count[i] > NEIGHBOUR_SLOTS) {
                    const uint32_t cell = sph_grid_cell(g, w->a.x[i], w->a.y[i]);
                    const sph_stencil st = sph_grid_stencil(&w->grid, w->start, (int)(cell % (uint32_t)g->nx), cy);
                    sums[l] = (gather_sums){.max_mu = 0};
                    gather_stencil(terms, c, w, i, &st, &sums[l], &candidates);
                } else {
                    candidates += w->count[i];
                }
                interactions += sums[l].interactions;
                coincident += sums[l].coincident;
                max_mu = sums[l].max_mu > max_mu ? sums[l].max_mu : max_mu;
                store_accel(terms, c, w, p, i, &sums[l]);
            }
        }
    }
#pragma omp critical(gather_totals)
    {
        totals->candidates += candidates;
        totals->interactions += interactions;
        totals->coincident += coincident;
        totals->max_mu = max_mu > totals->max_mu ? max_mu : totals->max_mu;
    }
}

/* Every cell row in parallel, every particle of it writing its own record:
 * with density set, rho_i = 4m/(pi h^2) + its sum (and the neighbour lists);
 * else a_i = g + its sum, drho_i in the wcsph scheme (p/rho^2 was set by the
 * sort), from the stencil. Called by every thread of a parallel region, with
 * density and terms literal constants: the region is outside the dispatch,
 * so each case is compiled (and vectorised) with its own terms. */
SPH_INLINE void gather_rows(const int density, const unsigned terms, sph_state *s,
                            gather_workspace *w, const sph_kernel_constants *c,
                            sph_pair_counts *totals)
{
    const sph_grid *g = &w->grid;
    sph_particle *p = s->particles;
    long long candidates = 0;
    gather_sums all = {0};
#pragma omp for schedule(dynamic, 1) nowait
    for (int cy = 0; cy < g->ny; ++cy) {
        for (int cx = 0; cx < g->nx; ++cx) {
            const uint32_t cell = (uint32_t)cy * (uint32_t)g->nx + (uint32_t)cx;
            if (w->start[cell] == w->start[cell + 1])
                continue;
            const sph_stencil st = sph_grid_stencil(&w->grid, w->start, cx, cy);
            for (size_t i = w->start[cell]; i < w->start[cell + 1]; ++i) {
                gather_sums sums = {.max_mu = all.max_mu};
                if (density)
                    density_of(terms, c, w, i, &st, &sums, &candidates);
                else
                    gather_stencil(terms, c, w, i, &st, &sums, &candidates);
                all.interactions += sums.interactions;
                all.coincident += sums.coincident;
                all.max_mu = sums.max_mu;
                if (density) {
                    w->a.rho[i] = sph_density_self(terms, c) + sums.rho;
                    p[i].rho = w->a.rho[i];
                    continue;
                }
                store_accel(terms, c, w, p, i, &sums);
            }
        }
    }
#pragma omp critical(gather_totals)
    {
        totals->candidates += candidates;
        totals->interactions += all.interactions;
        totals->coincident += all.coincident;
        totals->max_mu = all.max_mu > totals->max_mu ? all.max_mu : totals->max_mu;
    }
}

SPH_INLINE void gather_density_rows(const unsigned terms, sph_state *s, gather_workspace *w,
                                    const sph_kernel_constants *c, sph_pair_counts *totals)
{
    gather_rows(1, terms, s, w, c, totals);
}

SPH_DENSITY_FUNCTIONS(gather_density_terms, gather_density_rows,
                      (sph_state *s, gather_workspace *w, sph_kernel_constants c,
                       sph_pair_counts *totals),
                      (s, w, &c, totals))

SPH_INLINE void gather_accel_rows(const unsigned terms, sph_state *s, gather_workspace *w,
                                  const sph_kernel_constants *c, sph_pair_counts *totals)
{
    if (w->lists_ready)
        gather_rows_listed(terms, s, w, c, totals);
    else
        gather_rows(0, terms, s, w, c, totals);
}

/* rho_i = 4m/(pi h^2) + sum_{j in the stencil, j != i, r < h} 4m/(pi h^8) (h^2 - r^2)^3,
 * keeping each particle's neighbour list for the acceleration. */
static void gather_density(sph_state *s, void *workspace)
{
    gather_workspace *w = workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_pair_counts totals = {0};
#pragma omp parallel num_threads(w->sort.threads)
    SPH_DISPATCH_DENSITY(s, gather_density_terms, s, w, c, &totals);
    w->lists_ready = 1;
    sph_add_pair_counts(s, &totals);
}

SPH_PAIR_TERM_FUNCTIONS(gather_accel_terms, gather_accel_rows,
                        (sph_state *s, gather_workspace *w, sph_kernel_constants c,
                         sph_pair_counts *totals),
                        (s, w, &c, totals))

/* a_i = g + sum_{j in the stencil, j != i, r < h} f_ij, and in the wcsph
 * scheme drho_i/dt (the pair terms of core/kernel.h). */
static void gather_accel(sph_state *s, void *workspace)
{
    gather_workspace *w = workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_pair_counts totals = {0};
    s->max_mu = 0;
#pragma omp parallel num_threads(w->sort.threads)
    SPH_DISPATCH_PAIR_TERMS(s, gather_accel_terms, s, w, c, &totals);
    sph_add_pair_counts(s, &totals);
}

/* Re-sorted by cell every step into x, y, vx, vy, rho (p/rho^2) arrays;
 * neighbours listed (branch-free), then the pair terms over the list; the
 * reference acceleration reuses the density's lists. */
static const sph_memory_model memory = {
    .layout = "structure of arrays",
    .prepare_flops = SPH_CELL_PREPARE_FLOPS,
    .note = "re-sorted by cell every step into x, y, vx, vy, rho (p/rho^2) arrays; neighbours "
            "listed (branch-free), then the pair terms over the list; the reference acceleration "
            "reuses the density's lists (variants/gather.c)",
    .passes = {
        /* cell keys and the bounding box in one pass: x, y of the record; keys written */
        {"cell keys + box", {1, 0, 1, 0}, {0, 0, 1, 0}, SPH_PASS_PAIRS, 0},
        /* the counting sort's count: keys read, cell starts written */
        {"count", {0, 0, 2, 0}, {0, 0, 1, 0}, SPH_PASS_PAIRS, 0},
        /* each record to its sorted place (spare array: write-allocate) and
         * x, y, vx, vy into the arrays (write-allocate) */
        {"scatter", {2, 4, 1, 0}, {1, 4, 0, 0}, SPH_PASS_PAIRS, 0},
        /* Tait: also rho and p/rho^2 into the arrays */
        {"scatter rho, p/rho^2", {0, 2, 0, 0}, {0, 2, 0, 0}, SPH_PASS_TAIT_PAIRS, 0},
        /* x, y read; rho written to its array (write-allocate) and the
         * record; each particle's neighbour list kept for the acceleration:
         * its count and ~5 slots (the reference dam break's ~4.4 neighbours;
         * slot k of all particles is one column, write-allocate) */
        {"density pairs", {1, 3, 6, 0}, {1, 1, 6, 0}, SPH_PASS_DENSITY_PAIRS, 0},
        /* a summed density: the density's lists read back (count and ~5 slots) */
        {"accel lists", {0, 0, 6, 0}, {0, 0, 0, 0}, SPH_PASS_DENSITY_PAIRS, 0},
        /* x, y, vx, vy, rho read (Tait: p/rho^2 too, below); ax, ay (drho)
         * into the record */
        {"accel pairs", {1, 5, 0, 0}, {1, 0, 0, 0}, SPH_PASS_PAIRS, 0},
        {"accel p/rho^2", {0, 1, 0, 0}, {0, 0, 0, 0}, SPH_PASS_TAIT_PAIRS, 0},
        /* with no pair effect the body force is set by the shared accel start */
        {"accel start", {1, 0, 0, 0}, {1, 0, 0, 0}, SPH_PASS_NO_PAIRS, 0},
        SPH_PASS_INTEGRATE,
    },
};

const sph_variant sph_variant_gather = {
    .name = "gather",
    .description = "structure of arrays re-sorted by cell every step (parallel counting sort), "
                   "cells of width h read as three contiguous row ranges, vectorised gather, "
                   "OpenMP over cell rows",
    .parallel = 1,
    .pair_visits = 2,
    /* It reorders the particles every step, by its own counting sort, not
     * the sorted cell list's. The fastest: bin/sph runs it by default. */
    .reorders = 1,
    .sorted_cells = 0,
    .recommended = 1,
    .memory = &memory,
    .vector_pairs = 1,
    .cost_exponent = 1,
    .create = gather_create,
    .destroy = gather_destroy,
    .prepare = gather_prepare,
    .density = gather_density,
    .accel = gather_accel,
};
