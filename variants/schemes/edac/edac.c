/* The EDAC scheme (Ramachandran & Puri 2019, with the transport velocity of
 * Adami, Hu & Adams 2013; docs/physics.md): its row, its constants and its
 * set-up. */
#include <math.h>
#include <stdio.h>

#include "../../core/effects.h"
#include "../../core/kernel.h"
#include "../../core/scheme.h"
#include "../../core/wcsph.h"

void sph_edac_constants(const sph_state *s, sph_kernel_constants *c)
{
    const sph_params *p = &s->params;
    const double m = s->mass;
    const double l = p->h / 2;
    const double wendland_norm = 7 / (4 * M_PI * l * l);
    c->edac_density_scale = (real)(m * wendland_norm);
    c->edac_gradient_scale = (real)(-5 * wendland_norm / (l * l));
    c->edac_eta2 = (real)(SPH_EDAC_ETA2_OVER_L2 * l * l);
    c->edac_sound_mass = (real)(p->c0 * p->c0 * m);
    c->edac_viscous_scale = (real)(2 * p->nu * m);
    c->edac_damping_scale = (real)(2 * (SPH_EDAC_ALPHA * l * p->c0 / 8) * m);
    c->edac_background_scale = (real)(p->pb * m);
}

double sph_edac_fluid_pressure(const sph_params *params, const sph_particle *f)
{
    (void)params;
    return f->pressure;
}

void sph_edac_wall_pressure(const sph_params *params, sph_particle *wall, double pressure)
{
    (void)params;
    wall->pressure = wall->pressure_half = (real)fmax(pressure, 0);
}

/* What its files hold in their rho: its pressure as a density by the linear
 * equation of state, rho0 + p/c0^2, which edac_set_up reads back. */
static double edac_file_density(const sph_params *params, const sph_particle *p)
{
    return params->rho0 + p->pressure / (params->c0 * params->c0);
}

/* The artificial compressibility's speed of sound is c0. */
static double edac_sound_speed(const sph_params *p)
{
    return p->c0;
}

/* The speed of sound (10 sqrt(g H) unless given) and the starting pressure:
 * a fill's the hydrostatic rho0 g (H - y) on its uncompressed lattice (the
 * summation density is rho0 there, the pressure no function of it); a
 * file's rho0 c0^2 (rho/rho0 - 1), the linear equation of state read
 * backwards, so that a state written at rest density starts at p = 0. */
static int edac_set_up(sph_state *s, const sph_setup *setup, char err[SPH_ERROR_SIZE])
{
    const sph_fluid_column column = sph_fluid_column_of(s, setup->spacing);
    if (s->params.c0 == 0) {
        s->params.c0 = sph_default_sound_speed(s, setup->spacing);
        if (!(s->params.c0 > 0) && setup->steps && sph_needs_pairs(s)) {
            snprintf(err, SPH_ERROR_SIZE, "the edac scheme needs --c0 here: its default "
                                          "10 sqrt(g H) is 0 without gravity");
            return -1;
        }
    }
    if ((s->effects & SPH_TRANSPORT_VELOCITY) && !(s->params.pb > 0)) {
        snprintf(err, SPH_ERROR_SIZE, "the edac transport_velocity needs a background pressure "
                                      "--pb > 0 (PySPH's taylor_green.py takes rho0 c0^2)");
        return -1;
    }
    const double rho0 = s->params.rho0, c0 = s->params.c0;
    const double g = (s->effects & SPH_GRAVITY) ? s->params.g : 0;
    for (size_t i = 0; i < s->n; ++i) {
        sph_particle *p = &s->particles[i];
        double pressure;
        if (setup->source) {
            if (!(p->rho > 0)) {
                snprintf(err, SPH_ERROR_SIZE,
                         "%s: particle %u has rho %g; the edac scheme reads its starting "
                         "pressure from the file's densities, which must be positive",
                         setup->source, p->id, (double)p->rho);
                return -1;
            }
            pressure = c0 * c0 * (p->rho - rho0);
        } else {
            pressure = rho0 * g * fmax(column.top - p->y, 0);
            p->rho = (real)rho0;
        }
        p->pressure = p->pressure_half = (real)pressure;
    }
    if (s->effects & SPH_BOUNDARY_PARTICLES) {
        const size_t fluid = s->n;
        if (sph_set_up_boundary_particles(s, setup->spacing, err) != 0)
            return -1;
        /* The walls start at rest density with the column's pressure
         * continued through them (the generalized walls then extrapolate it
         * from the fluid; dynamic ones integrate it as the fluid's). */
        for (size_t i = fluid; i < s->n; ++i) {
            sph_particle *p = &s->particles[i];
            p->rho = (real)rho0;
            p->pressure = p->pressure_half = (real)(rho0 * g * fmax(column.top - p->y, 0));
        }
    }
    return 0;
}

