/* The square-cell grid over the particles' bounding box that both cell
 * lists lay down: the seed's bins (width >= 2h, core/bins.h) and gather's
 * cells (width >= h). Cells are at least min_width wide and widened until
 * they do not outnumber the particles (about one particle per cell when the
 * particles are sparse), so the grid's memory is O(n). A point outside the
 * grid is clamped into its edge cell, which keeps every pair within one
 * width in neighbouring cells (clamping never moves two indices apart). */
#ifndef SPH_GRID_H
#define SPH_GRID_H

#include <stddef.h>

#include "state.h"

typedef struct sph_grid {
    double x0, y0;    /* lower-left corner of cell (0, 0) */
    double width;     /* cell width (square cells) */
    double inv_width;
    int nx, ny;       /* cells per row and per column; nx * ny <= max(n, 1) */
} sph_grid;

/* The particles' bounding box; with parallel set, an OpenMP reduction
 * (exact, so the same box on any thread count). Comparisons rather than
 * fmin/fmax, which are library calls unless NaNs are ruled out: positions
 * are finite here (the driver stops a run at the first non-finite one). */
void sph_grid_bounds(const sph_state *s, int parallel, double low[2], double high[2]);

/* The grid over [low, high] for n particles: width max(min_width,
 * sqrt(area / n)), widened by >= 6% per pass until nx * ny <= n. */
sph_grid sph_grid_choose(const double low[2], const double high[2], size_t n, double min_width);

/* floor(coordinate) clamped to [0, count): the cell index along one axis of
 * a coordinate in cell units; NaN goes to 0. */
static inline int sph_grid_index(double coordinate, int count)
{
    const double index = __builtin_floor(coordinate);
    if (!(index >= 0))
        return 0;
    return index >= count ? count - 1 : (int)index;
}

#endif
