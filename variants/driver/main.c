/* bin/sph: runs one variant on one initial state and prints one JSON line
 * (the figure of merit, ns per particle-step, and a self-check of
 * observables). This file holds the set-up, the timed step loop and the exit
 * codes; the flags are one table in options.c, the JSON line is record.c.
 * Messages and progress go to stderr. */
#include <math.h>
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
#include "core/wcsph.h"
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

/* PATH with its folder resolved (symbolic links and .. followed), so that
 * two spellings of one file compare equal; NULL when the folder is missing. */
static char *resolved_path(const char *path)
{
    const char *slash = strrchr(path, '/');
    char *folder = slash ? strndup(path, (size_t)(slash - path) + 1) : strdup(".");
    char *real_folder = folder ? realpath(folder, NULL) : NULL;
    free(folder);
    if (!real_folder)
        return NULL;
    const char *base = slash ? slash + 1 : path;
    char *joined = malloc(strlen(real_folder) + strlen(base) + 2);
    if (joined)
        sprintf(joined, "%s/%s", real_folder, base);
    free(real_folder);
    return joined;
}

/* Every output can be written, and no two outputs are one file. */
static void check_outputs(const sph_options *o)
{
    const char *paths[] = {o->out, o->frames_path, o->forces_path};
    const char *names[] = {"--out", "--frames", "--forces-out"};
    enum { OUTPUTS = sizeof paths / sizeof paths[0] };
    char err[SPH_ERROR_SIZE];
    char *resolved[OUTPUTS] = {NULL};
    for (size_t i = 0; i < OUTPUTS; ++i) {
        if (!paths[i])
            continue;
        if (sph_check_writable(paths[i], err) != 0)
            fail("%s", err);
        resolved[i] = resolved_path(paths[i]);
        for (size_t j = 0; j < i; ++j)
            if (resolved[i] && resolved[j] && strcmp(resolved[i], resolved[j]) == 0)
                fail("%s and %s are both %s; each output needs its own file", names[j], names[i],
                     paths[i]);
    }
    for (size_t i = 0; i < OUTPUTS; ++i)
        free(resolved[i]);
}

/* With walls every fluid particle starts inside the box; with boundary
 * particles strictly inside their first layers (core/wcsph.h), so that a
 * state a run with them wrote, its fluid pressed a little past the box,
 * restarts, and no fluid particle sits on a boundary particle. */
static void check_initial_state(const sph_state *s, double spacing)
{
    if (!(s->effects & (SPH_WALLS | SPH_BOUNDARY_PARTICLES)))
        return;
    const int walls = (s->effects & SPH_WALLS) != 0;
    double low = SPH_BOX_MIN, high = SPH_BOX_MAX;
    if (!walls)
        sph_boundary_limits(spacing, &low, &high);
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        const int inside = walls ? p->x >= low && p->x <= high && p->y >= low && p->y <= high
                                 : p->x > low && p->x < high && p->y > low && p->y < high;
        if (p->id < s->fluid_count && !inside)
            fail("particle %u at (%g, %g) starts outside the box [%g, %g]^2 with %s on", p->id,
                 (double)p->x, (double)p->y, SPH_BOX_MIN, SPH_BOX_MAX,
                 walls ? "walls" : "boundary particles (it must lie inside their first layer)");
    }
}

/* The wcsph scheme's start (docs/design.md section 2b): mass rho0 dx^2, the
 * speed of sound, hydrostatic densities for a fill (a file's own
 * densities otherwise), and the boundary particles. */
