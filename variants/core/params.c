#include "params.h"

#include <string.h>

sph_params sph_default_params(void)
{
    sph_params p = {.scheme = SPH_SCHEME_REFERENCE, .h = 5e-2, .dt = 1e-4, .rho0 = 1000,
                    .k = 1e3, .mu = 0.1, .g = 9.8, .c0 = 0, .alpha = 0.1, .delta = 0.1,
                    .cfl = 0};
    return p;
}

/* One row per scheme. The reference scheme keeps the seed's lattice (its
 * results stand); wcsph fills cells as the codes it is compared with do. */
static const struct {
    const char *name;
    sph_fill fill;
} schemes[SPH_SCHEME_COUNT] = {
    [SPH_SCHEME_REFERENCE] = {"reference", SPH_FILL_LATTICE},
    [SPH_SCHEME_WCSPH] = {"wcsph", SPH_FILL_CELLS},
};

const char *sph_scheme_name(sph_scheme scheme)
{
    return (unsigned)scheme < SPH_SCHEME_COUNT ? schemes[scheme].name : "unknown";
}

int sph_scheme_of(const char *name)
{
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme)
        if (strcmp(schemes[scheme].name, name) == 0)
            return scheme;
    return -1;
}

sph_fill sph_scheme_fill(sph_scheme scheme)
{
    return (unsigned)scheme < SPH_SCHEME_COUNT ? schemes[scheme].fill : SPH_FILL_LATTICE;
}

const char *sph_fill_name(sph_fill fill)
{
    return fill == SPH_FILL_CELLS ? "cells" : "lattice";
}

sph_params sph_params_at_h(sph_params base, double h)
{
    sph_params p = base;
    p.dt = base.dt * h / base.h;
    p.h = h;
    return p;
}
