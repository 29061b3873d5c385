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
#include <stdint.h>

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

/* The cell of a point, numbered row by row (cy nx + cx), clamped. */
static inline uint32_t sph_grid_cell(const sph_grid *g, double x, double y)
{
    const int cx = sph_grid_index((x - g->x0) * g->inv_width, g->nx);
    const int cy = sph_grid_index((y - g->y0) * g->inv_width, g->ny);
    return (uint32_t)cy * (uint32_t)g->nx + (uint32_t)cx;
}

/* The 3 x 3 stencil round cell (cx, cy) of particles sorted by cell (row
 * by row): start[c] is cell c's first sorted index (start[nx ny] = n), so
 * cells cx-1..cx+1 of one row are the contiguous range [low, high) and the
 * stencil is (up to) three ranges, one per cell row. */
typedef struct sph_stencil {
    uint32_t low[3], high[3];
    int rows;
} sph_stencil;

static inline sph_stencil sph_grid_stencil(const sph_grid *g, const uint32_t *start, int cx, int cy)
{
    const int left = cx > 0 ? cx - 1 : 0, right = cx + 1 < g->nx ? cx + 1 : cx;
    sph_stencil st = {.rows = 0};
    for (int row = cy > 0 ? cy - 1 : 0; row <= cy + 1 && row < g->ny; ++row) {
        const uint32_t base = (uint32_t)row * (uint32_t)g->nx;
        st.low[st.rows] = start[base + (uint32_t)left];
        st.high[st.rows] = start[base + (uint32_t)right + 1];
        ++st.rows;
    }
    return st;
}

#endif
