/* The state the C tests step: the reference dam break at h = 0.04, filled as
 * each scheme fills it, then set up by the scheme's row. */
#ifndef SPH_TEST_DAM_BREAK_H
#define SPH_TEST_DAM_BREAK_H

#include <stdio.h>

#include "core/init.h"
#include "core/scheme.h"

#define TEST_H 0.04

/* The filled dam break (NULL when out of memory), and its set-up's facts. */
static sph_state *filled_dam_break(sph_scheme scheme, double dt, sph_setup *setup)
{
    sph_params params = sph_default_params();
    params.scheme = scheme;
    params.h = TEST_H;
    params.dt = dt;
    const sph_scheme_row *row = sph_scheme_at(scheme);
    const double spacing_factor = row->fill == SPH_FILL_CELLS ? 2.6 : 1.3;
    const sph_region box = sph_reference_dam_break();
    size_t n = 0;
    *setup = (sph_setup){.spacing = params.h / spacing_factor, .steps = 1};
    return sph_fill_regions(&box, 1, spacing_factor, params, row->all, &n);
}

/* The scheme's set-up of the state (boundary particles, densities): 0, or -1
 * with its line printed and the state freed. */
static int set_up_scheme(sph_state *s, const sph_setup *setup)
{
    const sph_scheme_row *row = sph_scheme_of_state(s);
    char err[SPH_ERROR_SIZE];
    if (row->set_up && row->set_up(s, setup, err) != 0) {
        printf("set-up: %s\n", err);
        sph_state_free(s);
        return -1;
    }
    return 0;
}

#endif
