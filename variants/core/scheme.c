#include "scheme.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "effects.h"
#include "init.h"
#include "kernel.h"
#include "wcsph.h"

/* ---- the reference scheme (Bindel's teaching code, docs/design.md section 2) ---- */

/* p = k (rho - rho0): small waves travel at c = sqrt(dp/drho) = sqrt(k). */
static double reference_sound_speed(const sph_params *p)
{
    return sqrt(p->k);
}

/* The given mass, or the one that brings the summation densities closest to
 * rho0 (core/init.h, sph_normalize_mass). */
static void reference_mass(sph_state *s, const sph_setup *setup, const sph_variant *variant,
                           void *workspace)
{
    if (setup->mass > 0)
        s->mass = (real)setup->mass;
    else
        sph_normalize_mass(s, variant, workspace);
}

/* ---- WCSPH (docs/design.md section 2b) ---- */

/* Tait's p = B ((rho/rho0)^7 - 1), B = c0^2 rho0 / 7: c = c0 at rho0. */
static double wcsph_sound_speed(const sph_params *p)
{
    return p->c0;
}

/* The speed of sound (10 sqrt(g H) unless given), hydrostatic densities for
 * a fill (a file's own densities otherwise), and the boundary particles
 * with hydrostatic densities of their own. */
static int wcsph_set_up(sph_state *s, const sph_setup *setup, char err[SPH_ERROR_SIZE])
{
    const sph_fluid_column column = sph_fluid_column_of(s, setup->spacing);
    if (s->params.c0 == 0) {
        s->params.c0 = sph_default_sound_speed(s, setup->spacing);
        /* c0 is read by the pair terms and the CFL step only (and by the
         * hydrostatic start, which needs no c0 without gravity); without
         * pairs and gravity nothing bounds the CFL step, which then takes
         * the fixed --dt (core/run.c). */
        if (!(s->params.c0 > 0) && setup->steps && sph_needs_pairs(s)) {
            snprintf(err, SPH_ERROR_SIZE, "the wcsph scheme needs --c0 here: its default "
                                          "10 sqrt(g H) is 0 without gravity");
            return -1;
        }
    }
    if (setup->source) {
        for (size_t i = 0; i < s->n; ++i)
            if (!(s->particles[i].rho > 0)) {
                snprintf(err, SPH_ERROR_SIZE,
                         "%s: particle %u has rho %g; the wcsph scheme starts from the file's "
                         "densities, which must be positive",
                         setup->source, s->particles[i].id, (double)s->particles[i].rho);
                return -1;
            }
    } else {
        sph_hydrostatic_density(s, column.top, 0);
    }
    if (s->effects & SPH_BOUNDARY_PARTICLES) {
        if (!(setup->spacing < s->params.h)) {
            snprintf(err, SPH_ERROR_SIZE,
                     "boundary particles need a fill spacing below h: --spacing-factor %g gives "
                     "h/S = %g >= h = %g, and no layer would be within reach of the fluid",
                     s->params.h / setup->spacing, setup->spacing, s->params.h);
            return -1;
        }
        const double walls = sph_boundary_particle_count(s->params.h, setup->spacing);
        if (walls > SPH_MAX_BOUNDARY_PARTICLES) {
            snprintf(err, SPH_ERROR_SIZE,
                     "boundary particles at fill spacing %g would number %.0f (%.0f layers "
                     "round the box), past the limit of %.0f; use a coarser spacing (a larger "
                     "-s or a smaller --spacing-factor) or walls",
                     setup->spacing, walls, ceil(s->params.h / setup->spacing),
                     SPH_MAX_BOUNDARY_PARTICLES);
            return -1;
        }
        if (sph_add_boundary_particles(s, setup->spacing) != 0) {
            snprintf(err, SPH_ERROR_SIZE,
                     "out of memory (or past 32-bit ids) adding the boundary particles");
            return -1;
        }
        sph_hydrostatic_density(s, column.top, (uint32_t)s->fluid_count);
    }
    return 0;
}

/* The given mass, or rho0 dx^2: each particle stands for its fill cell. */
static void wcsph_mass(sph_state *s, const sph_setup *setup, const sph_variant *variant,
                       void *workspace)
{
    (void)variant;
    (void)workspace;
    s->mass = (real)(setup->mass > 0 ? setup->mass
                                     : s->params.rho0 * setup->spacing * setup->spacing);
}

static const char *const no_knobs[] = {NULL};
static const char *const wcsph_knobs[] = {"c0", "alpha", "delta", "nu", "pb", NULL};

/* One row per scheme. The reference scheme keeps the seed's lattice (its
 * results stand); wcsph fills cells as the codes it is compared with do. */
