/* The variants that keep neighbour lists across steps (skin_lists,
 * core/variant.h) never miss a pair within h. Each step the particles move
 * (kinematically, by v dt, so that no force can blow up the test), the
 * variant computes its forces, and the oracle variant of the same build
 * computes them afresh on a copy of the same state: the pairs within h
 * each counted must agree exactly (a list never adds a pair that is not
 * within h, so equal counts are equal sets), and the densities and
 * accelerations to within rounding.
 * - The speeds: up to the largest a stable run allows, a particle moving
 *   l = h/2 in one step (the acoustic CFL at Courant number 1, with the
 *   particle as fast as sound), so a pair closes in by up to h per step;
 *   and slow enough (0.07 h a step) that the lists are reused for a few
 *   steps before a particle has moved half the skin.
 * - Half-way, the particle array is reversed: the record at each index is
 *   then another, far from where the index was at the build, and the lists
 *   must be built again.
 * - Skins 0, 0.05 and the default; both schemes; and a clump of 500
 *   particles within h/4 of one point (lists of 499 each); at the default
 *   skin on 2 threads too.
 * Prints one line per failure and a closing "N passed, N failed". */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "dam_break.h"

#include "core/variant.h"

enum { STEPS = 12 };

static int passed, failed;

static void check(int condition, const char *what, const char *variant, const char *scheme,
                  const char *layout, double skin, double move)
{
    if (condition) {
        ++passed;
        return;
    }
    ++failed;
    printf("FAILED %s (%s, %s, skin %g, %g h a step): %s\n", variant, scheme, layout, skin, move,
           what);
}

/* A deterministic uniform number in [-1, 1). */
static double uniform(unsigned long long *seed)
{
    *seed = *seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*seed >> 11) / (double)(1ULL << 52) - 1;
}

/* The dam break at h = 0.04 (or the clump), set up by the scheme's row,
 * each particle given a random velocity of at most `move` h per dt and
 * particle 0 exactly that. */
static sph_state *made(sph_scheme scheme, int clump, double move, const sph_variant *setup_variant)
{
    sph_setup setup;
    sph_state *s = filled_dam_break(scheme, 1e-4, &setup);
    if (!s)
        return NULL;
    const sph_params params = s->params;
    unsigned long long seed = 12345;
    if (clump) {
        s->n = s->fluid_count = s->n < 500 ? s->n : 500;
        for (size_t i = 0; i < s->n; ++i) {
            s->particles[i].x = (real)(0.5 + 0.25 * params.h * uniform(&seed) / sqrt(2));
            s->particles[i].y = (real)(0.5 + 0.25 * params.h * uniform(&seed) / sqrt(2));
        }
    }
    if (set_up_scheme(s, &setup) != 0)
        return NULL;
    const sph_scheme_row *row = sph_scheme_at(scheme);
    const sph_run_config config = {.threads = 1, .sort_every = 1, .skin = SPH_DEFAULT_SKIN};
    int ok = 1;
    void *workspace = sph_variant_create(setup_variant, s, &config, &ok);
    if (!ok) {
        sph_state_free(s);
        return NULL;
    }
    row->set_mass(s, &setup, setup_variant, workspace);
    sph_variant_destroy(setup_variant, workspace);
    const double speed = move * params.h / params.dt;
    for (size_t i = 0; i < s->fluid_count; ++i) {
        s->particles[i].vx = (real)(speed * uniform(&seed) / sqrt(2));
        s->particles[i].vy = (real)(speed * uniform(&seed) / sqrt(2));
    }
    s->particles[0].vx = (real)speed;
    s->particles[0].vy = 0;
    return s;
}

static sph_state *copied(const sph_state *s)
{
    sph_state *copy = sph_state_create(s->n, s->params, s->effects);
    if (!copy)
        return NULL;
    sph_particle *particles = copy->particles;
    *copy = *s;
    copy->particles = particles;
    memcpy(particles, s->particles, s->n * sizeof *particles);
    return copy;
}

/* Whether a's rho, a and drho agree with b's (by id) to within `relative`
 * of the largest of each over b. */
static int agree(const sph_state *a, const sph_state *b, double relative)
{
    const sph_particle **by_id = calloc(b->n, sizeof *by_id);
    if (!by_id || a->n != b->n) {
        free(by_id);
        return 0;
    }
    double largest[3] = {0, 0, 0};
    for (size_t i = 0; i < b->n; ++i) {
        const sph_particle *p = &b->particles[i];
        by_id[p->id] = p;
        largest[0] = fmax(largest[0], fabs((double)p->rho));
        largest[1] = fmax(largest[1], hypot(p->ax, p->ay));
        largest[2] = fmax(largest[2], fabs((double)p->drho));
    }
    int same = 1;
    for (size_t i = 0; i < a->n && same; ++i) {
        const sph_particle *p = &a->particles[i], *q = by_id[p->id];
        same = q && fabs((double)p->rho - q->rho) <= relative * largest[0] &&
               hypot(p->ax - q->ax, p->ay - q->ay) <= relative * largest[1] &&
               fabs((double)p->drho - q->drho) <= relative * largest[2];
    }
    free(by_id);
    return same;
}

