/* Each variant's traits against what it does (core/variant.h):
 *   reorders: the particle array's id order changes over a few steps (with
 *     --sort-every 1), and stays 0..n-1 when the trait is off;
 *   a serial variant's result does not depend on the thread count: its
 *     state after the steps is bitwise the same on 1 and 3 threads.
 * On the reference dam break at h = 0.04, both schemes. And the generated
 * effect dispatch (core/effects.h): every subset of every scheme's effects
 * reaches the pair loop compiled for exactly its scheme and term effects,
 * and a density pass the case of its scheme exactly when the scheme sums
 * its density.
 * Prints one line per failure and a closing "N passed, N failed". */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "dam_break.h"

#include "core/effects.h"
#include "core/init.h"
#include "core/integrate.h"
#include "core/scheme.h"
#include "core/variant.h"

enum { STEPS = 6 };

static int passed, failed;

static void check(int condition, const char *what, const char *variant, const char *scheme)
{
    if (condition) {
        ++passed;
    } else {
        ++failed;
        printf("FAILED %s (%s): %s\n", variant, scheme, what);
    }
}

/* The dam break after STEPS steps of variant v on `threads` threads, set up
 * by the scheme's row (NULL when out of memory). */
static sph_state *stepped(const sph_variant *v, sph_scheme scheme, int threads)
{
    sph_setup setup;
    sph_state *s = filled_dam_break(scheme, 1e-5, &setup);
    if (!s || set_up_scheme(s, &setup) != 0)
        return NULL;
    const sph_scheme_row *row = sph_scheme_at(scheme);
    const sph_run_config config = {.threads = threads, .sort_every = 1, .skin = SPH_DEFAULT_SKIN};
    omp_set_num_threads(threads);
    int ok = 1;
    void *workspace = sph_variant_create(v, s, &config, &ok);
    if (!ok) {
        sph_state_free(s);
        return NULL;
    }
    row->set_mass(s, &setup, v, workspace);
    const int parallel = sph_variant_integrates_in_parallel(v, &config);
    uint32_t particle;
    for (int step = 1; step <= STEPS; ++step) {
        sph_compute_forces(v, s, workspace);
        if (step == 1)
            sph_leapfrog_start(s, parallel, &particle);
        else
            sph_leapfrog_step(s, parallel, &particle);
    }
    sph_variant_destroy(v, workspace);
    return s;
}

static int in_id_order(const sph_state *s)
{
    for (size_t i = 0; i < s->n; ++i)
        if (s->particles[i].id != i)
            return 0;
    return 1;
}

/* The records by id, so that two runs compare whatever their order. */
static int same_by_id(const sph_state *a, const sph_state *b)
{
    if (a->n != b->n)
        return 0;
    sph_particle *by_id = calloc(a->n, sizeof *by_id);
    if (!by_id)
        return 0;
    for (size_t i = 0; i < a->n; ++i)
        by_id[a->particles[i].id] = a->particles[i];
    int same = 1;
    for (size_t i = 0; i < b->n && same; ++i) {
        sph_particle p = b->particles[i], q = by_id[p.id];
        p.next = q.next = 0; /* bin links are workspace, not result */
        same = memcmp(&p, &q, sizeof p) == 0;
    }
    free(by_id);
    return same;
}

/* A "pair loop" that records the constant it was compiled for. */
static inline __attribute__((always_inline)) void record_terms(const unsigned terms, unsigned *seen)
{
    *seen = terms;
}
SPH_PAIR_TERM_FUNCTIONS(record_terms_case, record_terms, (unsigned *seen), (seen))
/* The same for the density passes: a case per scheme that sums its density. */
SPH_DENSITY_FUNCTIONS(record_density_case, record_terms, (unsigned *seen), (seen))

static void check_dispatch(void)
{
    for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme) {
        const sph_scheme_row *row = sph_scheme_at((sph_scheme)scheme);
        sph_params params = sph_default_params();
        params.scheme = (sph_scheme)scheme;
        sph_state *s = sph_state_create(1, params, 0);
        check(s != NULL, "a one-particle state", "dispatch", row->name);
        if (!s)
            continue;
        check((row->terms_mask & ~row->effects) == 0, "its term effects are its own", "dispatch",
              row->name);
        check(row->terms == sph_scheme_terms_bit((sph_scheme)scheme),
              "its row's bit is not the bit of its index", "dispatch", row->name);
        unsigned density = ~0u;
        SPH_DISPATCH_DENSITY(s, record_density_case, &density);
        check(density == (row->sums_density ? row->terms : ~0u),
              row->sums_density ? "its density pass reached no case, or another scheme's"
                                : "a scheme that integrates its density reached a density case",
              "dispatch", row->name);
        for (unsigned effects = 0; effects <= SPH_KNOWN_EFFECTS; ++effects) {
            if (effects & ~row->effects)
                continue;
            s->effects = effects;
            unsigned seen = ~0u;
            SPH_DISPATCH_PAIR_TERMS(s, record_terms_case, &seen);
            check(seen == ((effects & row->terms_mask) | row->terms),
                  "a subset of its effects reached another loop", "dispatch", row->name);
        }
        sph_state_free(s);
    }
}

int main(void)
{
    check_dispatch();
    for (size_t i = 0; i < sph_variant_count(); ++i) {
        const sph_variant *v = sph_variant_at(i);
        for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme) {
            const char *name = sph_scheme_name((sph_scheme)scheme);
            sph_state *one = stepped(v, (sph_scheme)scheme, 1);
            sph_state *three = stepped(v, (sph_scheme)scheme, 3);
            check(one && three, "set up and stepped", v->name, name);
            if (one && three) {
                check(in_id_order(one) == !v->reorders,
                      v->reorders ? "says it reorders, kept the id order"
                                  : "says it keeps the order, reordered the particles",
                      v->name, name);
                if (!v->parallel)
                    check(same_by_id(one, three), "serial, yet 3 threads changed its result",
                          v->name, name);
            }
            sph_state_free(one);
            sph_state_free(three);
        }
    }
    printf("%d passed, %d failed\n", passed, failed);
    return failed != 0;
}
