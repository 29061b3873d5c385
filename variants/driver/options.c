#include "options.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "core/effects.h"
#include "core/periodic.h"
#include "core/scheme.h"
#include "core/variant.h"
#include "json.h"

/* What a flag's value is; the names are --list-flags' "kind". */
typedef enum {
    FLAG_POSITIVE_REAL,     /* a finite number > 0 */
    FLAG_NON_NEGATIVE_REAL, /* a finite number >= 0 */
    FLAG_FACTOR_OR_OFF,     /* 0 (off), or a finite number > 1 */
    FLAG_COUNT,             /* a whole number >= 1 */
    FLAG_NON_NEGATIVE_COUNT,
    FLAG_TEXT,              /* a name or a path */
    FLAG_BOX,               /* X0,Y0,X1,Y1, appended to the fluid regions */
    FLAG_CIRCLE,            /* CX,CY,R, appended to the fluid regions */
    FLAG_EFFECTS,           /* a comma list of effects, or all, or none */
    FLAG_SWITCH,            /* no value: sets an int to 1 */
    FLAG_SCHEME,            /* a scheme's name (core/params.h) */
    FLAG_AXES,              /* the box's periodic axes: x, y, x,y or none */
} flag_kind;

static const char *const kind_names[] = {
    [FLAG_POSITIVE_REAL] = "positive_real",
    [FLAG_NON_NEGATIVE_REAL] = "non_negative_real",
    [FLAG_FACTOR_OR_OFF] = "factor_or_off",
    [FLAG_COUNT] = "count",
    [FLAG_NON_NEGATIVE_COUNT] = "non_negative_count",
    [FLAG_TEXT] = "text",
    [FLAG_BOX] = "box",
    [FLAG_CIRCLE] = "circle",
    [FLAG_EFFECTS] = "effects",
    [FLAG_SWITCH] = "switch",
    [FLAG_SCHEME] = "scheme",
    [FLAG_AXES] = "axes",
};

typedef struct flag {
    const char *section;    /* the --help heading this flag opens, or NULL */
    const char *name;       /* long form; "--name=value" works too */
    const char *short_name; /* or NULL */
    flag_kind kind;
    const char *metavar;    /* NULL for a switch */
    size_t offset;          /* where the value goes in sph_options */
    /* The value before any flag, as the flag would take it: NULL for none,
     * CORE_DEFAULT for the value of the core's sph_default_params(). */
    const char *default_text;
    const char *scene_key; /* the scene-file key the harness fills it from */
    const char *help;
} flag;

#define AT(field) offsetof(sph_options, field)
/* The physics defaults are the reference code's, kept in the core
 * (core/params.c) for every user of the library. */
static const char core_default[] = "core default";
#define CORE_DEFAULT core_default
/* The registry's recommended variant (core/variant.h), a trait of its row. */
static const char recommended[] = "recommended";
#define RECOMMENDED recommended

