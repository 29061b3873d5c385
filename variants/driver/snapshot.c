#include "snapshot.h"

#include <stdlib.h>

int sph_snapshot_take(sph_force_snapshot *snapshot, const sph_state *s)
{
    snapshot->values = malloc(3 * (s->n ? s->n : 1) * sizeof *snapshot->values);
    if (!snapshot->values)
        return -1;
    for (size_t i = 0; i < s->n; ++i) {
        const size_t id = s->particles[i].id;
        snapshot->values[3 * id] = s->particles[i].rho;
        snapshot->values[3 * id + 1] = s->particles[i].ax;
        snapshot->values[3 * id + 2] = s->particles[i].ay;
    }
    return 0;
}

/* Written through a copy of the state whose rho and a are the snapshot's. */
int sph_snapshot_write(const char *path, const sph_force_snapshot *snapshot, const sph_state *s,
                       char err[SPH_ERROR_SIZE])
{
    sph_state copy = *s;
    copy.particles = malloc((s->n ? s->n : 1) * sizeof *copy.particles);
    if (!copy.particles) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory writing %s", path);
        return -1;
    }
    for (size_t i = 0; i < s->n; ++i) {
        const size_t id = s->particles[i].id;
        copy.particles[i] = s->particles[i];
        copy.particles[i].rho = snapshot->values[3 * id];
        copy.particles[i].ax = snapshot->values[3 * id + 1];
        copy.particles[i].ay = snapshot->values[3 * id + 2];
    }
    const int status = sph_write_forces(path, &copy, err);
    free(copy.particles);
    return status;
}

void sph_snapshot_free(sph_force_snapshot *snapshot)
{
    free(snapshot->values);
    snapshot->values = NULL;
}
