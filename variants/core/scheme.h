/* A physics scheme is one row of a table, as a variant is one row of the
 * registry: its name, the effects it defines, its defaults, how it sets up
 * a state, its sound speed, the passes it needs and its energy terms. The
 * driver and the variants ask the row; none compares scheme names. Each
 * row is defined in its scheme's folder (schemes/<name>/<name>.c) and
 * listed in SPH_SCHEMES (schemes/schemes.h); docs/adding-a-scheme.md. */
#ifndef SPH_SCHEME_H
#define SPH_SCHEME_H

#include "npy.h"
#include "params.h"
#include "state.h"
#include "variant.h"

/* What a set-up knows beyond the state: the fill spacing, a mass the user
 * gave (0: the scheme's own), the file the state was read from (NULL for a
 * fill), and whether the run will take steps (a set-up that only the steps
 * need may then be refused). */
typedef struct sph_setup {
    double spacing;
    double mass;
    const char *source;
    int steps;
} sph_setup;

/* A driver flag whose default differs under this scheme, as the flag would
 * take it ("--spacing-factor", "2.6"), unless one of the flags `unless`
 * names (NULL-padded) is given: "--cfl" 0.2 unless "--dt" says the user
 * wants a fixed step. */
enum { SPH_SCHEME_MAX_UNLESS = 2 };

typedef struct sph_scheme_default {
    const char *flag;
    const char *value;
    const char *unless[SPH_SCHEME_MAX_UNLESS];
} sph_scheme_default;

enum { SPH_SCHEME_MAX_DEFAULTS = 4 };

/* One term of a scheme's pair flops (its pair.h, SPH_FLOPS_*): the pass
 * it runs in, i's share, what applying it to j as well adds, the effects
 * any of which switch it on (0: always), and the square roots and divides
 * among its flops (SPH_SQRTS_*, SPH_DIVIDES_*; divides_once: j's too). */
typedef struct sph_flop_term {
    const char *name; /* NULL ends the list */
    int density_pass; /* the density pass (a scheme that sums it); else the acceleration's */
    double flops, pair_once_extra;
    unsigned when;
    double sqrts, divides, divides_once;
} sph_flop_term;

enum { SPH_SCHEME_MAX_FLOP_TERMS = 10 };

typedef struct sph_scheme_row {
    const char *name;
    const char *description;
    sph_fill fill;      /* how it fills its regions (params.h) */
    unsigned effects;   /* the effects it defines (effects.h) */
    unsigned all;       /* what "all" means in it */
    /* Its bit in the pair-term constant of SPH_DISPATCH_PAIR_TERMS, which
     * picks its pair terms (core/kernel.h): SPH_TERMS_<NAME>. */
    unsigned terms;
    /* Its effects that change a pair term (SPH_<NAME>_TERMS, its fields.h):
     * every subset of them has its own compiled pair loop. */
    unsigned terms_mask;
    /* The density is a sum over neighbours, a pass of its own before the
     * accelerations (rho_i = sum_j m W_ij); otherwise it is integrated from
     * drho/dt, which the acceleration's pair loop computes
     * (SPH_<NAME>_SUMS_DENSITY, its fields.h). */
    int sums_density;
    /* Tait's equation of state, p = B ((rho/rho0)^7 - 1): the pressure term
     * p/rho^2 is set once per force evaluation, and the total energy counts
     * the fluid's elastic energy. */
    int tait;
    /* Takes --cfl, the adaptive time step (core/wcsph.h, sph_cfl_dt). */
    int adaptive_dt;
    /* Its pressure is a field of its own, which a state read from a file
     * (--in) starts from its densities, p = c0^2 (rho - rho0), and which
     * file_density writes there: rho0 + p/c0^2 (a written state then
     * restarts with its pressure; its summed density is the positions'). */
    int pressure_from_density;
    /* The density a particle file holds of p (NULL: its rho). */
    double (*file_density)(const sph_params *params, const sph_particle *p);
    /* The speed of sound its pressure sets, c, and its formula's name: the
     * acoustic limit c dt < h/2 and the energy guard's Mach 0.1 read it. */
    const char *sound_speed_name;
    double (*sound_speed)(const sph_params *p);
    /* The parameters only it reads (their JSON keys, NULL-terminated);
     * the JSON line reports them as null under another scheme. */
    const char *const *knobs;
    sph_scheme_default defaults[SPH_SCHEME_MAX_DEFAULTS];
    /* The roofline's flop counts: per pair term, per fluid particle and
     * step, per boundary particle and step. */
    sph_flop_term pair_flops[SPH_SCHEME_MAX_FLOP_TERMS];
    double particle_flops, boundary_particle_flops;
    double particle_divides; /* per particle, fluid or boundary */
    /* Before the variant's workspace exists: the densities, the speed of
     * sound, added particles (a workspace is sized by the state). May be
     * NULL. Returns 0, or -1 with one line in err. */
    int (*set_up)(sph_state *s, const sph_setup *setup, char err[SPH_ERROR_SIZE]);
    /* The particle mass, with the variant's workspace at hand. */
    void (*set_mass)(sph_state *s, const sph_setup *setup, const sph_variant *variant,
                     void *workspace);
} sph_scheme_row;

/* The fields of a row that its fields.h already says, for its initializer:
 * SPH_SCHEME_ROW_FROM_FIELDS(WCSPH), (its effects, "all", bit, term
 * effects, whether it sums its density). */
#define SPH_SCHEME_ROW_FROM_FIELDS(NAME)                                                  \
    .effects = SPH_##NAME##_EFFECTS, .all = SPH_##NAME##_ALL, .terms = SPH_TERMS_##NAME,  \
    .terms_mask = SPH_##NAME##_TERMS, .sums_density = SPH_##NAME##_SUMS_DENSITY

/* Each scheme's row, sph_scheme_<name>, defined in its folder. */
#define SPH_SCHEME_ROW_DECLARATION(NAME, name, ...) extern const sph_scheme_row sph_scheme_##name;
SPH_EACH_SCHEME(SPH_SCHEME_ROW_DECLARATION)
#undef SPH_SCHEME_ROW_DECLARATION

/* The rows, in sph_scheme order; SPH_SCHEME_COUNT of them. */
const sph_scheme_row *sph_scheme_at(sph_scheme scheme);
/* The row of the state's scheme. */
const sph_scheme_row *sph_scheme_of_state(const sph_state *s);

/* The scheme's name ("reference", "wcsph"), and the scheme of a name
 * (-1 when unknown). */
const char *sph_scheme_name(sph_scheme scheme);
int sph_scheme_of(const char *name);
/* The scheme names as "a, b" (for a message). */
void sph_scheme_names(char *out, unsigned long size);

/* Whether the row lists knob (a JSON key such as "c0") among its own. */
int sph_scheme_reads(const sph_scheme_row *row, const char *knob);

#endif
