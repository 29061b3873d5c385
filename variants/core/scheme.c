#include "scheme.h"

#include <stdio.h>
#include <string.h>

/* One row per scheme, each defined in its folder (schemes/<name>/<name>.c). */
#define SPH_SCHEME_ROW_OF(NAME, name, ...) [SPH_SCHEME_##NAME] = &sph_scheme_##name,
static const sph_scheme_row *const schemes[SPH_SCHEME_COUNT] = {
    SPH_EACH_SCHEME(SPH_SCHEME_ROW_OF)};
#undef SPH_SCHEME_ROW_OF

const sph_scheme_row *sph_scheme_at(sph_scheme scheme)
{
    return (unsigned)scheme < SPH_SCHEME_COUNT ? schemes[scheme] : schemes[0];
}

const sph_scheme_row *sph_scheme_of_state(const sph_state *s)
{
    return sph_scheme_at(s->params.scheme);
}

const char *sph_scheme_name(sph_scheme scheme)
{
    return (unsigned)scheme < SPH_SCHEME_COUNT ? schemes[scheme]->name : "unknown";
}

int sph_scheme_of(const char *name)
{
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme)
        if (strcmp(schemes[scheme]->name, name) == 0)
            return scheme;
    return -1;
}

void sph_scheme_names(char *out, unsigned long size)
{
    size_t used = 0;
    out[0] = '\0';
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT && used < size; ++scheme)
        used += (size_t)snprintf(out + used, size - used, "%s%s", scheme ? ", " : "",
                                 schemes[scheme]->name);
}

int sph_scheme_reads(const sph_scheme_row *row, const char *knob)
{
    for (const char *const *k = row->knobs; *k; ++k)
        if (strcmp(*k, knob) == 0)
            return 1;
    return 0;
}
