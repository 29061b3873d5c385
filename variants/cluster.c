/* cluster: cluster-pair lists with a skin, evaluated block by block in
 * vector lanes (issue 22; the cluster-pair scheme of GROMACS, Pall & Hess,
 * Comput. Phys. Commun. 184, 2013, here in 2D and as a gather).
 * - A build cuts the particles' bounding box into columns about
 *   sqrt(CLUSTER_SIZE a) wide (a: its area per particle), orders each
 *   column by height (a counting sort by column and by bins a quarter of a
 *   column wide), and cuts each column into clusters of CLUSTER_SIZE
 *   consecutive particles: compact clusters, about square. A column's last
 *   cluster is filled up with copies of its last particle (pads), which
 *   are evaluated and never kept, so no cluster straddles two columns.
 * - Each cluster's bounding box is kept, and its list is every cluster
 *   whose box comes within R = h (1 + skin) of its own: the columns within
 *   R, and in each the run of clusters whose bins come within R (found by
 *   bisection: a column's clusters are in bin order), each box then tested.
 * - With each listed cluster goes a mask of its records within R of the
 *   listing cluster's box (near_mask); a cluster with an empty mask is not
 *   listed.
 * - A block is an i-cluster against one listed j-cluster: for each j of
 *   the mask (the same value in every lane, a broadcast) the pair terms
 *   run across the i-cluster's particles, one lane each, with contiguous
 *   loads and no gathers; a pair is kept within h and j != i. Most of a
 *   block's evaluations are of pairs beyond h: the price of loads without
 *   gathers. The terms are core/kernel.h's, so the physics is every
 *   variant's.
 * - The lists are reused while no particle has moved more than skin h / 2
 *   since the build: two particles then close in by at most skin h, so a
 *   pair now within h was within R at the build, and i lay in its
 *   cluster's box then, so j was within R of that box: in the mask.
 * - Lists longer than CLUSTER_MAX_MEAN_LIST clusters per cluster on
 *   average (a clump of coincident particles), or memory the lists cannot
 *   get, leave the build without lists: each pass then finds the near
 *   clusters itself, by the same search. */
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "core/counting_sort.h"
#include "core/grid.h"
#include "core/kernel.h"
#include "core/pair_cache.h"
#include "core/scheme.h"
#include "core/traffic.h"
#include "core/variant.h"

/* The particles of a cluster: one 256-bit vector of floats (two of doubles,
 * half of a 512-bit one). */
#define CLUSTER_SIZE 8u
/* Bins per column width, along the column. */
#define CLUSTER_BINS_PER_WIDTH 4
/* Relative margins that rounding can never cross (variants/verlet.c's). */
#define CLUSTER_MARGIN 1e-5
/* Past this many listed clusters per cluster on average, a build keeps no
 * lists (the passes search instead). */
#define CLUSTER_MAX_MEAN_LIST 128

typedef struct cluster_workspace {
    sph_counting_sort sort;
    uint32_t *key;       /* each record's (column, bin) key, in array order */
    uint32_t *start;     /* first sorted record of each key (keys + 1) */
    sph_particle *spare; /* target of the sort */
    /* The build's layout: column c holds x in [x0 + c width, x0 + (c + 1)
     * width), bin b of a column y in [y0 + b height, ...), clamped. */
    double x0, y0, inv_width, inv_height;
    int columns, bins;
    /* The slots: clusters of CLUSTER_SIZE, the fields of one record each or
     * of a pad; up to 2n + CLUSTER_SIZE of them (at most n / CLUSTER_SIZE +
     * 1 columns, each with fewer than CLUSTER_SIZE pads). */
    sph_pair_arrays a;
    real *x_built, *y_built;
    uint32_t *record; /* the record of each slot that is not a pad */
    size_t slot_capacity;
    /* The clusters: box (x low, x high, y low, y high), how many of their
     * slots are records (the first ones), their bins' range. */
    size_t clusters;
    real *box;
    uint32_t *filled, *bin_low, *bin_high;
    uint32_t *column_start; /* first cluster of each column (columns + 1) */
    /* Cluster c's list: length[c] entries from list[offset[c]] on, each
     * j-cluster with the mask of its records near c (near_mask). */
    size_t *offset;
    uint32_t *length;
    uint32_t *list;
    uint8_t *masks;
    size_t list_capacity;
    int listed; /* the build has lists; else the passes search */
    int built;
    double skin;          /* a fraction of h */
    double rebuild_move2; /* (skin h / 2)^2, less the margin */
    double radius;        /* R, with the margin */
    real list_r2;         /* R^2 */
    size_t n;
    int threads;
} cluster_workspace;

