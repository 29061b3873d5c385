#include "bins.h"

#include "grid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

/* Bins are made this much wider than 2h, so that rounding in the bin
 * coordinates can never make an h-circle reach both neighbouring columns. */
#define WIDTH_MARGIN 1e-5
/* Slack, in bin widths, when testing whether the h-circle crosses a bin edge:
 * a borderline bin is included (one extra bin visited) rather than missed. */
#define EDGE_SLACK 1e-6

int sph_bins_init(sph_bins *b, size_t n)
{
    memset(b, 0, sizeof *b);
    const size_t capacity = n ? n : 1;
    b->head = malloc(capacity * sizeof *b->head);
    b->bin_of = malloc(capacity * sizeof *b->bin_of);
    b->capacity = capacity;
    if (!b->head || !b->bin_of) {
        sph_bins_free(b);
        return -1;
    }
    return 0;
}

void sph_bins_free(sph_bins *b)
{
    free(b->head);
    free(b->bin_of);
    b->head = b->bin_of = NULL;
}

static void choose_geometry(sph_bins *b, const sph_state *s, int parallel)
{
    double low[2], high[2];
    sph_grid_bounds(s, parallel, low, high);
    const sph_grid grid = sph_grid_choose(low, high, s->n, 2 * s->params.h * (1 + WIDTH_MARGIN));
    b->x0 = grid.x0;
    b->y0 = grid.y0;
    b->width = grid.width;
    b->inv_width = grid.inv_width;
    b->nx = grid.nx;
    b->ny = grid.ny;
}

void sph_bins_build(sph_bins *b, sph_state *s)
{
    choose_geometry(b, s, 0);
    const size_t bins = (size_t)b->nx * (size_t)b->ny;
    for (size_t k = 0; k < bins; ++k)
        b->head[k] = SPH_NO_PARTICLE;
    sph_particle *p = s->particles;
    /* Inserting from the back keeps each list in array order. */
    for (size_t i = s->n; i-- > 0;) {
        const int bx = sph_grid_index((p[i].x - b->x0) * b->inv_width, b->nx);
        const int by = sph_grid_index((p[i].y - b->y0) * b->inv_width, b->ny);
        const uint32_t bin = (uint32_t)bx * (uint32_t)b->ny + (uint32_t)by;
        b->bin_of[i] = bin;
        p[i].next = b->head[bin];
        b->head[bin] = (uint32_t)i;
    }
}

/* Which neighbouring index along one axis the circle reaches: -1, 0 (none)
 * or +1. Bins are wider than 2h, so it reaches at most one side. */
static int side_reached(double coordinate, int index, int count, double h_in_bins)
{
    const double offset = coordinate - index;
    if (index > 0 && offset < h_in_bins + EDGE_SLACK)
        return -1;
    if (index + 1 < count && 1 - offset < h_in_bins + EDGE_SLACK)
        return 1;
    return 0;
}

int sph_bins_neighbors(const sph_bins *b, real x, real y, double h,
                       uint32_t out[SPH_MAX_NEIGHBOR_BINS])
{
    const double fx = (x - b->x0) * b->inv_width, fy = (y - b->y0) * b->inv_width;
    const int bx = sph_grid_index(fx, b->nx), by = sph_grid_index(fy, b->ny);
    const double h_in_bins = h * b->inv_width;
    const int sx = side_reached(fx, bx, b->nx, h_in_bins);
    const int sy = side_reached(fy, by, b->ny, h_in_bins);
    int count = 0;
    for (int i = 0; i <= (sx != 0); ++i)
        for (int j = 0; j <= (sy != 0); ++j)
            out[count++] = (uint32_t)(bx + i * sx) * (uint32_t)b->ny + (uint32_t)(by + j * sy);
    return count;
}

void sph_bins_sort(sph_bins *b, sph_state *s, sph_particle **spare)
{
    const size_t bins = (size_t)b->nx * (size_t)b->ny;
    /* head[] is reused as the running offset of each bin. */
    uint32_t *offset = b->head;
    memset(offset, 0, bins * sizeof *offset);
    for (size_t i = 0; i < s->n; ++i)
        ++offset[b->bin_of[i]];
    uint32_t total = 0;
    for (size_t k = 0; k < bins; ++k) {
        const uint32_t count = offset[k];
        offset[k] = total;
        total += count;
    }
    sph_particle *target = *spare;
    for (size_t i = 0; i < s->n; ++i)
        target[offset[b->bin_of[i]]++] = s->particles[i];
    *spare = s->particles;
    s->particles = target;
}

/* The parallel build: the bin of every particle, a stable counting sort
 * of the indices by bin (core/counting_sort.h) into order[] (sorted
 * position -> array index) and start[] (the first sorted position of each
 * bin), then each bin's list threaded through order[], so every list is in
 * array order as the serial insertion from the back makes it. */
