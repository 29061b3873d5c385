#include "bins.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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

static int bins_along(double length, double width)
{
    const double count = ceil(length / width);
    return count < 1 ? 1 : (int)fmin(count, (double)INT32_MAX);
}

static void choose_geometry(sph_bins *b, const sph_state *s)
{
    const sph_particle *p = s->particles;
    double low[2] = {p[0].x, p[0].y}, high[2] = {p[0].x, p[0].y};
    for (size_t i = 1; i < s->n; ++i) {
        low[0] = fmin(low[0], p[i].x);
        low[1] = fmin(low[1], p[i].y);
        high[0] = fmax(high[0], p[i].x);
        high[1] = fmax(high[1], p[i].y);
    }
    const double length[2] = {high[0] - low[0], high[1] - low[1]};
    double width = fmax(2 * s->params.h * (1 + WIDTH_MARGIN),
                        sqrt(length[0] * length[1] / (double)s->n));
    int nx = bins_along(length[0], width), ny = bins_along(length[1], width);
    /* Each pass widens the bins by at least 6%, so a finite extent (the
     * readers keep every coordinate within SPH_VALUE_LIMIT) settles within
     * a few hundred passes; the bound only keeps a non-finite one from
     * looping, which then gets a single bin. */
    for (int pass = 0; (double)nx * (double)ny > (double)s->n; ++pass) {
        if (pass == 2000 || !isfinite(width)) {
            nx = ny = 1;
            width = isfinite(width) ? width : DBL_MAX;
            break;
        }
        width *= 1.0625 * sqrt((double)nx * (double)ny / (double)s->n);
        nx = bins_along(length[0], width);
        ny = bins_along(length[1], width);
    }
    b->x0 = low[0];
    b->y0 = low[1];
    b->width = width;
    b->inv_width = 1 / width;
    b->nx = nx;
    b->ny = ny;
}

static int clamp_index(double coordinate, int count)
{
    const double index = floor(coordinate);
    if (!(index >= 0))
        return 0;
    return index >= count ? count - 1 : (int)index;
}

void sph_bins_build(sph_bins *b, sph_state *s)
{
    choose_geometry(b, s);
    const size_t bins = (size_t)b->nx * (size_t)b->ny;
    for (size_t k = 0; k < bins; ++k)
        b->head[k] = SPH_NO_PARTICLE;
    sph_particle *p = s->particles;
    /* Inserting from the back keeps each list in array order. */
    for (size_t i = s->n; i-- > 0;) {
        const int bx = clamp_index((p[i].x - b->x0) * b->inv_width, b->nx);
        const int by = clamp_index((p[i].y - b->y0) * b->inv_width, b->ny);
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
    const int bx = clamp_index(fx, b->nx), by = clamp_index(fy, b->ny);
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

void *sph_cell_workspace_create(const sph_state *s, const sph_run_config *config, int *ok)
{
    sph_cell_workspace *w = calloc(1, sizeof *w);
    const size_t n = s->n ? s->n : 1;
    if (w) {
        w->spare = malloc(n * sizeof *w->spare);
        w->seen = malloc(n);
        w->sort_every = config->sort_every;
    }
    if (!w || !w->spare || !w->seen || sph_bins_init(&w->bins, s->n) != 0) {
        sph_cell_workspace_destroy(w);
        *ok = 0;
        return NULL;
    }
    *ok = 1;
    return w;
}

void sph_cell_workspace_destroy(void *workspace)
{
    sph_cell_workspace *w = workspace;
    if (!w)
        return;
    sph_bins_free(&w->bins);
    free(w->spare);
    free(w->seen);
    free(w);
}

void sph_cell_prepare_rebin(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    sph_bins_build(&w->bins, s);
    ++w->prepare_calls;
}

void sph_cell_prepare_sorted(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    sph_bins_build(&w->bins, s);
    if (w->prepare_calls % w->sort_every == 0)
        sph_cell_sort(s, w);
    ++w->prepare_calls;
}

void sph_cell_sort(sph_state *s, void *workspace)
{
    sph_cell_workspace *w = workspace;
    sph_bins_sort(&w->bins, s, &w->spare);
    sph_bins_build(&w->bins, s);
}
