#include "variant.h"

void *sph_variant_create(const sph_variant *v, const sph_state *s, const sph_run_config *config,
                         int *ok)
{
    *ok = 1;
    return v->create ? v->create(s, config, ok) : NULL;
}

void sph_variant_destroy(const sph_variant *v, void *workspace)
{
    if (v->destroy)
        v->destroy(workspace);
}

void sph_variant_prepare(const sph_variant *v, sph_state *s, void *workspace)
{
    if (v->prepare)
        v->prepare(s, workspace);
}

void sph_compute_density(const sph_variant *v, sph_state *s, void *workspace)
{
    sph_variant_prepare(v, s, workspace);
    v->density(s, workspace);
}

void sph_compute_forces(const sph_variant *v, sph_state *s, void *workspace)
{
    sph_compute_density(v, s, workspace);
    v->accel(s, workspace);
}

int sph_variant_integrates_in_parallel(const sph_variant *v, const sph_run_config *config)
{
    return v->parallel && config->threads > 1;
}
