#include "periodic.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "effects.h"
#include "scheme.h"

/* The band is widened by this fraction, so that rounding in a position
 * never leaves out a particle on the band's edge (one image too many is
 * harmless: it meets nobody within h). */
#define BAND_MARGIN 1e-6

struct sph_images {
    unsigned axes;
    double low[2], length[2];
    double band;      /* h (1 + skin) (1 + BAND_MARGIN) */
    double trigger2;  /* (skin h / 2)^2: a move past it rebuilds */
    size_t owned;     /* the state's particles without images */
    size_t count;     /* images */
    size_t capacity;  /* of source and shift */
    uint32_t *source; /* per image: its source's id */
    real *shift;      /* per image: x, y */
    double *anchor;   /* per particle id: x, y at the last build */
    uint32_t *index;  /* per id, images included: its index in the array */
    size_t index_capacity;
    /* Per image: where the last force evaluation left it in the array (a
     * variant that reorders may have sorted the images among the
     * particles); the next puts it back there, so that the variant finds
     * the array as it left it. taken[k]: index k holds an image. */
    uint32_t *slot;
    unsigned char *taken;
    int slotted; /* the slots are from the last detach, not a new build */
    long long builds;
};

int sph_parse_periodic(const char *text, unsigned *axes)
{
    static const struct {
        const char *text;
        unsigned axes;
    } known[] = {{"none", 0},
                 {"x", SPH_PERIODIC_X},
                 {"y", SPH_PERIODIC_Y},
                 {"x,y", SPH_PERIODIC_AXES},
                 {"y,x", SPH_PERIODIC_AXES}};
    for (size_t i = 0; i < sizeof known / sizeof known[0]; ++i)
        if (strcmp(text, known[i].text) == 0) {
            *axes = known[i].axes;
            return 0;
        }
    return -1;
}

const char *sph_periodic_name(unsigned axes)
{
    static const char *const names[] = {"none", "x", "y", "x,y"};
    return names[axes & SPH_PERIODIC_AXES];
}

int sph_periodic_check(const sph_params *params, unsigned effects, double skin,
                       char err[SPH_ERROR_SIZE])
{
    if (!params->periodic)
        return 0;
    const double side = SPH_BOX_MAX - SPH_BOX_MIN;
    if (effects & (SPH_WALLS | SPH_BOUNDARY_PARTICLES)) {
        snprintf(err, SPH_ERROR_SIZE,
                 "--periodic %s with effect %s: the walls line all four sides of the box; a "
                 "periodic box takes neither walls nor boundary_particles",
                 sph_periodic_name(params->periodic),
                 (effects & SPH_WALLS) ? "walls" : "boundary_particles");
        return -1;
    }
    if (!(2 * params->h < side)) {
        snprintf(err, SPH_ERROR_SIZE,
                 "h = %g is not below half the periodic side (%g / 2): a particle would meet "
                 "a neighbour and its image, or its own image",
                 params->h, side);
        return -1;
    }
    if (!(params->h * (1 + skin) < side)) {
        snprintf(err, SPH_ERROR_SIZE,
                 "h (1 + skin) = %g (1 + %g) is not below the periodic side %g: particles "
                 "drifting skin h / 2 past the seams between image builds could miss a pair; "
                 "use a smaller --skin",
                 params->h, skin, side);
        return -1;
    }
    if ((params->periodic & SPH_PERIODIC_Y) && (effects & SPH_GRAVITY)) {
        snprintf(err, SPH_ERROR_SIZE,
                 "--periodic %s with effect gravity: gravity pulls along y, so the fluid would "
                 "fall through the periodic y for ever; leave out gravity or the y axis",
                 sph_periodic_name(params->periodic));
        return -1;
    }
    return 0;
}

double sph_periodic_wrap(double x, double low, double length)
{
    double wrapped = x - length * floor((x - low) / length);
    /* floor can leave x = low + length after rounding (x just below low). */
    if (wrapped >= low + length)
        wrapped -= length;
    if (wrapped < low)
        wrapped = low;
    return wrapped;
}

