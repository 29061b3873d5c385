/* The gather kernels of the binned variant, reused unchanged by `sorted`. */
#ifndef SPH_BINNED_H
#define SPH_BINNED_H

#include "core/state.h"

void sph_binned_density(sph_state *s, void *workspace);
void sph_binned_accel(sph_state *s, void *workspace);

#endif
