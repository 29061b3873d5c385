#include "setup.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/effects.h"
#include "core/init.h"
#include "core/npy.h"
#include "core/scheme.h"
#include "core/wcsph.h"
#include "fail.h"

/* PATH with its folder resolved (symbolic links and .. followed), so that
 * two spellings of one file compare equal; NULL when the folder is missing. */
static char *resolved_path(const char *path)
{
    const char *slash = strrchr(path, '/');
    char *folder = slash ? strndup(path, (size_t)(slash - path) + 1) : strdup(".");
    char *real_folder = folder ? realpath(folder, NULL) : NULL;
    free(folder);
    if (!real_folder)
        return NULL;
    const char *base = slash ? slash + 1 : path;
    char *joined = malloc(strlen(real_folder) + strlen(base) + 2);
    if (joined)
        sprintf(joined, "%s/%s", real_folder, base);
    free(real_folder);
    return joined;
}

void sph_check_outputs(const sph_options *o)
{
    const char *paths[] = {o->out, o->frames_path, o->forces_path};
    const char *names[] = {"--out", "--frames", "--forces-out"};
    enum { OUTPUTS = sizeof paths / sizeof paths[0] };
    char err[SPH_ERROR_SIZE];
    char *resolved[OUTPUTS] = {NULL};
    for (size_t i = 0; i < OUTPUTS; ++i) {
        if (!paths[i])
            continue;
        if (sph_check_writable(paths[i], err) != 0)
            sph_fail("%s", err);
        resolved[i] = resolved_path(paths[i]);
        for (size_t j = 0; j < i; ++j)
            if (resolved[i] && resolved[j] && strcmp(resolved[i], resolved[j]) == 0)
                sph_fail("%s and %s are both %s; each output needs its own file", names[j],
                         names[i], paths[i]);
    }
    for (size_t i = 0; i < OUTPUTS; ++i)
        free(resolved[i]);
}

/* A file's particles, or the fluid regions filled (the reference dam break
 * without any). */
static sph_state *initial_state(const sph_options *o)
{
    char err[SPH_ERROR_SIZE];
    if (o->in) {
        sph_state *s = sph_read_particles(o->in, o->params, o->effects, err);
        if (!s)
            sph_fail("%s", err);
        return s;
    }
    const sph_region dam_break = sph_reference_dam_break();
    const sph_region *regions = o->region_count ? o->regions : &dam_break;
    const size_t count = o->region_count ? o->region_count : 1;
    size_t n = 0;
    sph_state *s = sph_fill_regions(regions, count, o->spacing_factor, o->params, o->effects, &n);
    const double spacing = o->params.h / o->spacing_factor;
    if (!s && n == 0)
        sph_fail("the fluid regions hold no grid point at spacing h/%g = %g", o->spacing_factor,
                 spacing);
    if (!s && n == SIZE_MAX)
        sph_fail("the fluid regions span more grid points at spacing h/%g = %g than 32-bit ids "
                 "can number",
                 o->spacing_factor, spacing);
    if (!s)
        sph_fail("out of memory filling the fluid regions");
    return s;
}

/* With walls every fluid particle starts inside the box; with boundary
 * particles strictly inside their first layers (core/wcsph.h), so that a
 * state a run with them wrote, its fluid pressed a little past the box,
 * restarts, and no fluid particle sits on a boundary particle. */
static void check_initial_state(const sph_state *s, double spacing)
{
    if (!(s->effects & (SPH_WALLS | SPH_BOUNDARY_PARTICLES)))
        return;
    const int walls = (s->effects & SPH_WALLS) != 0;
    double low = SPH_BOX_MIN, high = SPH_BOX_MAX;
    if (!walls)
        sph_boundary_limits(spacing, &low, &high);
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        const int inside = walls ? p->x >= low && p->x <= high && p->y >= low && p->y <= high
                                 : p->x > low && p->x < high && p->y > low && p->y < high;
        if (p->id < s->fluid_count && !inside)
            sph_fail("particle %u at (%g, %g) starts outside the box [%g, %g]^2 with %s on",
                     p->id, (double)p->x, (double)p->y, SPH_BOX_MIN, SPH_BOX_MAX,
                     walls ? "walls" : "boundary particles (it must lie inside their first layer)");
    }
}

sph_state *sph_set_up(const sph_options *o, const sph_variant *variant,
                      const sph_run_config *config, void **workspace, sph_images **images,
                      sph_walls **walls, sph_transport_corrections **corrections)
{
    sph_state *s = initial_state(o);
    const sph_setup setup = {.spacing = o->params.h / o->spacing_factor, .mass = o->mass,
                             .source = o->in, .steps = !o->init_only};
    check_initial_state(s, setup.spacing);
    const sph_scheme_row *scheme = sph_scheme_of_state(s);
    char err[SPH_ERROR_SIZE];
    if (scheme->set_up && scheme->set_up(s, &setup, err) != 0)
        sph_fail("%s", err);
    int ok = 1;
    *workspace = sph_variant_create(variant, s, config, &ok);
    if (!ok)
        sph_fail("out of memory creating the %s workspace for %zu particles", variant->name, s->n);
    /* A mass by summation sees the images across the seams. */
    *images = sph_images_create(s, config->skin, &ok);
    if (!ok || sph_images_attach(*images, s, variant, config, workspace) != 0)
        sph_fail("out of memory making the periodic box's images of %zu particles", s->n);
    scheme->set_mass(s, &setup, variant, *workspace);
    sph_images_detach(*images, s);
    *walls = sph_walls_create(s, &ok);
    if (!ok)
        sph_fail("out of memory making the generalized walls' workspace for %zu particles", s->n);
    *corrections = sph_transport_corrections_create(s, &ok);
    if (!ok)
        sph_fail("out of memory making the transport corrections' workspace");
    return s;
}
