#include "average_pressure.h"

#include <stdlib.h>

#include "effects.h"
#include "generalized_walls.h"
#include "grid.h"

/* Every particle (images included) sorted into square cells at least h
 * wide over their bounding box: a counting sort every call, O(n). The
 * arrays grow with the count, which a periodic box's images change. */
struct sph_average_pressure {
    size_t capacity;   /* particles */
    size_t cell_capacity;
    uint32_t *cell_of; /* per array index: its cell */
    uint32_t *sorted;  /* the particles' indices, cell by cell */
    uint32_t *start;   /* per cell, its first place in sorted; cells + 1 */
    double *pressure;  /* per array index: the scheme's pressure */
};

sph_average_pressure *sph_average_pressure_create(const sph_state *s, int *ok)
{
    *ok = 1;
    if (!(s->effects & SPH_AVERAGE_PRESSURE))
        return NULL;
    sph_average_pressure *a = calloc(1, sizeof *a);
    if (!a)
        *ok = 0;
    return a;
}

void sph_average_pressure_free(sph_average_pressure *a)
{
    if (!a)
        return;
    free(a->cell_of);
    free(a->sorted);
    free(a->start);
    free(a->pressure);
    free(a);
}

/* Room for n particles and `cells` cells; 0, or -1 when memory runs out. */
static int reserve(sph_average_pressure *a, size_t n, size_t cells)
{
    if (n > a->capacity) {
        uint32_t *cell_of = realloc(a->cell_of, n * sizeof *cell_of);
        if (cell_of)
            a->cell_of = cell_of;
        uint32_t *sorted = realloc(a->sorted, n * sizeof *sorted);
        if (sorted)
            a->sorted = sorted;
        double *pressure = realloc(a->pressure, n * sizeof *pressure);
        if (pressure)
            a->pressure = pressure;
        if (!cell_of || !sorted || !pressure)
            return -1;
        a->capacity = n;
    }
    if (cells + 1 > a->cell_capacity) {
        uint32_t *start = realloc(a->start, (cells + 1) * sizeof *start);
        if (!start)
            return -1;
        a->start = start;
        a->cell_capacity = cells + 1;
    }
    return 0;
}

/* The counting sort by cell (the scheme's pressure read once per particle). */
static void sort_by_cell(sph_average_pressure *a, const sph_state *s, const sph_grid *g)
{
    const size_t cells = (size_t)g->nx * (size_t)g->ny;
    for (size_t c = 0; c <= cells; ++c)
        a->start[c] = 0;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        a->cell_of[i] = sph_grid_cell(g, p->x, p->y);
        a->pressure[i] = sph_walls_fluid_pressure(&s->params, p);
        ++a->start[a->cell_of[i] + 1];
    }
    for (size_t c = 0; c < cells; ++c)
        a->start[c + 1] += a->start[c];
    /* start[c] is now cell c's first place; fill each cell from there, then
     * step every start back to where its cell began. */
    for (size_t i = 0; i < s->n; ++i)
        a->sorted[a->start[a->cell_of[i]]++] = (uint32_t)i;
    for (size_t c = cells; c > 0; --c)
        a->start[c] = a->start[c - 1];
    a->start[0] = 0;
}

/* pavg_i: the mean pressure of the particles within h of particle i,
 * itself included (PySPH's ComputeAveragePressure). */
static double average_at(const sph_average_pressure *a, const sph_state *s, const sph_grid *g,
                         const sph_particle *target)
{
    const double h = s->params.h, h2 = h * h;
    const int cx = sph_grid_index((target->x - g->x0) * g->inv_width, g->nx);
    const int cy = sph_grid_index((target->y - g->y0) * g->inv_width, g->ny);
    const sph_stencil st = sph_grid_stencil(g, a->start, cx, cy);
    double sum = 0;
    long count = 0;
    for (int row = 0; row < st.rows; ++row)
        for (uint32_t k = st.low[row]; k < st.high[row]; ++k) {
            const uint32_t j = a->sorted[k];
            const sph_particle *p = &s->particles[j];
            const double dx = (double)target->x - p->x, dy = (double)target->y - p->y;
            if (dx * dx + dy * dy < h2) {
                sum += a->pressure[j];
                ++count;
            }
        }
    return count ? sum / (double)count : 0;
}

int sph_average_pressure_apply(sph_average_pressure *a, sph_state *s, int parallel)
{
    if (!a)
        return 0;
    double low[2], high[2];
    sph_grid_bounds(s, parallel, low, high);
    const sph_grid g = sph_grid_choose(low, high, s->n, s->params.h);
    if (reserve(a, s->n ? s->n : 1, (size_t)g.nx * (size_t)g.ny) != 0)
        return -1;
    sort_by_cell(a, s, &g);
    const double inv_pb = 1 / s->params.pb;
    const long long n = (long long)s->n;
    sph_particle *particles = s->particles;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        sph_particle *p = &particles[i];
        /* The fluid's own particles: images (ids past the state's own) are
         * read, never written, and boundary particles do not move. */
        if (p->id >= s->fluid_count)
            continue;
        const double scale = -average_at(a, s, &g, p) * inv_pb;
        p->ax = (real)(p->ax + scale * p->shift_ax);
        p->ay = (real)(p->ay + scale * p->shift_ay);
    }
    return 0;
}