/* A scheme's own defaults are its row's (core/scheme.h). */
static const flag flags[] = {
    {"physics (defaults of the reference code)", "--scheme", NULL, FLAG_SCHEME, "NAME",
     AT(params.scheme), "reference", "scheme",
     "physics scheme (docs/physics.md; each described under Schemes below), one"},
    {NULL, "--h", "-s", FLAG_POSITIVE_REAL, "H", AT(params.h), CORE_DEFAULT, "params.h",
     "cut-off radius h: pairs closer than h interact (wcsph: smoothing length h/2)"},
    {NULL, "--dt", "-t", FLAG_POSITIVE_REAL, "DT", AT(params.dt), CORE_DEFAULT, "params.dt",
     "time step (with --cfl, unused)"},
    {NULL, "--rho0", "-d", FLAG_POSITIVE_REAL, "RHO0", AT(params.rho0), CORE_DEFAULT,
     "params.rho0", "reference density"},
    {NULL, "--k", "-k", FLAG_NON_NEGATIVE_REAL, "K", AT(params.k), CORE_DEFAULT, "params.k",
     "reference: bulk modulus"},
    {NULL, "--mu", "-v", FLAG_NON_NEGATIVE_REAL, "MU", AT(params.mu), CORE_DEFAULT, "params.mu",
     "reference: viscosity"},
    {NULL, "--g", "-g", FLAG_NON_NEGATIVE_REAL, "G", AT(params.g), CORE_DEFAULT, "params.g",
     "gravity, pulling along -y"},
    {NULL, "--c0", NULL, FLAG_POSITIVE_REAL, "C0", AT(params.c0), NULL, "params.c0",
     "wcsph, edac: speed of sound; without it 10 sqrt(g H), H the fluid's initial height"},
    {NULL, "--alpha", NULL, FLAG_NON_NEGATIVE_REAL, "ALPHA", AT(params.alpha), CORE_DEFAULT,
     "params.alpha", "wcsph: artificial viscosity (effect viscosity)"},
    {NULL, "--delta", NULL, FLAG_NON_NEGATIVE_REAL, "DELTA", AT(params.delta), CORE_DEFAULT,
     "params.delta", "wcsph: density diffusion (effect density_diffusion)"},
    {NULL, "--nu", NULL, FLAG_NON_NEGATIVE_REAL, "NU", AT(params.nu), CORE_DEFAULT, "params.nu",
     "wcsph, edac: kinematic viscosity of the laminar viscosity (effect laminar_viscosity)"},
    {NULL, "--pb", NULL, FLAG_NON_NEGATIVE_REAL, "PB", AT(params.pb), CORE_DEFAULT, "params.pb",
     "wcsph: background pressure added to Tait's p, against the tensile instability where p "
     "< 0 (0: none); edac: the transport velocity's (effect transport_velocity)"},
    {NULL, "--cfl", NULL, FLAG_POSITIVE_REAL, "C", AT(params.cfl), NULL, "params.cfl",
     "wcsph, edac: adaptive dt = C min(sqrt(l/|a|), l/(c0 + max|mu|)), C in (0, 1], and at most "
     "0.125 l^2/nu with laminar_viscosity; without it, --dt"},
    {NULL, "--effects", NULL, FLAG_EFFECTS, "LIST", AT(effects), "all", "effects",
     "effects to simulate, a comma list"},
    {NULL, "--periodic", NULL, FLAG_AXES, "AXES", AT(params.periodic), "none", "periodic",
     "periodic sides of the box [0, 1]^2: x, y, x,y or none; the cut-off h must stay below "
     "half a periodic side; neither walls nor boundary_particles may be on (--effects all "
     "leaves them out) (core/periodic.h)"},
    {NULL, "--mass", NULL, FLAG_POSITIVE_REAL, "M", AT(mass), NULL, NULL,
     "particle mass; without it, reference: normalised so that the densities best match "
     "rho0; wcsph, edac: rho0 (h/S)^2"},
    {"run length", "--frame-count", "-F", FLAG_COUNT, "FRAMES", AT(frames), "400", "run.frames",
     "frames"},
    {NULL, "--steps-per-frame", "-f", FLAG_COUNT, "STEPS", AT(steps_per_frame), "100",
     "run.steps_per_frame", "steps per frame"},
    {NULL, "--steps", NULL, FLAG_COUNT, "N", AT(steps), NULL, "run.steps",
     "timed steps; without it (and without --time), FRAMES * STEPS"},
    {NULL, "--time", NULL, FLAG_POSITIVE_REAL, "T", AT(time_end), NULL, "run.time",
     "run to simulated time T instead (the last step shortened to land on it); frames every "
     "T/FRAMES"},
    {NULL, "--warmup", NULL, FLAG_NON_NEGATIVE_COUNT, "W", AT(warmup), "0", NULL,
     "untimed steps before the timed ones"},
    {NULL, "--max-steps", NULL, FLAG_COUNT, "N", AT(max_steps), "1000000000", NULL,
     "refuse a run of more steps, warm-up included: --steps, T/dt, or under --cfl T over the "
     "dt floor (1e-3 of the first step's dt)"},
    {NULL, "--energy-limit", NULL, FLAG_FACTOR_OR_OFF, "F", AT(energy_limit), "2",
     "run.energy_limit",
     "stop (exit 3, energy_growth) when kinetic + gravitational + elastic energy passes F "
     "times its start, checked every 16 steps; 0: off"},
    {"initial state (without --in, --box or --circle: the reference dam break)", "--in", NULL,
     FLAG_TEXT, "FILE.npy", AT(in), NULL, NULL,
     "read particles (id <u4, x y vx vy rho as <f4 or <f8; ids 0..n-1; wcsph starts from "
     "their rho, edac from p = c0^2 (rho - rho0))"},
    {NULL, "--box", NULL, FLAG_BOX, "X0,Y0,X1,Y1", AT(regions), NULL, "fluid.box",
     "fill grid points with X0 <= x < X1, Y0 <= y < Y1 (repeatable)"},
    {NULL, "--circle", NULL, FLAG_CIRCLE, "CX,CY,R", AT(regions), NULL, "fluid.circle",
     "fill grid points with |p - c| < R (repeatable)"},
    {NULL, "--spacing-factor", NULL, FLAG_POSITIVE_REAL, "S", AT(spacing_factor), "1.3",
     "params.spacing_factor", "grid spacing h/S for the fill, points at (i h/S, j h/S)"},
    {"outputs (written to a temporary name, renamed when complete)", "--out", NULL, FLAG_TEXT,
     "FILE.npy", AT(out), NULL, NULL, "final state, in id order"},
    {NULL, "--frames", NULL, FLAG_TEXT, "FILE.npy", AT(frames_path), NULL, NULL,
     "initial state and one frame every STEPS steps (or every T/FRAMES with --time), warm-up "
     "included: shape (1 + (warmup + steps)/STEPS, n) or (1 + FRAMES, n)"},
    {NULL, "--forces-out", NULL, FLAG_TEXT, "FILE.npy", AT(forces_path), NULL, NULL,
     "rho, a and drho/dt of the initial state (id <u4, rho, ax, ay, drho)"},
    {NULL, "--init-only", NULL, FLAG_SWITCH, NULL, AT(init_only), NULL, NULL,
     "fill, set the mass and rho (reference: by summation; wcsph: hydrostatic), write --out; "
     "no steps"},
    {"execution", "--variant", NULL, FLAG_TEXT, "NAME", AT(variant), RECOMMENDED, NULL,
     "variant to run; see --list-variants"},
    {NULL, "--threads", NULL, FLAG_COUNT, "N", AT(threads), "1", NULL,
     "OpenMP threads, for the parallel variants"},
    {NULL, "--sort-every", NULL, FLAG_COUNT, "K", AT(sort_every), "200", NULL,
     "steps between re-sorts of the particles by bin, for the variants that sort"},
    {NULL, "--skin", NULL, FLAG_NON_NEGATIVE_REAL, "SKIN", AT(skin), SPH_TEXT_OF(SPH_DEFAULT_SKIN),
     NULL,
     "for the variants with neighbour lists: lists of radius h (1 + SKIN), rebuilt once a "
     "particle has moved SKIN h/2"},
    {"information (printed instead of a run)", "--list-variants", NULL, FLAG_SWITCH, NULL,
     AT(list_variants), NULL, NULL, "the variants and their properties"},
    {NULL, "--json", NULL, FLAG_SWITCH, NULL, AT(json), NULL, NULL,
     "with --list-variants: print them as JSON"},
    {NULL, "--list-flags", NULL, FLAG_SWITCH, NULL, AT(list_flags), NULL, NULL,
     "this table of flags as JSON (the harness builds its command lines from it)"},
    {NULL, "--help", "-h", FLAG_SWITCH, NULL, AT(help), NULL, NULL, "this text"},
};

