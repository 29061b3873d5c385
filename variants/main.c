/* bin/sph: runs one variant on one initial state and prints one JSON line
 * (the figure of merit, ns per particle-step, and a self-check of
 * observables). Messages and progress go to stderr. */
#include <errno.h>
#include <limits.h>
#include <omp.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/effects.h"
#include "core/init.h"
#include "core/integrate.h"
#include "core/npy.h"
#include "core/observe.h"
#include "core/timer.h"
#include "core/variant.h"

#ifndef SPH_COMPILER
#define SPH_COMPILER "unknown"
#endif
#ifndef SPH_CFLAGS
#define SPH_CFLAGS "unknown"
#endif

enum { EXIT_BAD_INPUT = 1, EXIT_UNSTABLE = 3 };

typedef struct options {
    sph_params params;
    long long frames, steps_per_frame, steps, warmup;
    const char *variant, *in, *out, *frames_path, *forces_path;
    sph_region *regions;
    size_t region_count;
    double spacing_factor, mass;
    unsigned effects;
    long long threads, sort_every;
    int init_only;
} options;

static void fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    fputs("sph: error: ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    exit(EXIT_BAD_INPUT);
}

static void print_help(void)
{
    const sph_params d = sph_default_params();
    printf("usage: sph [flags]\n"
           "Runs a 2D SPH simulation with one variant and prints one JSON line on stdout.\n\n"
           "physics (defaults of the reference code):\n"
           "  -s H               kernel radius h (%g)\n"
           "  -t DT              time step (%g)\n"
           "  -d RHO0            reference density (%g)\n"
           "  -k K               bulk modulus (%g)\n"
           "  -v MU              viscosity (%g)\n"
           "  -g G               gravity along -y (%g)\n"
           "  --effects LIST     comma list of gravity,pressure,viscosity,walls, or all, or none "
           "(all)\n"
           "  --mass M           particle mass (default: normalised so densities best match rho0)\n"
           "run length:\n"
           "  -F FRAMES          frames (400)\n"
           "  -f STEPS           steps per frame (100)\n"
           "  --steps N          timed steps, overriding FRAMES * STEPS\n"
           "  --warmup W         untimed steps before the timed ones (0)\n"
           "initial state (default: the reference dam break, --box 0,0,0.5,0.5):\n"
           "  --in FILE.npy      read particles (id <u4, x y vx vy rho as <f4 or <f8; ids 0..n-1)\n"
           "  --box X0,Y0,X1,Y1  fill grid points with X0 <= x < X1, Y0 <= y < Y1 (repeatable)\n"
           "  --circle CX,CY,R   fill grid points with |p - c| < R (repeatable)\n"
           "  --spacing-factor S grid spacing h/S for the fill, points at (i h/S, j h/S) (1.3)\n"
           "outputs (written to a temporary name, renamed when complete):\n"
           "  --out FILE.npy     final state, in id order\n"
           "  --frames FILE.npy  initial state and one frame every STEPS steps, warm-up included:\n"
           "                     shape (1 + (warmup + steps)/STEPS, n)\n"
           "  --forces-out FILE.npy  rho and a of the initial state (id <u4, rho, ax, ay)\n"
           "  --init-only        fill, normalise the mass, compute rho, write --out; no steps\n"
           "execution:\n"
           "  --variant NAME     variant to run (naive); see --list-variants\n"
           "  --threads N        OpenMP threads, for the parallel variants (1)\n"
           "  --sort-every K     steps between re-sorts of the particles by bin, sorted variants "
           "(200)\n"
           "  --list-variants    print the variants, one per line: name<TAB>description\n"
           "  --help             this text\n\n"
           "Exit status: 0 ok; 1 bad input (one line on stderr); 3 the run went unstable (the JSON\n"
           "line names the problem, the step and the particle id).\n"
           "JSON keys: variant parallel precision n steps threads dt h rho0 k mu g mass effects warmup_steps\n"
           "seconds phases{prepare,density,accel,integrate}\n"
           "ns_per_particle_step kinetic_energy potential_energy momentum centre_of_mass\n"
           "max_abs_density_deviation coincident_pairs pair_candidates pair_interactions status failed_step failed_particle time "
           "build\n",
           d.h, d.dt, d.rho0, d.k, d.mu, d.g);
}

