/* The reference scheme (Bindel's teaching code, docs/design.md section 2):
 * its row, its constants and its set-up. */
#include <math.h>

#include "../../core/effects.h"
#include "../../core/init.h"
#include "../../core/kernel.h"
#include "../../core/scheme.h"

void sph_reference_constants(const sph_state *s, sph_kernel_constants *c)
{
    const sph_params *p = &s->params;
    const double h2 = p->h * p->h;
    const double m = s->mass;
    c->density_self = (real)(4 * m / (M_PI * h2));
    c->density_scale = (real)(4 * m / (M_PI * h2 * h2 * h2 * h2));
    c->w0_scale = (real)(m / (M_PI * h2 * h2));
    c->pressure_scale = (real)(15 * p->k);
    c->viscosity_scale = (real)(-40 * p->mu);
    c->coincident_r2 = (real)(SPH_COINCIDENT_Q * SPH_COINCIDENT_Q * h2);
}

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

static const char *const no_knobs[] = {NULL};

/* It keeps the seed's lattice (its results stand). */
const sph_scheme_row sph_scheme_reference = {
    .name = "reference",
    .description = "Bindel's teaching code: summation density, p = k (rho - rho0)",
    .fill = SPH_FILL_LATTICE,
    SPH_SCHEME_ROW_FROM_FIELDS(REFERENCE),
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
};
