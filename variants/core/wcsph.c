#include "wcsph.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "effects.h"
#include "kernel.h"

sph_fluid_column sph_fluid_column_of(const sph_state *s, double spacing)
{
    double low = INFINITY, high = -INFINITY;
    for (size_t i = 0; i < s->n; ++i) {
        if (s->particles[i].id >= s->fluid_count)
            continue;
        low = fmin(low, s->particles[i].y);
        high = fmax(high, s->particles[i].y);
    }
    const sph_fluid_column column = {high + spacing / 2, high - low + spacing};
    return column;
}

double sph_default_sound_speed(const sph_state *s, double spacing)
{
    const double g = (s->effects & SPH_GRAVITY) ? s->params.g : 0;
    return 10 * sqrt(g * sph_fluid_column_of(s, spacing).height);
}

/* a = rho0 g / B: the column's compression per unit depth at the surface. */
static double compressibility(const sph_state *s)
{
    const sph_params *p = &s->params;
    const double g = (s->effects & SPH_GRAVITY) ? p->g : 0;
    const double b = p->c0 * p->c0 * p->rho0 / SPH_TAIT_GAMMA;
    return g > 0 && b > 0 ? p->rho0 * g / b : 0;
}

/* The geometric depth of mass depth d in the exact column, gamma = 7:
 *   D(d) = gamma / ((gamma - 1) a) ((1 + a d)^((gamma - 1)/gamma) - 1),
 * from dD/dd = rho0 / rho(d), rho(d) = rho0 (1 + a d)^(1/gamma). */
static double geometric_depth(double a, double d)
{
    const double gamma = SPH_TAIT_GAMMA;
    return gamma / ((gamma - 1) * a) * (pow(1 + a * d, (gamma - 1) / gamma) - 1);
}

double sph_hydrostatic_heights(sph_state *s, sph_fluid_column column)
{
    const double a = compressibility(s);
    if (!(a > 0))
        return column.top;
    const double bottom = column.top - column.height;
    const double top = bottom + geometric_depth(a, column.height);
    for (size_t i = 0; i < s->n; ++i) {
        if (s->particles[i].id >= s->fluid_count)
            continue;
        const double depth = fmax(column.top - s->particles[i].y, 0);
        s->particles[i].y = (real)(top - geometric_depth(a, depth));
    }
    return top;
}

void sph_hydrostatic_density(sph_state *s, double top, uint32_t first_id)
{
    const sph_params *p = &s->params;
    const double a = compressibility(s);
    const double gamma = SPH_TAIT_GAMMA;
    for (size_t i = 0; i < s->n; ++i) {
        if (s->particles[i].id < first_id)
            continue;
        const double depth = fmax(top - s->particles[i].y, 0);
        s->particles[i].rho = (real)(p->rho0 * pow(1 + (gamma - 1) / gamma * a * depth, 1 / (gamma - 1)));
    }
}

/* The box's cells a side: as many as a cell fill of the box holds (core/init.c),
 * the centres (i + 1/2) spacing below SPH_BOX_MAX by more than the fill's
 * tolerance, so that a layer filling the box's width meets both walls (a
 * half-integer width in spacings rounds down in both). */
static long long box_cells(double spacing)
{
    return (long long)ceil((SPH_BOX_MAX - SPH_BOX_MIN) / spacing - 0.5 - SPH_FILL_TOLERANCE);
}

void sph_boundary_limits(double spacing, double *low, double *high)
{
    *low = SPH_BOX_MIN - spacing / 2;
    *high = SPH_BOX_MIN + ((double)box_cells(spacing) + 0.5) * spacing;
}

/* The layers a side: enough that a fluid particle in the first cell sees a
 * full kernel of wall. */
static long long boundary_layers(double h, double spacing)
{
    return (long long)ceil(h / spacing);
}

double sph_boundary_particle_count(double h, double spacing)
{
    const double layers = (double)boundary_layers(h, spacing);
    const double cells = (double)box_cells(spacing);
    return 4 * layers * cells + 4 * layers * layers;
}

