/* The WCSPH scheme (docs/design.md section 2b): its row, its constants and
 * its set-up. */
#include <math.h>
#include <stdio.h>

#include "../../core/effects.h"
#include "../../core/kernel.h"
#include "../../core/scheme.h"
#include "../../core/wcsph.h"

void sph_wcsph_constants(const sph_state *s, sph_kernel_constants *c)
{
    const sph_params *p = &s->params;
    const double m = s->mass;
    const double l = p->h / 2;
    const double wendland_norm = 7 / (4 * M_PI * l * l);
    c->gradient_scale = (real)(-5 * wendland_norm / (l * l));
    c->eta2 = (real)(SPH_ETA2_OVER_L2 * l * l);
    c->smoothing_length = (real)l;
    c->viscosity_wcsph = (real)(p->alpha * p->c0);
    c->diffusion_scale = (real)(2 * p->delta * l * p->c0);
    c->laminar_scale = (real)(4 * p->nu * m);
    c->tait_b = (real)(p->c0 * p->c0 * p->rho0 / SPH_TAIT_GAMMA);
    c->tait_offset = (real)(p->c0 * p->c0 * p->rho0 / SPH_TAIT_GAMMA - p->pb);
    c->inv_rho0 = (real)(1 / p->rho0);
}

double sph_wcsph_fluid_pressure(const sph_params *params, const sph_particle *f)
{
    const double tait_b = params->c0 * params->c0 * params->rho0 / SPH_TAIT_GAMMA;
    const double ratio = f->rho / params->rho0;
    const double ratio2 = ratio * ratio;
    return tait_b * (ratio2 * ratio2 * ratio2 * ratio - 1) + params->pb;
}

void sph_wcsph_wall_pressure(const sph_params *params, sph_particle *wall, double pressure)
{
    const double tait_b = params->c0 * params->c0 * params->rho0 / SPH_TAIT_GAMMA;
    const double gauge = fmax(pressure - params->pb, 0);
    wall->rho = (real)(params->rho0 * pow(gauge / tait_b + 1, 1.0 / SPH_TAIT_GAMMA));
}

/* Tait's p = B ((rho/rho0)^7 - 1), B = c0^2 rho0 / 7: c = c0 at rho0. */
static double wcsph_sound_speed(const sph_params *p)
{
    return p->c0;
}

/* The speed of sound (10 sqrt(g H) unless given), for a fill its rows at
 * the exact hydrostatic column's heights with its densities (a file's own
 * heights and densities otherwise), and the boundary particles with
 * hydrostatic densities of their own. */
static int wcsph_set_up(sph_state *s, const sph_setup *setup, char err[SPH_ERROR_SIZE])
{
    const sph_fluid_column column = sph_fluid_column_of(s, setup->spacing);
    /* A file's state keeps its heights: the hydrostatic column's surface is
     * then the fill's measure of it. */
    double surface = column.top;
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
        surface = sph_hydrostatic_heights(s, column);
        sph_hydrostatic_density(s, surface, 0);
    }
    if (s->effects & SPH_BOUNDARY_PARTICLES) {
        if (sph_set_up_boundary_particles(s, setup->spacing, err) != 0)
            return -1;
        sph_hydrostatic_density(s, surface, (uint32_t)s->fluid_count);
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

static const char *const wcsph_knobs[] = {"c0", "alpha", "delta", "nu", "pb", NULL};

/* It fills cells as the codes it is compared with do. */
const sph_scheme_row sph_scheme_wcsph = {
    .name = "wcsph",
    .description = "weakly compressible SPH: continuity density, Tait pressure, "
                   "boundary particles",
    .fill = SPH_FILL_CELLS,
    SPH_SCHEME_ROW_FROM_FIELDS(WCSPH),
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
};
