/* Spatial bins (a cell list) shared by the binned variants: square bins of
 * width at least 2h over the particles' bounding box, as linked lists
 * threaded through the particles' `next` field. Bins are stored column by
 * column (bin = bx * ny + by), so a bin column is a contiguous range. */
#ifndef SPH_BINS_H
#define SPH_BINS_H

#include <stddef.h>
#include <stdint.h>

#include "counting_sort.h"
#include "state.h"
#include "variant.h"

#define SPH_NO_PARTICLE UINT32_MAX
#define SPH_MAX_NEIGHBOR_BINS 4

typedef struct sph_bins {
    double x0, y0;    /* lower-left corner of bin (0, 0) */
    double width;     /* bin width (square bins) */
    double inv_width;
    int nx, ny;       /* bins per row and per column; nx * ny <= n */
    uint32_t *head;   /* first particle of each bin, or SPH_NO_PARTICLE */
    uint32_t *bin_of; /* bin of each particle, by array index */
    size_t capacity;  /* particles (and so bins) the arrays hold */
} sph_bins;

/* Allocates for n particles; returns 0, or -1 when out of memory. */
int sph_bins_init(sph_bins *b, size_t n);
void sph_bins_free(sph_bins *b);

/* Chooses the bins for the current positions and inserts every particle.
 * Width: max(2h, sqrt(area / n)) -- at least 2h so that an h-circle touches
 * at most 2 x 2 bins, and about one particle per bin when the particles are
 * sparse -- widened further until the bins do not outnumber the particles.
 * Insertion is O(1) per particle: floor((x - x0) / width), clamped. */
void sph_bins_build(sph_bins *b, sph_state *s);

/* The bins (at most 4) that the circle of radius h around (x, y) touches;
 * returns how many were written to out. A point inside the grid. */
int sph_bins_neighbors(const sph_bins *b, real x, real y, double h,
                       uint32_t out[SPH_MAX_NEIGHBOR_BINS]);

/* Counting sort of the particle array by bin (linear in n + bins), using
 * spare (n particles) as the target; the two arrays are swapped, so *spare
 * receives the old array. The bins must be rebuilt afterwards. */
void sph_bins_sort(sph_bins *b, sph_state *s, sph_particle **spare);

/* Private workspace of the binned variants. */
typedef struct sph_cell_workspace {
    sph_bins bins;
    sph_particle *spare;     /* target of the counting sort */
    unsigned char *seen;     /* pair-once flags (symmetric variants) */
    long long sort_every;    /* the run's sort schedule (sph_run_config) */
    long long prepare_calls; /* steps seen, for the sort schedule */
    /* The parallel build and sort only (sph_cell_workspace_create_parallel):
     * the counting sort of indices by bin, its order (sorted position ->
     * array index) and each bin's first sorted position (bins + 1). */
    sph_counting_sort sort;
    uint32_t *order;
    uint32_t *start;
} sph_cell_workspace;

void *sph_cell_workspace_create(const sph_state *s, const sph_run_config *config, int *ok);
/* With the parallel build's arrays, for config->threads threads. */
void *sph_cell_workspace_create_parallel(const sph_state *s, const sph_run_config *config,
                                         int *ok);
void sph_cell_workspace_destroy(void *workspace);

/* Rebins every step (binned). */
void sph_cell_prepare_rebin(sph_state *s, void *workspace);
/* Rebins every step and re-sorts every sort_every calls, first at the first
 * (the variants with `sorted_cells` set: sorted, symmetric, parallel3). */
void sph_cell_prepare_sorted(sph_state *s, void *workspace);
/* sph_cell_prepare_sorted in parallel (parallel3): the same bins, lists and
 * sorted order, built by OpenMP threads (the workspace of
 * sph_cell_workspace_create_parallel). */
void sph_cell_prepare_sorted_parallel(sph_state *s, void *workspace);
/* The counting sort of binned particles and the rebin that must follow it
 * (the benchmarks time it alone). */
void sph_cell_sort(sph_state *s, void *workspace);

/* The registry fields of a variant on the cell list: its workspace and its
 * per-step preparation, rebinning every step (SPH_CELL_LIST) or re-sorting on
 * the run's schedule too (SPH_SORTED_CELL_LIST: `sorted_cells`, and the
 * particle array reordered). */
#define SPH_CELL_LIST                                                                      \
    .cost_exponent = 1, .create = sph_cell_workspace_create,                              \
    .destroy = sph_cell_workspace_destroy, .prepare = sph_cell_prepare_rebin
#define SPH_SORTED_CELL_LIST                                                               \
    .reorders = 1, .sorted_cells = 1, .cost_exponent = 1,                                 \
    .create = sph_cell_workspace_create,                                                   \
    .destroy = sph_cell_workspace_destroy, .prepare = sph_cell_prepare_sorted
/* The same, binned and sorted in parallel (parallel3). */
#define SPH_PARALLEL_SORTED_CELL_LIST                                                      \
    .reorders = 1, .sorted_cells = 1, .cost_exponent = 1,                                 \
    .create = sph_cell_workspace_create_parallel,                                          \
    .destroy = sph_cell_workspace_destroy, .prepare = sph_cell_prepare_sorted_parallel

#endif
