/* One interface, many variants: a variant is a row of the registry, and the
 * driver, the tests and the benchmarks all read the same table. What a
 * variant is (its properties) is read from its row, never from its name. */
#ifndef SPH_VARIANT_H
#define SPH_VARIANT_H

#include "state.h"

/* How a run is executed, as opposed to what it simulates (sph_state). */
typedef struct sph_run_config {
    int threads;          /* OpenMP threads (the driver's --threads) */
    long long sort_every; /* steps between re-sorts by bin, for variants that sort */
    /* The variants with skin_lists: their lists reach h (1 + skin) and are
     * rebuilt once a particle has moved skin h / 2 (the driver's --skin). */
    double skin;
} sph_run_config;

/* --skin's default, as a fraction of h: the skin study's choice, the
 * fastest skin of both dam breaks at n = 38809 (sphbench sweep-skin;
 * the report's "Verlet skin", docs/variants.md). */
#define SPH_DEFAULT_SKIN 0.2
/* A larger skin lists more than (1 + 2)^2 = 9 times the pairs within h: a
 * slip (30 for 0.3), not a choice. */
#define SPH_MAX_SKIN 2.0
#define SPH_TEXT_OF(value) SPH_TEXT_OF_LITERAL(value)
#define SPH_TEXT_OF_LITERAL(value) #value

/* The roofline's memory model of a variant (docs/roofline.md): the DRAM
 * traffic of one step if the particle arrays stream from memory in every
 * pass while the caches hold the few neighbour cells a particle's pairs
 * read. Each pass reads every particle's data it touches once and writes
 * back what it dirties once; a pass that touches any field of an
 * array-of-structs record moves the whole record (its cache lines); a write
 * to a line the pass did not read first also reads it (write-allocate),
 * counted among the reads. Per particle: whole records, reals, 32-bit words
 * and raw bytes. */
typedef struct sph_traffic {
    double records, reals, words, raw;
} sph_traffic;

/* When a pass runs, by the scheme's traits (core/scheme.h) and the effects. */
typedef enum {
    SPH_PASS_ALWAYS,
    SPH_PASS_PAIRS,         /* some pair effect on */
    SPH_PASS_NO_PAIRS,      /* no pair effect on */
    SPH_PASS_DENSITY_PAIRS, /* some pair effect on, in a scheme that sums its density */
    SPH_PASS_TAIT,          /* a scheme with Tait's equation of state */
    SPH_PASS_TAIT_PAIRS,    /* the same, some pair effect on */
    SPH_PASS_WHEN_COUNT
} sph_pass_when;

typedef struct sph_pass {
    const char *name; /* NULL ends a model's list */
    sph_traffic read, write;
    sph_pass_when when;
    int per_sort; /* runs once per re-sort, every --sort-every steps */
} sph_pass;

enum { SPH_MAX_PASSES = 16 };

typedef struct sph_memory_model {
    const char *layout; /* "array of structs" or "structure of arrays" */
    /* The pair terms run for every candidate (branch-free loops that
     * select), not for the pairs within h only. */
    int terms_per_candidate;
    double lookup_flops;  /* per particle and pair pass: the cell-list bin lookup */
    double prepare_flops; /* per particle and step: its bin */
    const char *note;
    sph_pass passes[SPH_MAX_PASSES];
} sph_memory_model;