static void cluster_destroy(void *workspace)
{
    cluster_workspace *w = workspace;
    if (!w)
        return;
    sph_counting_sort_free(&w->sort);
    void *arrays[] = {w->key,     w->start,    w->spare,        w->x_built, w->y_built,
                      w->record,  w->box,      w->filled,       w->bin_low, w->bin_high,
                      w->column_start, w->offset, w->length,    w->list,    w->masks};
    for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; ++k)
        free(arrays[k]);
    sph_pair_arrays_free(&w->a);
    free(w);
}

static void *cluster_create(const sph_state *s, const sph_run_config *config, int *ok)
{
    cluster_workspace *w = calloc(1, sizeof *w);
    const size_t n = s->n ? s->n : 1;
    *ok = 0;
    if (!w)
        return NULL;
    w->n = n;
    w->threads = config->threads;
    w->skin = config->skin;
    const double h = s->params.h;
    const double move = 0.5 * config->skin * h;
    w->rebuild_move2 = move * move * (1 - CLUSTER_MARGIN);
    w->radius = h * (1 + config->skin) * (1 + CLUSTER_MARGIN);
    w->list_r2 = (real)(w->radius * w->radius);
    w->slot_capacity = 2 * n + CLUSTER_SIZE;
    const size_t cluster_capacity = w->slot_capacity / CLUSTER_SIZE;
    w->key = malloc(n * sizeof *w->key);
    w->start = malloc((n + 1) * sizeof *w->start);
    w->spare = malloc(n * sizeof *w->spare);
    w->record = malloc(w->slot_capacity * sizeof *w->record);
    w->box = malloc(4 * cluster_capacity * sizeof *w->box);
    w->filled = malloc(cluster_capacity * sizeof *w->filled);
    w->bin_low = malloc(cluster_capacity * sizeof *w->bin_low);
    w->bin_high = malloc(cluster_capacity * sizeof *w->bin_high);
    w->column_start = malloc((n / CLUSTER_SIZE + 2) * sizeof *w->column_start);
    w->offset = malloc((cluster_capacity + 1) * sizeof *w->offset);
    w->length = malloc(cluster_capacity * sizeof *w->length);
    real **arrays[] = {&w->x_built, &w->y_built};
    int failed = !w->key || !w->start || !w->spare || !w->record || !w->box || !w->filled ||
                 !w->bin_low || !w->bin_high || !w->column_start || !w->offset || !w->length ||
                 sph_counting_sort_init(&w->sort, n, config->threads) != 0 ||
                 sph_pair_arrays_create(&w->a, w->slot_capacity, 0) != 0;
    for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; ++k) {
        *arrays[k] = malloc(w->slot_capacity * sizeof(real));
        failed |= *arrays[k] == NULL;
    }
    if (failed) {
        cluster_destroy(w);
        return NULL;
    }
    *ok = 1;
    return w;
}

static int clamped_count(double count, int most)
{
    if (!(count >= 1))
        return 1;
    return count >= most ? most : (int)count;
}

/* The columns and bins over the bounding box [low, high] of n particles:
 * columns sqrt(CLUSTER_SIZE a) wide, a = the box's area per particle (a
 * line of particles: its length per particle times CLUSTER_SIZE), at most
 * n / CLUSTER_SIZE + 1 of them, and bins a quarter of a width high, at
 * most n keys in all. */
