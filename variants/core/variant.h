/* One interface, many variants: a variant is a row of the registry, and the
 * driver, the tests and the benchmarks all read the same table. */
#ifndef SPH_VARIANT_H
#define SPH_VARIANT_H

#include "state.h"

typedef struct sph_variant {
    const char *name;
    const char *description;
    /* Runs its loops with OpenMP: the driver's --threads applies, and the
     * integrator runs as `omp for` too. */
    int parallel;
    /* Private workspace (bins, sorted copies, ...) for a state of s->n
     * particles; NULL is a valid workspace for a variant that needs none.
     * *ok is set to 0 when allocation fails. */
    void *(*create)(const sph_state *s, int *ok);
    void (*destroy)(void *workspace);
    /* Per-step preparation before density (binning, sorting); may be NULL. */
    void (*prepare)(sph_state *s, void *workspace);
    /* rho of every particle from positions and mass. */
    void (*density)(sph_state *s, void *workspace);
    /* a of every particle from positions, velocities and rho. */
    void (*accel)(sph_state *s, void *workspace);
} sph_variant;

/* The registry, in the order of variants/registry.def. */
size_t sph_variant_count(void);
const sph_variant *sph_variant_at(size_t index);
const sph_variant *sph_variant_find(const char *name);

#endif
