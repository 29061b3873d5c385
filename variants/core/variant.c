#include "variant.h"

#include "kernel.h"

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

int sph_needs_pairs(const sph_state *s)
{
    return (s->effects & SPH_PAIR_EFFECTS) != 0;
}

void sph_phase_prepare(const sph_variant *v, sph_state *s, void *workspace)
{
    if (sph_needs_pairs(s))
        sph_variant_prepare(v, s, workspace);
}

void sph_phase_density(const sph_variant *v, sph_state *s, void *workspace)
{
    if (sph_needs_pairs(s) && sph_scheme_of_state(s)->sums_density)
        v->density(s, workspace);
}

void sph_phase_accel(const sph_variant *v, sph_state *s, void *workspace, int parallel)
{
    if (sph_needs_pairs(s)) {
        v->accel(s, workspace);
        return;
    }
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_accel_start(s, &c, parallel);
}

void sph_compute_forces(const sph_variant *v, sph_state *s, void *workspace)
{
    sph_phase_prepare(v, s, workspace);
    sph_phase_density(v, s, workspace);
    sph_phase_accel(v, s, workspace, 0);
}

int sph_variant_integrates_in_parallel(const sph_variant *v, const sph_run_config *config)
{
    return v->parallel && config->threads > 1;
}