static void choose_layout(cluster_workspace *w, const double low[2], const double high[2],
                          size_t n)
{
    const double length_x = high[0] - low[0], length_y = high[1] - low[1];
    const double area = length_x * length_y;
    double width = area > 0 ? sqrt(CLUSTER_SIZE * area / (double)n)
                            : CLUSTER_SIZE * (length_x + length_y) / (double)n;
    const int most_columns = (int)(n / CLUSTER_SIZE + 1);
    w->columns = width > 0 ? clamped_count(ceil(length_x / width), most_columns) : 1;
    const int most_bins = (int)(n / (size_t)w->columns);
    const double height = width / CLUSTER_BINS_PER_WIDTH;
    w->bins = height > 0 ? clamped_count(ceil(length_y / height), most_bins) : 1;
    w->x0 = low[0];
    w->y0 = low[1];
    w->inv_width = length_x > 0 ? w->columns / length_x : 0;
    w->inv_height = length_y > 0 ? w->bins / length_y : 0;
}

static int column_of(const cluster_workspace *w, double x)
{
    return sph_grid_index((x - w->x0) * w->inv_width, w->columns);
}

static uint32_t bin_of(const cluster_workspace *w, double y)
{
    return (uint32_t)sph_grid_index((y - w->y0) * w->inv_height, w->bins);
}

/* The build's sort and slots: the records in (column, bin) order, each
 * column's records in slots from a cluster boundary on, its last cluster
 * filled up with pads; each slot's fields, record and build position. */
static void sort_into_clusters(sph_state *s, cluster_workspace *w, unsigned scheme,
                               const sph_kernel_constants *c)
{
    double low[2], high[2];
    sph_grid_bounds(s, w->threads > 1, low, high);
    const size_t n = s->n;
    choose_layout(w, low, high, n);
    const uint32_t keys = (uint32_t)w->columns * (uint32_t)w->bins;
    const sph_particle *p = s->particles;
    sph_particle *target = w->spare;
#pragma omp parallel num_threads(w->sort.threads)
    {
#pragma omp for schedule(static)
        for (size_t i = 0; i < n; ++i)
            w->key[i] = (uint32_t)column_of(w, p[i].x) * (uint32_t)w->bins + bin_of(w, p[i].y);
        sph_counting_sort_count(&w->sort, w->key, n, keys, w->start);
#pragma omp single
        {
            uint32_t cluster = 0;
            for (int column = 0; column < w->columns; ++column) {
                w->column_start[column] = cluster;
                const uint32_t records = w->start[(uint32_t)(column + 1) * (uint32_t)w->bins] -
                                         w->start[(uint32_t)column * (uint32_t)w->bins];
                cluster += (records + CLUSTER_SIZE - 1) / CLUSTER_SIZE;
            }
            w->column_start[w->columns] = cluster;
            w->clusters = cluster;
        }
        const int thread = omp_get_thread_num();
        size_t first, end;
        sph_counting_sort_chunk(n, thread, omp_get_num_threads(), &first, &end);
        for (size_t i = first; i < end; ++i) {
            const uint32_t k = sph_counting_sort_place(&w->sort, thread, w->key[i]);
            const uint32_t column = w->key[i] / (uint32_t)w->bins;
            const size_t slot = (size_t)w->column_start[column] * CLUSTER_SIZE +
                                (k - w->start[column * (uint32_t)w->bins]);
            target[k] = p[i];
            w->record[slot] = k;
            w->x_built[slot] = p[i].x;
            w->y_built[slot] = p[i].y;
            sph_pair_arrays_load(scheme, c, &w->a, slot, &p[i]);
        }
    }
    /* A column's last cluster filled up with its last record's position at
     * rest (finite terms, never kept). */
    for (int column = 0; column < w->columns; ++column) {
        const uint32_t records = w->start[(uint32_t)(column + 1) * (uint32_t)w->bins] -
                                 w->start[(uint32_t)column * (uint32_t)w->bins];
        const size_t first_slot = (size_t)w->column_start[column] * CLUSTER_SIZE;
        const size_t end_slot = (size_t)w->column_start[column + 1] * CLUSTER_SIZE;
        for (size_t slot = first_slot + records; slot < end_slot; ++slot) {
            const size_t last = first_slot + records - 1;
            sph_pair_arrays_copy(&w->a, slot, last);
            w->x_built[slot] = w->a.x[last];
            w->y_built[slot] = w->a.y[last];
            w->a.vx[slot] = w->a.vy[slot] = 0;
            w->record[slot] = UINT32_MAX;
        }
    }
    w->spare = s->particles;
    s->particles = target;
}