#define FLAG_COUNT_IN_TABLE (sizeof flags / sizeof flags[0])

__attribute__((format(printf, 2, 3))) static int failure(char err[SPH_ERROR_SIZE],
                                                         const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(err, SPH_ERROR_SIZE, format, args);
    va_end(args);
    return -1;
}

static void *destination(sph_options *o, const flag *f)
{
    return (char *)o + f->offset;
}

/* "A,B,C" into count finite numbers. */
static int parse_list(const char *typed, const char *text, double *values, int count,
                      char err[SPH_ERROR_SIZE])
{
    const char *start = text;
    for (int i = 0; i < count; ++i) {
        char *end;
        errno = 0;
        values[i] = strtod(start, &end);
        const char expected = i + 1 < count ? ',' : '\0';
        if (end == start || *end != expected || errno == ERANGE || !isfinite(values[i]))
            return failure(err, "%s expects %d comma-separated numbers, got '%s'", typed, count,
                           text);
        start = end + 1;
    }
    return 0;
}

static int add_region(sph_options *o, sph_region region, char err[SPH_ERROR_SIZE])
{
    sph_region *grown = realloc(o->regions, (o->region_count + 1) * sizeof *grown);
    if (!grown)
        return failure(err, "out of memory");
    o->regions = grown;
    o->regions[o->region_count++] = region;
    return 0;
}

