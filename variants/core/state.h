/* The shared simulation state every variant reads and writes: an array of
 * particle records with stable ids, the mass, the clock, the parameters and
 * the effects mask. A variant may reorder the records (ids stay with them)
 * and keep private helpers, but its result lives here. How a run executes
 * (threads, sort schedule) is not state: see sph_run_config (variant.h). */
#ifndef SPH_STATE_H
#define SPH_STATE_H

#include <stddef.h>
#include <stdint.h>

#include "params.h"
#include "real.h"

/* Each scheme's fields (its fields.h, SPH_<NAME>_RECORD: an anonymous
 * struct, or nothing), side by side in one union: a run has one scheme, so
 * the record is as large as the core's fields and the largest scheme's. */
#define SPH_SCHEME_RECORD_FIELDS(NAME, name, ...) SPH_##NAME##_RECORD

typedef struct sph_particle {
    real x, y;     /* position */
    real vx, vy;   /* velocity at the full step */
    real vhx, vhy; /* velocity at the half step (leapfrog) */
    real ax, ay;   /* acceleration */
    real rho;      /* density (wcsph: at the full step, predicted like v) */
    /* The rate of the field its scheme integrates in time (its fields.h,
     * SPH_<NAME>_INTEGRATED): wcsph's drho/dt, the continuity equation plus
     * diffusion; edac's dp/dt. Named for the density, the first such field. */
    real drho;
    /* The transport acceleration, of a scheme that advects its particles
     * with a velocity other than their own (its fields.h,
     * SPH_<NAME>_SHIFT_EFFECT): x moves with vh + a_shift dt (edac's
     * background pressure, Adami, Hu & Adams 2013). */
    real shift_ax, shift_ay;
    union {
        SPH_EACH_SCHEME(SPH_SCHEME_RECORD_FIELDS)
    };
    uint32_t id;   /* stable identity: index in every file */
    uint32_t next; /* next particle in the same bin (binned variants only) */
} sph_particle;

/* Pair work done by the force evaluations, summed over the run: a candidate
 * is a pair whose distance was computed (the checked pairs), an interaction
 * one within h whose pair term was evaluated (the real pairs; density and
 * acceleration each count theirs). */
typedef struct sph_pair_counts {
    long long candidates;
    long long interactions;
    /* Pair evaluations whose pressure term was dropped because the two
     * particles (nearly) coincide. */
    long long coincident;
    /* wcsph: the largest |mu_ij| met (a max, not a sum): sph_add_pair_counts
     * keeps it in the state's max_mu for this force evaluation only. */
    double max_mu;
    /* Neighbour searches built from scratch (binning, a sort by cell, a
     * Verlet list): a cell list builds one every step, a variant with a
     * skin (core/variant.h, skin_lists) once its particles have moved too
     * far, naive none. */
    long long list_builds;
    /* Of the candidates, the distances the list builds computed (a Verlet
     * or cluster list's search of the cells), which no pair term follows:
     * the roofline counts the terms over the others only. */
    long long list_candidates;
} sph_pair_counts;

typedef struct sph_state {
    size_t n;           /* particles in the array: the fluid and any boundary particles */
    size_t fluid_count; /* the fluid particles, ids 0..fluid_count-1; boundary ids follow */
    sph_particle *particles;
    real mass;
    double time;
    double dt_previous; /* the last step's dt (the leapfrog's kick spans two half steps) */
    /* wcsph: max |mu_ij| over the last force evaluation's pairs (the CFL's
     * viscous term; 0 with viscosity off). */
    double max_mu;
    sph_params params;
    unsigned effects;
    sph_pair_counts pairs;
} sph_state;

/* Allocates n zeroed fluid particles with ids 0..n-1; NULL when out of memory. */
sph_state *sph_state_create(size_t n, sph_params params, unsigned effects);
void sph_state_free(sph_state *s);

#endif