static double parse_number(const char *flag, const char *text)
{
    char *end;
    errno = 0;
    const double value = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE || !isfinite(value))
        fail("%s expects a number, got '%s'", flag, text);
    return value;
}

static double parse_positive(const char *flag, const char *text)
{
    const double value = parse_number(flag, text);
    if (value <= 0)
        fail("%s must be positive, got %s", flag, text);
    return value;
}

static double parse_non_negative(const char *flag, const char *text)
{
    const double value = parse_number(flag, text);
    if (value < 0)
        fail("%s must not be negative, got %s", flag, text);
    return value;
}

static long long parse_non_negative_count(const char *flag, const char *text)
{
    char *end;
    errno = 0;
    const long long value = strtoll(text, &end, 10);
    if (end == text || *end != '\0' || errno == ERANGE)
        fail("%s expects a whole number, got '%s'", flag, text);
    if (value < 0)
        fail("%s must not be negative, got %s", flag, text);
    return value;
}

static long long parse_count(const char *flag, const char *text)
{
    const long long value = parse_non_negative_count(flag, text);
    if (value == 0)
        fail("%s must be positive, got %s", flag, text);
    return value;
}

/* "A,B,C" into count numbers. */
static void parse_list(const char *flag, const char *text, double *values, int count)
{
    const char *start = text;
    for (int i = 0; i < count; ++i) {
        char *end;
        errno = 0;
        values[i] = strtod(start, &end);
        const char expected = i + 1 < count ? ',' : '\0';
        if (end == start || *end != expected || errno == ERANGE || !isfinite(values[i]))
            fail("%s expects %d comma-separated numbers, got '%s'", flag, count, text);
        start = end + 1;
    }
}

static void add_region(options *o, sph_region region)
{
    sph_region *grown = realloc(o->regions, (o->region_count + 1) * sizeof *grown);
    if (!grown)
        fail("out of memory");
    o->regions = grown;
    o->regions[o->region_count++] = region;
}

static sph_region parse_box(const char *text)
{
    double v[4];
    parse_list("--box", text, v, 4);
    if (v[2] <= v[0] || v[3] <= v[1])
        fail("--box %s is empty: it needs X0 < X1 and Y0 < Y1", text);
    sph_region r = {.kind = SPH_REGION_BOX, .a = {v[0], v[1]}, .b = {v[2], v[3]}};
    return r;
}

static sph_region parse_circle(const char *text)
{
    double v[3];
    parse_list("--circle", text, v, 3);
    if (v[2] <= 0)
        fail("--circle %s is empty: its radius must be positive", text);
    sph_region r = {.kind = SPH_REGION_CIRCLE, .a = {v[0], v[1]}, .b = {v[2], 0}};
    return r;
}

static void list_variants(void)
{
    for (size_t i = 0; i < sph_variant_count(); ++i)
        printf("%s\t%s\n", sph_variant_at(i)->name, sph_variant_at(i)->description);
}

/* Flags that take a value; a flag's value is the next argument or follows '='. */
static const char *const valued_flags[] = {
    "-s", "-t", "-F", "-f", "-d", "-k", "-v", "-g", "--variant", "--in", "--box", "--circle",
    "--spacing-factor", "--steps", "--out", "--frames", "--forces-out", "--effects",
    "--threads", "--mass", "--sort-every", "--warmup", NULL};

static int takes_value(const char *flag)
{
    for (int i = 0; valued_flags[i]; ++i)
        if (strcmp(valued_flags[i], flag) == 0)
            return 1;
    return 0;
}