static int parse_region(const flag *f, const char *typed, const char *text, sph_options *o,
                        char err[SPH_ERROR_SIZE])
{
    double v[4];
    if (f->kind == FLAG_BOX) {
        if (parse_list(typed, text, v, 4, err) != 0)
            return -1;
        if (v[2] <= v[0] || v[3] <= v[1])
            return failure(err, "%s %s is empty: it needs X0 < X1 and Y0 < Y1", typed, text);
        const sph_region box = {.kind = SPH_REGION_BOX, .a = {v[0], v[1]}, .b = {v[2], v[3]}};
        return add_region(o, box, err);
    }
    if (parse_list(typed, text, v, 3, err) != 0)
        return -1;
    if (v[2] <= 0)
        return failure(err, "%s %s is empty: its radius must be positive", typed, text);
    const sph_region circle = {.kind = SPH_REGION_CIRCLE, .a = {v[0], v[1]}, .b = {v[2], 0}};
    return add_region(o, circle, err);
}

static int parse_real(const flag *f, const char *typed, const char *text, double *value,
                      char err[SPH_ERROR_SIZE])
{
    char *end;
    errno = 0;
    *value = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(*value))
        return failure(err, "%s expects a number, got '%s'", typed, text);
    if (f->kind == FLAG_POSITIVE_REAL && !(*value > 0))
        return failure(err, "%s must be positive, got %s", typed, text);
    if (f->kind == FLAG_NON_NEGATIVE_REAL && *value < 0)
        return failure(err, "%s must not be negative, got %s", typed, text);
    if (f->kind == FLAG_FACTOR_OR_OFF && !(*value == 0 || *value > 1))
        return failure(err, "%s must be above 1 (or 0: off), got %s", typed, text);
    return 0;
}

static int parse_count(const flag *f, const char *typed, const char *text, long long *value,
                       char err[SPH_ERROR_SIZE])
{
    char *end;
    errno = 0;
    *value = strtoll(text, &end, 10);
    if (end == text || *end != '\0' || errno == ERANGE)
        return failure(err, "%s expects a whole number, got '%s'", typed, text);
    if (*value < 0)
        return failure(err, "%s must not be negative, got %s", typed, text);
    if (f->kind == FLAG_COUNT && *value == 0)
        return failure(err, "%s must be positive, got %s", typed, text);
    return 0;
}

/* "gravity, pressure, ...": the effects of a mask, comma-separated. */
static size_t effect_list(unsigned mask, char *text, size_t size)
{
    size_t used = 0;
    text[0] = '\0';
    for (unsigned bit = 1; bit <= SPH_KNOWN_EFFECTS && used < size; bit <<= 1)
        if (mask & bit)
            used += (size_t)snprintf(text + used, size - used, "%s%s", used ? ", " : "",
                                     sph_effect_name(bit));
    return used;
}

/* What --effects takes: every scheme's effects, then all and none. */
static void known_effects(char *text, size_t size)
{
    const size_t used = effect_list(SPH_KNOWN_EFFECTS, text, size);
    snprintf(text + used, size - used, ", all, none");
}

/* Stores the flag's value (text as given, typed as the user wrote the flag). */
static int apply(const flag *f, const char *typed, const char *text, sph_options *o,
                 char err[SPH_ERROR_SIZE])
{
    void *target = destination(o, f);
    switch (f->kind) {
    case FLAG_POSITIVE_REAL:
    case FLAG_NON_NEGATIVE_REAL:
    case FLAG_FACTOR_OR_OFF:
        return parse_real(f, typed, text, target, err);
    case FLAG_COUNT:
    case FLAG_NON_NEGATIVE_COUNT:
        return parse_count(f, typed, text, target, err);
    case FLAG_TEXT:
        *(const char **)target = text;
        return 0;
    case FLAG_BOX:
    case FLAG_CIRCLE:
        return parse_region(f, typed, text, o, err);
    case FLAG_EFFECTS: {
        char bad[64], known[256];
        if (sph_parse_effects(text, target, bad, sizeof bad) == 0)
            return 0;
        known_effects(known, sizeof known);
        return failure(err, "unknown effect '%s' in %s %s (known: %s)", bad, typed, text, known);
    }
    case FLAG_SWITCH:
        *(int *)target = 1;
        return 0;
    case FLAG_AXES:
        if (sph_parse_periodic(text, target) == 0)
            return 0;
        return failure(err, "%s expects x, y, x,y or none, got '%s'", typed, text);
    case FLAG_SCHEME: {
        const int scheme = sph_scheme_of(text);
        char known[128];
        sph_scheme_names(known, sizeof known);
        if (scheme < 0)
            return failure(err, "unknown scheme '%s' in %s (known: %s)", text, typed, known);
        *(sph_scheme *)target = (sph_scheme)scheme;
        return 0;
    }
    }
    return failure(err, "%s: unknown flag kind", typed);
}