/* Each cluster's box, records and bins. */
static void measure_clusters(cluster_workspace *w)
{
    const long long clusters = (long long)w->clusters;
#pragma omp parallel for num_threads(w->threads) schedule(static)
    for (long long k = 0; k < clusters; ++k) {
        const size_t first = (size_t)k * CLUSTER_SIZE;
        real x_low = w->a.x[first], x_high = x_low, y_low = w->a.y[first], y_high = y_low;
        uint32_t filled = 0;
        for (size_t l = 0; l < CLUSTER_SIZE; ++l) {
            const real x = w->a.x[first + l], y = w->a.y[first + l];
            x_low = x < x_low ? x : x_low;
            x_high = x > x_high ? x : x_high;
            y_low = y < y_low ? y : y_low;
            y_high = y > y_high ? y : y_high;
            filled += w->record[first + l] != UINT32_MAX;
        }
        real *box = w->box + 4 * (size_t)k;
        box[0] = x_low;
        box[1] = x_high;
        box[2] = y_low;
        box[3] = y_high;
        w->filled[k] = filled;
        w->bin_low[k] = bin_of(w, w->a.y[first]);
        w->bin_high[k] = bin_of(w, w->a.y[first + CLUSTER_SIZE - 1]);
    }
}

/* The columns [*first, *last] within R of cluster i's box. */
static void near_columns(const cluster_workspace *w, size_t i, int *first, int *last)
{
    const real *box = w->box + 4 * i;
    *first = column_of(w, box[0] - w->radius);
    *last = column_of(w, box[1] + w->radius);
}

/* The clusters [*first, *end) of a column whose bins come within R of
 * cluster i's box: bin_high and bin_low both grow along a column, so the
 * run is found by bisection. */
static void near_run(const cluster_workspace *w, size_t i, int column, uint32_t *first,
                     uint32_t *end)
{
    const real *box = w->box + 4 * i;
    const uint32_t bin_first = bin_of(w, box[2] - w->radius);
    const uint32_t bin_last = bin_of(w, box[3] + w->radius);
    uint32_t low = w->column_start[column], high = w->column_start[column + 1];
    while (low < high) {
        const uint32_t middle = low + (high - low) / 2;
        if (w->bin_high[middle] < bin_first)
            low = middle + 1;
        else
            high = middle;
    }
    *first = low;
    high = w->column_start[column + 1];
    while (low < high) {
        const uint32_t middle = low + (high - low) / 2;
        if (w->bin_low[middle] <= bin_last)
            low = middle + 1;
        else
            high = middle;
    }
    *end = low;
}

/* The square of the gap between the ranges [low_a, high_a] and [low_b,
 * high_b] plus that along the other axis: 0 where they overlap. */
static inline real gap2(real low_a, real high_a, real low_b, real high_b)
{
    const real gap = low_b - high_a > low_a - high_b ? low_b - high_a : low_a - high_b;
    return gap > 0 ? gap * gap : 0;
}

/* Which records of cluster j lie within R of cluster i's box at the build,
 * bit l for slot l (0: none, or the boxes themselves are farther apart):
 * the j a block of i against j evaluates. A pair within R at the build has
 * its j within R of i's box, as the box holds i. */
