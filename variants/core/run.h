/* The run: the timed step loop with its clock (a number of steps, or a
 * simulated time landed on exactly), the dt choice, the guards (stability,
 * energy, the adaptive dt's collapse), the dt statistics and the frames.
 * Whoever drives it (bin/sph, a benchmark) fills a plan; nothing of a
 * command line reaches the loop. */
#ifndef SPH_RUN_H
#define SPH_RUN_H

#include "transport_corrections.h"
#include "npy.h"
#include "generalized_walls.h"
#include "observe.h"
#include "periodic.h"
#include "snapshot.h"
#include "variant.h"

/* Seconds of the timed steps in each phase of a step. */
typedef struct sph_phase_seconds {
    /* binning and sorting (variant->prepare); a periodic box's images; the
     * generalized walls' extrapolation */
    double prepare;
    double density;   /* variant->density */
    double accel;     /* variant->accel; the transport corrections */
    double integrate; /* the dt, leapfrog, walls and the stability check */
} sph_phase_seconds;

typedef struct sph_run_plan {
    sph_state *s;
    const sph_variant *variant;
    const sph_run_config *config;
    /* The variant's workspace; a periodic run makes it anew at each build of
     * its images (the caller destroys the last one). */
    void *workspace;
    sph_images *images; /* a periodic box's images (core/periodic.h), or NULL */
    sph_walls *walls;   /* the generalized walls' workspace (core/generalized_walls.h), or NULL */
    /* the transport velocity's corrections' workspace (core/transport_corrections.h), or NULL */
    sph_transport_corrections *transport_corrections;
    int parallel_integrator; /* sph_variant_integrates_in_parallel */
    /* No steps: the initial state's densities (a scheme that sums them),
     * checked. */
    int init_only;
    long long warmup, steps;  /* steps mode: untimed, then timed steps */
    long long steps_per_frame; /* steps mode: a frame every this many steps */
    double end;               /* time mode: run to simulated time T; 0 in steps mode */
    long long frames;         /* time mode: frames every T/frames */
    /* Time mode under a CFL dt: refuse a run whose dt floor
     * (SPH_DT_COLLAPSE_RATIO of the first step's) could take more steps to
     * reach T (0: no limit). */
    long long max_steps;
    double fixed_dt;          /* the dt without an adaptive one */
    /* Stop when the total energy passes this times its start plus the
     * fluid's kinetic energy at Mach 0.1 (0: off; see run.c). */
    double energy_limit;
    sph_frames_writer *frames_out;  /* opened for sph_run_frame_count frames, or NULL */
    sph_force_snapshot *snapshot;   /* the first force evaluation kept here, or NULL */
    int progress;                   /* a progress line on stderr, once a second */
} sph_run_plan;

typedef struct sph_run_result {
    long long steps_done; /* timed steps done (after the warm-up) */
    long long warmup_done;
    double seconds;       /* sum of the phases */
    sph_phase_seconds phases;
    sph_pair_counts timed_pairs_start; /* s->pairs when the timed steps began */
    sph_stability stability;
    long long failed_step;
    uint32_t failed_particle;
    char detail[192]; /* why, beyond the stability's name ("" or " (...)") */
    /* The dt each step chose (fixed, or the CFL's), warm-up included, before
     * any shortening to land on a frame time or T; 0 when no step ran. */
    double dt_min, dt_median, dt_max;
    double fixed_dt;  /* the plan's */
    double first_cfl_dt; /* the first step's adaptive dt (0: fixed) */
} sph_run_result;

/* The frames a run of this plan writes: the initial state and one per frame
 * time, or per steps_per_frame steps, warm-up included. */
size_t sph_run_frame_count(const sph_run_plan *plan);

/* Runs the plan: the initial frame, the steps (or, init_only, none) and the
 * final state's check. Returns 0 with *r, stable or not; -1 with one line in
 * err when the run could not go on (out of memory, a frame not written, a
 * dt floor past max_steps). */
int sph_run(sph_run_plan *plan, sph_run_result *r, char err[SPH_ERROR_SIZE]);

/* The name of a stability verdict in words ("non-finite value", ...). */
const char *sph_stability_reason(sph_stability stability);

#endif
