#include "grid.h"

#include <float.h>
#include <math.h>
#include <stdint.h>

void sph_grid_bounds(const sph_state *s, int parallel, double low[2], double high[2])
{
    const sph_particle *p = s->particles;
    const long long n = (long long)s->n;
    double low_x = p[0].x, low_y = p[0].y, high_x = p[0].x, high_y = p[0].y;
#pragma omp parallel for schedule(static) if (parallel) \
    reduction(min : low_x, low_y) reduction(max : high_x, high_y)
    for (long long i = 1; i < n; ++i) {
        low_x = p[i].x < low_x ? p[i].x : low_x;
        low_y = p[i].y < low_y ? p[i].y : low_y;
        high_x = p[i].x > high_x ? p[i].x : high_x;
        high_y = p[i].y > high_y ? p[i].y : high_y;
    }
    low[0] = low_x;
    low[1] = low_y;
    high[0] = high_x;
    high[1] = high_y;
}

static int cells_along(double length, double width)
{
    const double count = ceil(length / width);
    return count < 1 ? 1 : (int)fmin(count, (double)INT32_MAX);
}

sph_grid sph_grid_choose(const double low[2], const double high[2], size_t n, double min_width)
{
    const double count = n ? (double)n : 1;
    const double length[2] = {high[0] - low[0], high[1] - low[1]};
    double width = fmax(min_width, sqrt(length[0] * length[1] / count));
    int nx = cells_along(length[0], width), ny = cells_along(length[1], width);
    /* Each pass widens the cells by at least 6%, so a finite extent (the
     * readers keep every coordinate within SPH_VALUE_LIMIT) settles within
     * a few hundred passes; the bound only keeps a non-finite one from
     * looping, which then gets a single cell. */
    for (int pass = 0; (double)nx * (double)ny > count; ++pass) {
        if (pass == 2000 || !isfinite(width)) {
            nx = ny = 1;
            width = isfinite(width) ? width : DBL_MAX;
            break;
        }
        width *= 1.0625 * sqrt((double)nx * (double)ny / count);
        nx = cells_along(length[0], width);
        ny = cells_along(length[1], width);
    }
    const sph_grid grid = {low[0], low[1], width, 1 / width, nx, ny};
    return grid;
}