static inline int boxes_near(const cluster_workspace *w, size_t i, size_t j)
{
    const real *a = w->box + 4 * i, *b = w->box + 4 * j;
    return gap2(a[0], a[1], b[0], b[1]) + gap2(a[2], a[3], b[2], b[3]) < w->list_r2;
}

static inline unsigned near_mask(const cluster_workspace *w, size_t i, size_t j)
{
    if (!boxes_near(w, i, j))
        return 0;
    const real *a = w->box + 4 * i;
    unsigned mask = 0;
    for (size_t l = 0; l < w->filled[j]; ++l) {
        const real x = w->x_built[j * CLUSTER_SIZE + l], y = w->y_built[j * CLUSTER_SIZE + l];
        mask |= (unsigned)(gap2(a[0], a[1], x, x) + gap2(a[2], a[3], y, y) < w->list_r2) << l;
    }
    return mask;
}

/* With out NULL, how many clusters' boxes come within R of cluster i's (a
 * cheap bound); else the clusters with records near it, written with their
 * masks to out and masks, and their count. Adds the boxes tested to
 * *checked. */
static size_t near_clusters(const cluster_workspace *w, size_t i, uint32_t *out,
                            uint8_t *masks, long long *checked)
{
    int first_column, last_column;
    near_columns(w, i, &first_column, &last_column);
    size_t count = 0;
    for (int column = first_column; column <= last_column; ++column) {
        uint32_t first, end;
        near_run(w, i, column, &first, &end);
        *checked += end - first;
        for (uint32_t j = first; j < end; ++j) {
            if (!out) {
                count += (size_t)boxes_near(w, i, j);
                continue;
            }
            /* A write past the last entry could reach the next cluster's
             * list, which another thread may have filled: write only an
             * entry. */
            const unsigned mask = near_mask(w, i, j);
            if (mask) {
                out[count] = j;
                masks[count] = (uint8_t)mask;
                ++count;
            }
        }
    }
    return count;
}

/* The lists of the build: each cluster's room counted (the boxes near it),
 * summed into offsets, then filled with the clusters whose records come
 * near (a list may fall short of its room); no lists when they would be too
 * long or the memory is not there. Adds the boxes tested to *checked. */
static void build_lists(cluster_workspace *w, long long *checked)
{
    const long long clusters = (long long)w->clusters;
    long long met = 0;
#pragma omp parallel for num_threads(w->threads) schedule(static) reduction(+ : met)
    for (long long i = 0; i < clusters; ++i)
        w->offset[i + 1] = near_clusters(w, (size_t)i, NULL, NULL, &met);
    w->offset[0] = 0;
    for (size_t i = 0; i < w->clusters; ++i)
        w->offset[i + 1] += w->offset[i];
    const size_t total = w->offset[w->clusters];
    w->listed = total <= CLUSTER_MAX_MEAN_LIST * w->clusters;
    if (w->listed && total > w->list_capacity) {
        /* A margin, so that a few growing builds do not each reallocate. */
        const size_t capacity = total + total / 4 + 1;
        uint32_t *grown = realloc(w->list, capacity * sizeof *grown);
        if (grown)
            w->list = grown;
        uint8_t *grown_masks = grown ? realloc(w->masks, capacity) : NULL;
        if (grown_masks)
            w->masks = grown_masks;
        w->listed = grown_masks != NULL;
        if (w->listed)
            w->list_capacity = capacity;
    }
    if (w->listed) {
        long long again = 0;
#pragma omp parallel for num_threads(w->threads) schedule(static) reduction(+ : again)
        for (long long i = 0; i < clusters; ++i)
            w->length[i] = (uint32_t)near_clusters(w, (size_t)i, w->list + w->offset[i],
                                                   w->masks + w->offset[i], &again);
    }
    *checked += met;
}

/* The records' pair fields into their slots (core/pair_cache.h), and
 * whether the lists still hold:
 * no record has moved skin h / 2 from where its slot was at the build (a
 * NaN displacement is a move too far). The pads stay where they were. */
