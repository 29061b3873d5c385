#include "transport_corrections.h"

#include <math.h>
#include <stdlib.h>

#include "effects.h"
#include "generalized_walls.h"
#include "grid.h"
#include "kernel.h"

/* Every particle (images included) sorted into square cells at least h
 * wide over their bounding box: a counting sort every call, O(n). The
 * arrays grow with the count, which a periodic box's images change. */
struct sph_transport_corrections {
    unsigned effects;  /* SPH_AVERAGE_PRESSURE, SPH_ARTIFICIAL_STRESS */
    size_t owned;      /* the fluid's and the boundary's particles: ids past them are images */
    size_t capacity;   /* particles */
    size_t cell_capacity;
    uint32_t *cell_of; /* per array index: its cell */
    uint32_t *sorted;  /* the particles' indices, cell by cell */
    uint32_t *start;   /* per cell, its first place in sorted; cells + 1 */
    double *pressure;  /* per array index: the scheme's pressure */
    size_t lead_capacity;
    double *lead;      /* per id: d = v~ - v, x and y */
};

sph_transport_corrections *sph_transport_corrections_create(const sph_state *s, int *ok)
{
    *ok = 1;
    const unsigned effects = s->effects & (SPH_AVERAGE_PRESSURE | SPH_ARTIFICIAL_STRESS);
    if (!effects)
        return NULL;
    sph_transport_corrections *t = calloc(1, sizeof *t);
    if (!t) {
        *ok = 0;
        return NULL;
    }
    t->effects = effects;
    t->owned = s->n;
    return t;
}

void sph_transport_corrections_free(sph_transport_corrections *t)
{
    if (!t)
        return;
    free(t->cell_of);
    free(t->sorted);
    free(t->start);
    free(t->pressure);
    free(t->lead);
    free(t);
}

int sph_transport_corrections_keep(sph_transport_corrections *t, const sph_state *s)
{
    if (!t || !(t->effects & SPH_ARTIFICIAL_STRESS))
        return 0;
    if (s->n > t->lead_capacity) {
        double *lead = realloc(t->lead, 2 * s->n * sizeof *lead);
        if (!lead)
            return -1;
        t->lead = lead;
        t->lead_capacity = s->n;
    }
    const double dt = s->dt_previous;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        t->lead[2 * p->id] = p->shift_ax * dt;
        t->lead[2 * p->id + 1] = p->shift_ay * dt;
    }
    return 0;
}

/* Room for n particles and `cells` cells; 0, or -1 when memory runs out. */
static int reserve(sph_transport_corrections *a, size_t n, size_t cells)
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
static void sort_by_cell(sph_transport_corrections *a, const sph_state *s, const sph_grid *g)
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

/* What the corrections add to a fluid particle's acceleration. */
typedef struct correction {
    double ax, ay;
} correction;

/* Particle i's corrections from its neighbours within h, itself included
 * in the mean: pavg_i (PySPH's ComputeAveragePressure) and the artificial
 * stress's sum, with F_ij of the edac kernel (schemes/edac/pair.h). */
static correction correction_at(const sph_transport_corrections *a, const sph_state *s,
                                const sph_grid *g, const sph_kernel_constants *c,
                                const sph_particle *target)
{
    const double h = s->params.h, h2 = h * h, inv_h = 1 / h, mass = s->mass;
    const int cx = sph_grid_index((target->x - g->x0) * g->inv_width, g->nx);
    const int cy = sph_grid_index((target->y - g->y0) * g->inv_width, g->ny);
    const sph_stencil st = sph_grid_stencil(g, a->start, cx, cy);
    const int stress = (a->effects & SPH_ARTIFICIAL_STRESS) != 0;
    const double rho_i = target->rho, inv_rho_i2 = 1 / (rho_i * rho_i);
    const double *lead_i = stress ? &a->lead[2 * target->id] : NULL;
    double pressure_sum = 0, stress_x = 0, stress_y = 0;
    long count = 0;
    for (int row = 0; row < st.rows; ++row)
        for (uint32_t k = st.low[row]; k < st.high[row]; ++k) {
            const uint32_t j = a->sorted[k];
            const sph_particle *p = &s->particles[j];
            const double dx = (double)target->x - p->x, dy = (double)target->y - p->y;
            const double r2 = dx * dx + dy * dy;
            if (!(r2 < h2))
                continue;
            pressure_sum += a->pressure[j];
            ++count;
            const int fluid = p->id < s->fluid_count || p->id >= a->owned;
            if (!stress || !fluid || p->id == target->id)
                continue;
            const double fall = 1 - sqrt(r2) * inv_h;
            const double gradient = (double)c->edac_gradient_scale * fall * fall * fall;
            const double rho_j = p->rho;
            const double weight = 0.5 * mass * (inv_rho_i2 + 1 / (rho_j * rho_j)) * gradient;
            const double *lead_j = &a->lead[2 * p->id];
            const double along_i = rho_i * (lead_i[0] * dx + lead_i[1] * dy);
            const double along_j = rho_j * (lead_j[0] * dx + lead_j[1] * dy);
            stress_x += weight * (along_i * target->vx + along_j * p->vx);
            stress_y += weight * (along_i * target->vy + along_j * p->vy);
        }
    correction out = {stress_x, stress_y};
    if ((a->effects & SPH_AVERAGE_PRESSURE) && count) {
        const double scale = -(pressure_sum / (double)count) / s->params.pb;
        out.ax += scale * target->shift_ax;
        out.ay += scale * target->shift_ay;
    }
    return out;
}

int sph_transport_corrections_apply(sph_transport_corrections *a, sph_state *s, int parallel)
{
    if (!a)
        return 0;
    double low[2], high[2];
    sph_grid_bounds(s, parallel, low, high);
    const sph_grid g = sph_grid_choose(low, high, s->n, s->params.h);
    if (reserve(a, s->n ? s->n : 1, (size_t)g.nx * (size_t)g.ny) != 0)
        return -1;
    sort_by_cell(a, s, &g);
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    const long long n = (long long)s->n;
    sph_particle *particles = s->particles;
    /* Added in place: a correction reads no particle's acceleration. */
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        sph_particle *p = &particles[i];
        /* The fluid's own particles: images (ids past the state's own) are
         * read, never written, and boundary particles do not move. */
        if (p->id >= s->fluid_count)
            continue;
        const correction add = correction_at(a, s, &g, &c, p);
        p->ax = (real)(p->ax + add.ax);
        p->ay = (real)(p->ay + add.ay);
    }
    return 0;
}
