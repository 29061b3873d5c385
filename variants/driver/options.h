/* The driver's options and its ONE table of flags (options.c): the parser,
 * --help and the machine-readable --list-flags are all made from it, and the
 * harness builds its command lines from --list-flags, so a flag is named
 * once. */
#ifndef SPH_OPTIONS_H
#define SPH_OPTIONS_H

#include <stddef.h>
#include <stdio.h>

#include "core/init.h"
#include "core/npy.h"
#include "core/params.h"

/* The most OpenMP threads a run may ask for: libgomp overflows its stack or
 * runs out of memory long before INT_MAX (measured: 100000 segfaults). */
#define SPH_MAX_THREADS 1024

typedef struct sph_options {
    sph_params params;
    long long frames, steps_per_frame, steps, warmup;
    long long max_steps; /* the most steps a run may take (warm-up included) */
    const char *variant, *in, *out, *frames_path, *forces_path;
    sph_region *regions; /* --box and --circle, in the order given */
    size_t region_count;
    double spacing_factor, mass; /* mass 0: normalise (reference) or rho0 dx^2 (wcsph) */
    double time_end;             /* --time: simulated time to run to; 0: run --steps */
    double energy_limit;         /* stop when the total energy passes this times its start; 0: off */
    unsigned effects;
    long long threads, sort_every;
    double skin; /* Verlet lists' skin, a fraction of h (core/variant.h) */
    int init_only;
    int help, list_variants, list_flags, json; /* information wanted instead of a run */
} sph_options;

/* Parses argv into *o (defaults first, then each flag in order) and checks
 * how the flags combine. Returns 0, or -1 with one line in err. */
int sph_parse_options(int argc, char **argv, sph_options *o, char err[SPH_ERROR_SIZE]);
void sph_options_free(sph_options *o);

/* --help: usage, every flag with its default, exit status. */
void sph_print_help(FILE *out);
/* --list-flags: the table as JSON, {"flags": [...], "effects": [...]}; each
 * flag with its name, short form, value kind, metavar, default, help and the
 * scene key the harness fills it from (docs/driver.md). */
void sph_print_flags_json(FILE *out);

#endif