static void set_up_wcsph(sph_state *s, const sph_options *o)
{
    const double spacing = o->params.h / o->spacing_factor;
    s->mass = (real)(o->mass > 0 ? o->mass : o->params.rho0 * spacing * spacing);
    const sph_fluid_column column = sph_fluid_column_of(s, spacing);
    if (s->params.c0 == 0) {
        s->params.c0 = sph_default_sound_speed(s, spacing);
        /* c0 is read by the pair terms and the CFL step only (and by the
         * hydrostatic start, which needs no c0 without gravity). */
        if (!(s->params.c0 > 0) && !o->init_only && (sph_needs_pairs(s) || s->params.cfl > 0))
            fail("the wcsph scheme needs --c0 here: its default 10 sqrt(g H) is 0 without "
                 "gravity");
    }
    if (o->in) {
        for (size_t i = 0; i < s->n; ++i)
            if (!(s->particles[i].rho > 0))
                fail("%s: particle %u has rho %g; the wcsph scheme starts from the file's "
                     "densities, which must be positive",
                     o->in, s->particles[i].id, (double)s->particles[i].rho);
    } else {
        sph_hydrostatic_density(s, column.top, 0);
    }
    if (s->effects & SPH_BOUNDARY_PARTICLES) {
        if (!(spacing < o->params.h))
            fail("boundary particles need a fill spacing below h: --spacing-factor %g gives "
                 "h/S = %g >= h = %g, and no layer would be within reach of the fluid",
                 o->spacing_factor, spacing, o->params.h);
        if (sph_add_boundary_particles(s, spacing) != 0)
            fail("out of memory (or past 32-bit ids) adding the boundary particles");
        sph_hydrostatic_density(s, column.top, (uint32_t)s->fluid_count);
    }
}

/* A fixed dt beyond the explicit scheme's limits: a wave (c = c0 under
 * wcsph, sqrt(k) under the reference's p = k (rho - rho0)) or the fastest
 * particle crossing more than the smoothing length h/2 in one step. A
 * warning, not a stop: the run then usually ends at the energy guard or the
 * escape check, and a user probing the limit sees it coming. */
static void warn_beyond_courant(const sph_state *s)
{
    if (s->params.cfl > 0)
        return;
    const double l = s->params.h / 2, dt = s->params.dt;
    if (s->effects & SPH_PRESSURE) {
        const int wcsph = s->params.scheme == SPH_SCHEME_WCSPH;
        const double c = wcsph ? s->params.c0 : sqrt(s->params.k);
        if (c * dt > l)
            fprintf(stderr,
                    "sph: warning: dt = %g is beyond the acoustic limit: c dt / (h/2) = %.3g > 1 "
                    "(c = %s = %g); expect a blow-up; use --dt %.3g or less%s\n",
                    dt, c * dt / l, wcsph ? "c0" : "sqrt(k)", c, 0.25 * l / c,
                    wcsph ? " or --cfl 0.2" : "");
    }
    const sph_particle *fastest = &s->particles[0];
    double speed = 0;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        const double v = sqrt((double)p->vx * p->vx + (double)p->vy * p->vy);
        if (p->id < s->fluid_count && v > speed) {
            speed = v;
            fastest = p;
        }
    }
    if (speed * dt > l)
        fprintf(stderr,
                "sph: warning: particle %u moves %.3g smoothing lengths (h/2) in one step of dt = "
                "%g; it can pass through its neighbours and the walls\n",
                fastest->id, speed * dt / l, dt);
}

/* ---- the step loop ---- */

/* What every step works on. */
typedef struct simulation {
    sph_state *s;
    const sph_variant *variant;
    void *workspace;
    int parallel_integrator;
} simulation;

/* The run's length and clock: a number of steps, or (--time) a simulated
 * time T with frames every T/FRAMES, each step's dt shortened where it
 * would pass the next of those times so that the run lands on them. */
typedef struct run_clock {
    long long warmup, steps;  /* steps mode: warm-up and timed steps */
    double end;               /* time mode: T (0 in steps mode) */
    long long frames;         /* time mode: frames after the initial one (0: none written) */
    long long next_frame;     /* time mode: the next frame time's index, 1..frames */
    double first_cfl_dt;      /* the first step's adaptive dt */
} run_clock;

/* The time the next step must not pass; time mode only. */
static double next_target(const run_clock *clock)
{
    if (clock->frames == 0 || clock->next_frame >= clock->frames)
        return clock->end;
    return (double)clock->next_frame * clock->end / (double)clock->frames;
}