static void build_parallel(sph_cell_workspace *w, sph_state *s)
{
    sph_bins *b = &w->bins;
    choose_geometry(b, s, 1);
    const uint32_t bins = (uint32_t)b->nx * (uint32_t)b->ny;
    const long long n = (long long)s->n;
    sph_particle *p = s->particles;
    uint32_t *order = w->order, *start = w->start;
#pragma omp parallel num_threads(w->sort.threads)
    {
#pragma omp for schedule(static)
        for (long long i = 0; i < n; ++i) {
            const int bx = sph_grid_index((p[i].x - b->x0) * b->inv_width, b->nx);
            const int by = sph_grid_index((p[i].y - b->y0) * b->inv_width, b->ny);
            b->bin_of[i] = (uint32_t)bx * (uint32_t)b->ny + (uint32_t)by;
        }
        sph_counting_sort_count(&w->sort, b->bin_of, (size_t)n, bins, start);
        const int thread = omp_get_thread_num();
        size_t first, end;
        sph_counting_sort_chunk((size_t)n, thread, omp_get_num_threads(), &first, &end);
        for (size_t i = first; i < end; ++i)
            order[sph_counting_sort_place(&w->sort, thread, b->bin_of[i])] = (uint32_t)i;
#pragma omp barrier
#pragma omp for schedule(static)
        for (long long k = 0; k < n; ++k) {
            const uint32_t i = order[k];
            p[i].next = (uint32_t)k + 1 < start[b->bin_of[i] + 1] ? order[k + 1] : SPH_NO_PARTICLE;
        }
#pragma omp for schedule(static)
        for (uint32_t bin = 0; bin < bins; ++bin)
            b->head[bin] = start[bin] < start[bin + 1] ? order[start[bin]] : SPH_NO_PARTICLE;
    }
}

/* The parallel sort, after build_parallel: particle order[k] moves to k,
 * and as each bin is then contiguous its list is k, k+1, ... (the lists
 * the serial rebuild after a sort makes; the geometry is unchanged, as the
 * bounding box is). */
static void sort_parallel(sph_cell_workspace *w, sph_state *s)
{
    sph_bins *b = &w->bins;
    const uint32_t bins = (uint32_t)b->nx * (uint32_t)b->ny;
    const long long n = (long long)s->n;
    const sph_particle *p = s->particles;
    sph_particle *target = w->spare;
    const uint32_t *order = w->order, *start = w->start;
#pragma omp parallel num_threads(w->sort.threads)
    {
#pragma omp for schedule(static)
        for (long long k = 0; k < n; ++k)
            target[k] = p[order[k]];
#pragma omp for schedule(static)
        for (uint32_t bin = 0; bin < bins; ++bin) {
            b->head[bin] = start[bin] < start[bin + 1] ? start[bin] : SPH_NO_PARTICLE;
            for (uint32_t k = start[bin]; k < start[bin + 1]; ++k) {
                b->bin_of[k] = bin;
                target[k].next = k + 1 < start[bin + 1] ? k + 1 : SPH_NO_PARTICLE;
            }
        }
    }
    w->spare = s->particles;
    s->particles = target;
}

static sph_cell_workspace *create(const sph_state *s, const sph_run_config *config, int parallel)
{
    sph_cell_workspace *w = calloc(1, sizeof *w);
    const size_t n = s->n ? s->n : 1;
    if (!w)
        return NULL;
    w->spare = malloc(n * sizeof *w->spare);
    w->seen = malloc(n);
    w->sort_every = config->sort_every;
    int failed = !w->spare || !w->seen || sph_bins_init(&w->bins, s->n) != 0;
    if (parallel && !failed) {
        w->order = malloc(n * sizeof *w->order);
        w->start = malloc((n + 1) * sizeof *w->start);
        failed = !w->order || !w->start ||
                 sph_counting_sort_init(&w->sort, n, config->threads) != 0;
    }
    if (failed) {
        sph_cell_workspace_destroy(w);
        return NULL;
    }
    return w;
}

void *sph_cell_workspace_create(const sph_state *s, const sph_run_config *config, int *ok)
{
    sph_cell_workspace *w = create(s, config, 0);
    *ok = w != NULL;
    return w;
}

void *sph_cell_workspace_create_parallel(const sph_state *s, const sph_run_config *config,
                                         int *ok)
{
    sph_cell_workspace *w = create(s, config, 1);
    *ok = w != NULL;
    return w;
}

void sph_cell_workspace_destroy(void *workspace)
{
    sph_cell_workspace *w = workspace;
    if (!w)
        return;
    sph_bins_free(&w->bins);
    sph_counting_sort_free(&w->sort);
    free(w->spare);
    free(w->seen);
    free(w->order);
    free(w->start);
    free(w);
}

void sph_cell_prepare_rebin(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    sph_bins_build(&w->bins, s);
    ++w->prepare_calls;
    ++s->pairs.list_builds;
}

void sph_cell_prepare_sorted(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    sph_bins_build(&w->bins, s);
    if (w->prepare_calls % w->sort_every == 0)
        sph_cell_sort(s, w);
    ++w->prepare_calls;
    ++s->pairs.list_builds;
}

void sph_cell_sort(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    sph_bins_sort(&w->bins, s, &w->spare);
    sph_bins_build(&w->bins, s);
}

void sph_cell_prepare_sorted_parallel(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    build_parallel(w, s);
    if (w->prepare_calls % w->sort_every == 0)
        sort_parallel(w, s);
    ++w->prepare_calls;
    ++s->pairs.list_builds;
}
