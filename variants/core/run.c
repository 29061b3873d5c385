#include "run.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "effects.h"
#include "integrate.h"
#include "scheme.h"
#include "timer.h"
#include "wcsph.h"

/* ---- the clock ---- */

/* The run's length and clock: a number of steps, or a simulated time T with
 * frames every T/FRAMES, each step's dt shortened where it would pass the
 * next of those times so that the run lands on them. */
typedef struct run_clock {
    long long warmup, steps; /* steps mode */
    double end;              /* time mode: T (0 in steps mode) */
    long long frames;        /* time mode: frames after the initial one (0: none written) */
    long long next_frame;    /* time mode: the next frame time's index, 1..frames */
    long long steps_per_frame;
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

/* Whether this step's end is a frame: every STEPS steps, or (time mode) on
 * landing at a frame time. */
static int frame_due(run_clock *clock, long long step, double landing)
{
    if (clock->end == 0)
        return step % clock->steps_per_frame == 0;
    if (landing < 0 || clock->frames == 0 || clock->next_frame > clock->frames)
        return 0;
    ++clock->next_frame;
    return 1;
}

size_t sph_run_frame_count(const sph_run_plan *plan)
{
    if (plan->end > 0)
        return 1 + (size_t)plan->frames;
    return 1 + (size_t)((plan->warmup + plan->steps) / plan->steps_per_frame);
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

/* ---- the dt ---- */

/* dt values of the steps, for min / median / max. */
typedef struct dt_log {
    double *values;
    size_t count, capacity;
} dt_log;

static int dt_log_add(dt_log *log, double dt)
{
    if (log->count == log->capacity) {
        const size_t capacity = log->capacity ? 2 * log->capacity : 1024;
        double *grown = realloc(log->values, capacity * sizeof *grown);
        if (!grown)
            return -1;
        log->values = grown;
        log->capacity = capacity;
    }
    log->values[log->count++] = dt;
    return 0;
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

/* ---- the guards ---- */

/* A fixed dt beyond the explicit scheme's limits: a wave (at the scheme's
 * sound speed c) or the fastest particle crossing more than the smoothing
 * length h/2 in one step. A warning, not a stop: the run then usually ends
 * at the energy guard or the escape check, and a user probing the limit
 * sees it coming. */
static void warn_beyond_courant(const sph_state *s)
{
    if (s->params.cfl > 0)
        return;
    const sph_scheme_row *scheme = sph_scheme_of_state(s);
    const double l = s->params.h / 2, dt = s->params.dt;
    if (s->effects & SPH_PRESSURE) {
        const double c = scheme->sound_speed(&s->params);
        if (c * dt > l)
            fprintf(stderr,
                    "sph: warning: dt = %g is beyond the acoustic limit: c dt / (h/2) = %.3g > 1 "
                    "(c = %s = %g); expect a blow-up; use --dt %.3g or less%s\n",
                    dt, c * dt / l, scheme->sound_speed_name, c, 0.25 * l / c,
                    scheme->adaptive_dt ? " or --cfl 0.2" : "");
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

/* The energy guard (plan->energy_limit F): every ENERGY_CHECK_EVERY steps
 * and at the last, the total energy (sph_guard_energy; gravitational energy
 * from the floor of the box, or from the lowest particle without walls) must
 * stay below F E0 + M (c/10)^2 / 2: F times that of the initial state, plus,
 * with pressure on, the kinetic energy of the whole fluid moving at Mach 0.1
 * (c the scheme's sound speed), the speed a weakly compressible scheme
 * assumes it stays below. That allowance covers energy no sum counts: the
 * reference scheme's summation density falls short at a free surface and
 * sets a fluid at rest moving (blob.toml). Off when F is 0 or the bound is 0
 * (no energy, no pressure). Outside the timers: an O(n) sum, with a pow per
 * particle under Tait's equation of state. */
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
        const double c =
            (s->effects & SPH_PRESSURE) ? sph_scheme_of_state(s)->sound_speed(&s->params) : 0;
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

/* A state every later number of the JSON line can be made from: a finite,
 * positive mass, finite particles and finite observables. SPH_STABLE, or
 * the problem with r->detail saying which. */
static sph_stability check_state(const sph_state *s, sph_run_result *r)
{
    r->detail[0] = '\0';
    if (!(isfinite((double)s->mass) && s->mass > 0)) {
        r->failed_particle = 0;
        snprintf(r->detail, sizeof r->detail,
                 " (the particle mass is not a finite positive number: h, rho0 or --mass "
                 "out of range)");
        return SPH_NON_FINITE;
    }
    const sph_stability stability = sph_check_stability(s, &r->failed_particle);
    if (stability != SPH_STABLE)
        return stability;
    const sph_observables observed = sph_observe(s);
    if (!sph_observables_finite(&observed)) {
        r->failed_particle = sph_fastest_particle(s);
        snprintf(r->detail, sizeof r->detail,
                 " (an energy, momentum or centre of mass is beyond the range of numbers)");
        return SPH_NON_FINITE;
    }
    return SPH_STABLE;
}

/* ---- the steps ---- */

/* This step's dt: fixed, or the CFL's (logged in *dts as chosen); in time
 * mode shortened to land on the next frame time or T (*landing then says
 * where). SPH_DT_COLLAPSE when the adaptive dt has fallen below
 * SPH_DT_COLLAPSE_RATIO of the first. */
static sph_stability choose_dt(const sph_run_plan *plan, const run_clock *clock, long long step,
                               double *landing, dt_log *dts, sph_run_result *r, int *out_of_memory)
{
    sph_state *s = plan->s;
    double dt = plan->fixed_dt;
    if (s->params.cfl > 0) {
        dt = sph_cfl_dt(s, plan->parallel_integrator);
        /* Nothing bounds the step (no force, no sound speed: a fluid at
         * rest without gravity or pressure): the fixed one. */
        if (!isfinite(dt))
            dt = plan->fixed_dt;
        if (step == 1)
            r->first_cfl_dt = dt;
        if (!(dt >= SPH_DT_COLLAPSE_RATIO * r->first_cfl_dt)) {
            r->failed_particle = fastest_accelerating(s);
            return SPH_DT_COLLAPSE;
        }
    }
    if (dt_log_add(dts, dt) != 0)
        *out_of_memory = 1;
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
static sph_stability one_step(sph_run_plan *plan, const run_clock *clock, long long step,
                              sph_phase_seconds *phases, double *landing, dt_log *dts,
                              sph_run_result *r, int *out_of_memory)
{
    sph_state *s = plan->s;
    double t0 = sph_seconds_now();
    if (sph_images_attach(plan->images, s, plan->variant, plan->config, &plan->workspace) != 0) {
        *out_of_memory = 1;
        return SPH_STABLE;
    }
    /* Before the variant's prepare, which may copy the particles' fields
     * or move the records. */
    sph_walls_extrapolate(plan->walls, s, plan->parallel_integrator);
    if (sph_transport_corrections_keep(plan->transport_corrections, s) != 0) {
        *out_of_memory = 1;
        return SPH_STABLE;
    }
    sph_phase_prepare(plan->variant, s, plan->workspace);
    const double t1 = sph_seconds_now();
    sph_phase_density(plan->variant, s, plan->workspace);
    sph_images_mirror_density(plan->images, s);
    const double t2 = sph_seconds_now();
    sph_phase_accel(plan->variant, s, plan->workspace, plan->parallel_integrator);
    /* After the variant's accelerations, which it has written back into the
     * records, and before the images go: they are neighbours too. */
    if (sph_transport_corrections_apply(plan->transport_corrections, s, plan->parallel_integrator) != 0) {
        *out_of_memory = 1;
        return SPH_STABLE;
    }
    sph_images_detach(plan->images, s);
    const double t3 = sph_seconds_now();
    phases->prepare += t1 - t0;
    phases->density += t2 - t1;
    phases->accel += t3 - t2;
    if (step == 1 && plan->snapshot && sph_snapshot_take(plan->snapshot, s) != 0)
        *out_of_memory = 1;
    t0 = sph_seconds_now();
    sph_stability stability = choose_dt(plan, clock, step, landing, dts, r, out_of_memory);
    if (stability == SPH_STABLE) {
        if (step == 1)
            stability = sph_leapfrog_start(s, plan->parallel_integrator, &r->failed_particle);
        else
            stability = sph_leapfrog_step(s, plan->parallel_integrator, &r->failed_particle);
        if (*landing >= 0)
            s->time = *landing;
    }
    phases->integrate += sph_seconds_now() - t0;
    return stability;
}

/* Whether a run to T whose adaptive dt may fall to its floor,
 * SPH_DT_COLLAPSE_RATIO of the first step's (below it the run stops with
 * dt_collapse), could take more than plan->max_steps steps. */
static int floor_past_limit(const sph_run_plan *plan, double first_cfl_dt)
{
    if (!(plan->end > 0 && first_cfl_dt > 0 && plan->max_steps > 0))
        return 0;
    return !(plan->end / (SPH_DT_COLLAPSE_RATIO * first_cfl_dt) <= (double)plan->max_steps);
}

/* plan->warmup untimed steps, then the timed ones (plan->steps, or until
 * T); frames are written outside the timers. */
static int run_steps(sph_run_plan *plan, sph_run_result *r, char err[SPH_ERROR_SIZE])
{
    run_clock clock = {.warmup = plan->warmup, .steps = plan->steps, .end = plan->end,
                       .frames = plan->frames_out ? plan->frames : 0, .next_frame = 1,
                       .steps_per_frame = plan->steps_per_frame};
    sph_state *s = plan->s;
    double last_report = sph_seconds_now();
    sph_phase_seconds warmup = {0};
    dt_log dts = {0};
    int out_of_memory = 0, status = 0;
    const energy_guard guard = energy_guard_of(s, plan->energy_limit);
    for (long long step = 1; !run_finished(&clock, s, step - 1); ++step) {
        const int timed = step > plan->warmup;
        if (step == plan->warmup + 1)
            r->timed_pairs_start = s->pairs;
        double landing = -1;
        r->stability = one_step(plan, &clock, step, timed ? &r->phases : &warmup, &landing, &dts,
                                r, &out_of_memory);
        if (out_of_memory) {
            snprintf(err, SPH_ERROR_SIZE, "out of memory keeping the time steps, the "
                                          "initial forces, a periodic box's images or "
                                          "the transport corrections' cells");
            status = -1;
            break;
        }
        if (step == 1 && floor_past_limit(plan, r->first_cfl_dt)) {
            snprintf(err, SPH_ERROR_SIZE,
                     "the first adaptive dt is %g (--cfl %g): under its floor of %g times it, "
                     "t = %g could take %.3g steps, more than --max-steps %lld",
                     r->first_cfl_dt, s->params.cfl, SPH_DT_COLLAPSE_RATIO, plan->end,
                     plan->end / (SPH_DT_COLLAPSE_RATIO * r->first_cfl_dt), plan->max_steps);
            status = -1;
            break;
        }
        if (r->stability == SPH_STABLE)
            r->stability = check_energy(&guard, s, step, run_finished(&clock, s, step),
                                        &r->failed_particle);
        if (r->stability != SPH_STABLE) {
            r->failed_step = step;
            break;
        }
        ++*(timed ? &r->steps_done : &r->warmup_done);
        if (plan->frames_out && frame_due(&clock, step, landing) &&
            sph_frames_append(plan->frames_out, s, err) != 0) {
            status = -1;
            break;
        }
        if (plan->progress)
            report_progress(&clock, s, step, &last_report);
    }
    r->seconds = r->phases.prepare + r->phases.density + r->phases.accel + r->phases.integrate;
    dt_log_summarise(&dts, r);
    if (plan->progress)
        fputs("\r\033[K", stderr);
    return status;
}

/* Why a run that stopped stopped, beyond the verdict's name. */
static void explain(const sph_run_plan *plan, sph_run_result *r)
{
    uint32_t ignored;
    if (r->stability == SPH_DT_COLLAPSE)
        snprintf(r->detail, sizeof r->detail, " (dt below %g of the first step's %g)",
                 SPH_DT_COLLAPSE_RATIO, r->first_cfl_dt);
    if (r->stability == SPH_ENERGY_GROWTH)
        snprintf(r->detail, sizeof r->detail,
                 " (above %g times its start plus the fluid's kinetic energy at Mach 0.1; "
                 "--energy-limit)",
                 plan->energy_limit);
    if (r->stability == SPH_NON_FINITE && sph_check_stability(plan->s, &ignored) == SPH_STABLE)
        snprintf(r->detail, sizeof r->detail,
                 " (the total energy is beyond the range of numbers)");
}

/* The initial state's densities by summation, a periodic box's images
 * included. */
static int initial_density(sph_run_plan *plan, char err[SPH_ERROR_SIZE])
{
    if (sph_images_attach(plan->images, plan->s, plan->variant, plan->config,
                          &plan->workspace) != 0) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory making a periodic box's images");
        return -1;
    }
    sph_compute_density(plan->variant, plan->s, plan->workspace);
    sph_images_mirror_density(plan->images, plan->s);
    sph_images_detach(plan->images, plan->s);
    return 0;
}

int sph_run(sph_run_plan *plan, sph_run_result *r, char err[SPH_ERROR_SIZE])
{
    sph_state *s = plan->s;
    memset(r, 0, sizeof *r);
    r->fixed_dt = plan->fixed_dt;
    r->timed_pairs_start = s->pairs;
    if (plan->init_only) {
        if (sph_scheme_of_state(s)->sums_density && initial_density(plan, err) != 0)
            return -1;
        r->timed_pairs_start = s->pairs;
        r->stability = check_state(s, r);
        return 0;
    }
    if (!(isfinite((double)s->mass) && s->mass > 0)) {
        r->stability = check_state(s, r);
        return 0;
    }
    warn_beyond_courant(s);
    if (plan->frames_out && sph_frames_append(plan->frames_out, s, err) != 0)
        return -1;
    if (run_steps(plan, r, err) != 0)
        return -1;
    explain(plan, r);
    if (r->stability == SPH_STABLE) {
        r->stability = check_state(s, r);
        r->failed_step = r->warmup_done + r->steps_done;
    }
    return 0;
}

const char *sph_stability_reason(sph_stability stability)
{
    static const char *const reasons[] = {
        [SPH_STABLE] = "stable",
        [SPH_NON_FINITE] = "non-finite value",
        [SPH_ESCAPED] = "particle outside the box",
        [SPH_DT_COLLAPSE] = "the adaptive time step collapsed",
        [SPH_ENERGY_GROWTH] = "the total energy grew past its limit",
    };
    return (unsigned)stability < sizeof reasons / sizeof reasons[0] ? reasons[stability]
                                                                    : "unknown";
}