static int run_finished(const run_clock *clock, const sph_state *s, long long steps_taken)
{
    if (clock->end > 0)
        return s->time >= clock->end;
    return steps_taken >= clock->warmup + clock->steps;
}

/* dt values of the steps, for min / median / max. */
typedef struct dt_log {
    double *values;
    size_t count, capacity;
} dt_log;

static void dt_log_add(dt_log *log, double dt)
{
    if (log->count == log->capacity) {
        const size_t capacity = log->capacity ? 2 * log->capacity : 1024;
        double *grown = realloc(log->values, capacity * sizeof *grown);
        if (!grown)
            fail("out of memory logging the time steps");
        log->values = grown;
        log->capacity = capacity;
    }
    log->values[log->count++] = dt;
}

static int compare_doubles(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void dt_log_summarise(dt_log *log, sph_run_result *r)
{
    if (log->count) {
        qsort(log->values, log->count, sizeof *log->values, compare_doubles);
        const size_t mid = log->count / 2;
        r->dt_min = log->values[0];
        r->dt_max = log->values[log->count - 1];
        r->dt_median = log->count % 2 ? log->values[mid]
                                      : (log->values[mid - 1] + log->values[mid]) / 2;
    }
    free(log->values);
    log->values = NULL;
}

static void report_progress(const run_clock *clock, const sph_state *s, long long step,
                            double *last_report)
{
    const double now = sph_seconds_now();
    if (now - *last_report < 1.0)
        return;
    *last_report = now;
    if (clock->end > 0)
        fprintf(stderr, "\rsph: step %lld, t = %.4g of %g (%.0f%%)", step, s->time, clock->end,
                100.0 * s->time / clock->end);
    else
        fprintf(stderr, "\rsph: step %lld/%lld (%.0f%%)", step, clock->warmup + clock->steps,
                100.0 * step / (clock->warmup + clock->steps));
    fflush(stderr);
}

/* The fluid particle with the largest acceleration: the one a collapsing
 * adaptive dt is limited by. */
static uint32_t fastest_accelerating(const sph_state *s)
{
    double largest = -1;
    uint32_t id = 0;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        const double a2 = (double)p->ax * p->ax + (double)p->ay * p->ay;
        if (p->id < s->fluid_count && a2 > largest) {
            largest = a2;
            id = p->id;
        }
    }
    return id;
}

/* This step's dt: fixed, or the CFL's (logged in *dts as chosen); with
 * --time shortened to land on the next frame time or T (*landing then says
 * where). SPH_DT_COLLAPSE when the adaptive dt has fallen below
 * SPH_DT_COLLAPSE_RATIO of the first. */
static sph_stability choose_dt(const simulation *sim, const sph_options *o, run_clock *clock,
                               long long step, double *landing, dt_log *dts,
                               uint32_t *failed_particle)
{
    sph_state *s = sim->s;
    double dt = o->params.dt;
    if (s->params.cfl > 0) {
        dt = sph_cfl_dt(s, sim->parallel_integrator);
        if (step == 1)
            clock->first_cfl_dt = dt;
        if (!(dt >= SPH_DT_COLLAPSE_RATIO * clock->first_cfl_dt)) {
            *failed_particle = fastest_accelerating(s);
            return SPH_DT_COLLAPSE;
        }
    }
    dt_log_add(dts, dt);
    *landing = -1;
    if (clock->end > 0) {
        const double target = next_target(clock);
        /* A step within round-off of the target lands on it, never leaving a sliver. */
        if (target - s->time <= dt * (1 + 1e-9)) {
            dt = target - s->time;
            *landing = target;
        }
    }
    s->params.dt = dt;
    return SPH_STABLE;
}

/* One step: forces (each phase doing only what the scheme and effects
 * read, core/variant.h), the dt, leapfrog (the start variant on step 1),
 * walls and the stability check, each phase timed into *phases. The force
 * snapshot is taken outside the timers. */
