/* The driver's one JSON line: what ran, the figure of merit (ns per
 * particle-step), the phases, the self-check of observables and the pair
 * counts (docs/driver.md lists every key). */
#ifndef SPH_RECORD_H
#define SPH_RECORD_H

#include <stdio.h>

#include "core/observe.h"
#include "core/variant.h"

/* Seconds of the timed steps in each phase of a step. */
typedef struct sph_phase_seconds {
    double prepare;   /* binning and sorting (variant->prepare) */
    double density;   /* variant->density */
    double accel;     /* variant->accel */
    double integrate; /* leapfrog, walls and the stability check */
} sph_phase_seconds;

typedef struct sph_run_result {
    long long steps_done; /* timed steps done (after the warm-up) */
    long long warmup_done;
    double seconds;       /* sum of the phases */
    sph_phase_seconds phases;
    sph_pair_counts timed_pairs_start; /* s->pairs when the timed steps began */
    sph_stability stability;
    long long failed_step;
    uint32_t failed_particle;
    /* The dt each step chose (fixed, or the CFL's), warm-up included, before
     * any shortening to land on a frame time or --time; 0 when no step ran. */
    double dt_min, dt_median, dt_max;
    double fixed_dt; /* the --dt of the run (its steps may be shortened to land on --time) */
} sph_run_result;

void sph_print_record(FILE *out, const sph_variant *variant, const sph_run_config *config,
                      const sph_state *s, const sph_run_result *r);

#endif