static int refresh(sph_state *s, cluster_workspace *w, unsigned scheme,
                   const sph_kernel_constants *c)
{
    const sph_particle *p = s->particles;
    const long long clusters = (long long)w->clusters;
    const real move2 = (real)w->rebuild_move2;
    int stale = 0;
#pragma omp parallel for num_threads(w->threads) schedule(static) reduction(| : stale)
    for (long long k = 0; k < clusters; ++k) {
        const size_t first = (size_t)k * CLUSTER_SIZE;
        for (size_t slot = first; slot < first + w->filled[k]; ++slot) {
            const sph_particle *q = &p[w->record[slot]];
            sph_pair_arrays_load(scheme, c, &w->a, slot, q);
            const real dx = q->x - w->x_built[slot], dy = q->y - w->y_built[slot];
            stale |= !(dx * dx + dy * dy <= move2);
        }
    }
    return !stale;
}

/* The step's slots, and a build when the lists no longer hold. */
static void cluster_prepare(sph_state *s, void *workspace)
{
    cluster_workspace *w = workspace;
    const unsigned scheme = sph_scheme_terms_bit(s->params.scheme);
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    if (s->n == 0 || (w->built && refresh(s, w, scheme, &c)))
        return;
    sort_into_clusters(s, w, scheme, &c);
    measure_clusters(w);
    sph_pair_counts counts = {.list_builds = 1};
    build_lists(w, &counts.candidates);
    counts.list_candidates = counts.candidates;
    w->built = 1;
    sph_add_pair_counts(s, &counts);
}

/* An i-cluster's running sums, one lane per particle. */
typedef struct cluster_lanes {
    real rho[CLUSTER_SIZE], ax[CLUSTER_SIZE], ay[CLUSTER_SIZE], drho[CLUSTER_SIZE];
    real mu[CLUSTER_SIZE], shift_x[CLUSTER_SIZE], shift_y[CLUSTER_SIZE];
    int close[CLUSTER_SIZE], coincident[CLUSTER_SIZE];
    long long checked;
} cluster_lanes;

/* The block (cluster i, cluster j): each record of cluster j in the mask
 * against every slot of cluster i, the slots side by side in a vector loop. */
SPH_INLINE void block(const int density, const unsigned terms, const sph_kernel_constants *c,
                      const cluster_workspace *w, size_t i, size_t j, unsigned mask,
                      cluster_lanes *lanes)
{
    const size_t first_i = i * CLUSTER_SIZE, first_j = j * CLUSTER_SIZE;
    lanes->checked += (long long)CLUSTER_SIZE * __builtin_popcount(mask);
    for (; mask; mask &= mask - 1) {
        const size_t k = first_j + (size_t)__builtin_ctz(mask);
#pragma omp simd
        for (size_t l = 0; l < CLUSTER_SIZE; ++l) {
            const sph_kept_pair t =
                sph_kept_pair_of(density, terms, c, &w->a, first_i + l, k);
            lanes->rho[l] += t.rho;
            lanes->ax[l] += t.ax;
            lanes->ay[l] += t.ay;
            lanes->drho[l] += t.drho;
            if (sph_terms_shift(terms)) {
                lanes->shift_x[l] += t.shift_x;
                lanes->shift_y[l] += t.shift_y;
            }
            lanes->mu[l] = t.abs_mu > lanes->mu[l] ? t.abs_mu : lanes->mu[l];
            lanes->close[l] += t.close;
            lanes->coincident[l] += t.coincident;
        }
    }
}

/* Cluster i's sums over its list, or over the clusters its search finds (a
 * build without lists). */
SPH_INLINE void cluster_sums(const int density, const unsigned terms,
                             const sph_kernel_constants *c, const cluster_workspace *w, size_t i,
                             cluster_lanes *lanes)
{
    memset(lanes, 0, sizeof *lanes);
    if (w->listed) {
        for (size_t e = w->offset[i]; e < w->offset[i] + w->length[i]; ++e)
            block(density, terms, c, w, i, w->list[e], w->masks[e], lanes);
        return;
    }
    int first_column, last_column;
    near_columns(w, i, &first_column, &last_column);
    for (int column = first_column; column <= last_column; ++column) {
        uint32_t first, end;
        near_run(w, i, column, &first, &end);
        lanes->checked += end - first;
        for (uint32_t j = first; j < end; ++j)
            block(density, terms, c, w, i, j, near_mask(w, i, j), lanes);
    }
}

