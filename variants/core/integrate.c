#include "integrate.h"

#include "effects.h"

/* The kick of a step spans half the last step and half this one,
 * (dt_previous + dt)/2: dt with a fixed step, exactly (computed in double). */
static real kick_of(const sph_state *s)
{
    return (real)((s->dt_previous + s->params.dt) / 2);
}

static void finish_step(sph_state *s, int parallel)
{
    s->time += s->params.dt;
    s->dt_previous = s->params.dt;
    sph_apply_walls(s, parallel);
}

/* wcsph: the same leapfrog for v and rho alike; boundary particles (ids from
 * fluid_count on) keep their place and zero velocity, only their density
 * moves. start: vh = v + a dt/2, v += a dt, x += vh dt (rho likewise);
 * step: vh += a kick, v = vh + a dt/2, x += vh dt. */
static void wcsph_leapfrog(sph_state *s, int start, int parallel)
{
    const real dt = (real)s->params.dt;
    const real kick = start ? dt / 2 : kick_of(s);
    const uint32_t fluid = (uint32_t)s->fluid_count;
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        p[i].rhoh = (start ? p[i].rho : p[i].rhoh) + p[i].drho * kick;
        p[i].rho = p[i].rhoh + p[i].drho * dt / 2;
        if (p[i].id >= fluid)
            continue;
        p[i].vhx = (start ? p[i].vx : p[i].vhx) + p[i].ax * kick;
        p[i].vhy = (start ? p[i].vy : p[i].vhy) + p[i].ay * kick;
        p[i].vx = p[i].vhx + p[i].ax * dt / 2;
        p[i].vy = p[i].vhy + p[i].ay * dt / 2;
        p[i].x += p[i].vhx * dt;
        p[i].y += p[i].vhy * dt;
    }
    finish_step(s, parallel);
}

void sph_leapfrog_start(sph_state *s, int parallel)
{
    if (s->params.scheme == SPH_SCHEME_WCSPH) {
        wcsph_leapfrog(s, 1, parallel);
        return;
    }
    const real dt = (real)s->params.dt;
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        p[i].vhx = p[i].vx + p[i].ax * dt / 2;
        p[i].vhy = p[i].vy + p[i].ay * dt / 2;
        p[i].vx += p[i].ax * dt;
        p[i].vy += p[i].ay * dt;
        p[i].x += p[i].vhx * dt;
        p[i].y += p[i].vhy * dt;
    }
    finish_step(s, parallel);
}

void sph_leapfrog_step(sph_state *s, int parallel)
{
    if (s->params.scheme == SPH_SCHEME_WCSPH) {
        wcsph_leapfrog(s, 0, parallel);
        return;
    }
    const real dt = (real)s->params.dt;
    const real kick = kick_of(s);
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        p[i].vhx += p[i].ax * kick;
        p[i].vhy += p[i].ay * kick;
        p[i].vx = p[i].vhx + p[i].ax * dt / 2;
        p[i].vy = p[i].vhy + p[i].ay * dt / 2;
        p[i].x += p[i].vhx * dt;
        p[i].y += p[i].vhy * dt;
    }
    finish_step(s, parallel);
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

void sph_apply_walls(sph_state *s, int parallel)
{
    if (!(s->effects & SPH_WALLS))
        return;
    const real low = (real)SPH_BOX_MIN;
    const real high = (real)SPH_BOX_MAX;
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        if (p[i].x < low)
            damp_reflect(0, low, &p[i]);
        if (p[i].x > high)
            damp_reflect(0, high, &p[i]);
        if (p[i].y < low)
            damp_reflect(1, low, &p[i]);
        if (p[i].y > high)
            damp_reflect(1, high, &p[i]);
    }
}
