#include "init.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "scheme.h"

sph_region sph_reference_dam_break(void)
{
    sph_region box = {.kind = SPH_REGION_BOX, .a = {0, 0}, .b = {0.5, 0.5}};
    return box;
}

/* The tolerance is SPH_FILL_TOLERANCE of the spacing, or of the region's
 * size where that is smaller (a spacing wider than the region would
 * otherwise shrink it to nothing). */
static int region_holds(const sph_region *r, double x, double y, double hh)
{
    const double size = r->kind == SPH_REGION_BOX ? fmin(r->b[0] - r->a[0], r->b[1] - r->a[1]) : r->b[0];
    const double eps = SPH_FILL_TOLERANCE * fmin(hh, size);
    if (r->kind == SPH_REGION_BOX)
        return x >= r->a[0] - eps && x < r->b[0] - eps && y >= r->a[1] - eps &&
               y < r->b[1] - eps;
    const double dx = x - r->a[0];
    const double dy = y - r->a[1];
    const double radius = r->b[0] - eps;
    return radius > 0 && dx * dx + dy * dy < radius * radius;
}

static int union_holds(const sph_region *regions, size_t count, double x, double y, double hh)
{
    for (size_t i = 0; i < count; ++i)
        if (region_holds(&regions[i], x, y, hh))
            return 1;
    return 0;
}

static void region_bounds(const sph_region *r, double low[2], double high[2])
{
    for (int axis = 0; axis < 2; ++axis) {
        if (r->kind == SPH_REGION_BOX) {
            low[axis] = r->a[axis];
            high[axis] = r->b[axis];
        } else {
            low[axis] = r->a[axis] - r->b[0];
            high[axis] = r->a[axis] + r->b[0];
        }
    }
}

/* Visits the fill's points over the union's bounding box: x = i hh for the
 * lattice, x = low + (i + 1/2) hh for cells; with store == NULL it only
 * counts the points inside. */
static size_t visit_grid(const sph_region *regions, size_t count, double hh, sph_fill fill,
                         sph_particle *store)
{
    double low[2] = {INFINITY, INFINITY}, high[2] = {-INFINITY, -INFINITY};
    for (size_t r = 0; r < count; ++r) {
        double lo[2], hi[2];
        region_bounds(&regions[r], lo, hi);
        for (int axis = 0; axis < 2; ++axis) {
            low[axis] = fmin(low[axis], lo[axis]);
            high[axis] = fmax(high[axis], hi[axis]);
        }
    }
    /* A grid no file could number (ids are 32-bit) is refused before the
     * indices below could overflow. */
    const double columns = (high[0] - low[0]) / hh + 3, rows = (high[1] - low[1]) / hh + 3;
    if (!(columns * rows <= (double)UINT32_MAX) || !(fabs(low[0]) / hh < 1e15) ||
        !(fabs(low[1]) / hh < 1e15) || !(fabs(high[0]) / hh < 1e15) || !(fabs(high[1]) / hh < 1e15))
        return SIZE_MAX;
    const int cells = fill == SPH_FILL_CELLS;
    const double origin[2] = {cells ? low[0] + hh / 2 : 0, cells ? low[1] + hh / 2 : 0};
    long long first[2], last[2];
    for (int axis = 0; axis < 2; ++axis) {
        first[axis] = (long long)floor((low[axis] - origin[axis]) / hh) - 1;
        last[axis] = (long long)ceil((high[axis] - origin[axis]) / hh) + 1;
    }
    size_t found = 0;
    for (long long i = first[0]; i <= last[0]; ++i) {
        for (long long j = first[1]; j <= last[1]; ++j) {
            const double x = origin[0] + (double)i * hh, y = origin[1] + (double)j * hh;
            if (!union_holds(regions, count, x, y, hh))
                continue;
            if (store) {
                store[found].x = (real)x;
                store[found].y = (real)y;
            }
            ++found;
        }
    }
    return found;
}

sph_state *sph_fill_regions(const sph_region *regions, size_t count, double spacing_factor,
                            sph_params params, unsigned effects, size_t *n)
{
    const double hh = params.h / spacing_factor;
    const sph_fill fill = sph_scheme_at(params.scheme)->fill;
    *n = visit_grid(regions, count, hh, fill, NULL);
    if (*n == 0 || *n == SIZE_MAX)
        return NULL;
    sph_state *s = sph_state_create(*n, params, effects);
    if (!s) {
        *n = SIZE_MAX - 1;
        return NULL;
    }
    visit_grid(regions, count, hh, fill, s->particles);
    return s;
}

void sph_normalize_mass(sph_state *s, const sph_variant *variant, void *workspace)
{
    s->mass = 1;
    sph_compute_density(variant, s, workspace);
    double rho_sum = 0, rho2_sum = 0;
    for (size_t i = 0; i < s->n; ++i) {
        /* The fluid's densities only: a periodic box's images repeat them. */
        if (s->particles[i].id >= s->fluid_count)
            continue;
        const double rho = s->particles[i].rho;
        rho_sum += rho;
        rho2_sum += rho * rho;
    }
    s->mass = (real)(s->params.rho0 * rho_sum / rho2_sum);
    /* The summation density is linear in m: the state's densities are those
     * of its mass (the initial frame shows them; the energy guard reads them). */
    for (size_t i = 0; i < s->n; ++i)
        s->particles[i].rho *= s->mass;
}
