/* bin/sph: runs one variant on one initial state and prints one JSON line
 * (the figure of merit, ns per particle-step, and a self-check of
 * observables). This file holds the set-up, the timed step loop and the exit
 * codes; the flags are one table in options.c, the JSON line is record.c.
 * Messages and progress go to stderr. */
#include <omp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "core/init.h"
#include "core/integrate.h"
#include "core/npy.h"
#include "core/observe.h"
#include "core/timer.h"
#include "core/variant.h"
#include "listing.h"
#include "options.h"
#include "record.h"
#include "snapshot.h"

enum { EXIT_OK = 0, EXIT_BAD_INPUT = 1, EXIT_UNSTABLE = 3 };

__attribute__((format(printf, 1, 2), noreturn)) static void fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    fputs("sph: error: ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    exit(EXIT_BAD_INPUT);
}

/* ---- set-up ---- */

static sph_state *initial_state(const sph_options *o)
{
    char err[SPH_ERROR_SIZE];
    if (o->in) {
        sph_state *s = sph_read_particles(o->in, o->params, o->effects, err);
        if (!s)
            fail("%s", err);
        return s;
    }
    const sph_region dam_break = sph_reference_dam_break();
    const sph_region *regions = o->region_count ? o->regions : &dam_break;
    const size_t count = o->region_count ? o->region_count : 1;
    size_t n = 0;
    sph_state *s = sph_fill_regions(regions, count, o->spacing_factor, o->params, o->effects, &n);
    const double spacing = o->params.h / o->spacing_factor;
    if (!s && n == 0)
        fail("the fluid regions hold no grid point at spacing h/%g = %g", o->spacing_factor,
             spacing);
    if (!s && n == SIZE_MAX)
        fail("the fluid regions span more grid points at spacing h/%g = %g than 32-bit ids "
             "can number",
             o->spacing_factor, spacing);
    if (!s)
        fail("out of memory filling the fluid regions");
    return s;
}

static void check_outputs(const sph_options *o)
{
    const char *paths[] = {o->out, o->frames_path, o->forces_path};
    char err[SPH_ERROR_SIZE];
    for (size_t i = 0; i < sizeof paths / sizeof paths[0]; ++i)
        if (paths[i] && sph_check_writable(paths[i], err) != 0)
            fail("%s", err);
}

static void check_initial_state(const sph_state *s)
{
    uint32_t id = 0;
    if (sph_check_stability(s, &id) != SPH_ESCAPED)
        return;
    for (size_t i = 0; i < s->n; ++i)
        if (s->particles[i].id == id)
            fail("particle %u at (%g, %g) starts outside the box [%g, %g]^2 with walls on", id,
                 (double)s->particles[i].x, (double)s->particles[i].y, SPH_BOX_MIN, SPH_BOX_MAX);
}

/* ---- the step loop ---- */

/* What every step works on. */
typedef struct simulation {
    sph_state *s;
    const sph_variant *variant;
    void *workspace;
    int parallel_integrator;
} simulation;

static void report_progress(long long step, long long steps, double *last_report)
{
    const double now = sph_seconds_now();
    if (now - *last_report < 1.0)
        return;
    *last_report = now;
    fprintf(stderr, "\rsph: step %lld/%lld (%.0f%%)", step, steps, 100.0 * step / steps);
    fflush(stderr);
}

/* One step: forces, leapfrog (the start variant on step 1), walls and the
 * stability check, each phase timed into *phases. The force snapshot is
 * taken outside the timers. */
static sph_stability one_step(const simulation *sim, long long step, sph_force_snapshot *snapshot,
                              sph_phase_seconds *phases, uint32_t *failed_particle)
{
    sph_state *s = sim->s;
    double t0 = sph_seconds_now();
    sph_variant_prepare(sim->variant, s, sim->workspace);
    const double t1 = sph_seconds_now();
    sim->variant->density(s, sim->workspace);
    const double t2 = sph_seconds_now();
    sim->variant->accel(s, sim->workspace);
    const double t3 = sph_seconds_now();
    phases->prepare += t1 - t0;
    phases->density += t2 - t1;
    phases->accel += t3 - t2;
    if (step == 1 && snapshot && sph_snapshot_take(snapshot, s) != 0)
        fail("out of memory keeping the initial forces");
    t0 = sph_seconds_now();
    if (step == 1)
        sph_leapfrog_start(s, sim->parallel_integrator);
    else
        sph_leapfrog_step(s, sim->parallel_integrator);
    const sph_stability stability = sph_check_stability(s, failed_particle);
    phases->integrate += sph_seconds_now() - t0;
    return stability;
}

/* o->warmup untimed steps, then o->steps timed ones; frames are written
 * outside the timers. */