typedef struct sph_variant {
    const char *name;
    const char *description;
    /* Runs its loops with OpenMP: the driver's --threads applies, and the
     * integrator runs as `omp for` too. */
    int parallel;
    /* How many times one force evaluation meets each pair within h: 1 for
     * the pair-once variants, 2 for a gather that sees a pair from both of
     * its particles. Divides the coincident-pair count of the JSON line. */
    int pair_visits;
    /* Reorders the particle array during a run (ids stay with their
     * records): a user of the array must go by id, never by index. */
    int reorders;
    /* Its workspace is the sorted cell list, sph_cell_workspace (core/bins.h),
     * re-sorted by bin every config->sort_every steps. */
    int sorted_cells;
    /* Keeps neighbour lists of radius h (1 + config->skin) across steps,
     * rebuilt once a particle has moved half the skin (Verlet lists): the
     * driver's --skin applies. */
    int skin_lists;
    /* Work per step grows as n^cost_exponent: 2 for all pairs, 1 for a cell
     * list. The benchmarks cap n and the thread sweep leaves out by it. */
    int cost_exponent;
    /* The reference: its double build is the oracle every variant is checked
     * against. */
    int oracle;
    /* The one to run when none is named: bin/sph's default. */
    int recommended;
    /* Its acceleration's pair loops evaluate the pair terms in vector lanes
     * (`omp simd` over a particle's neighbours or across particles), in
     * every case SPH_PAIR_TERM_FUNCTIONS compiles: tests/test_vector_code.py
     * reads each case's object code for packed arithmetic. */
    int vector_pairs;
    /* Its memory model for the roofline; every variant has one (a test
     * checks), so that none is ever modelled by another's. */
    const sph_memory_model *memory;
    /* Private workspace (bins, sorted copies, ...) for a state of s->n
     * particles; NULL is a valid workspace for a variant that needs none.
     * *ok is set to 0 when allocation fails. May be NULL. */
    void *(*create)(const sph_state *s, const sph_run_config *config, int *ok);
    void (*destroy)(void *workspace);
    /* Per-step preparation before density (binning, sorting); may be NULL. */
    void (*prepare)(sph_state *s, void *workspace);
    /* rho of every particle from positions and mass. */
    void (*density)(sph_state *s, void *workspace);
    /* a of every particle from positions, velocities and rho. */
    void (*accel)(sph_state *s, void *workspace);
} sph_variant;

/* The registry, in the order of variants/registry.def. */
size_t sph_variant_count(void);
const sph_variant *sph_variant_at(size_t index);
const sph_variant *sph_variant_find(const char *name);
/* The variant whose double build is the oracle. */
const sph_variant *sph_variant_oracle(void);
/* The recommended variant (the oracle when no row says so). */
const sph_variant *sph_variant_recommended(void);
/* The variant that makes initial states (fill, mass normalisation) for the
 * harness and the benchmarks: the first serial variant with cost exponent 1,
 * as an O(n^2) density would dominate set-up at large n; the oracle when no
 * variant is O(n). */
const sph_variant *sph_variant_for_setup(void);

/* The calls every user of a variant makes, each optional part checked once
 * here. create's *ok is 1 for a variant without a workspace. */
void *sph_variant_create(const sph_variant *v, const sph_state *s, const sph_run_config *config,
                         int *ok);
void sph_variant_destroy(const sph_variant *v, void *workspace);
void sph_variant_prepare(const sph_variant *v, sph_state *s, void *workspace);
/* prepare, then the reference density by summation (mass normalisation,
 * --init-only). */
void sph_compute_density(const sph_variant *v, sph_state *s, void *workspace);

/* The three phases of one force evaluation, each doing only what the
 * scheme and the effects read: with no pair effect on, no binning, no
 * density and no neighbour loop run, and the acceleration is the body
 * force alone; the density pass is the reference scheme's (the wcsph
 * density is integrated, its rate comes from the acceleration's loop). */
int sph_needs_pairs(const sph_state *s);
void sph_phase_prepare(const sph_variant *v, sph_state *s, void *workspace);
void sph_phase_density(const sph_variant *v, sph_state *s, void *workspace);
void sph_phase_accel(const sph_variant *v, sph_state *s, void *workspace, int parallel);
/* The three phases: one full force evaluation. */
void sph_compute_forces(const sph_variant *v, sph_state *s, void *workspace);
/* Whether the integrator runs its loops with OpenMP for this run. */
int sph_variant_integrates_in_parallel(const sph_variant *v, const sph_run_config *config);

#endif
