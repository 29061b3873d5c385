#include "effects.h"

#include <stdio.h>
#include <string.h>

static const struct {
    unsigned bit;
    const char *name;
} effect_names[] = {
#define SPH_EFFECT(NAME, name, pairs) {SPH_##NAME, name},
#include "effects.def"
#undef SPH_EFFECT
};

const char *sph_effect_name(unsigned bit)
{
    for (size_t i = 0; i < sizeof effect_names / sizeof effect_names[0]; ++i)
        if (effect_names[i].bit == bit)
            return effect_names[i].name;
    return NULL;
}

static int lookup_effect(const char *name, size_t length, unsigned *bit)
{
    for (size_t i = 0; i < sizeof effect_names / sizeof effect_names[0]; ++i) {
        if (strlen(effect_names[i].name) == length &&
            strncmp(effect_names[i].name, name, length) == 0) {
            *bit = effect_names[i].bit;
            return 0;
        }
    }
    return -1;
}

int sph_parse_effects(const char *list, unsigned *mask, char *bad, unsigned long bad_size)
{
    if (strcmp(list, "none") == 0) {
        *mask = 0;
        return 0;
    }
    if (strcmp(list, "all") == 0) {
        *mask = SPH_ALL_PENDING;
        return 0;
    }
    unsigned result = 0;
    const char *start = list;
    for (;;) {
        const char *end = strchr(start, ',');
        size_t length = end ? (size_t)(end - start) : strlen(start);
        unsigned bit = 0;
        if (lookup_effect(start, length, &bit) != 0) {
            snprintf(bad, bad_size, "%.*s", (int)length, start);
            return -1;
        }
        result |= bit;
        if (!end)
            break;
        start = end + 1;
    }
    *mask = result;
    return 0;
}

/* The effects that act only with another: what each does to the other, for
 * the refusal's one line. */
static const struct {
    unsigned effect, needs;
    const char *why;
} needs[] = {
    {SPH_GENERALIZED_WALLS, SPH_BOUNDARY_PARTICLES, "sets the boundary particles' pressure"},
    {SPH_AVERAGE_PRESSURE, SPH_TRANSPORT_VELOCITY,
     "scales the transport velocity's background-pressure sum"},
    {SPH_ARTIFICIAL_STRESS, SPH_TRANSPORT_VELOCITY, "is the transport velocity's lead v~ - v"},
};

int sph_resolve_effects(sph_scheme scheme, unsigned *mask, char *err, unsigned long err_size)
{
    const sph_scheme_row *row = sph_scheme_at(scheme);
    if (*mask & SPH_ALL_PENDING)
        *mask = row->all;
    const unsigned foreign = *mask & ~row->effects;
    if (foreign) {
        const unsigned bit = foreign & -foreign;
        snprintf(err, err_size, "effect '%s' is not defined by the %s scheme", sph_effect_name(bit),
                 row->name);
        return -1;
    }
    if ((*mask & SPH_WALLS) && (*mask & SPH_BOUNDARY_PARTICLES)) {
        snprintf(err, err_size,
                 "effects walls and boundary_particles are two kinds of wall; choose one");
        return -1;
    }
    for (size_t i = 0; i < sizeof needs / sizeof needs[0]; ++i)
        if ((*mask & needs[i].effect) && !(*mask & needs[i].needs)) {
            snprintf(err, err_size, "effect %s %s: it needs %s", sph_effect_name(needs[i].effect),
                     needs[i].why, sph_effect_name(needs[i].needs));
            return -1;
        }
    return 0;
}
