/* Structure tests of the cell list (variants/core/bins.c) on random clouds:
 * every particle in exactly one bin, bins never outnumbering particles, the
 * neighbour bins of a particle covering every particle within h (checked by
 * brute force, with particles placed exactly on bin edges and in the last
 * column and row), and a sort leaving each bin contiguous; the parallel
 * counting sort (core/counting_sort.c) giving the serial stable order on 1,
 * 2, 3 and 8 threads, and the parallel bin build (parallel3's) the serial
 * build's lists. Prints one line per failure and a closing "N passed, N
 * failed". */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#include "core/bins.h"
#include "core/counting_sort.h"
#include "core/effects.h"

static int passed, failed;

static void check(int condition, const char *what, const char *label)
{
    if (condition) {
        ++passed;
    } else {
        ++failed;
        printf("FAILED %s: %s\n", label, what);
    }
}

static double uniform(unsigned long long *seed)
{
    *seed = *seed * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*seed >> 11) / 9007199254740992.0;
}

static sph_state *cloud(size_t n, double cx, double cy, double spread, double h,
                        unsigned long long seed)
{
    sph_params params = sph_default_params();
    params.h = h;
    sph_state *s = sph_state_create(n, params, SPH_PRESSURE | SPH_VISCOSITY);
    for (size_t i = 0; i < n; ++i) {
        s->particles[i].x = (real)(cx + spread * (uniform(&seed) - 0.5));
        s->particles[i].y = (real)(cy + spread * (uniform(&seed) - 0.5));
    }
    return s;
}

/* Moves some particles exactly onto interior bin edges and onto the far
 * edges of the bounding box (the last column and row), keeping the box. */
static void place_on_edges(sph_state *s, const sph_bins *b)
{
    size_t next = 0;
    double high_x = s->particles[0].x, high_y = s->particles[0].y;
    for (size_t i = 1; i < s->n; ++i) {
        if (s->particles[i].x > high_x)
            high_x = s->particles[i].x;
        if (s->particles[i].y > high_y)
            high_y = s->particles[i].y;
    }
    for (int k = 1; k < b->nx && next + 2 < s->n; ++k, next += 2) {
        s->particles[next].x = (real)(b->x0 + k * b->width);
        s->particles[next + 1].x = (real)high_x;
    }
    for (int k = 1; k < b->ny && next + 2 < s->n; ++k, next += 2) {
        s->particles[next].y = (real)(b->y0 + k * b->width);
        s->particles[next + 1].y = (real)high_y;
    }
}

static void check_membership(const sph_state *s, const sph_bins *b, const char *label)
{
    const size_t bins = (size_t)b->nx * (size_t)b->ny;
    check(bins <= s->n, "bins outnumber particles", label);
    unsigned *visits = calloc(s->n, sizeof *visits);
    int consistent = 1;
    for (size_t k = 0; k < bins; ++k)
        for (uint32_t j = b->head[k]; j != SPH_NO_PARTICLE; j = s->particles[j].next) {
            ++visits[j];
            consistent &= b->bin_of[j] == k;
        }
    int once = 1;
    for (size_t i = 0; i < s->n; ++i)
        once &= visits[i] == 1;
    check(once, "a particle is not in exactly one bin", label);
    check(consistent, "bin_of disagrees with the lists", label);
    free(visits);
}

static void check_neighbours(const sph_state *s, const sph_bins *b, const char *label)
{
    const real h2 = (real)(s->params.h * s->params.h);
    unsigned char *reached = malloc(s->n);
    int covered = 1, at_most_four = 1;
    for (size_t i = 0; i < s->n && covered; ++i) {
        uint32_t nearby[SPH_MAX_NEIGHBOR_BINS];
        const int count = sph_bins_neighbors(b, s->particles[i].x, s->particles[i].y,
                                             s->params.h, nearby);
        at_most_four &= count >= 1 && count <= 4;
        memset(reached, 0, s->n);
        for (int k = 0; k < count; ++k)
            for (uint32_t j = b->head[nearby[k]]; j != SPH_NO_PARTICLE; j = s->particles[j].next)
                reached[j] = 1;
        for (size_t j = 0; j < s->n; ++j) {
            const real dx = s->particles[i].x - s->particles[j].x;
            const real dy = s->particles[i].y - s->particles[j].y;
            if (dx * dx + dy * dy < h2 && !reached[j]) {
                covered = 0;
                printf("  particle %zu misses %zu at r^2 = %g (h^2 = %g)\n", i, j,
                       (double)(dx * dx + dy * dy), (double)h2);
            }
        }
    }
    check(at_most_four, "a query returned no bin or more than 4", label);
    check(covered, "neighbour bins miss a particle within h", label);
    free(reached);
}

