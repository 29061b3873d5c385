#include "snapshot.h"

#include <stdlib.h>

enum { SNAPSHOT_FIELDS = 4 };

int sph_snapshot_take(sph_force_snapshot *snapshot, const sph_state *s)
{
    snapshot->values = malloc(SNAPSHOT_FIELDS * (s->n ? s->n : 1) * sizeof *snapshot->values);
    if (!snapshot->values)
        return -1;
    for (size_t i = 0; i < s->n; ++i) {
        real *out = snapshot->values + SNAPSHOT_FIELDS * (size_t)s->particles[i].id;
        out[0] = s->particles[i].rho;
        out[1] = s->particles[i].ax;
        out[2] = s->particles[i].ay;
        out[3] = s->particles[i].drho;
    }
    return 0;
}

/* Written through a copy of the state whose rho, a and drho are the snapshot's. */
int sph_snapshot_stage(const char *path, const sph_force_snapshot *snapshot, const sph_state *s,
                       sph_staged *staged, char err[SPH_ERROR_SIZE])
{
    sph_state copy = *s;
    copy.particles = malloc((s->n ? s->n : 1) * sizeof *copy.particles);
    if (!copy.particles) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory writing %s", path);
        return -1;
    }
    for (size_t i = 0; i < s->n; ++i) {
        const real *in = snapshot->values + SNAPSHOT_FIELDS * (size_t)s->particles[i].id;
        copy.particles[i] = s->particles[i];
        copy.particles[i].rho = in[0];
        copy.particles[i].ax = in[1];
        copy.particles[i].ay = in[2];
        copy.particles[i].drho = in[3];
    }
    const int status = sph_stage_forces(path, &copy, staged, err);
    free(copy.particles);
    return status;
}

void sph_snapshot_free(sph_force_snapshot *snapshot)
{
    free(snapshot->values);
    snapshot->values = NULL;
}