/* One pass over every cluster (density set: the reference density, else
 * the acceleration); each record of a cluster gets its lane's sums, the
 * pads' lanes are dropped. Called by every thread of a parallel region,
 * with density and terms literal constants. */
SPH_INLINE void cluster_rows(const int density, const unsigned terms, sph_state *s,
                             cluster_workspace *w, const sph_kernel_constants *c,
                             sph_pair_counts *totals)
{
    sph_particle *p = s->particles;
    const long long clusters = (long long)w->clusters;
    sph_pair_counts all = {0};
#pragma omp for schedule(static) nowait
    for (long long i = 0; i < clusters; ++i) {
        cluster_lanes lanes;
        cluster_sums(density, terms, c, w, (size_t)i, &lanes);
        all.candidates += lanes.checked;
        const size_t first = (size_t)i * CLUSTER_SIZE;
        for (size_t l = 0; l < w->filled[i]; ++l) {
            const size_t slot = first + l;
            sph_particle *q = &p[w->record[slot]];
            all.interactions += lanes.close[l];
            all.coincident += lanes.coincident[l];
            all.max_mu = lanes.mu[l] > all.max_mu ? lanes.mu[l] : all.max_mu;
            if (density) {
                w->a.rho[slot] = sph_density_self(terms, c) + lanes.rho[l];
                q->rho = w->a.rho[slot];
                continue;
            }
            sph_pair_sums_store(terms, c, &w->a, slot, q, lanes.ax[l], lanes.ay[l], lanes.drho[l],
                                lanes.shift_x[l], lanes.shift_y[l]);
        }
    }
#pragma omp critical(cluster_totals)
    {
        totals->candidates += all.candidates;
        totals->interactions += all.interactions;
        totals->coincident += all.coincident;
        totals->max_mu = all.max_mu > totals->max_mu ? all.max_mu : totals->max_mu;
    }
}

SPH_INLINE void cluster_density_rows(const unsigned terms, sph_state *s, cluster_workspace *w,
                                     const sph_kernel_constants *c, sph_pair_counts *totals)
{
    cluster_rows(1, terms, s, w, c, totals);
}

SPH_DENSITY_FUNCTIONS(cluster_density_terms, cluster_density_rows,
                      (sph_state *s, cluster_workspace *w, sph_kernel_constants c,
                       sph_pair_counts *totals),
                      (s, w, &c, totals))

SPH_INLINE void cluster_accel_rows(const unsigned terms, sph_state *s, cluster_workspace *w,
                                   const sph_kernel_constants *c, sph_pair_counts *totals)
{
    cluster_rows(0, terms, s, w, c, totals);
}

SPH_PAIR_TERM_FUNCTIONS(cluster_accel_terms, cluster_accel_rows,
                        (sph_state *s, cluster_workspace *w, sph_kernel_constants c,
                         sph_pair_counts *totals),
                        (s, w, &c, totals))

/* rho_i = 4m/(pi h^2) + sum_{j in listed clusters, r < h} 4m/(pi h^8) (h^2 - r^2)^3. */
static void cluster_density(sph_state *s, void *workspace)
{
    cluster_workspace *w = workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_pair_counts totals = {0};
    if (s->n == 0)
        return;
#pragma omp parallel num_threads(w->threads)
    SPH_DISPATCH_DENSITY(s, cluster_density_terms, s, w, c, &totals);
    sph_add_pair_counts(s, &totals);
}

/* a_i = g + sum_{j in listed clusters, r < h} f_ij, and in the wcsph scheme
 * drho_i/dt (the pair terms of core/kernel.h). */