static const flag *find_flag(const char *typed)
{
    for (size_t i = 0; i < FLAG_COUNT_IN_TABLE; ++i)
        if (strcmp(flags[i].name, typed) == 0 ||
            (flags[i].short_name && strcmp(flags[i].short_name, typed) == 0))
            return &flags[i];
    return NULL;
}

/* The core's physics defaults, then every default_text through the parser. */
static void set_defaults(sph_options *o)
{
    memset(o, 0, sizeof *o);
    o->params = sph_default_params();
    char err[SPH_ERROR_SIZE];
    for (size_t i = 0; i < FLAG_COUNT_IN_TABLE; ++i)
        if (flags[i].default_text && flags[i].default_text != CORE_DEFAULT &&
            flags[i].default_text != RECOMMENDED)
            apply(&flags[i], flags[i].name, flags[i].default_text, o, err);
}

/* The scheme's own default for flag f, or NULL. */
static const sph_scheme_default *scheme_default_row(const sph_scheme_row *scheme, const flag *f)
{
    for (int i = 0; i < SPH_SCHEME_MAX_DEFAULTS && scheme->defaults[i].flag; ++i)
        if (strcmp(scheme->defaults[i].flag, f->name) == 0)
            return &scheme->defaults[i];
    return NULL;
}

/* " unless --dt" (or "unless --steps or --warmup"), or "". */
static void unless_text(const sph_scheme_default *row, char *text, size_t size)
{
    size_t used = 0;
    text[0] = '\0';
    for (int i = 0; i < SPH_SCHEME_MAX_UNLESS && row->unless[i] && used < size; ++i)
        used += (size_t)snprintf(text + used, size - used, "%s%s", i ? " or " : " unless ",
                                 row->unless[i]);
}

static const flag *find_flag(const char *typed);

/* Whether a flag `unless` names was given. */
static int overridden(const sph_scheme_default *row, const unsigned char *given)
{
    for (int i = 0; i < SPH_SCHEME_MAX_UNLESS && row->unless[i]; ++i) {
        const flag *other = find_flag(row->unless[i]);
        if (other && given[other - flags])
            return 1;
    }
    return 0;
}

/* The name of the first scheme with an adaptive dt, for a message. */
static const char *adaptive_scheme(void)
{
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme)
        if (sph_scheme_at((sph_scheme)scheme)->adaptive_dt)
            return sph_scheme_name((sph_scheme)scheme);
    return "none";
}

/* The scheme's defaults for the flags not given, then its effects. */
static int apply_scheme(sph_options *o, const unsigned char *given, char err[SPH_ERROR_SIZE])
{
    const sph_scheme_row *scheme = sph_scheme_at(o->params.scheme);
    for (size_t i = 0; i < FLAG_COUNT_IN_TABLE; ++i) {
        const sph_scheme_default *row = scheme_default_row(scheme, &flags[i]);
        if (row && !given[i] && !overridden(row, given) &&
            apply(&flags[i], flags[i].name, row->value, o, err) != 0)
            return -1;
    }
    /* "all" in a periodic box is all but the walls, which line every side
     * (the generalized walls with the boundary particles they need). */
    const int all = (o->effects & SPH_ALL_PENDING) != 0;
    if (sph_resolve_effects(o->params.scheme, &o->effects, err, SPH_ERROR_SIZE) != 0)
        return -1;
    if (all && o->params.periodic)
        o->effects &= ~(unsigned)(SPH_WALLS | SPH_BOUNDARY_PARTICLES | SPH_GENERALIZED_WALLS);
    if (all && (o->params.periodic & SPH_PERIODIC_Y))
        o->effects &= ~(unsigned)SPH_GRAVITY;
    if (o->params.cfl > 0 && !scheme->adaptive_dt)
        return failure(err, "--cfl is a knob of a scheme with an adaptive dt (add --scheme %s)",
                       adaptive_scheme());
    if (o->params.cfl > 1)
        return failure(err, "--cfl must be in (0, 1], got %g", o->params.cfl);
    return 0;
}

/* A fill's regions inside the box along its periodic axes: a region past a
 * seam would fill the same places twice once its particles wrap. */