static const sph_scheme_row schemes[SPH_SCHEME_COUNT] = {
    [SPH_SCHEME_REFERENCE] = {
        .name = "reference",
        .description = "Bindel's teaching code: summation density, p = k (rho - rho0)",
        .fill = SPH_FILL_LATTICE,
        .effects = SPH_REFERENCE_EFFECTS,
        .all = SPH_REFERENCE_EFFECTS,
        .terms = 0,
        .terms_mask = SPH_REFERENCE_TERMS,
        .sums_density = 1,
        .sound_speed_name = "sqrt(k)",
        .sound_speed = reference_sound_speed,
        .knobs = no_knobs,
        .pair_flops = {
            {"density", 1, SPH_FLOPS_REFERENCE_DENSITY, SPH_FLOPS_REFERENCE_DENSITY_ONCE, 0},
            {"accumulate", 0, SPH_FLOPS_REFERENCE_ACCUMULATE, SPH_FLOPS_REFERENCE_ACCUMULATE_ONCE, 0},
            {"common", 0, SPH_FLOPS_REFERENCE_COMMON, 0, SPH_PRESSURE | SPH_VISCOSITY,
             SPH_SQRTS_REFERENCE_COMMON, SPH_DIVIDES_REFERENCE_COMMON, 0},
            {"pressure", 0, SPH_FLOPS_REFERENCE_PRESSURE, 0, SPH_PRESSURE, 0,
             SPH_DIVIDES_REFERENCE_PRESSURE, 0},
            {"viscosity", 0, SPH_FLOPS_REFERENCE_VISCOSITY, 0, SPH_VISCOSITY},
        },
        .particle_flops = SPH_FLOPS_REFERENCE_PARTICLE,
        .set_mass = reference_mass,
    },
    [SPH_SCHEME_WCSPH] = {
        .name = "wcsph",
        .description = "weakly compressible SPH: continuity density, Tait pressure, "
                       "boundary particles",
        .fill = SPH_FILL_CELLS,
        .effects = SPH_WCSPH_EFFECTS,
        .all = SPH_WCSPH_ALL,
        .terms = SPH_TERMS_WCSPH,
        .terms_mask = SPH_WCSPH_TERMS,
        .tait = 1,
        .adaptive_dt = 1,
        .sound_speed_name = "c0",
        .sound_speed = wcsph_sound_speed,
        .knobs = wcsph_knobs,
        /* Its fill is finer (a support of 2.6 spacings, as PySPH's hdx = 1.3),
         * its step adaptive (the CFL's, a fixed one being a trap: at -s
         * 0.0042 the reference's dt blows up at step 14), and its run one
         * simulated second, not 40,000 steps. */
        .defaults = {{"--spacing-factor", "2.6", {NULL}},
                     {"--cfl", "0.2", {"--dt", NULL}},
                     {"--time", "1", {"--steps", "--warmup"}}},
        .pair_flops = {
            {"common", 0, SPH_FLOPS_WCSPH_COMMON, 0, 0, SPH_SQRTS_WCSPH_COMMON, 0, 0},
            {"force", 0, SPH_FLOPS_WCSPH_FORCE, 0, 0},
            {"accumulate", 0, SPH_FLOPS_WCSPH_ACCUMULATE, SPH_FLOPS_WCSPH_ACCUMULATE_ONCE, 0},
            {"denominator", 0, SPH_FLOPS_WCSPH_DENOMINATOR, 0,
             SPH_DENSITY_DIFFUSION | SPH_VISCOSITY | SPH_LAMINAR_VISCOSITY},
            {"density_diffusion", 0, SPH_FLOPS_WCSPH_DIFFUSION, SPH_FLOPS_WCSPH_DIFFUSION_ONCE,
             SPH_DENSITY_DIFFUSION, 0, SPH_DIVIDES_WCSPH_DIFFUSION, SPH_DIVIDES_WCSPH_DIFFUSION_ONCE},
            {"pressure", 0, SPH_FLOPS_WCSPH_PRESSURE, 0, SPH_PRESSURE},
            {"viscosity", 0, SPH_FLOPS_WCSPH_VISCOSITY, 0, SPH_VISCOSITY, 0,
             SPH_DIVIDES_WCSPH_VISCOSITY, 0},
            {"laminar_viscosity", 0, SPH_FLOPS_WCSPH_LAMINAR, 0, SPH_LAMINAR_VISCOSITY, 0,
             SPH_DIVIDES_WCSPH_LAMINAR, 0},
        },
        .particle_flops = SPH_FLOPS_WCSPH_PARTICLE,
        .boundary_particle_flops = SPH_FLOPS_WCSPH_BOUNDARY_PARTICLE,
        .particle_divides = SPH_DIVIDES_WCSPH_PARTICLE,
        .set_up = wcsph_set_up,
        .set_mass = wcsph_mass,
    },
};

const sph_scheme_row *sph_scheme_at(sph_scheme scheme)
{
    return (unsigned)scheme < SPH_SCHEME_COUNT ? &schemes[scheme] : &schemes[0];
}

const sph_scheme_row *sph_scheme_of_state(const sph_state *s)
{
    return sph_scheme_at(s->params.scheme);
}

const char *sph_scheme_name(sph_scheme scheme)
{
    return (unsigned)scheme < SPH_SCHEME_COUNT ? schemes[scheme].name : "unknown";
}

int sph_scheme_of(const char *name)
{
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme)
        if (strcmp(schemes[scheme].name, name) == 0)
            return scheme;
    return -1;
}

void sph_scheme_names(char *out, unsigned long size)
{
    size_t used = 0;
    out[0] = '\0';
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT && used < size; ++scheme)
        used += (size_t)snprintf(out + used, size - used, "%s%s", scheme ? ", " : "",
                                 schemes[scheme].name);
}

int sph_scheme_reads(const sph_scheme_row *row, const char *knob)
{
    for (const char *const *k = row->knobs; *k; ++k)
        if (strcmp(*k, knob) == 0)
            return 1;
    return 0;
}