static void check_sort(sph_state *s, sph_bins *b, const char *label)
{
    sph_particle *spare = malloc(s->n * sizeof *spare);
    sph_particle *by_id = malloc(s->n * sizeof *by_id);
    for (size_t i = 0; i < s->n; ++i)
        by_id[s->particles[i].id] = s->particles[i];
    sph_bins_sort(b, s, &spare);
    sph_bins_build(b, s);
    int contiguous = 1;
    const size_t bins = (size_t)b->nx * (size_t)b->ny;
    for (size_t k = 0; k < bins; ++k) {
        uint32_t expected = b->head[k];
        for (uint32_t j = b->head[k]; j != SPH_NO_PARTICLE; j = s->particles[j].next)
            contiguous &= j == expected++;
    }
    for (size_t i = 1; i < s->n; ++i)
        contiguous &= b->bin_of[i - 1] <= b->bin_of[i];
    unsigned char *seen = calloc(s->n, 1);
    int kept = 1;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        kept &= p->id < s->n && !seen[p->id];
        if (p->id < s->n) {
            seen[p->id] = 1;
            kept &= p->x == by_id[p->id].x && p->y == by_id[p->id].y;
        }
    }
    check(contiguous, "a bin is not contiguous after the sort", label);
    check(kept, "the sort lost or changed particles", label);
    free(by_id);
    free(seen);
    free(spare);
}

static void check_parallel_build(const sph_state *s, int threads, const char *label);

static void run_case(size_t n, double cx, double cy, double spread, double h,
                     unsigned long long seed)
{
    char label[160];
    snprintf(label, sizeof label, "n=%zu centre=(%g,%g) spread=%g h=%g seed=%llu", n, cx, cy,
             spread, h, seed);
    sph_state *s = cloud(n, cx, cy, spread, h, seed);
    sph_bins b;
    if (sph_bins_init(&b, n) != 0) {
        check(0, "out of memory", label);
        return;
    }
    sph_bins_build(&b, s);
    place_on_edges(s, &b);
    sph_bins_build(&b, s);
    check_membership(s, &b, label);
    check_neighbours(s, &b, label);
    check_sort(s, &b, label);
    check_membership(s, &b, label);
    check_neighbours(s, &b, label);
    check_parallel_build(s, 3, label);
    sph_bins_free(&b);
    sph_state_free(s);
}

/* The parallel counting sort against the serial stable one: the same
 * starts and every particle placed after the earlier ones of its key. */
static void check_counting_sort(size_t n, uint32_t keys, int threads, unsigned long long seed)
{
    char label[96];
    snprintf(label, sizeof label, "counting sort n=%zu keys=%u threads=%d", n, keys, threads);
    uint32_t *key = malloc(n * sizeof *key), *start = malloc((keys + 1) * sizeof *start);
    uint32_t *place = malloc(n * sizeof *place), *expected = malloc(n * sizeof *expected);
    uint32_t *seen = calloc(keys + 1, sizeof *seen);
    sph_counting_sort sort;
    if (!key || !start || !place || !expected || !seen ||
        sph_counting_sort_init(&sort, keys, threads) != 0) {
        check(0, "out of memory", label);
        return;
    }
    for (size_t i = 0; i < n; ++i)
        key[i] = (uint32_t)(uniform(&seed) * keys) % keys;
    for (size_t i = 0; i < n; ++i)
        ++seen[key[i] + 1];
    for (uint32_t k = 0; k < keys; ++k)
        seen[k + 1] += seen[k];
    for (size_t i = 0; i < n; ++i)
        expected[i] = seen[key[i]]++;
#pragma omp parallel num_threads(threads)
    {
        sph_counting_sort_count(&sort, key, n, keys, start);
        const int thread = omp_get_thread_num();
        size_t first, end;
        sph_counting_sort_chunk(n, thread, omp_get_num_threads(), &first, &end);
        for (size_t i = first; i < end; ++i)
            place[i] = sph_counting_sort_place(&sort, thread, key[i]);
    }
    int same = start[keys] == n;
    for (size_t i = 0; i < n; ++i)
        same &= place[i] == expected[i];
    check(same, "the parallel sort is not the serial stable one", label);
    sph_counting_sort_free(&sort);
    free(key);
    free(start);
    free(place);
    free(expected);
    free(seen);
}

