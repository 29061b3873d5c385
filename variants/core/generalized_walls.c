#include "generalized_walls.h"

#include <math.h>
#include <stdlib.h>

#include "effects.h"
#include "kernel.h"

/* The fluid particles within h of the box's sides, sorted into square cells
 * at least h wide over the box widened by h on every side (a boundary
 * particle's fluid neighbours are within h of a side): a counting sort
 * every call, O(n) with the fluid read once. */
struct sph_walls {
    size_t capacity;   /* particles */
    uint32_t *cell_of; /* per array index: its cell, or UINT32_MAX (not near a side) */
    uint32_t *sorted;  /* the near fluid particles' indices, cell by cell */
    uint32_t *start;   /* per cell, its first place in sorted; cells + 1 */
    int side_cells;    /* cells a side */
    double low, width, inv_width;
};

sph_walls *sph_walls_create(const sph_state *s, int *ok)
{
    *ok = 1;
    if (!(s->effects & SPH_GENERALIZED_WALLS))
        return NULL;
    sph_walls *w = calloc(1, sizeof *w);
    if (!w) {
        *ok = 0;
        return NULL;
    }
    const double h = s->params.h, span = (SPH_BOX_MAX - SPH_BOX_MIN) + 2 * h;
    w->side_cells = (int)fmax(1, floor(span / h));
    w->width = span / w->side_cells;
    w->inv_width = 1 / w->width;
    w->low = SPH_BOX_MIN - h;
    w->capacity = s->n ? s->n : 1;
    const size_t cells = (size_t)w->side_cells * (size_t)w->side_cells;
    w->cell_of = malloc(w->capacity * sizeof *w->cell_of);
    w->sorted = malloc(w->capacity * sizeof *w->sorted);
    w->start = calloc(cells + 1, sizeof *w->start);
    if (!w->cell_of || !w->sorted || !w->start) {
        sph_walls_free(w);
        *ok = 0;
        return NULL;
    }
    return w;
}

void sph_walls_free(sph_walls *w)
{
    if (!w)
        return;
    free(w->cell_of);
    free(w->sorted);
    free(w->start);
    free(w);
}

static int cell_index(const sph_walls *w, double coordinate)
{
    const double index = floor((coordinate - w->low) * w->inv_width);
    if (!(index >= 0))
        return 0;
    return index >= w->side_cells ? w->side_cells - 1 : (int)index;
}

static int near_a_side(double x, double y, double h)
{
    return x < SPH_BOX_MIN + h || x > SPH_BOX_MAX - h || y < SPH_BOX_MIN + h ||
           y > SPH_BOX_MAX - h;
}

/* The counting sort of the near fluid particles by cell. */
static void sort_near_fluid(sph_walls *w, const sph_state *s)
{
    const size_t cells = (size_t)w->side_cells * (size_t)w->side_cells;
    for (size_t c = 0; c <= cells; ++c)
        w->start[c] = 0;
    const double h = s->params.h;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        w->cell_of[i] = UINT32_MAX;
        if (p->id >= s->fluid_count || !near_a_side(p->x, p->y, h))
            continue;
        const uint32_t cell =
            (uint32_t)cell_index(w, p->y) * (uint32_t)w->side_cells + (uint32_t)cell_index(w, p->x);
        w->cell_of[i] = cell;
        ++w->start[cell + 1];
    }
    for (size_t c = 0; c < cells; ++c)
        w->start[c + 1] += w->start[c];
    /* start[c] is now cell c's first place; fill each cell from there, then
     * step every start back to where its cell began. */
    for (size_t i = 0; i < s->n; ++i)
        if (w->cell_of[i] != UINT32_MAX)
            w->sorted[w->start[w->cell_of[i]]++] = (uint32_t)i;
    for (size_t c = cells; c > 0; --c)
        w->start[c] = w->start[c - 1];
    w->start[0] = 0;
}

/* What a boundary particle takes from the fluid round it (the module's
 * header gives the formulas). */
typedef struct wall_sums {
    double weight, pressure, head;
} wall_sums;

