#include "integrate.h"

#include "effects.h"
#include "kernel.h"

/* The kick of a step spans half the last step and half this one,
 * (dt_previous + dt)/2: dt with a fixed step, exactly (computed in double). */
static real kick_of(const sph_state *s)
{
    return (real)((s->dt_previous + s->params.dt) / 2);
}

static void advance_clock(sph_state *s)
{
    s->time += s->params.dt;
    s->dt_previous = s->params.dt;
}

/* The particle crossed the wall at `barrier` along axis `axis` (0: x, 1: y)
 * during the last step. With tb = (x_w - b)/v_w the time since the crossing,
 * pull the position back by v (1 - DAMP) tb (the damped particle travels less
 * after the bounce), mirror x_w in the wall, negate v_w and vh_w, and damp
 * both velocities by DAMP. A particle with v_w == 0 cannot have crossed. */
static void damp_reflect(int axis, real barrier, sph_particle *p)
{
    const real damp = (real)SPH_WALL_DAMP;
    real *position[2] = {&p->x, &p->y};
    real *velocity[2] = {&p->vx, &p->vy};
    real *half_velocity[2] = {&p->vhx, &p->vhy};
    const real v_wall = *velocity[axis];
    if (v_wall == 0)
        return;
    const real t_bounce = (*position[axis] - barrier) / v_wall;
    p->x -= p->vx * (1 - damp) * t_bounce;
    p->y -= p->vy * (1 - damp) * t_bounce;
    *position[axis] = 2 * barrier - *position[axis];
    *velocity[axis] = -*velocity[axis];
    *half_velocity[axis] = -*half_velocity[axis];
    p->vx *= damp;
    p->vy *= damp;
    p->vhx *= damp;
    p->vhy *= damp;
}

/* The walls on one particle, per axis and per wall crossed. */
static inline void reflect(sph_particle *p)
{
    const real low = (real)SPH_BOX_MIN;
    const real high = (real)SPH_BOX_MAX;
    if (p->x < low)
        damp_reflect(0, low, p);
    if (p->x > high)
        damp_reflect(0, high, p);
    if (p->y < low)
        damp_reflect(1, low, p);
    if (p->y > high)
        damp_reflect(1, high, p);
}

/* The field a scheme integrates (its SPH_<NAME>_INTEGRATED), with the
 * velocity's leapfrog: half = (start ? full : half) + rate kick, full =
 * half + rate dt/2. */
#define SPH_INTEGRATE_FIELD(full, half, p, start, dt, kick)                               \
    (p)->half = ((start) ? (p)->full : (p)->half) + (p)->drho * (kick);                   \
    (p)->full = (p)->half + (p)->drho * (dt) / 2;
#define SPH_INTEGRATE_FIELD_OF(NAME, name, p, scheme, start, dt, kick)                    \
    if ((scheme) == SPH_SCHEME_##NAME) {                                                  \
        SPH_##NAME##_INTEGRATED(SPH_INTEGRATE_FIELD, p, start, dt, kick)                  \
    }

/* One particle's leapfrog, per scheme and per first or later step:
 *   reference start: vh = v + a dt/2;  v += a dt;  x += vh dt
 *   reference step:  vh += a kick;  v = vh + a dt/2;  x += vh dt
 *   a scheme that integrates a field (wcsph's density, edac's pressure):
 *   the same for v and the field alike (from the core's rate drho);
 *   boundary particles (ids from fluid_count on) keep their place and zero
 *   velocity, only their field moves. With shift set (the scheme's shift
 *   effect), x moves with the transport velocity vh + a_shift dt (Adami, Hu
 *   & Adams 2013): PySPH's EDACTVFStep advects with uhat = u + dt a_shift
 *   in its corrector, so a step shifts x by a_shift dt^2. */
static inline void move(sph_particle *p, sph_scheme scheme, int integrates_field, int shift,
                        int start, real dt, real kick, uint32_t fluid)
{
    if (integrates_field) {
        SPH_SCHEMES(SPH_INTEGRATE_FIELD_OF, p, scheme, start, dt, kick)
        if (p->id >= fluid)
            return;
        p->vhx = (start ? p->vx : p->vhx) + p->ax * kick;
        p->vhy = (start ? p->vy : p->vhy) + p->ay * kick;
        p->vx = p->vhx + p->ax * dt / 2;
        p->vy = p->vhy + p->ay * dt / 2;
    } else if (start) {
        p->vhx = p->vx + p->ax * dt / 2;
        p->vhy = p->vy + p->ay * dt / 2;
        p->vx += p->ax * dt;
        p->vy += p->ay * dt;
    } else {
        p->vhx += p->ax * kick;
        p->vhy += p->ay * kick;
        p->vx = p->vhx + p->ax * dt / 2;
        p->vy = p->vhy + p->ay * dt / 2;
    }
    if (shift) {
        p->x += (p->vhx + p->shift_ax * dt) * dt;
        p->y += (p->vhy + p->shift_ay * dt) * dt;
        return;
    }
    p->x += p->vhx * dt;
    p->y += p->vhy * dt;
}
#undef SPH_INTEGRATE_FIELD

/* One pass: each particle moved, reflected by the walls and checked, so the
 * step reads and writes every record once. The first failing particle in
 * array order is found by a min reduction, as sph_check_stability does. */
static sph_stability leapfrog(sph_state *s, int start, int parallel, uint32_t *failed_particle)
{
    const sph_scheme scheme = s->params.scheme;
    const int integrates_field = sph_terms_integrate_field(sph_scheme_terms_bit(scheme));
    const int shift = sph_terms_shift(sph_scheme_terms_bit(scheme) | s->effects);
    const int walls = (s->effects & SPH_WALLS) != 0;
    const real dt = (real)s->params.dt;
    const real kick = start ? dt / 2 : kick_of(s);
    const uint32_t fluid = (uint32_t)s->fluid_count;
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
    long long first = n;
#pragma omp parallel for schedule(static) if (parallel) reduction(min : first)
    for (long long i = 0; i < n; ++i) {
        move(&p[i], scheme, integrates_field, shift, start, dt, kick, fluid);
        if (walls)
            reflect(&p[i]);
        if (sph_particle_stability(s, &p[i]) != SPH_STABLE && i < first)
            first = i;
    }
    advance_clock(s);
    return sph_stability_of(s, first, failed_particle);
}

sph_stability sph_leapfrog_start(sph_state *s, int parallel, uint32_t *failed_particle)
{
    return leapfrog(s, 1, parallel, failed_particle);
}

sph_stability sph_leapfrog_step(sph_state *s, int parallel, uint32_t *failed_particle)
{
    return leapfrog(s, 0, parallel, failed_particle);
}