static int check_periodic_regions(const sph_options *o, char err[SPH_ERROR_SIZE])
{
    for (size_t i = 0; i < o->region_count; ++i) {
        const sph_region *r = &o->regions[i];
        for (int axis = 0; axis < 2; ++axis) {
            if (!(o->params.periodic & (axis ? SPH_PERIODIC_Y : SPH_PERIODIC_X)))
                continue;
            const double low = r->kind == SPH_REGION_BOX ? r->a[axis] : r->a[axis] - r->b[0];
            const double high = r->kind == SPH_REGION_BOX ? r->b[axis] : r->a[axis] + r->b[0];
            if (low < SPH_BOX_MIN || high > SPH_BOX_MAX)
                return failure(err,
                               "fluid region %zu reaches past the periodic %c sides [%g, %g]: "
                               "its particles would wrap onto others",
                               i + 1, axis ? 'y' : 'x', SPH_BOX_MIN, SPH_BOX_MAX);
        }
    }
    return 0;
}

/* The run length and how the flags combine, once every flag is read. */
static int check_combination(sph_options *o, const unsigned char *given,
                             char err[SPH_ERROR_SIZE])
{
    if (apply_scheme(o, given, err) != 0)
        return -1;
    if (o->time_end > 0 && o->steps)
        return failure(err, "--time and --steps both give the run length; use one");
    if (o->time_end > 0 && o->warmup)
        return failure(err, "--warmup counts steps and --time simulated time; with --time "
                            "leave out --warmup");
    if (o->threads > SPH_MAX_THREADS)
        return failure(err, "--threads %lld is more than the %d threads a run may use",
                       o->threads, SPH_MAX_THREADS);
    if (o->skin > SPH_MAX_SKIN)
        return failure(err, "--skin %g is more than %g (lists of radius %g h)", o->skin,
                       SPH_MAX_SKIN, 1 + SPH_MAX_SKIN);
    if (sph_periodic_check(&o->params, o->effects, o->skin, err) != 0)
        return -1;
    if (o->params.periodic && !o->in && check_periodic_regions(o, err) != 0)
        return -1;
    if (o->init_only && (o->frames_path || o->forces_path))
        return failure(err, "--init-only writes only --out; --frames and --forces-out need "
                            "steps (--steps 1 gives the initial frame and forces)");
    if (!o->steps && o->time_end == 0) {
        if (o->frames > LLONG_MAX / o->steps_per_frame)
            return failure(err, "%lld frames (-F) of %lld steps (-f) is too many steps",
                           o->frames, o->steps_per_frame);
        o->steps = o->frames * o->steps_per_frame;
    }
    if (o->warmup > LLONG_MAX - o->steps)
        return failure(err, "--warmup %lld plus %lld steps is too many", o->warmup, o->steps);
    if (o->warmup + o->steps > o->max_steps)
        return failure(err, "%lld steps (warm-up included) is more than --max-steps %lld",
                       o->warmup + o->steps, o->max_steps);
    /* Under --cfl the floor is known once the first forces are (core/run.c). */
    if (o->time_end > 0 && !(o->params.cfl > 0) &&
        !(o->time_end / o->params.dt <= (double)o->max_steps))
        return failure(err, "--time %g at dt %g is %.3g steps, more than --max-steps %lld",
                       o->time_end, o->params.dt, o->time_end / o->params.dt, o->max_steps);
    if (o->in && o->region_count)
        return failure(err, "--in and --box/--circle both give the initial state; use one");
    if (o->json && !o->list_variants)
        return failure(err, "--json goes with --list-variants");
    return 0;
}

int sph_parse_options(int argc, char **argv, sph_options *o, char err[SPH_ERROR_SIZE])
{
    set_defaults(o);
    unsigned char given[FLAG_COUNT_IN_TABLE] = {0};
    for (int i = 1; i < argc; ++i) {
        char typed[64];
        const char *arg = argv[i];
        const char *equals = strncmp(arg, "--", 2) == 0 ? strchr(arg, '=') : NULL;
        snprintf(typed, sizeof typed, "%.*s", equals ? (int)(equals - arg) : (int)strlen(arg),
                 arg);
        const flag *f = find_flag(typed);
        if (!f && arg[0] == '-')
            return failure(err, "unknown flag '%s' (see --help)", typed);
        if (!f)
            return failure(err, "unexpected argument '%s' (see --help)", arg);
        const char *value = NULL;
        if (f->kind == FLAG_SWITCH) {
            if (equals)
                return failure(err, "%s takes no value, got '%s'", typed, equals + 1);
        } else if (equals) {
            value = equals + 1;
        } else if (i + 1 < argc) {
            value = argv[++i];
        } else {
            return failure(err, "%s needs a value", typed);
        }
        if (apply(f, typed, value, o, err) != 0)
            return -1;
        given[f - flags] = 1;
    }
    return check_combination(o, given, err);
}