/* The given mass, or rho0 dx^2: each particle stands for its fill cell. */
static void edac_mass(sph_state *s, const sph_setup *setup, const sph_variant *variant,
                      void *workspace)
{
    (void)variant;
    (void)workspace;
    s->mass = (real)(setup->mass > 0 ? setup->mass
                                     : s->params.rho0 * setup->spacing * setup->spacing);
}

static const char *const edac_knobs[] = {"c0", "nu", "pb", NULL};

/* It fills cells as PySPH does, with a support of 4 spacings (PySPH's
 * taylor_green.py reaches 3.9: its quintic spline's 3h at hdx 1.3; the
 * transport velocity keeps no vortex at wcsph's 2.6) and wcsph's adaptive
 * step. */
const sph_scheme_row sph_scheme_edac = {
    .name = "edac",
    .description = "entropically damped artificial compressibility: summation density, "
                   "integrated pressure, transport velocity",
    .fill = SPH_FILL_CELLS,
    SPH_SCHEME_ROW_FROM_FIELDS(EDAC),
    .adaptive_dt = 1,
    .pressure_from_density = 1,
    .file_density = edac_file_density,
    .sound_speed_name = "c0",
    .sound_speed = edac_sound_speed,
    .knobs = edac_knobs,
    .defaults = {{"--spacing-factor", "4", {NULL}},
                 {"--cfl", "0.2", {"--dt", NULL}},
                 {"--time", "1", {"--steps", "--warmup"}}},
    .pair_flops = {
        {"density", 1, SPH_FLOPS_EDAC_DENSITY, SPH_FLOPS_EDAC_DENSITY_ONCE, 0, SPH_SQRTS_EDAC_COMMON, 0,
         0},
        {"common", 0, SPH_FLOPS_EDAC_COMMON, 0, 0, SPH_SQRTS_EDAC_COMMON,
         SPH_DIVIDES_EDAC_COMMON, 0},
        {"accumulate", 0, SPH_FLOPS_EDAC_ACCUMULATE, SPH_FLOPS_EDAC_ACCUMULATE_ONCE, 0},
        {"viscous", 0, SPH_FLOPS_EDAC_VISCOUS, 0, SPH_LAMINAR_VISCOSITY | SPH_PRESSURE_DAMPING,
         0, SPH_DIVIDES_EDAC_VISCOUS, 0},
        {"pressure", 0, SPH_FLOPS_EDAC_PRESSURE, 0, SPH_PRESSURE, 0, SPH_DIVIDES_EDAC_PRESSURE,
         0},
        {"laminar_viscosity", 0, SPH_FLOPS_EDAC_LAMINAR, 0, SPH_LAMINAR_VISCOSITY},
        {"transport_velocity", 0, SPH_FLOPS_EDAC_TRANSPORT, SPH_FLOPS_EDAC_TRANSPORT_ONCE,
         SPH_TRANSPORT_VELOCITY},
        {"pressure_evolution", 0, SPH_FLOPS_EDAC_EVOLUTION, SPH_FLOPS_EDAC_EVOLUTION_ONCE,
         SPH_PRESSURE_EVOLUTION},
        {"pressure_damping", 0, SPH_FLOPS_EDAC_DAMPING, SPH_FLOPS_EDAC_DAMPING_ONCE,
         SPH_PRESSURE_DAMPING},
    },
    .particle_flops = SPH_FLOPS_EDAC_PARTICLE,
    .boundary_particle_flops = SPH_FLOPS_EDAC_BOUNDARY_PARTICLE,
    .particle_divides = SPH_DIVIDES_EDAC_PARTICLE,
    .set_up = edac_set_up,
    .set_mass = edac_mass,
};