static sph_stability one_step(const simulation *sim, const sph_options *o, run_clock *clock,
                              long long step, sph_force_snapshot *snapshot,
                              sph_phase_seconds *phases, double *landing, dt_log *dts,
                              uint32_t *failed_particle)
{
    sph_state *s = sim->s;
    double t0 = sph_seconds_now();
    sph_phase_prepare(sim->variant, s, sim->workspace);
    const double t1 = sph_seconds_now();
    sph_phase_density(sim->variant, s, sim->workspace);
    const double t2 = sph_seconds_now();
    sph_phase_accel(sim->variant, s, sim->workspace, sim->parallel_integrator);
    const double t3 = sph_seconds_now();
    phases->prepare += t1 - t0;
    phases->density += t2 - t1;
    phases->accel += t3 - t2;
    if (step == 1 && snapshot && sph_snapshot_take(snapshot, s) != 0)
        fail("out of memory keeping the initial forces");
    t0 = sph_seconds_now();
    sph_stability stability = choose_dt(sim, o, clock, step, landing, dts, failed_particle);
    if (stability == SPH_STABLE) {
        if (step == 1)
            stability = sph_leapfrog_start(s, sim->parallel_integrator, failed_particle);
        else
            stability = sph_leapfrog_step(s, sim->parallel_integrator, failed_particle);
        if (*landing >= 0)
            s->time = *landing;
    }
    phases->integrate += sph_seconds_now() - t0;
    return stability;
}

/* Whether this step's end is a frame: every STEPS steps, or (--time) on
 * landing at a frame time. */
static int frame_due(run_clock *clock, const sph_options *o, long long step, double landing)
{
    if (clock->end == 0)
        return step % o->steps_per_frame == 0;
    if (landing < 0 || clock->frames == 0 || clock->next_frame > clock->frames)
        return 0;
    ++clock->next_frame;
    return 1;
}

/* The energy guard (--energy-limit F): every ENERGY_CHECK_EVERY steps and
 * at the last, the total energy (sph_guard_energy; gravitational energy from
 * the floor of the box, or from the lowest particle without walls) must
 * stay below F E0 + M (c/10)^2 / 2: F times that of the initial state, plus,
 * with pressure on, the kinetic energy of the whole fluid moving at Mach 0.1
 * (c = c0, or sqrt(k) for the reference's p = k (rho - rho0)), the speed a
 * weakly compressible scheme assumes it stays below. That allowance covers
 * energy no sum counts: the reference scheme's summation density falls short
 * at a free surface and sets a fluid at rest moving (blob.toml). Off when F
 * is 0 or the bound is 0 (no energy, no pressure). Outside the timers: an
 * O(n) sum, with a pow per particle under wcsph. */
enum { ENERGY_CHECK_EVERY = 16 };

typedef struct energy_guard {
    double limit, floor_y, bound;
} energy_guard;

static energy_guard energy_guard_of(const sph_state *s, double limit)
{
    energy_guard guard = {.limit = limit, .floor_y = SPH_BOX_MIN};
    if (!(s->effects & (SPH_WALLS | SPH_BOUNDARY_PARTICLES))) {
        guard.floor_y = INFINITY;
        for (size_t i = 0; i < s->n; ++i)
            if (s->particles[i].id < s->fluid_count)
                guard.floor_y = fmin(guard.floor_y, s->particles[i].y);
    }
    if (limit > 0) {
        const int wcsph = s->params.scheme == SPH_SCHEME_WCSPH;
        const double c = (s->effects & SPH_PRESSURE) ? (wcsph ? s->params.c0 : sqrt(s->params.k)) : 0;
        const double mach_speed = 0.1 * c;
        guard.bound = limit * sph_guard_energy(s, guard.floor_y) +
                      0.5 * (double)s->mass * (double)s->fluid_count * mach_speed * mach_speed;
    }
    return guard;
}