#define SPH_FLUID_PRESSURE_CASE(NAME, name, ...)                                         \
    case SPH_SCHEME_##NAME:                                                               \
        return sph_##name##_fluid_pressure(params, f);
#define SPH_SCHEME_FLUID_PRESSURE_CASE(NAME, name, ...)                                   \
    SPH_##NAME##_WALL_CASES(SPH_FLUID_PRESSURE_CASE, )
double sph_walls_fluid_pressure(const sph_params *params, const sph_particle *f)
{
    switch (params->scheme) {
        SPH_EACH_SCHEME(SPH_SCHEME_FLUID_PRESSURE_CASE)
    default:
        return 0;
    }
}

/* A boundary particle's fields from its extrapolated pressure (the
 * scheme's sph_<name>_wall_pressure). */
#define SPH_WALL_PRESSURE_CASE(NAME, name, ...)                                           \
    case SPH_SCHEME_##NAME:                                                               \
        sph_##name##_wall_pressure(params, wall, pressure);                               \
        break;
#define SPH_SCHEME_WALL_PRESSURE_CASE(NAME, name, ...)                                    \
    SPH_##NAME##_WALL_CASES(SPH_WALL_PRESSURE_CASE, )
static void set_wall_pressure(const sph_params *params, sph_particle *wall, double pressure)
{
    switch (params->scheme) {
        SPH_EACH_SCHEME(SPH_SCHEME_WALL_PRESSURE_CASE)
    default:
        break;
    }
}

static wall_sums sums_at(const sph_walls *w, const sph_state *s, const sph_particle *wall,
                         double gravity_y)
{
    const sph_params *params = &s->params;
    const double h = params->h, h2 = h * h;
    wall_sums sums = {0, 0, 0};
    const int cx = cell_index(w, wall->x), cy = cell_index(w, wall->y);
    for (int row = cy > 0 ? cy - 1 : 0; row <= cy + 1 && row < w->side_cells; ++row)
        for (int column = cx > 0 ? cx - 1 : 0; column <= cx + 1 && column < w->side_cells;
             ++column) {
            const size_t cell = (size_t)row * (size_t)w->side_cells + (size_t)column;
            for (uint32_t k = w->start[cell]; k < w->start[cell + 1]; ++k) {
                const sph_particle *f = &s->particles[w->sorted[k]];
                const double dx = (double)wall->x - f->x, dy = (double)wall->y - f->y;
                const double r2 = dx * dx + dy * dy;
                if (!(r2 < h2))
                    continue;
                /* The Wendland C2 kernel up to its constant, s = r / h:
                 * W ~ (1 - s)^4 (1 + 4 s); the constant cancels in each ratio. */
                const double q = sqrt(r2) / h, fall = 1 - q;
                const double weight = fall * fall * fall * fall * (1 + 4 * q);
                const double p_f = sph_walls_fluid_pressure(params, f);
                sums.weight += weight;
                sums.pressure += p_f * weight;
                sums.head += f->rho * gravity_y * dy * weight;
            }
        }
    return sums;
}

void sph_walls_extrapolate(sph_walls *w, sph_state *s, int parallel)
{
    if (!w)
        return;
    sort_near_fluid(w, s);
    const sph_params *params = &s->params;
    const double gravity_y = (s->effects & SPH_GRAVITY) ? -params->g : 0;
    const long long n = (long long)s->n;
    sph_particle *particles = s->particles;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        sph_particle *wall = &particles[i];
        if (wall->id < s->fluid_count)
            continue;
        const wall_sums sums = sums_at(w, s, wall, gravity_y);
        /* A wall with no fluid within h takes the pressure of fluid at rest
         * density and no pressure of its own (wcsph's pb, edac's 0). */
        const sph_particle rest = {.rho = (real)params->rho0};
        const double pressure = sums.weight > 0 ? (sums.pressure + sums.head) / sums.weight
                                                : sph_walls_fluid_pressure(params, &rest);
        set_wall_pressure(params, wall, pressure);
        wall->vx = 0;
        wall->vy = 0;
    }
}