static void apply_flag(options *o, const char *flag, const char *value)
{
    if (strcmp(flag, "-s") == 0)
        o->params.h = parse_positive(flag, value);
    else if (strcmp(flag, "-t") == 0)
        o->params.dt = parse_positive(flag, value);
    else if (strcmp(flag, "-F") == 0)
        o->frames = parse_count(flag, value);
    else if (strcmp(flag, "-f") == 0)
        o->steps_per_frame = parse_count(flag, value);
    else if (strcmp(flag, "-d") == 0)
        o->params.rho0 = parse_positive(flag, value);
    else if (strcmp(flag, "-k") == 0)
        o->params.k = parse_non_negative(flag, value);
    else if (strcmp(flag, "-v") == 0)
        o->params.mu = parse_non_negative(flag, value);
    else if (strcmp(flag, "-g") == 0)
        o->params.g = parse_number(flag, value);
    else if (strcmp(flag, "--variant") == 0)
        o->variant = value;
    else if (strcmp(flag, "--in") == 0)
        o->in = value;
    else if (strcmp(flag, "--box") == 0)
        add_region(o, parse_box(value));
    else if (strcmp(flag, "--circle") == 0)
        add_region(o, parse_circle(value));
    else if (strcmp(flag, "--spacing-factor") == 0)
        o->spacing_factor = parse_positive(flag, value);
    else if (strcmp(flag, "--steps") == 0)
        o->steps = parse_count(flag, value);
    else if (strcmp(flag, "--warmup") == 0)
        o->warmup = parse_non_negative_count(flag, value);
    else if (strcmp(flag, "--out") == 0)
        o->out = value;
    else if (strcmp(flag, "--frames") == 0)
        o->frames_path = value;
    else if (strcmp(flag, "--forces-out") == 0)
        o->forces_path = value;
    else if (strcmp(flag, "--threads") == 0)
        o->threads = parse_count(flag, value);
    else if (strcmp(flag, "--sort-every") == 0)
        o->sort_every = parse_count(flag, value);
    else if (strcmp(flag, "--mass") == 0)
        o->mass = parse_positive(flag, value);
    else if (strcmp(flag, "--effects") == 0) {
        char bad[64];
        if (sph_parse_effects(value, &o->effects, bad, sizeof bad) != 0)
            fail("unknown effect '%s' in --effects %s (known: gravity, pressure, viscosity, "
                 "walls, all, none)",
                 bad, value);
    }
}

static options parse_options(int argc, char **argv)
{
    options o = {.params = sph_default_params(), .frames = 400, .steps_per_frame = 100,
                 .variant = "naive", .spacing_factor = 1.3, .effects = SPH_ALL_EFFECTS,
                 .threads = 1, .sort_every = 200};
    for (int i = 1; i < argc; ++i) {
        char flag[64];
        const char *arg = argv[i];
        const char *equals = strncmp(arg, "--", 2) == 0 ? strchr(arg, '=') : NULL;
        const char *value = NULL;
        snprintf(flag, sizeof flag, "%.*s", equals ? (int)(equals - arg) : (int)strlen(arg), arg);
        if (strcmp(flag, "--help") == 0 || strcmp(flag, "-h") == 0) {
            print_help();
            exit(0);
        }
        if (strcmp(flag, "--list-variants") == 0) {
            list_variants();
            exit(0);
        }
        if (strcmp(flag, "--init-only") == 0) {
            o.init_only = 1;
            continue;
        }
        if (!takes_value(flag)) {
            if (arg[0] == '-')
                fail("unknown flag '%s' (see --help)", flag);
            fail("unexpected argument '%s' (see --help)", arg);
        }
        if (equals)
            value = equals + 1;
        else if (i + 1 < argc)
            value = argv[++i];
        else
            fail("%s needs a value", flag);
        apply_flag(&o, flag, value);
    }
    if (o.threads > INT_MAX)
        fail("--threads %lld is too large", o.threads);
    if (!o.steps) {
        if (o.frames > LLONG_MAX / o.steps_per_frame)
            fail("-F %lld times -f %lld steps is too many", o.frames, o.steps_per_frame);
        o.steps = o.frames * o.steps_per_frame;
    }
    if (o.warmup > LLONG_MAX - o.steps)
        fail("--warmup %lld plus %lld steps is too many", o.warmup, o.steps);
    if (o.in && o.region_count)
        fail("--in and --box/--circle both give the initial state; use one");
    return o;
}

