#include "state.h"

#include <stdlib.h>

sph_state *sph_state_create(size_t n, sph_params params, unsigned effects)
{
    sph_state *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->particles = calloc(n ? n : 1, sizeof *s->particles);
    if (!s->particles) {
        free(s);
        return NULL;
    }
    s->n = n;
    s->fluid_count = n;
    s->dt_previous = params.dt;
    s->mass = 1;
    s->params = params;
    s->effects = effects;
    for (size_t i = 0; i < n; ++i)
        s->particles[i].id = (uint32_t)i;
    return s;
}

void sph_state_free(sph_state *s)
{
    if (!s)
        return;
    free(s->particles);
    free(s);
}