static sph_stability check_energy(const energy_guard *guard, const sph_state *s, long long step,
                                  int last, uint32_t *failed_particle)
{
    if (!(guard->bound > 0) || (step % ENERGY_CHECK_EVERY != 0 && !last))
        return SPH_STABLE;
    const double energy = sph_guard_energy(s, guard->floor_y);
    if (!isfinite(energy)) {
        *failed_particle = sph_fastest_particle(s);
        return SPH_NON_FINITE;
    }
    if (energy > guard->bound) {
        *failed_particle = sph_fastest_particle(s);
        return SPH_ENERGY_GROWTH;
    }
    return SPH_STABLE;
}

/* o->warmup untimed steps, then the timed ones (o->steps, or until --time);
 * frames are written outside the timers. */
static sph_run_result run_steps(const simulation *sim, const sph_options *o, run_clock *clock,
                                sph_frames_writer *frames, sph_force_snapshot *snapshot)
{
    sph_run_result r = {.fixed_dt = o->params.dt};
    const int progress = isatty(STDERR_FILENO);
    double last_report = sph_seconds_now();
    char err[SPH_ERROR_SIZE];
    sph_phase_seconds warmup = {0};
    dt_log dts = {0};
    energy_guard guard = energy_guard_of(sim->s, o->energy_limit);
    r.timed_pairs_start = sim->s->pairs;
    for (long long step = 1; !run_finished(clock, sim->s, step - 1); ++step) {
        const int timed = step > o->warmup;
        if (step == o->warmup + 1)
            r.timed_pairs_start = sim->s->pairs;
        double landing = -1;
        r.stability = one_step(sim, o, clock, step, snapshot, timed ? &r.phases : &warmup,
                               &landing, &dts, &r.failed_particle);
        if (r.stability == SPH_STABLE)
            r.stability = check_energy(&guard, sim->s, step, run_finished(clock, sim->s, step),
                                       &r.failed_particle);
        if (r.stability != SPH_STABLE) {
            r.failed_step = step;
            break;
        }
        ++*(timed ? &r.steps_done : &r.warmup_done);
        if (frames && frame_due(clock, o, step, landing) &&
            sph_frames_append(frames, sim->s, err) != 0) {
            sph_frames_abort(frames);
            fail("%s", err);
        }
        if (progress)
            report_progress(clock, sim->s, step, &last_report);
    }
    r.seconds = r.phases.prepare + r.phases.density + r.phases.accel + r.phases.integrate;
    dt_log_summarise(&dts, &r);
    if (progress)
        fputs("\r\033[K", stderr);
    return r;
}

/* The JSON line of a run that stopped, and its reason on stderr. */
static int stop_unstable(const simulation *sim, const sph_run_config *config,
                         const sph_run_result *r, const char *detail)
{
    static const char *const reasons[] = {
        [SPH_NON_FINITE] = "non-finite value",
        [SPH_ESCAPED] = "particle outside the box",
        [SPH_DT_COLLAPSE] = "the adaptive time step collapsed",
        [SPH_ENERGY_GROWTH] = "the total energy grew past its limit",
    };
    sph_print_record(stdout, sim->variant, config, sim->s, r);
    fprintf(stderr, "sph: unstable: %s at step %lld, particle %u%s\n", reasons[r->stability],
            r->failed_step, r->failed_particle, detail);
    return EXIT_UNSTABLE;
}

/* A state every later number of the JSON line can be made from: a finite,
 * positive mass, finite particles and finite observables. SPH_STABLE, or
 * the problem with *detail saying which. */
static sph_stability check_state(const sph_state *s, uint32_t *particle, const char **detail)
{
    *detail = "";
    if (!(isfinite((double)s->mass) && s->mass > 0)) {
        *particle = 0;
        *detail = " (the particle mass is not a finite positive number: h, rho0 or --mass "
                  "out of range)";
        return SPH_NON_FINITE;
    }
    const sph_stability stability = sph_check_stability(s, particle);
    if (stability != SPH_STABLE)
        return stability;
    const sph_observables observed = sph_observe(s);
    if (!sph_observables_finite(&observed)) {
        *particle = sph_fastest_particle(s);
        *detail = " (an energy, momentum or centre of mass is beyond the range of numbers)";
        return SPH_NON_FINITE;
    }
    return SPH_STABLE;
}