static sph_run_result run_steps(const simulation *sim, const sph_options *o,
                                sph_frames_writer *frames, sph_force_snapshot *snapshot)
{
    sph_run_result r = {0};
    const int progress = isatty(STDERR_FILENO);
    double last_report = sph_seconds_now();
    char err[SPH_ERROR_SIZE];
    const long long total = o->warmup + o->steps;
    sph_phase_seconds warmup = {0};
    r.timed_pairs_start = sim->s->pairs;
    for (long long step = 1; step <= total; ++step) {
        const int timed = step > o->warmup;
        if (step == o->warmup + 1)
            r.timed_pairs_start = sim->s->pairs;
        r.stability = one_step(sim, step, snapshot, timed ? &r.phases : &warmup,
                               &r.failed_particle);
        ++*(timed ? &r.steps_done : &r.warmup_done);
        if (r.stability != SPH_STABLE) {
            r.failed_step = step;
            break;
        }
        if (frames && step % o->steps_per_frame == 0 &&
            sph_frames_append(frames, sim->s, err) != 0) {
            sph_frames_abort(frames);
            fail("%s", err);
        }
        if (progress)
            report_progress(step, total, &last_report);
    }
    r.seconds = r.phases.prepare + r.phases.density + r.phases.accel + r.phases.integrate;
    if (progress)
        fputs("\r\033[K", stderr);
    return r;
}

/* --init-only: the densities of the initial state, written; no steps. */
static int run_init_only(const simulation *sim, const sph_options *o,
                         const sph_run_config *config)
{
    char err[SPH_ERROR_SIZE];
    sph_compute_density(sim->variant, sim->s, sim->workspace);
    sph_run_result r = {0};
    r.timed_pairs_start = sim->s->pairs;
    if (o->out && sph_write_particles(o->out, sim->s, err) != 0)
        fail("%s", err);
    sph_print_record(stdout, sim->variant, config, sim->s, &r);
    return EXIT_OK;
}

static int run_simulation(const simulation *sim, const sph_options *o,
                          const sph_run_config *config)
{
    char err[SPH_ERROR_SIZE];
    sph_frames_writer *frames = NULL;
    if (o->frames_path) {
        const size_t count = 1 + (size_t)((o->warmup + o->steps) / o->steps_per_frame);
        frames = sph_frames_open(o->frames_path, sim->s->n, count, err);
        if (!frames || sph_frames_append(frames, sim->s, err) != 0) {
            sph_frames_abort(frames);
            fail("%s", err);
        }
    }
    sph_force_snapshot snapshot = {0};
    const sph_run_result r = run_steps(sim, o, frames, o->forces_path ? &snapshot : NULL);
    if (r.stability != SPH_STABLE) {
        sph_frames_abort(frames);
        sph_snapshot_free(&snapshot);
        sph_print_record(stdout, sim->variant, config, sim->s, &r);
        fprintf(stderr, "sph: unstable: %s at step %lld, particle %u\n",
                r.stability == SPH_NON_FINITE ? "non-finite value" : "particle outside the box",
                r.failed_step, r.failed_particle);
        return EXIT_UNSTABLE;
    }
    if (frames && sph_frames_commit(frames, err) != 0)
        fail("%s", err);
    if (o->forces_path && sph_snapshot_write(o->forces_path, &snapshot, sim->s, err) != 0)
        fail("%s", err);
    sph_snapshot_free(&snapshot);
    if (o->out && sph_write_particles(o->out, sim->s, err) != 0)
        fail("%s", err);
    sph_print_record(stdout, sim->variant, config, sim->s, &r);
    return EXIT_OK;
}

int main(int argc, char **argv)
{
    sph_options o;
    char err[SPH_ERROR_SIZE];
    if (sph_parse_options(argc, argv, &o, err) != 0)
        fail("%s", err);
    if (o.help || o.list_flags || o.list_variants) {
        if (o.help)
            sph_print_help(stdout);
        else if (o.list_flags)
            sph_print_flags_json(stdout);
        else
            sph_print_variants(stdout, o.json);
        sph_options_free(&o);
        return EXIT_OK;
    }
    const sph_variant *variant = sph_variant_find(o.variant);
    if (!variant)
        fail("unknown variant '%s' (see --list-variants)", o.variant);
    check_outputs(&o);
    const sph_run_config config = {.threads = (int)o.threads, .sort_every = o.sort_every};
    omp_set_num_threads(config.threads);

    simulation sim = {.s = initial_state(&o), .variant = variant,
                      .parallel_integrator = sph_variant_integrates_in_parallel(variant, &config)};
    check_initial_state(sim.s);
    int ok = 1;
    sim.workspace = sph_variant_create(variant, sim.s, &config, &ok);
    if (!ok)
        fail("out of memory creating the %s workspace for %zu particles", variant->name, sim.s->n);
    if (o.mass > 0)
        sim.s->mass = (real)o.mass;
    else
        sph_normalize_mass(sim.s, variant, sim.workspace);

    const int status = o.init_only ? run_init_only(&sim, &o, &config)
                                   : run_simulation(&sim, &o, &config);
    sph_variant_destroy(variant, sim.workspace);
    sph_state_free(sim.s);
    sph_options_free(&o);
    return status;
}
