#include "record.h"

#include "core/effects.h"
#include "core/scheme.h"
#include "json.h"

#ifndef SPH_COMPILER
#define SPH_COMPILER "unknown"
#endif
#ifndef SPH_CFLAGS
#define SPH_CFLAGS "unknown"
#endif

static void pair_field(FILE *out, const char *key, const double value[2])
{
    fprintf(out, "\"%s\": [", key);
    sph_json_number(out, value[0]);
    fputs(", ", out);
    sph_json_number(out, value[1]);
    fputs("], ", out);
}

static void effects_field(FILE *out, unsigned effects)
{
    fputs("\"effects\": ", out);
    sph_json_effects(out, effects);
    fputs(", ", out);
}

/* The dt of the steps; "dt" is the fixed step or, with --cfl, the median. */
static void time_step_fields(FILE *out, const sph_state *s, const sph_run_result *r)
{
    const int adaptive = s->params.cfl > 0;
    sph_json_number_field(out, "dt", adaptive ? r->dt_median : r->fixed_dt, 0);
    sph_json_number_field(out, "dt_min", r->dt_min, 0);
    sph_json_number_field(out, "dt_median", r->dt_median, 0);
    sph_json_number_field(out, "dt_max", r->dt_max, 0);
    fputs("\"cfl\": ", out);
    if (adaptive)
        sph_json_number(out, s->params.cfl);
    else
        fputs("null", out);
    fputs(", ", out);
}

/* The box's periodic axes as a JSON list: [], ["x"], ["y"] or ["x", "y"]. */
static void periodic_field(FILE *out, unsigned periodic)
{
    fprintf(out, "\"periodic\": [%s%s%s], ", (periodic & SPH_PERIODIC_X) ? "\"x\"" : "",
            periodic == SPH_PERIODIC_AXES ? ", " : "", (periodic & SPH_PERIODIC_Y) ? "\"y\"" : "");
}

/* The knobs of one scheme (its row's), null under a scheme that reads none of them. */
static void knob_fields(FILE *out, const sph_state *s)
{
    const sph_scheme_row *scheme = sph_scheme_of_state(s);
    const char *keys[] = {"c0", "alpha", "delta", "nu", "pb"};
    const double values[] = {s->params.c0, s->params.alpha, s->params.delta, s->params.nu,
                             s->params.pb};
    for (int i = 0; i < 5; ++i) {
        fprintf(out, "\"%s\": ", keys[i]);
        if (sph_scheme_reads(scheme, keys[i]))
            sph_json_number(out, values[i]);
        else
            fputs("null", out);
        fputs(", ", out);
    }
}

static void phases_field(FILE *out, const sph_phase_seconds *phases)
{
    fputs("\"phases\": {", out);
    sph_json_number_field(out, "prepare", phases->prepare, 0);
    sph_json_number_field(out, "density", phases->density, 0);
    sph_json_number_field(out, "accel", phases->accel, 0);
    sph_json_number_field(out, "integrate", phases->integrate, 1);
    fputs("}, ", out);
}

/* Pair counts of the timed steps (candidates: the checked pairs,
 * interactions: the real ones, within h; list_candidates: the candidates
 * a list build checked, no pair term evaluated); the coincident ones over
 * the whole run, in pairs (a gather meets each pair pair_visits times).
 * The skin of a variant with lists or of a periodic box's images (their
 * band and rebuilds), else null. */
static void pairs_fields(FILE *out, const sph_variant *variant, const sph_run_config *config,
                         const sph_state *s, const sph_run_result *r)
{
    fprintf(out, "\"coincident_pairs\": %lld, \"pair_candidates\": %lld, "
                 "\"pair_interactions\": %lld, \"list_builds\": %lld, \"list_candidates\": %lld, "
                 "\"skin\": ",
            s->pairs.coincident / variant->pair_visits,
            s->pairs.candidates - r->timed_pairs_start.candidates,
            s->pairs.interactions - r->timed_pairs_start.interactions,
            s->pairs.list_builds - r->timed_pairs_start.list_builds,
            s->pairs.list_candidates - r->timed_pairs_start.list_candidates);
    if (variant->skin_lists || s->params.periodic)
        sph_json_number(out, config->skin);
    else
        fputs("null", out);
    fputs(", ", out);
}

static void status_fields(FILE *out, const sph_run_result *r)
{
    sph_json_string_field(out, "status", sph_stability_name(r->stability), 0);
    if (r->stability == SPH_STABLE)
        fputs("\"failed_step\": null, \"failed_particle\": null, ", out);
    else
        fprintf(out, "\"failed_step\": %lld, \"failed_particle\": %u, ", r->failed_step,
                r->failed_particle);
}

void sph_print_record(FILE *out, const sph_variant *variant, const sph_run_config *config,
                      const sph_state *s, const sph_run_result *r)
{
    const sph_observables obs = sph_observe(s);
    /* Per fluid particle: boundary particles are walls, not the flow. */
    const double particle_steps = (double)s->fluid_count * (double)r->steps_done;
    fputs("{", out);
    sph_json_string_field(out, "variant", variant->name, 0);
    sph_json_bool_field(out, "parallel", variant->parallel, 0);
    sph_json_string_field(out, "precision", SPH_PRECISION, 0);
    sph_json_string_field(out, "scheme", sph_scheme_name(s->params.scheme), 0);
    fprintf(out, "\"n\": %zu, \"boundary_particles\": %zu, \"steps\": %lld, \"threads\": %d, ",
            s->fluid_count, s->n - s->fluid_count, r->steps_done, config->threads);
    time_step_fields(out, s, r);
    sph_json_number_field(out, "h", s->params.h, 0);
    sph_json_number_field(out, "rho0", s->params.rho0, 0);
    sph_json_number_field(out, "k", s->params.k, 0);
    sph_json_number_field(out, "mu", s->params.mu, 0);
    sph_json_number_field(out, "g", s->params.g, 0);
    knob_fields(out, s);
    sph_json_number_field(out, "mass", s->mass, 0);
    effects_field(out, s->effects);
    periodic_field(out, s->params.periodic);
    fprintf(out, "\"warmup_steps\": %lld, ", r->warmup_done);
    sph_json_number_field(out, "seconds", r->seconds, 0);
    phases_field(out, &r->phases);
    sph_json_number_field(out, "ns_per_particle_step",
                          particle_steps > 0 ? 1e9 * r->seconds / particle_steps : 0, 0);
    sph_json_number_field(out, "kinetic_energy", obs.kinetic_energy, 0);
    sph_json_number_field(out, "potential_energy", obs.potential_energy, 0);
    pair_field(out, "momentum", obs.momentum);
    pair_field(out, "centre_of_mass", obs.centre_of_mass);
    sph_json_number_field(out, "max_abs_density_deviation", obs.max_abs_density_deviation, 0);
    pairs_fields(out, variant, config, s, r);
    status_fields(out, r);
    sph_json_number_field(out, "time", s->time, 0);
    fputs("\"build\": {", out);
    sph_json_string_field(out, "compiler", SPH_COMPILER, 0);
    sph_json_string_field(out, "flags", SPH_CFLAGS, 1);
    fputs("}}\n", out);
    fflush(out);
}

void sph_print_unstable(FILE *out, const sph_variant *variant, const sph_run_config *config,
                        const sph_state *s, const sph_run_result *r)
{
    sph_print_record(out, variant, config, s, r);
    fprintf(stderr, "sph: unstable: %s at step %lld, particle %u%s\n",
            sph_stability_reason(r->stability), r->failed_step, r->failed_particle, r->detail);
}
