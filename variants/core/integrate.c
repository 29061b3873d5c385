#include "integrate.h"

#include "effects.h"

void sph_leapfrog_start(sph_state *s, int parallel)
{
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
    s->time += s->params.dt;
    sph_apply_walls(s, parallel);
}

void sph_leapfrog_step(sph_state *s, int parallel)
{
    const real dt = (real)s->params.dt;
    sph_particle *p = s->particles;
    const long long n = (long long)s->n;
#pragma omp parallel for schedule(static) if (parallel)
    for (long long i = 0; i < n; ++i) {
        p[i].vhx += p[i].ax * dt;
        p[i].vhy += p[i].ay * dt;
        p[i].vx = p[i].vhx + p[i].ax * dt / 2;
        p[i].vy = p[i].vhy + p[i].ay * dt / 2;
        p[i].x += p[i].vhx * dt;
        p[i].y += p[i].vhy * dt;
    }
    s->time += s->params.dt;
    sph_apply_walls(s, parallel);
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