static void cluster_accel(sph_state *s, void *workspace)
{
    cluster_workspace *w = workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_pair_counts totals = {0};
    s->max_mu = 0;
    if (s->n == 0)
        return;
#pragma omp parallel num_threads(w->threads)
    SPH_DISPATCH_PAIR_TERMS(s, cluster_accel_terms, s, w, c, &totals);
    sph_add_pair_counts(s, &totals);
}

/* Per step: the records' fields copied to slots (and the displacement),
 * the density and acceleration over the cluster lists; per build (per_sort,
 * once every list_builds of a run): the sort into slots, the boxes and the
 * lists. A cluster's list is ~8 clusters (room for ~9) at the developed
 * reference dam break, n = 38809, default skin (16 in wcsph's): per
 * particle about one list word and one mask byte; a cluster's offset (8
 * bytes), length and record count (4 each) are 2 bytes a particle, and
 * each slot's record index one word. */
static const sph_memory_model memory = {
    .layout = "structure of arrays",
    .terms_per_candidate = 1,
    .note = "cluster-pair lists of radius h (1 + skin) between clusters of 8 particles, reused "
            "until a particle has moved skin h / 2; each step copies x, y, vx, vy (rho, p/rho^2) "
            "to slots and evaluates each block of 8 i by the masked j in vector lanes, kept "
            "within h (variants/cluster.c)",
    .passes = {
        /* the record, its slot index and build position read; x, y, vx,
         * vy into the slots (write-allocate) */
        {"copy + displacement", {1, 6, 1, 0}, {0, 4, 0, 0}, SPH_PASS_PAIRS, 0},
        {"copy rho, p/rho^2", {0, 2, 0, 0}, {0, 2, 0, 0}, SPH_PASS_TAIT_PAIRS, 0},
        /* x, y, the slots' records, the cluster's list, masks, offset,
         * length and record count read (the j-clusters' slots from cache);
         * rho into its slot (write-allocate) and the record */
        {"density pairs", {1, 3, 2, 3}, {1, 1, 0, 0}, SPH_PASS_DENSITY_PAIRS, 0},
        /* x, y, vx, vy, rho, the records and the list read; ax, ay (drho)
         * into the record */
        {"accel pairs", {1, 5, 2, 3}, {1, 0, 0, 0}, SPH_PASS_PAIRS, 0},
        {"accel p/rho^2", {0, 1, 0, 0}, {0, 0, 0, 0}, SPH_PASS_TAIT_PAIRS, 0},
        {"accel start", {1, 0, 0, 0}, {1, 0, 0, 0}, SPH_PASS_NO_PAIRS, 0},
        SPH_PASS_INTEGRATE,
        /* the build: box, keys, count, the records and their slots placed */
        {"sort into clusters", {4, 0, 3, 0}, {2, 8, 4, 0}, SPH_PASS_PAIRS, 1},
        /* the boxes measured (x, y and the slots' records read; 4 reals and
         * 3 words a cluster written); the lists' room counted and the lists
         * filled from the boxes and build positions */
        {"boxes + lists", {0, 4, 1, 0}, {0, 0.5, 2, 2}, SPH_PASS_PAIRS, 1},
    },
};

const sph_variant sph_variant_cluster = {
    .name = "cluster",
    .description = "cluster-pair lists of radius h (1 + skin) between clusters of 8 particles "
                   "sorted by column and height, each with a mask of its particles near the "
                   "listing cluster, reused until a particle has moved half the skin; each block "
                   "of 8 i by the masked j evaluated in vector lanes, j broadcast, no gathers; "
                   "OpenMP over clusters",
    .parallel = 1,
    .pair_visits = 2,
    .reorders = 1,
    .skin_lists = 1,
    .memory = &memory,
    .vector_pairs = 1,
    .cost_exponent = 1,
    .create = cluster_create,
    .destroy = cluster_destroy,
    .prepare = cluster_prepare,
    .density = cluster_density,
    .accel = cluster_accel,
};