void sph_options_free(sph_options *o)
{
    free(o->regions);
    o->regions = NULL;
    o->region_count = 0;
}

/* The shortest text that reads back to the same double. */
static void format_real(double value, char *text, size_t size)
{
    for (int digits = 6; digits <= 17; ++digits) {
        snprintf(text, size, "%.*g", digits, value);
        if (strtod(text, NULL) == value)
            return;
    }
}

/* A flag's default as the flag would take it; "" when it has none. */
static void default_of(const flag *f, const sph_options *defaults, char *text, size_t size)
{
    text[0] = '\0';
    if (f->default_text == CORE_DEFAULT)
        format_real(*(const double *)((const char *)defaults + f->offset), text, size);
    else if (f->default_text == RECOMMENDED)
        snprintf(text, size, "%s", sph_variant_recommended()->name);
    else if (f->default_text)
        snprintf(text, size, "%s", f->default_text);
}

void sph_print_help(FILE *out)
{
    sph_options defaults;
    set_defaults(&defaults);
    char known[256];
    known_effects(known, sizeof known);
    fputs("usage: sph [flags]\n"
          "Runs a 2D SPH simulation with one variant and prints one JSON line on stdout.\n"
          "A value follows its flag, or '=' after a long flag (--steps=7).\n",
          out);
    for (size_t i = 0; i < FLAG_COUNT_IN_TABLE; ++i) {
        const flag *f = &flags[i];
        if (f->section)
            fprintf(out, "\n%s:\n", f->section);
        char usage[64], value[64];
        snprintf(usage, sizeof usage, "%s%s%s%s%s", f->short_name ? f->short_name : "",
                 f->short_name ? ", " : "", f->name, f->metavar ? " " : "",
                 f->metavar ? f->metavar : "");
        default_of(f, &defaults, value, sizeof value);
        fprintf(out, "  %-30s %s", usage, f->help);
        if (f->kind == FLAG_EFFECTS)
            fprintf(out, " of %s", known);
        if (f->kind == FLAG_SCHEME) {
            char schemes[256];
            sph_scheme_names(schemes, sizeof schemes);
            fprintf(out, " of %s", schemes);
        }
        char own[160] = "";
        for (int scheme = 0, used = 0; scheme < SPH_SCHEME_COUNT; ++scheme) {
            const sph_scheme_default *row = scheme_default_row(sph_scheme_at((sph_scheme)scheme), f);
            char unless[64];
            if (!row)
                continue;
            unless_text(row, unless, sizeof unless);
            used += snprintf(own + used, sizeof own - (size_t)used, "%s%s %s%s",
                             value[0] || used ? "; " : "", sph_scheme_name((sph_scheme)scheme),
                             row->value, unless);
        }
        if (value[0] || own[0])
            fprintf(out, " (%s%s)\n", value, own);
        else
            fputc('\n', out);
    }
    fputs("\nSchemes:\n", out);
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme) {
        const sph_scheme_row *row = sph_scheme_at((sph_scheme)scheme);
        fprintf(out, "  %-10s %s\n", row->name, row->description);
    }
    fputs("\nEffects by scheme ('all' is the scheme's own list):\n", out);
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme) {
        const sph_scheme_row *row = sph_scheme_at((sph_scheme)scheme);
        char list[256];
        effect_list(row->effects, list, sizeof list);
        fprintf(out, "  %-10s %s", row->name, list);
        effect_list(row->all, list, sizeof list);
        fprintf(out, "; all: %s\n", list);
    }
    fputs("  walls and boundary_particles are two kinds of wall: one at a time.\n", out);
    sph_options_free(&defaults);
    fputs("\nExit status: 0 ok; 1 bad input (one line on stderr); 3 the run went unstable (the\n"
          "JSON line names the problem -- non_finite, escaped, dt_collapse or energy_growth --\n"
          "the step and the particle id).\n"
          "JSON keys: variant parallel precision scheme n boundary_particles steps threads dt\n"
          "dt_min dt_median dt_max cfl h rho0 k mu g c0 alpha delta nu pb mass effects periodic\n"
          "warmup_steps seconds phases{prepare,density,accel,integrate} ns_per_particle_step\n"
          "kinetic_energy potential_energy momentum centre_of_mass max_abs_density_deviation\n"
          "coincident_pairs pair_candidates pair_interactions list_builds list_candidates skin\n"
          "status failed_step failed_particle time build\n",
          out);
}