/* ---- the run ---- */

static sph_state *initial_state(options *o)
{
    char err[SPH_ERROR_SIZE];
    sph_state *s;
    if (o->in) {
        s = sph_read_particles(o->in, o->params, o->effects, err);
        if (!s)
            fail("%s", err);
        return s;
    }
    if (!o->region_count)
        add_region(o, sph_reference_dam_break());
    size_t n = 0;
    s = sph_fill_regions(o->regions, o->region_count, o->spacing_factor, o->params, o->effects,
                         &n);
    if (!s && n == 0)
        fail("the fluid regions hold no grid point at spacing h/%g = %g", o->spacing_factor,
             o->params.h / o->spacing_factor);
    if (!s && n == SIZE_MAX)
        fail("the fluid regions span more grid points at spacing h/%g = %g than 32-bit ids "
             "can number",
             o->spacing_factor, o->params.h / o->spacing_factor);
    if (!s)
        fail("out of memory filling the fluid regions");
    return s;
}

static void check_outputs(const options *o)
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
    const sph_stability stability = sph_check_stability(s, &id);
    if (stability == SPH_ESCAPED) {
        const sph_particle *p = s->particles;
        for (size_t i = 0; i < s->n; ++i)
            if (p[i].id == id)
                fail("particle %u at (%g, %g) starts outside the box [%g, %g]^2 with walls on",
                     id, (double)p[i].x, (double)p[i].y, SPH_BOX_MIN, SPH_BOX_MAX);
    }
}

/* Seconds of the timed steps in each phase of a step. */
typedef struct phase_seconds {
    double prepare;   /* binning and sorting (variant->prepare) */
    double density;   /* variant->density */
    double accel;     /* variant->accel */
    double integrate; /* leapfrog, walls and the stability check */
} phase_seconds;

typedef struct run_result {
    long long steps_done; /* timed steps done (after the warm-up) */
    long long warmup_done;
    double seconds;       /* sum of the phases */
    phase_seconds phases;
    sph_pair_counts timed_pairs_start; /* s->pairs when the timed steps began */
    sph_stability stability;
    long long failed_step;
    uint32_t failed_particle;
} run_result;

typedef struct force_snapshot {
    real *values; /* rho, ax, ay per particle, by id */
} force_snapshot;

static void take_snapshot(force_snapshot *snapshot, const sph_state *s)
{
    snapshot->values = malloc(3 * s->n * sizeof *snapshot->values);
    if (!snapshot->values)
        fail("out of memory keeping the initial forces");
    /* By id: a sorting variant may reorder the particles before the end. */
    for (size_t i = 0; i < s->n; ++i) {
        const size_t id = s->particles[i].id;
        snapshot->values[3 * id] = s->particles[i].rho;
        snapshot->values[3 * id + 1] = s->particles[i].ax;
        snapshot->values[3 * id + 2] = s->particles[i].ay;
    }
}

/* Writes the snapshot through a state whose rho and a are the snapshot's. */
static void write_snapshot(const char *path, const force_snapshot *snapshot, const sph_state *s)
{
    sph_state copy = *s;
    copy.particles = malloc(s->n * sizeof *copy.particles);
    if (!copy.particles)
        fail("out of memory writing %s", path);
    for (size_t i = 0; i < s->n; ++i) {
        const size_t id = s->particles[i].id;
        copy.particles[i] = s->particles[i];
        copy.particles[i].rho = snapshot->values[3 * id];
        copy.particles[i].ax = snapshot->values[3 * id + 1];
        copy.particles[i].ay = snapshot->values[3 * id + 2];
    }
    char err[SPH_ERROR_SIZE];
    const int status = sph_write_forces(path, &copy, err);
    free(copy.particles);
    if (status != 0)
        fail("%s", err);
}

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
 * stability check, each phase timed into *phases. */