/* parallel3's parallel prepare against the serial one, on copies of one
 * state: the same sorted records and the same bins, lists and heads, on a
 * sort step and on the rebin-only step after it. */
static void check_parallel_build(const sph_state *s, int threads, const char *label)
{
    const sph_run_config config = {.threads = threads, .sort_every = 2, .skin = SPH_DEFAULT_SKIN};
    sph_state *serial = sph_state_create(s->n, s->params, s->effects);
    sph_state *parallel = sph_state_create(s->n, s->params, s->effects);
    int ok_serial = 0, ok_parallel = 0;
    sph_cell_workspace *ws = serial ? sph_cell_workspace_create(serial, &config, &ok_serial) : NULL;
    sph_cell_workspace *wp = parallel ? sph_cell_workspace_create_parallel(parallel, &config, &ok_parallel) : NULL;
    if (!ok_serial || !ok_parallel) {
        check(0, "out of memory", label);
    } else {
        int same = 1;
        for (int step = 0; step < 2; ++step) {
            memcpy(serial->particles, s->particles, s->n * sizeof *s->particles);
            memcpy(parallel->particles, s->particles, s->n * sizeof *s->particles);
            if (step == 1) { /* move the particles a little: the rebin sees a new order */
                for (size_t i = 0; i < s->n; ++i) {
                    serial->particles[i].x = parallel->particles[i].x = s->particles[s->n - 1 - i].x;
                    serial->particles[i].y = parallel->particles[i].y = s->particles[s->n - 1 - i].y;
                }
            }
            sph_cell_prepare_sorted(serial, ws);
            sph_cell_prepare_sorted_parallel(parallel, wp);
            const size_t bins = (size_t)ws->bins.nx * (size_t)ws->bins.ny;
            same &= ws->bins.nx == wp->bins.nx && ws->bins.ny == wp->bins.ny;
            for (size_t k = 0; same && k < bins; ++k)
                same &= ws->bins.head[k] == wp->bins.head[k];
            for (size_t i = 0; same && i < s->n; ++i)
                same &= serial->particles[i].id == parallel->particles[i].id &&
                        serial->particles[i].next == parallel->particles[i].next &&
                        ws->bins.bin_of[i] == wp->bins.bin_of[i];
        }
        check(same, "the parallel build differs from the serial one", label);
    }
    sph_cell_workspace_destroy(ws);
    sph_cell_workspace_destroy(wp);
    sph_state_free(serial);
    sph_state_free(parallel);
}

int main(void)
{
    const int thread_counts[] = {1, 2, 3, 8};
    unsigned long long sort_seed = 99;
    for (size_t t = 0; t < sizeof thread_counts / sizeof thread_counts[0]; ++t) {
        check_counting_sort(1, 1, thread_counts[t], sort_seed++);
        check_counting_sort(5, 7, thread_counts[t], sort_seed++);  /* fewer particles than threads */
        check_counting_sort(1000, 1, thread_counts[t], sort_seed++);
        check_counting_sort(5000, 4999, thread_counts[t], sort_seed++);
        check_counting_sort(20000, 300, thread_counts[t], sort_seed++);
    }
    const double hs[] = {0.01, 0.05, 0.3, 2.0};
    const size_t sizes[] = {1, 2, 17, 400, 3000};
    unsigned long long seed = 1;
    for (size_t k = 0; k < sizeof hs / sizeof hs[0]; ++k)
        for (size_t m = 0; m < sizeof sizes / sizeof sizes[0]; ++m) {
            run_case(sizes[m], 0.5, 0.5, 1.0, hs[k], seed++);
            run_case(sizes[m], 1e3, -1e3, 10.0, hs[k], seed++); /* far outside the unit box */
            run_case(sizes[m], 0.3, 0.7, hs[k] / 10, hs[k], seed++); /* all in one bin */
            run_case(sizes[m], 0.5, 0.5, 0.0, hs[k], seed++); /* all on one point */
        }
    printf("test_bins: %d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