sph_images *sph_images_create(const sph_state *s, double skin, int *ok)
{
    *ok = 1;
    if (!s->params.periodic)
        return NULL;
    sph_images *im = calloc(1, sizeof *im);
    if (im)
        im->anchor = malloc(2 * (s->n ? s->n : 1) * sizeof *im->anchor);
    if (!im || !im->anchor) {
        sph_images_free(im);
        *ok = 0;
        return NULL;
    }
    im->axes = s->params.periodic;
    for (int axis = 0; axis < 2; ++axis) {
        im->low[axis] = SPH_BOX_MIN;
        im->length[axis] = SPH_BOX_MAX - SPH_BOX_MIN;
    }
    /* A scheme that sums its density sums it for the images too: those
     * within h (1 + skin) of the box then need their own neighbours within h,
     * so the band reaches h further (the variants that keep the density
     * pass's sums in arrays of their own read the images' sums, not the
     * copies sph_images_mirror_density makes). */
    const double reach = sph_scheme_of_state(s)->sums_density ? 2 + skin : 1 + skin;
    im->band = s->params.h * reach * (1 + BAND_MARGIN);
    const double trigger = skin * s->params.h / 2;
    im->trigger2 = trigger * trigger;
    im->owned = s->n;
    return im;
}

void sph_images_free(sph_images *im)
{
    if (!im)
        return;
    free(im->source);
    free(im->shift);
    free(im->anchor);
    free(im->index);
    free(im->slot);
    free(im->taken);
    free(im);
}

long long sph_images_builds(const sph_images *im)
{
    return im ? im->builds : 0;
}

/* Whether a particle has moved past the trigger since the last build. */
static int build_due(const sph_images *im, const sph_state *s)
{
    if (im->builds == 0 || im->trigger2 == 0)
        return 1;
    for (size_t i = 0; i < im->owned; ++i) {
        const sph_particle *p = &s->particles[i];
        const double dx = (double)p->x - im->anchor[2 * p->id];
        const double dy = (double)p->y - im->anchor[2 * p->id + 1];
        if (dx * dx + dy * dy > im->trigger2)
            return 1;
    }
    return 0;
}

/* The shifts along one axis that put an image of coordinate x within the
 * band of the box: +length near the low side, -length near the high side
 * (both when the band is over half the side). Returns how many. */
static int axis_shifts(const sph_images *im, int axis, double x, double out[3])
{
    int count = 0;
    out[count++] = 0;
    if (!(im->axes & (1u << axis)))
        return count;
    if (x < im->low[axis] + im->band)
        out[count++] = im->length[axis];
    if (x >= im->low[axis] + im->length[axis] - im->band)
        out[count++] = -im->length[axis];
    return count;
}

static int add_image(sph_images *im, uint32_t source, double sx, double sy)
{
    if (im->count == im->capacity) {
        const size_t capacity = im->capacity ? 2 * im->capacity : 1024;
        uint32_t *grown_source = realloc(im->source, capacity * sizeof *grown_source);
        if (grown_source)
            im->source = grown_source;
        real *grown_shift = realloc(im->shift, 2 * capacity * sizeof *grown_shift);
        if (grown_shift)
            im->shift = grown_shift;
        if (!grown_source || !grown_shift)
            return -1;
        im->capacity = capacity;
    }
    im->source[im->count] = source;
    im->shift[2 * im->count] = (real)sx;
    im->shift[2 * im->count + 1] = (real)sy;
    ++im->count;
    return 0;
}

/* Wraps the particles into the box, records where they are and lists the
 * images: every combination of the shifts of both axes but none. */
static int choose_images(sph_images *im, sph_state *s)
{
    im->count = 0;
    for (size_t i = 0; i < im->owned; ++i) {
        sph_particle *p = &s->particles[i];
        if (im->axes & SPH_PERIODIC_X)
            p->x = (real)sph_periodic_wrap(p->x, im->low[0], im->length[0]);
        if (im->axes & SPH_PERIODIC_Y)
            p->y = (real)sph_periodic_wrap(p->y, im->low[1], im->length[1]);
        im->anchor[2 * p->id] = p->x;
        im->anchor[2 * p->id + 1] = p->y;
        double sx[3], sy[3];
        const int nx = axis_shifts(im, 0, p->x, sx), ny = axis_shifts(im, 1, p->y, sy);
        for (int a = 0; a < nx; ++a)
            for (int b = 0; b < ny; ++b)
                if ((a || b) && add_image(im, p->id, sx[a], sy[b]) != 0)
                    return -1;
    }
    return 0;
}