static sph_stability one_step(sph_state *s, const sph_variant *variant, void *workspace,
                              long long step, force_snapshot *snapshot, phase_seconds *phases,
                              uint32_t *failed_particle)
{
    double t0 = sph_seconds_now();
    if (variant->prepare)
        variant->prepare(s, workspace);
    const double t1 = sph_seconds_now();
    variant->density(s, workspace);
    const double t2 = sph_seconds_now();
    variant->accel(s, workspace);
    const double t3 = sph_seconds_now();
    phases->prepare += t1 - t0;
    phases->density += t2 - t1;
    phases->accel += t3 - t2;
    if (step == 1 && snapshot)
        take_snapshot(snapshot, s);
    t0 = sph_seconds_now();
    if (step == 1)
        sph_leapfrog_start(s);
    else
        sph_leapfrog_step(s);
    const sph_stability stability = sph_check_stability(s, failed_particle);
    phases->integrate += sph_seconds_now() - t0;
    return stability;
}

/* The step loop: o->warmup untimed steps, then o->steps timed ones. Frame
 * writing and the force snapshot are outside the timers. */
static run_result run_steps(sph_state *s, const sph_variant *variant, void *workspace,
                            const options *o, sph_frames_writer *frames, force_snapshot *snapshot)
{
    run_result r = {0};
    const int progress = isatty(STDERR_FILENO);
    double last_report = sph_seconds_now();
    char err[SPH_ERROR_SIZE];
    const long long total = o->warmup + o->steps;
    phase_seconds warmup = {0};
    for (long long step = 1; step <= total; ++step) {
        const int timed = step > o->warmup;
        if (step == o->warmup + 1)
            r.timed_pairs_start = s->pairs;
        r.stability = one_step(s, variant, workspace, step, snapshot,
                               timed ? &r.phases : &warmup, &r.failed_particle);
        if (timed)
            ++r.steps_done;
        else
            ++r.warmup_done;
        if (r.stability != SPH_STABLE) {
            r.failed_step = step;
            break;
        }
        if (frames && step % o->steps_per_frame == 0 && sph_frames_append(frames, s, err) != 0) {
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

/* ---- the JSON line ---- */

static void json_number(const char *key, double value, int last)
{
    if (isfinite(value))
        printf("\"%s\": %.17g%s", key, value, last ? "" : ", ");
    else
        printf("\"%s\": null%s", key, last ? "" : ", ");
}

static void json_pair(const char *key, const double value[2])
{
    printf("\"%s\": [", key);
    for (int i = 0; i < 2; ++i) {
        if (isfinite(value[i]))
            printf("%.17g", value[i]);
        else
            printf("null");
        printf(i ? "], " : ", ");
    }
}

static void print_json(const options *o, const sph_variant *variant, const sph_state *s,
                       const run_result *r)
{
    const sph_observables obs = sph_observe(s);
    const double particle_steps = (double)s->n * (double)r->steps_done;
    printf("{\"variant\": \"%s\", \"parallel\": %s, \"precision\": \"%s\", \"n\": %zu, "
           "\"steps\": %lld, \"threads\": %lld, ",
           o->variant, variant->parallel ? "true" : "false", SPH_PRECISION, s->n, r->steps_done,
           o->threads);
    json_number("dt", s->params.dt, 0);
    json_number("h", s->params.h, 0);
    json_number("rho0", s->params.rho0, 0);
    json_number("k", s->params.k, 0);
    json_number("mu", s->params.mu, 0);
    json_number("g", s->params.g, 0);
    json_number("mass", s->mass, 0);
    printf("\"effects\": [");
    int first = 1;
    for (unsigned bit = 1; bit <= SPH_WALLS; bit <<= 1) {
        if (s->effects & bit) {
            printf("%s\"%s\"", first ? "" : ", ", sph_effect_name(bit));
            first = 0;
        }
    }
    printf("], ");
    printf("\"warmup_steps\": %lld, ", r->warmup_done);
    json_number("seconds", r->seconds, 0);
    printf("\"phases\": {");
    json_number("prepare", r->phases.prepare, 0);
    json_number("density", r->phases.density, 0);
    json_number("accel", r->phases.accel, 0);
    json_number("integrate", r->phases.integrate, 1);
    printf("}, ");
    json_number("ns_per_particle_step",
                particle_steps > 0 ? 1e9 * r->seconds / particle_steps : 0, 0);
    json_number("kinetic_energy", obs.kinetic_energy, 0);
    json_number("potential_energy", obs.potential_energy, 0);
    json_pair("momentum", obs.momentum);
    json_pair("centre_of_mass", obs.centre_of_mass);
    json_number("max_abs_density_deviation", obs.max_abs_density_deviation, 0);
    printf("\"coincident_pairs\": %lld, \"pair_candidates\": %lld, \"pair_interactions\": %lld, "
           "\"status\": \"%s\", ",
           s->pairs.coincident, s->pairs.candidates - r->timed_pairs_start.candidates,
           s->pairs.interactions - r->timed_pairs_start.interactions,
           sph_stability_name(r->stability));
    if (r->stability == SPH_STABLE)
        printf("\"failed_step\": null, \"failed_particle\": null, ");
    else
        printf("\"failed_step\": %lld, \"failed_particle\": %u, ", r->failed_step,
               r->failed_particle);
    json_number("time", s->time, 0);
    printf("\"build\": {\"compiler\": \"%s\", \"flags\": \"%s\"}}\n", SPH_COMPILER, SPH_CFLAGS);
    fflush(stdout);
}

int main(int argc, char **argv)
{
    options o = parse_options(argc, argv);
    const sph_variant *variant = sph_variant_find(o.variant);
    if (!variant)
        fail("unknown variant '%s' (see --list-variants)", o.variant);
    check_outputs(&o);
    omp_set_num_threads((int)o.threads);

    sph_state *s = initial_state(&o);
    s->threads = (int)o.threads;
    s->parallel_integrator = variant->parallel && o.threads > 1;
    s->sort_every = o.sort_every;
    check_initial_state(s);
    int ok = 1;
    void *workspace = variant->create ? variant->create(s, &ok) : NULL;
    if (!ok)
        fail("out of memory creating the %s workspace for %zu particles", variant->name, s->n);
    if (o.mass > 0)
        s->mass = (real)o.mass;
    else
        sph_normalize_mass(s, variant, workspace);

    char err[SPH_ERROR_SIZE];
    run_result r = {0};
    r.timed_pairs_start = s->pairs;
    if (o.init_only) {
        if (variant->prepare)
            variant->prepare(s, workspace);
        variant->density(s, workspace);
        r.timed_pairs_start = s->pairs; /* no timed steps: no timed pairs */
        if (o.out && sph_write_particles(o.out, s, err) != 0)
            fail("%s", err);
        print_json(&o, variant, s, &r);
    } else {
        sph_frames_writer *frames = NULL;
        if (o.frames_path) {
            frames = sph_frames_open(o.frames_path, s->n,
                                     1 + (size_t)((o.warmup + o.steps) / o.steps_per_frame), err);
            if (!frames || sph_frames_append(frames, s, err) != 0) {
                sph_frames_abort(frames);
                fail("%s", err);
            }
        }
        force_snapshot snapshot = {0};
        r = run_steps(s, variant, workspace, &o, frames, o.forces_path ? &snapshot : NULL);
        if (r.stability != SPH_STABLE) {
            sph_frames_abort(frames);
            print_json(&o, variant, s, &r);
            fprintf(stderr, "sph: unstable: %s at step %lld, particle %u\n",
                    r.stability == SPH_NON_FINITE ? "non-finite value"
                                                  : "particle outside the box",
                    r.failed_step, r.failed_particle);
            return EXIT_UNSTABLE;
        }
        if (frames && sph_frames_commit(frames, err) != 0)
            fail("%s", err);
        if (o.forces_path)
            write_snapshot(o.forces_path, &snapshot, s);
        if (o.out && sph_write_particles(o.out, s, err) != 0)
            fail("%s", err);
        free(snapshot.values);
        print_json(&o, variant, s, &r);
    }
    if (variant->destroy)
        variant->destroy(workspace);
    sph_state_free(s);
    free(o.regions);
    return 0;
}