void sph_print_flags_json(FILE *out)
{
    sph_options defaults;
    set_defaults(&defaults);
    fputs("{\"flags\": [", out);
    for (size_t i = 0; i < FLAG_COUNT_IN_TABLE; ++i) {
        const flag *f = &flags[i];
        char value[64];
        default_of(f, &defaults, value, sizeof value);
        fputs(i ? ", {" : "{", out);
        sph_json_string_field(out, "name", f->name, 0);
        sph_json_string_field(out, "short", f->short_name, 0);
        sph_json_string_field(out, "kind", kind_names[f->kind], 0);
        sph_json_string_field(out, "metavar", f->metavar, 0);
        sph_json_string_field(out, "default", value[0] ? value : NULL, 0);
        sph_json_string_field(out, "scene_key", f->scene_key, 0);
        fputs("\"scheme_defaults\": ", out);
        int own = 0;
        for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme) {
            const sph_scheme_default *row = scheme_default_row(sph_scheme_at((sph_scheme)scheme), f);
            if (!row)
                continue;
            fputs(own++ ? ", " : "{", out);
            sph_json_string(out, sph_scheme_name((sph_scheme)scheme));
            fputs(": {", out);
            sph_json_string_field(out, "value", row->value, 0);
            fputs("\"unless\": [", out);
            for (int u = 0; u < SPH_SCHEME_MAX_UNLESS && row->unless[u]; ++u) {
                fputs(u ? ", " : "", out);
                sph_json_string(out, row->unless[u]);
            }
            fputs("]}", out);
        }
        fputs(own ? "}, " : "null, ", out);
        sph_json_string_field(out, "help", f->help, 1);
        fputs("}", out);
    }
    fputs("], \"effects\": ", out);
    sph_json_effects(out, SPH_KNOWN_EFFECTS);
    fputs(", \"schemes\": {", out);
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme) {
        const sph_scheme_row *row = sph_scheme_at((sph_scheme)scheme);
        fputs(scheme ? ", " : "", out);
        sph_json_string(out, row->name);
        fputs(": {", out);
        sph_json_string_field(out, "description", row->description, 0);
        fputs("\"effects\": ", out);
        sph_json_effects(out, row->effects);
        fputs(", \"all\": ", out);
        sph_json_effects(out, row->all);
        fputs(", ", out);
        sph_json_string_field(out, "fill", sph_fill_name(row->fill), 0);
        sph_json_bool_field(out, "sums_density", row->sums_density, 0);
        sph_json_bool_field(out, "tait", row->tait, 0);
        sph_json_bool_field(out, "adaptive_dt", row->adaptive_dt, 0);
        sph_json_bool_field(out, "pressure_from_density", row->pressure_from_density, 0);
        sph_json_string_field(out, "sound_speed", row->sound_speed_name, 0);
        fputs("\"knobs\": [", out);
        for (const char *const *knob = row->knobs; *knob; ++knob) {
            fputs(knob == row->knobs ? "" : ", ", out);
            sph_json_string(out, *knob);
        }
        fputs("], \"pair_flops\": [", out);
        for (int t = 0; t < SPH_SCHEME_MAX_FLOP_TERMS && row->pair_flops[t].name; ++t) {
            const sph_flop_term *term = &row->pair_flops[t];
            fputs(t ? ", {" : "{", out);
            sph_json_string_field(out, "name", term->name, 0);
            sph_json_string_field(out, "pass", term->density_pass ? "density" : "accel", 0);
            sph_json_number_field(out, "flops", term->flops, 0);
            sph_json_number_field(out, "pair_once_extra", term->pair_once_extra, 0);
            sph_json_number_field(out, "sqrts", term->sqrts, 0);
            sph_json_number_field(out, "divides", term->divides, 0);
            sph_json_number_field(out, "divides_once", term->divides_once, 0);
            fputs("\"when\": ", out);
            sph_json_effects(out, term->when);
            fputs("}", out);
        }
        fputs("], ", out);
        sph_json_number_field(out, "particle_flops", row->particle_flops, 0);
        sph_json_number_field(out, "boundary_particle_flops", row->boundary_particle_flops, 0);
        sph_json_number_field(out, "particle_divides", row->particle_divides, 1);
        fputs("}", out);
    }
    fputs("}}\n", out);
    sph_options_free(&defaults);
}
