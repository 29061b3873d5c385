#include <string.h>

#include "variant.h"

#define SPH_VARIANT(name) extern const sph_variant sph_variant_##name;
#include "../registry.def"
#undef SPH_VARIANT

static const sph_variant *const registry[] = {
#define SPH_VARIANT(name) &sph_variant_##name,
#include "../registry.def"
#undef SPH_VARIANT
};

size_t sph_variant_count(void)
{
    return sizeof registry / sizeof registry[0];
}

const sph_variant *sph_variant_at(size_t index)
{
    return index < sph_variant_count() ? registry[index] : NULL;
}

const sph_variant *sph_variant_find(const char *name)
{
    for (size_t i = 0; i < sph_variant_count(); ++i)
        if (strcmp(registry[i]->name, name) == 0)
            return registry[i];
    return NULL;
}

const sph_variant *sph_variant_oracle(void)
{
    for (size_t i = 0; i < sph_variant_count(); ++i)
        if (registry[i]->oracle)
            return registry[i];
    return registry[0];
}

const sph_variant *sph_variant_recommended(void)
{
    for (size_t i = 0; i < sph_variant_count(); ++i)
        if (registry[i]->recommended)
            return registry[i];
    return sph_variant_oracle();
}

const sph_variant *sph_variant_for_setup(void)
{
    for (size_t i = 0; i < sph_variant_count(); ++i)
        if (!registry[i]->parallel && registry[i]->cost_exponent == 1)
            return registry[i];
    return sph_variant_oracle();
}
