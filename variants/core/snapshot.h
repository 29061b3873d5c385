/* The --forces-out snapshot: rho and a of the first force evaluation, kept
 * by id (a sorting variant reorders the particles before the run ends). */
#ifndef SPH_SNAPSHOT_H
#define SPH_SNAPSHOT_H

#include "npy.h"

typedef struct sph_force_snapshot {
    real *values; /* rho, ax, ay, drho per fluid particle, by id */
} sph_force_snapshot;

/* Returns 0, or -1 when out of memory. */
int sph_snapshot_take(sph_force_snapshot *snapshot, const sph_state *s);
/* Stages the snapshot (records id, rho, ax, ay, drho in id order; npy.h).
 * Returns 0, or -1 with err. */
int sph_snapshot_stage(const char *path, const sph_force_snapshot *snapshot, const sph_state *s,
                       sph_staged *staged, char err[SPH_ERROR_SIZE]);
void sph_snapshot_free(sph_force_snapshot *snapshot);

#endif