/* Writes the cell centres of the boundary layers to out, column by column
 * (i outer, j inner, the interior skipped), and returns how many there are.
 * Only the layers are visited: a column that crosses the box holds its two
 * runs of K cells below and above it, one outside it every cell, so the
 * walk is O(K M), not O((M + 2K)^2). */
static size_t boundary_lattice(const sph_state *s, double spacing, sph_particle *out)
{
    const long long layers = boundary_layers(s->params.h, spacing);
    const long long cells = box_cells(spacing);
    const long long low = -layers, high = cells + layers - 1;
    size_t count = 0;
    for (long long i = low; i <= high; ++i) {
        const int crosses = i >= 0 && i < cells;
        for (long long j = low; j <= high; ++j) {
            if (crosses && j == 0)
                j = cells;
            sph_particle *p = &out[count];
            *p = (sph_particle){0};
            p->x = (real)(SPH_BOX_MIN + ((double)i + 0.5) * spacing);
            p->y = (real)(SPH_BOX_MIN + ((double)j + 0.5) * spacing);
            p->rho = (real)s->params.rho0;
            p->id = (uint32_t)(s->fluid_count + count);
            ++count;
        }
    }
    return count;
}

int sph_add_boundary_particles(sph_state *s, double spacing)
{
    const double count = sph_boundary_particle_count(s->params.h, spacing);
    if (!(count <= SPH_MAX_BOUNDARY_PARTICLES) || (double)s->n + count > UINT32_MAX)
        return -1;
    sph_particle *grown = realloc(s->particles, (s->n + (size_t)count) * sizeof *grown);
    if (!grown)
        return -1;
    s->particles = grown;
    s->n += boundary_lattice(s, spacing, s->particles + s->n);
    return 0;
}

double sph_cfl_dt(const sph_state *s, int parallel)
{
    const sph_particle *p = s->particles;
    const long long n = (long long)s->n;
    const uint32_t fluid = (uint32_t)s->fluid_count;
    double max_a2 = 0;
#pragma omp parallel for schedule(static) reduction(max : max_a2) if (parallel)
    for (long long i = 0; i < n; ++i) {
        if (p[i].id >= fluid)
            continue;
        const double a2 = (double)p[i].ax * p[i].ax + (double)p[i].ay * p[i].ay;
        max_a2 = a2 > max_a2 ? a2 : max_a2;
    }
    const double l = s->params.h / 2;
    const double force_limit = max_a2 > 0 ? sqrt(l / sqrt(max_a2)) : INFINITY;
    const double sound_limit = l / (s->params.c0 + s->max_mu);
    const double viscous_limit = (s->effects & SPH_LAMINAR_VISCOSITY) && s->params.nu > 0
                                     ? SPH_VISCOUS_DT * l * l / s->params.nu
                                     : INFINITY;
    return fmin(s->params.cfl * fmin(force_limit, sound_limit), viscous_limit);
}

int sph_set_up_boundary_particles(sph_state *s, double spacing, char err[SPH_ERROR_SIZE])
{
    if (!(spacing < s->params.h)) {
        snprintf(err, SPH_ERROR_SIZE,
                 "boundary particles need a fill spacing below h: --spacing-factor %g gives "
                 "h/S = %g >= h = %g, and no layer would be within reach of the fluid",
                 s->params.h / spacing, spacing, s->params.h);
        return -1;
    }
    const double walls = sph_boundary_particle_count(s->params.h, spacing);
    if (walls > SPH_MAX_BOUNDARY_PARTICLES) {
        snprintf(err, SPH_ERROR_SIZE,
                 "boundary particles at fill spacing %g would number %.0f (%.0f layers "
                 "round the box), past the limit of %.0f; use a coarser spacing (a larger "
                 "-s or a smaller --spacing-factor) or walls",
                 spacing, walls, ceil(s->params.h / spacing), SPH_MAX_BOUNDARY_PARTICLES);
        return -1;
    }
    if (sph_add_boundary_particles(s, spacing) != 0) {
        snprintf(err, SPH_ERROR_SIZE,
                 "out of memory (or past 32-bit ids) adding the boundary particles");
        return -1;
    }
    return 0;
}
