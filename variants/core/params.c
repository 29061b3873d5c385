#include "params.h"


sph_params sph_default_params(void)
{
    sph_params p = {.scheme = SPH_SCHEME_REFERENCE, .h = 5e-2, .dt = 1e-4, .rho0 = 1000,
                    .k = 1e3, .mu = 0.1, .g = 9.8, .c0 = 0, .alpha = 0.1, .delta = 0.1,
                    .cfl = 0};
    return p;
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