/* Room in the index for `records` ids. */
static int reserve_index(sph_images *im, size_t records)
{
    if (im->index_capacity >= records)
        return 0;
    uint32_t *grown = realloc(im->index, (records ? records : 1) * sizeof *grown);
    if (!grown)
        return -1;
    im->index = grown;
    im->index_capacity = records;
    return 0;
}

/* index[id] for every record of the array (reserved for s->n ids). */
static void index_records(sph_images *im, const sph_state *s)
{
    for (size_t i = 0; i < s->n; ++i)
        im->index[s->particles[i].id] = (uint32_t)i;
}

/* Opens the array up again at the last evaluation's image slots, the
 * particles moving back to the places they had between them (from the
 * back, so nothing is overwritten before it moves). */
static void reopen_slots(sph_images *im, sph_state *s)
{
    sph_particle *p = s->particles;
    size_t from = im->owned;
    for (size_t to = im->owned + im->count; to-- > 0;)
        if (!im->taken[to])
            p[to] = p[--from];
}

/* The images' records, copies of their sources: behind the particles after
 * a build, else at their slots. index[] must hold the particles' places. */
static void place_images(sph_images *im, sph_state *s)
{
    sph_particle *p = s->particles;
    for (size_t k = 0; k < im->count; ++k) {
        const size_t at = im->slotted ? im->slot[k] : im->owned + k;
        sph_particle *image = &p[at];
        *image = p[im->index[im->source[k]]];
        image->x += im->shift[2 * k];
        image->y += im->shift[2 * k + 1];
        image->id = (uint32_t)(im->owned + k);
    }
    s->n = im->owned + im->count;
}

/* A new image set: the workspace goes first (a sorted variant may own the
 * array the state's particles started in), then the array grows and the
 * workspace is made for the new count. */
static int rebuild(sph_images *im, sph_state *s, const sph_variant *variant,
                   const sph_run_config *config, void **workspace)
{
    if (choose_images(im, s) != 0)
        return -1;
    if ((double)im->owned + (double)im->count > UINT32_MAX)
        return -1;
    sph_variant_destroy(variant, *workspace);
    *workspace = NULL;
    sph_particle *grown =
        realloc(s->particles, (im->owned + im->count + 1) * sizeof *s->particles);
    if (!grown)
        return -1;
    s->particles = grown;
    ++im->builds;
    unsigned char *taken = realloc(im->taken, im->owned + im->count + 1);
    uint32_t *slot = realloc(im->slot, (im->count + 1) * sizeof *slot);
    if (taken)
        im->taken = taken;
    if (slot)
        im->slot = slot;
    if (!taken || !slot || reserve_index(im, im->owned + im->count) != 0)
        return -1;
    im->slotted = 0;
    index_records(im, s);
    place_images(im, s);
    int ok = 1;
    *workspace = sph_variant_create(variant, s, config, &ok);
    return ok ? 0 : -1;
}

int sph_images_attach(sph_images *im, sph_state *s, const sph_variant *variant,
                      const sph_run_config *config, void **workspace)
{
    if (!im)
        return 0;
    if (build_due(im, s))
        return rebuild(im, s, variant, config, workspace);
    if (im->slotted) {
        reopen_slots(im, s);
        for (size_t i = 0; i < im->owned + im->count; ++i)
            if (!im->taken[i])
                im->index[s->particles[i].id] = (uint32_t)i;
    } else {
        index_records(im, s);
    }
    place_images(im, s);
    return 0;
}

void sph_images_mirror_density(sph_images *im, sph_state *s)
{
    if (!im)
        return;
    /* The variant's prepare may have reordered the array since the index
     * was taken. */
    index_records(im, s);
    sph_particle *p = s->particles;
    for (size_t k = 0; k < im->count; ++k)
        p[im->index[im->owned + k]].rho = p[im->index[im->source[k]]].rho;
}

void sph_images_detach(sph_images *im, sph_state *s)
{
    if (!im)
        return;
    sph_particle *p = s->particles;
    size_t kept = 0;
    for (size_t i = 0; i < s->n; ++i) {
        const int image = p[i].id >= im->owned;
        im->taken[i] = (unsigned char)image;
        if (image) {
            im->slot[p[i].id - im->owned] = (uint32_t)i;
            continue;
        }
        if (kept != i)
            p[kept] = p[i];
        ++kept;
    }
    s->n = kept;
    im->slotted = 1;
}
