/* Reads a particle file with the core reader and writes it back with the
 * core writer: the C half of the NPY round-trip tests. */
#include <stdio.h>

#include "core/effects.h"
#include "core/npy.h"

int main(int argc, char **argv)
{
    if (argc != 3) {
        fprintf(stderr, "usage: npy_roundtrip IN.npy OUT.npy\n");
        return 2;
    }
    char err[SPH_ERROR_SIZE];
    sph_state *s = sph_read_particles(argv[1], sph_default_params(), SPH_REFERENCE_EFFECTS, err);
    if (!s || sph_write_particles(argv[2], s, err) != 0) {
        fprintf(stderr, "npy_roundtrip: error: %s\n", err);
        sph_state_free(s);
        return 1;
    }
    sph_state_free(s);
    return 0;
}