/* --init-only: the densities of the initial state (the reference's by
 * summation; the wcsph's are set already), checked, written; no steps. */
static int run_init_only(const simulation *sim, const sph_options *o,
                         const sph_run_config *config)
{
    char err[SPH_ERROR_SIZE];
    if (sim->s->params.scheme == SPH_SCHEME_REFERENCE)
        sph_compute_density(sim->variant, sim->s, sim->workspace);
    sph_run_result r = {.fixed_dt = o->params.dt};
    r.timed_pairs_start = sim->s->pairs;
    const char *detail;
    r.stability = check_state(sim->s, &r.failed_particle, &detail);
    if (r.stability != SPH_STABLE)
        return stop_unstable(sim, config, &r, detail);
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
    run_clock clock = {.warmup = o->warmup, .steps = o->steps, .end = o->time_end,
                       .frames = o->frames_path ? o->frames : 0, .next_frame = 1};
    if (o->frames_path) {
        const size_t count = 1 + (size_t)(o->time_end > 0 ? o->frames
                                                          : (o->warmup + o->steps) / o->steps_per_frame);
        frames = sph_frames_open(o->frames_path, sim->s->fluid_count, count, err);
        if (!frames || sph_frames_append(frames, sim->s, err) != 0) {
            sph_frames_abort(frames);
            fail("%s", err);
        }
    }
    sph_force_snapshot snapshot = {0};
    sph_run_result r = run_steps(sim, o, &clock, frames, o->forces_path ? &snapshot : NULL);
    char detail[160] = "";
    if (r.stability == SPH_DT_COLLAPSE)
        snprintf(detail, sizeof detail, " (dt below %g of the first step's %g)",
                 SPH_DT_COLLAPSE_RATIO, clock.first_cfl_dt);
    if (r.stability == SPH_ENERGY_GROWTH)
        snprintf(detail, sizeof detail,
                 " (above %g times its start plus the fluid's kinetic energy at Mach 0.1; "
                 "--energy-limit)",
                 o->energy_limit);
    uint32_t ignored;
    if (r.stability == SPH_NON_FINITE && sph_check_stability(sim->s, &ignored) == SPH_STABLE)
        snprintf(detail, sizeof detail, " (the total energy is beyond the range of numbers)");
    if (r.stability == SPH_STABLE) {
        const char *state_detail;
        r.stability = check_state(sim->s, &r.failed_particle, &state_detail);
        r.failed_step = r.warmup_done + r.steps_done;
        snprintf(detail, sizeof detail, "%s", state_detail);
    }
    if (r.stability != SPH_STABLE) {
        sph_frames_abort(frames);
        sph_snapshot_free(&snapshot);
        return stop_unstable(sim, config, &r, detail);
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
    check_initial_state(sim.s, o.params.h / o.spacing_factor);
    if (o.params.scheme == SPH_SCHEME_WCSPH)
        set_up_wcsph(sim.s, &o);
    int ok = 1;
    sim.workspace = sph_variant_create(variant, sim.s, &config, &ok);
    if (!ok)
        fail("out of memory creating the %s workspace for %zu particles", variant->name, sim.s->n);
    if (o.params.scheme == SPH_SCHEME_REFERENCE) {
        if (o.mass > 0)
            sim.s->mass = (real)o.mass;
        else
            sph_normalize_mass(sim.s, variant, sim.workspace);
    }

    int status;
    if (!o.init_only && !(isfinite((double)sim.s->mass) && sim.s->mass > 0)) {
        sph_run_result r = {.fixed_dt = o.params.dt, .stability = SPH_NON_FINITE};
        const char *detail;
        check_state(sim.s, &r.failed_particle, &detail);
        status = stop_unstable(&sim, &config, &r, detail);
    } else {
        if (!o.init_only)
            warn_beyond_courant(sim.s);
        status = o.init_only ? run_init_only(&sim, &o, &config) : run_simulation(&sim, &o, &config);
    }
    sph_variant_destroy(variant, sim.workspace);
    sph_state_free(sim.s);
    sph_options_free(&o);
    return status;
}
