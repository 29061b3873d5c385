/* bin/sph: runs one variant on one initial state and prints one JSON line
 * (the figure of merit, ns per particle-step, and a self-check of
 * observables). main reads as the algorithm: parse (options.c, the one flag
 * table), set up (setup.c, the scheme's row), run (core/run.c, the timed
 * loop and its guards), record (record.c, the JSON line; the outputs).
 * Messages and progress go to stderr. */
#include <omp.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include "core/npy.h"
#include "core/run.h"
#include "core/variant.h"
#include "fail.h"
#include "listing.h"
#include "options.h"
#include "record.h"
#include "setup.h"

/* --help, --list-flags or --list-variants: printed instead of a run. */
static int print_information(const sph_options *o)
{
    if (o->help)
        sph_print_help(stdout);
    else if (o->list_flags)
        sph_print_flags_json(stdout);
    else
        sph_print_variants(stdout, o->json);
    return SPH_EXIT_OK;
}

/* The variant the options name, or the registry's recommended one. */
static const sph_variant *chosen_variant(const sph_options *o)
{
    const sph_variant *variant = o->variant ? sph_variant_find(o->variant)
                                            : sph_variant_recommended();
    if (!variant)
        sph_fail("unknown variant '%s' (see --list-variants)", o->variant);
    if (!variant->parallel && o->threads > 1)
        fprintf(stderr, "sph: note: %s is a serial variant: it runs on one thread whatever "
                        "--threads says\n",
                variant->name);
    return variant;
}

/* What the run does, from the options: nothing of the parser goes further. */
static sph_run_plan plan_of(const sph_options *o, sph_state *s, const sph_variant *variant,
                            void *workspace, sph_images *images, sph_walls *walls,
                            sph_transport_corrections *corrections, const sph_run_config *config)
{
    const sph_run_plan plan = {
        .s = s,
        .variant = variant,
        .config = config,
        .workspace = workspace,
        .images = images,
        .walls = walls,
        .transport_corrections = corrections,
        .parallel_integrator = sph_variant_integrates_in_parallel(variant, config),
        .init_only = o->init_only,
        .warmup = o->warmup,
        .steps = o->steps,
        .steps_per_frame = o->steps_per_frame,
        .end = o->time_end,
        .frames = o->frames,
        .max_steps = o->max_steps,
        .fixed_dt = o->params.dt,
        .energy_limit = o->energy_limit,
        .progress = isatty(STDERR_FILENO),
    };
    return plan;
}

/* The frames file, opened for the plan's frames; NULL without --frames. */
static sph_frames_writer *open_frames(const sph_options *o, const sph_run_plan *plan)
{
    char err[SPH_ERROR_SIZE];
    if (!o->frames_path)
        return NULL;
    sph_frames_writer *frames =
        sph_frames_open(o->frames_path, plan->s->fluid_count, sph_run_frame_count(plan), err);
    if (!frames)
        sph_fail("%s", err);
    return frames;
}

/* A finished run's outputs, the frames, the initial forces and the final
 * state: each written in full under a temporary name, then all renamed into
 * place together, so that a write error leaves none of them. */
static void write_outputs(const sph_options *o, sph_run_plan *plan)
{
    char err[SPH_ERROR_SIZE];
    sph_staged staged[3] = {{0}};
    int failed = plan->frames_out && sph_frames_stage(plan->frames_out, &staged[0], err) != 0;
    plan->frames_out = NULL;
    failed = failed || (o->forces_path && sph_snapshot_stage(o->forces_path, plan->snapshot,
                                                              plan->s, &staged[1], err) != 0);
    failed = failed || (o->out && sph_stage_particles(o->out, plan->s, &staged[2], err) != 0);
    if (failed) {
        sph_discard_staged(staged, 3);
        sph_fail("%s", err);
    }
    if (sph_commit_staged(staged, 3, err) != 0)
        sph_fail("%s", err);
}

/* The run's JSON line and outputs; the exit status. An unstable run writes
 * no output file. */
static int record(const sph_options *o, sph_run_plan *plan, const sph_run_config *config,
                  const sph_run_result *r)
{
    if (r->stability != SPH_STABLE) {
        sph_frames_abort(plan->frames_out);
        plan->frames_out = NULL;
        sph_print_unstable(stdout, plan->variant, config, plan->s, r);
        return SPH_EXIT_UNSTABLE;
    }
    write_outputs(o, plan);
    sph_print_record(stdout, plan->variant, config, plan->s, r);
    return SPH_EXIT_OK;
}

int main(int argc, char **argv)
{
    /* A file past the size limit (RLIMIT_FSIZE) is a write error like a full
     * disk (EFBIG: one line, exit 1, no output left), not a kill by SIGXFSZ
     * that would leave the temporaries behind. */
    signal(SIGXFSZ, SIG_IGN);
    sph_options o;
    char err[SPH_ERROR_SIZE];
    if (sph_parse_options(argc, argv, &o, err) != 0)
        sph_fail("%s", err);
    if (o.help || o.list_flags || o.list_variants) {
        const int status = print_information(&o);
        sph_options_free(&o);
        return status;
    }
    const sph_variant *variant = chosen_variant(&o);
    sph_check_outputs(&o);
    const sph_run_config config = {
        .threads = (int)o.threads, .sort_every = o.sort_every, .skin = o.skin};
    omp_set_num_threads(config.threads);

    void *workspace = NULL;
    sph_images *images = NULL;
    sph_walls *walls = NULL;
    sph_transport_corrections *corrections = NULL;
    sph_state *s = sph_set_up(&o, variant, &config, &workspace, &images, &walls, &corrections);
    sph_run_plan plan = plan_of(&o, s, variant, workspace, images, walls, corrections, &config);
    sph_force_snapshot snapshot = {0};
    plan.snapshot = o.forces_path ? &snapshot : NULL;
    plan.frames_out = open_frames(&o, &plan);

    sph_run_result result;
    if (sph_run(&plan, &result, err) != 0) {
        sph_frames_abort(plan.frames_out);
        sph_fail("%s", err);
    }
    const int status = record(&o, &plan, &config, &result);

    sph_snapshot_free(&snapshot);
    sph_variant_destroy(variant, plan.workspace);
    sph_images_free(images);
    sph_walls_free(walls);
    sph_transport_corrections_free(corrections);
    sph_state_free(s);
    sph_options_free(&o);
    return status;
}