static void reverse(sph_state *s)
{
    for (size_t i = 0, j = s->n - 1; i < j; ++i, --j) {
        const sph_particle swap = s->particles[i];
        s->particles[i] = s->particles[j];
        s->particles[j] = swap;
    }
}

/* STEPS kinematic steps of v at this skin and speed on `threads` threads,
 * each checked against the oracle. */
static void follow(const sph_variant *v, sph_scheme scheme, int clump, double skin, double move,
                   int threads)
{
    const sph_variant *oracle = sph_variant_oracle();
    const char *scheme_name = sph_scheme_name(scheme);
    char layout[64];
    snprintf(layout, sizeof layout, "%s, %d thread%s", clump ? "clump" : "dam break", threads,
             threads > 1 ? "s" : "");
    sph_state *s = made(scheme, clump, move, sph_variant_for_setup());
    const sph_run_config config = {.threads = threads, .sort_every = 1, .skin = skin};
    int ok = 1;
    void *workspace = s ? sph_variant_create(v, s, &config, &ok) : NULL;
    check(s && ok, "set up", v->name, scheme_name, layout, skin, move);
    if (!s || !ok) {
        sph_state_free(s);
        return;
    }
    int counts_agree = 1, forces_agree = 1;
    const long long builds_before = s->pairs.list_builds;
    for (int step = 0; step < STEPS; ++step) {
        if (step == STEPS / 2)
            reverse(s);
        const long long before = s->pairs.interactions;
        sph_compute_forces(v, s, workspace);
        sph_state *fresh = copied(s);
        if (!fresh) {
            counts_agree = 0;
            break;
        }
        fresh->pairs = (sph_pair_counts){0};
        sph_compute_forces(oracle, fresh, NULL);
        counts_agree &= (s->pairs.interactions - before) * oracle->pair_visits ==
                        fresh->pairs.interactions * v->pair_visits;
        forces_agree &= agree(s, fresh, 1e-4);
        sph_state_free(fresh);
        for (size_t i = 0; i < s->n; ++i) {
            if (s->particles[i].id >= s->fluid_count)
                continue;
            s->particles[i].x += (real)(s->particles[i].vx * s->params.dt);
            s->particles[i].y += (real)(s->particles[i].vy * s->params.dt);
        }
    }
    const long long builds = s->pairs.list_builds - builds_before;
    check(counts_agree, "missed (or added) a pair within h", v->name, scheme_name, layout, skin,
          move);
    check(forces_agree, "forces differ from the oracle's beyond rounding", v->name, scheme_name,
          layout, skin, move);
    /* A build every step when a particle moves half the skin in one; one at
     * the start and one for the reversal at least. */
    const int every_step = move >= 0.5 * skin;
    check(every_step ? builds == STEPS : builds >= 2 && builds < STEPS,
          every_step ? "a particle moved past half the skin and the lists were kept"
                     : "slow particles, yet the lists were not reused (or not rebuilt)",
          v->name, scheme_name, layout, skin, move);
    sph_variant_destroy(v, workspace);
    sph_state_free(s);
}

int main(void)
{
    omp_set_num_threads(1);
    const double skins[] = {0, 0.05, SPH_DEFAULT_SKIN};
    const double moves[] = {0.5, 0.07};
    for (size_t i = 0; i < sph_variant_count(); ++i) {
        const sph_variant *v = sph_variant_at(i);
        if (!v->skin_lists)
            continue;
        for (int scheme = 0; scheme < SPH_SCHEME_COUNT; ++scheme) {
            for (size_t k = 0; k < sizeof skins / sizeof skins[0]; ++k)
                for (size_t m = 0; m < sizeof moves / sizeof moves[0]; ++m)
                    follow(v, (sph_scheme)scheme, 0, skins[k], moves[m], 1);
            follow(v, (sph_scheme)scheme, 1, SPH_DEFAULT_SKIN, 0.07, 1);
            /* Two threads: each builds, fills and sums its own share of the
             * lists, which must meet exactly (a write past a share's end once
             * reached the next thread's lists). */
            for (size_t m = 0; m < sizeof moves / sizeof moves[0]; ++m)
                follow(v, (sph_scheme)scheme, 0, SPH_DEFAULT_SKIN, moves[m], 2);
            follow(v, (sph_scheme)scheme, 1, SPH_DEFAULT_SKIN, 0.07, 2);
        }
    }
    printf("%d passed, %d failed\n", passed, failed);
    return failed != 0;
}
