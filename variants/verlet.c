/* verlet: neighbour lists with a skin, reused across steps (issue 22; the
 * buffered lists of LAMMPS and GROMACS).
 * - A build sorts the particle records by cell (cells of width just over
 *   R = h (1 + skin), core/counting_sort.h), then lists for each particle
 *   every j within R of it in one pass over the 3 x 3 stencil: each thread
 *   packs its particles' neighbours into a scratch of its own (a vector
 *   left-pack, 8 candidates at a time), and once the groups' lengths are
 *   summed, moves them into the groups' slots. A second pass over the
 *   stencil, to count before filling, would cost as much as the first.
 * - The lists are kept by groups of VERLET_LANES consecutive particles
 *   (neighbours in the sort): slot k of a group holds the k-th neighbour of
 *   each of its particles side by side, and the group's lists are as long
 *   as its longest, the shorter ones padded with the particle itself (a
 *   pair j = i, never within h). A pair loop then runs across the group's
 *   particles, one lane each, with no remainder and no mask but "within h":
 *   a reference particle lists ~8 neighbours, too few for a vector loop of
 *   its own.
 * - The lists are reused while no particle has moved more than skin h / 2
 *   since the build: two particles then close in by at most skin h, so a
 *   pair now within h was within R at the build and is listed. Each step
 *   copies the records' x, y, vx, vy (rho, p/rho^2) into arrays in the same
 *   pass that measures the largest displacement; past skin h / 2 the lists
 *   are built again. The records keep their order between builds, and the
 *   lists are by index: what is measured is the record at each index, so
 *   records put in another order by someone else are moves like any other.
 * - In a float AVX2 build the acceleration loads each slot's neighbours
 *   from packed records (core/pair_cache.h): one 32-byte load a lane and an
 *   8 x 8 transpose give all their fields, where gathering each field lane
 *   by lane (GCC's emulated gathers: a scalar load and an insert each) cost
 *   most of the pair loop. The density reads x and y only, from the arrays.
 * - Every slot is evaluated and kept only within h (a select): the terms
 *   are core/kernel.h's, so the physics is every variant's. Each particle
 *   writes only its own sums: OpenMP over groups, no atomics, the result
 *   the same on any thread count.
 * - Lists longer than VERLET_MAX_MEAN_LIST per particle on average (a clump
 *   of coincident particles would make them O(n^2)), or memory the lists
 *   cannot get, leave the build without lists: each pass then searches the
 *   build's cells, which is exact for the same reason (a pair within h now
 *   was within R, so in neighbouring cells of width >= R at the build). */
#include <stdlib.h>
#include <string.h>

#include <omp.h>

#if defined(__AVX2__) && !defined(SPH_DOUBLE)
#include <immintrin.h>
/* The build's left-pack of 8 float candidates in one 256-bit vector; any
 * other build (double, or no AVX2) packs one candidate at a time. */
#define VERLET_PACK_LANES 8u
#endif

#include "core/counting_sort.h"
#include "core/grid.h"
#include "core/kernel.h"
#include "core/pair_cache.h"
#include "core/scheme.h"
#include "core/traffic.h"
#include "core/variant.h"

/* Relative margins that rounding can never cross: the cells and the list
 * radius are this much wider than R, and a rebuild comes this much before
 * skin h / 2. A distance computed in floating point is within a few
 * epsilon of the exact one, relatively, whatever the coordinates' size. */
#define VERLET_MARGIN 1e-5
/* Past this many list entries per particle on average, a build keeps no
 * lists (the passes search the cells instead). */
#define VERLET_MAX_MEAN_LIST 256
/* The particles of a group: one 256-bit vector of floats (two of doubles,
 * half of a 512-bit one). */
#define VERLET_LANES 8u
/* A build's fill compacts this many candidates at a time. */
#define VERLET_FILL_BLOCK 256u
/* Each thread's scratch to begin with (it grows by doubling): never a null
 * pointer to offset or copy into. */
#define VERLET_SCRATCH_START 4096u

/* One thread's neighbours of a build, particle after particle (key[i] of
 * them each), before they move into the groups' slots. */
typedef struct verlet_scratch {
    uint32_t *near;
    size_t capacity;
    int full; /* it could not grow: its particles are counted, not kept */
} verlet_scratch;

typedef struct verlet_workspace {
    sph_grid grid;
    sph_counting_sort sort;
    /* The cell of each particle in array order before the sort; after it,
     * how many j each particle lists. */
    uint32_t *key;
    uint32_t *start;     /* first sorted index of each cell (cells + 1) */
    uint32_t *home;      /* the cell of each particle at the build */
    sph_particle *spare; /* target of the sort */
    /* The particles' fields in array order, copied every step; VERLET_LANES
     * entries of 1 past n, for the lanes of a last group past n. */
    sph_pair_arrays a;
#ifdef SPH_PAIR_RECORDS
    /* The same fields as packed records (core/pair_cache.h), which the
     * acceleration's slots load whole. */
    float *records;
#endif
    /* Each particle's position at the build. */
    real *x_built, *y_built;
    /* Group g (particles g VERLET_LANES ...) has the slots
     * offset[g]..offset[g + 1]: j of its lane l at slot k is
     * list[k VERLET_LANES + l]. */
    size_t *offset;
    uint32_t *list;
    size_t groups;
    size_t list_capacity;
    int listed; /* the build has lists; else the passes search its cells */
    int built;
    double skin;          /* a fraction of h */
    double rebuild_move2; /* (skin h / 2)^2, less the margin */
    real list_r2;         /* R^2, with the margin */
    verlet_scratch *scratch; /* one per thread */
#ifdef VERLET_PACK_LANES
    /* For each mask of the candidates kept, their lanes in order: the
     * permutation that packs them to the front. */
    uint32_t pack[1u << VERLET_PACK_LANES][VERLET_PACK_LANES];
#endif
    size_t n;
    int threads;
} verlet_workspace;

static void verlet_destroy(void *workspace)
{
    verlet_workspace *w = workspace;
    if (!w)
        return;
    sph_counting_sort_free(&w->sort);
    for (int t = 0; w->scratch && t < w->threads; ++t)
        free(w->scratch[t].near);
    free(w->scratch);
    void *arrays[] = {w->key,     w->start,   w->home,   w->spare,
                      w->x_built, w->y_built, w->offset, w->list};
    for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; ++k)
        free(arrays[k]);
    sph_pair_arrays_free(&w->a);
#ifdef SPH_PAIR_RECORDS
    free(w->records);
#endif
    free(w);
}

static void *verlet_create(const sph_state *s, const sph_run_config *config, int *ok)
{
    verlet_workspace *w = calloc(1, sizeof *w);
    const size_t n = s->n ? s->n : 1;
    *ok = 0;
    if (!w)
        return NULL;
    w->n = n;
    w->threads = config->threads > 0 ? config->threads : 1;
    w->skin = config->skin;
    const double h = s->params.h;
    const double move = 0.5 * config->skin * h;
    w->rebuild_move2 = move * move * (1 - VERLET_MARGIN);
    const double radius = h * (1 + config->skin) * (1 + VERLET_MARGIN);
    w->list_r2 = (real)(radius * radius);
    w->key = malloc(n * sizeof *w->key);
    w->start = malloc((n + 1) * sizeof *w->start);
    w->home = malloc(n * sizeof *w->home);
    w->spare = malloc(n * sizeof *w->spare);
    w->groups = (n + VERLET_LANES - 1) / VERLET_LANES;
    w->offset = calloc(w->groups + 1, sizeof *w->offset);
    w->scratch = calloc((size_t)w->threads, sizeof *w->scratch);
#ifdef VERLET_PACK_LANES
    for (unsigned mask = 0; mask < 1u << VERLET_PACK_LANES; ++mask) {
        unsigned kept = 0;
        for (unsigned lane = 0; lane < VERLET_PACK_LANES; ++lane)
            if (mask >> lane & 1u)
                w->pack[mask][kept++] = lane;
        while (kept < VERLET_PACK_LANES)
            w->pack[mask][kept++] = 0;
    }
#endif
    real **arrays[] = {&w->x_built, &w->y_built};
    int failed = !w->scratch;
    for (int t = 0; w->scratch && t < w->threads; ++t) {
        w->scratch[t].near = malloc(VERLET_SCRATCH_START * sizeof *w->scratch[t].near);
        w->scratch[t].capacity = w->scratch[t].near ? VERLET_SCRATCH_START : 0;
        failed |= w->scratch[t].near == NULL;
    }
    failed |= !w->key || !w->start || !w->home || !w->spare || !w->offset ||
                 sph_counting_sort_init(&w->sort, n, config->threads) != 0 ||
                 sph_pair_arrays_create(&w->a, n, VERLET_LANES) != 0;
#ifdef SPH_PAIR_RECORDS
    w->records = sph_pair_records_create(n, VERLET_LANES);
    failed |= w->records == NULL;
#endif
    for (size_t k = 0; k < sizeof arrays / sizeof arrays[0]; ++k) {
        *arrays[k] = malloc((n + VERLET_LANES) * sizeof(real));
        failed |= *arrays[k] == NULL;
        for (size_t j = n; *arrays[k] && j < n + VERLET_LANES; ++j)
            (*arrays[k])[j] = 1;
    }
    if (failed) {
        verlet_destroy(w);
        return NULL;
    }
    *ok = 1;
    return w;
}

/* Record p's pair fields into index k of the arrays (core/pair_cache.h)
 * and of the packed records. */
static inline void load_at(verlet_workspace *w, unsigned scheme, const sph_kernel_constants *c,
                           size_t k, const sph_particle *p)
{
    sph_pair_arrays_load(scheme, c, &w->a, k, p);
#ifdef SPH_PAIR_RECORDS
    sph_pair_record_store(&w->a, w->records, k);
#endif
}

/* The records' pair fields into the arrays (core/pair_cache.h), and
 * whether the lists still hold:
 * no record has moved skin h / 2 from where its index was at the build. A
 * NaN displacement is a move too far. */
static int refresh(sph_state *s, verlet_workspace *w, unsigned scheme,
                   const sph_kernel_constants *c)
{
    const sph_particle *p = s->particles;
    const long long n = (long long)s->n;
    const real move2 = (real)w->rebuild_move2;
    int stale = 0;
#pragma omp parallel for num_threads(w->threads) schedule(static) reduction(| : stale)
    for (long long i = 0; i < n; ++i) {
        load_at(w, scheme, c, (size_t)i, &p[i]);
        const real dx = p[i].x - w->x_built[i], dy = p[i].y - w->y_built[i];
        stale |= !(dx * dx + dy * dy <= move2);
    }
    return !stale;
}

/* The build's sort: cell keys, the counting sort, each record to its place
 * with its fields into the arrays and its cell and position kept. */
static void sort_by_cell(sph_state *s, verlet_workspace *w, unsigned scheme,
                         const sph_kernel_constants *c)
{
    double low[2], high[2];
    sph_grid_bounds(s, w->threads > 1, low, high);
    const double min_width = s->params.h * (1 + w->skin) * (1 + 2 * VERLET_MARGIN);
    w->grid = sph_grid_choose(low, high, s->n, min_width);
    const sph_grid *g = &w->grid;
    const uint32_t cells = (uint32_t)g->nx * (uint32_t)g->ny;
    const size_t n = s->n;
    const sph_particle *p = s->particles;
    sph_particle *target = w->spare;
#pragma omp parallel num_threads(w->sort.threads)
    {
#pragma omp for schedule(static)
        for (size_t i = 0; i < n; ++i)
            w->key[i] = sph_grid_cell(g, p[i].x, p[i].y);
        sph_counting_sort_count(&w->sort, w->key, n, cells, w->start);
        const int thread = omp_get_thread_num();
        size_t first, end;
        sph_counting_sort_chunk(n, thread, omp_get_num_threads(), &first, &end);
        for (size_t i = first; i < end; ++i) {
            const uint32_t k = sph_counting_sort_place(&w->sort, thread, w->key[i]);
            target[k] = p[i];
            w->home[k] = w->key[i];
            w->x_built[k] = p[i].x;
            w->y_built[k] = p[i].y;
            load_at(w, scheme, c, k, &p[i]);
        }
    }
    w->spare = s->particles;
    s->particles = target;
}

static sph_stencil stencil_at(const verlet_workspace *w, size_t i)
{
    const uint32_t nx = (uint32_t)w->grid.nx;
    return sph_grid_stencil(&w->grid, w->start, (int)(w->home[i] % nx), (int)(w->home[i] / nx));
}

/* Whether j != i lies within R of (xi, yi). */
static inline int within_list_radius(const verlet_workspace *w, real xi, real yi, size_t i, size_t j)
{
    const real dx = xi - w->a.x[j], dy = yi - w->a.y[j];
    return (dx * dx + dy * dy < w->list_r2) & (j != i);
}

/* The j in [low, high) within R of particle i, written to near (room for
 * high - low + VERLET_LANES entries: a vector store writes whole vectors);
 * returns their count. Branch-free: a branch on the distance would be
 * mispredicted about once a candidate in three. */
static size_t near_of(const verlet_workspace *w, uint32_t i, uint32_t low, uint32_t high,
                      uint32_t *near)
{
    const real xi = w->a.x[i], yi = w->a.y[i];
    size_t found = 0;
    uint32_t j = low;
#ifdef VERLET_PACK_LANES
    const __m256 vxi = _mm256_set1_ps(xi), vyi = _mm256_set1_ps(yi);
    const __m256 radius2 = _mm256_set1_ps(w->list_r2);
    const __m256i self = _mm256_set1_epi32((int)i), step = _mm256_set1_epi32(VERLET_PACK_LANES);
    __m256i index = _mm256_add_epi32(_mm256_set1_epi32((int)low),
                                     _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
    for (; j + VERLET_PACK_LANES <= high; j += VERLET_PACK_LANES) {
        const __m256 dx = _mm256_sub_ps(vxi, _mm256_loadu_ps(w->a.x + j));
        const __m256 dy = _mm256_sub_ps(vyi, _mm256_loadu_ps(w->a.y + j));
        const __m256 r2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
        const unsigned within = (unsigned)_mm256_movemask_ps(_mm256_cmp_ps(r2, radius2, _CMP_LT_OQ));
        const unsigned is_self =
            (unsigned)_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(index, self)));
        const unsigned kept = within & ~is_self;
        const __m256i order = _mm256_loadu_si256((const __m256i *)w->pack[kept]);
        _mm256_storeu_si256((__m256i *)(near + found), _mm256_permutevar8x32_epi32(index, order));
        found += (size_t)__builtin_popcount(kept);
        index = _mm256_add_epi32(index, step);
    }
#endif
    for (; j < high; ++j) {
        near[found] = j;
        found += (size_t)within_list_radius(w, xi, yi, i, j);
    }
    return found;
}

/* Room in a thread's scratch for `needed` entries: it grows by doubling,
 * to at most `bound` (past which the build keeps no lists anyway); 0 when
 * it cannot. */
static int scratch_room(verlet_scratch *sc, size_t needed, size_t bound)
{
    if (needed <= sc->capacity)
        return 1;
    if (needed > bound)
        return 0;
    size_t capacity = sc->capacity ? 2 * sc->capacity : VERLET_SCRATCH_START;
    capacity = capacity < needed ? needed : capacity > bound ? bound : capacity;
    uint32_t *grown = realloc(sc->near, capacity * sizeof *grown);
    if (!grown)
        return 0;
    sc->near = grown;
    sc->capacity = capacity;
    return 1;
}

/* Particle i's neighbours appended to its thread's scratch at *used, each
 * stencil row by blocks of VERLET_FILL_BLOCK candidates: straight into the
 * scratch where it has room for a block's every candidate, else through a
 * buffer, so that no write passes its end. Returns their count, kept or
 * not (a full scratch still counts). Adds the stencil's size to *checked. */
static uint32_t gather_near(const verlet_workspace *w, verlet_scratch *sc, size_t i,
                            size_t *used, size_t bound, long long *checked)
{
    const sph_stencil st = stencil_at(w, i);
    uint32_t near[VERLET_FILL_BLOCK + VERLET_LANES];
    size_t count = 0;
    for (int r = 0; r < st.rows; ++r) {
        *checked += (long long)(st.high[r] - st.low[r]);
        for (uint32_t block = st.low[r]; block < st.high[r]; block += VERLET_FILL_BLOCK) {
            const uint32_t end = st.high[r] - block > VERLET_FILL_BLOCK ? block + VERLET_FILL_BLOCK
                                                                        : st.high[r];
            const size_t at = *used + count;
            if (!sc->full && at + (end - block) + VERLET_LANES <= sc->capacity) {
                count += near_of(w, (uint32_t)i, block, end, sc->near + at);
                continue;
            }
            const size_t found = near_of(w, (uint32_t)i, block, end, near);
            sc->full |= !sc->full && !scratch_room(sc, at + found, bound);
            if (!sc->full && found)
                memcpy(sc->near + at, near, found * sizeof *near);
            count += found;
        }
    }
    *used += count;
    return (uint32_t)count;
}

/* The lists of the build, in one pass over the stencil: each thread finds
 * its groups' neighbours (into key and its scratch) and each group's length
 * (its longest); the offsets are summed; then each thread moves its groups'
 * neighbours into their slots, padded with the particle itself. No lists
 * when they would be too long (past VERLET_MAX_MEAN_LIST entries per
 * particle, a decision of the counts alone, the same on any thread count)
 * or the memory is not there. Adds the candidates met to *checked. */
static void build_lists(verlet_workspace *w, size_t n, long long *checked)
{
    const size_t bound = VERLET_MAX_MEAN_LIST * n;
    long long met = 0;
#pragma omp parallel num_threads(w->threads) reduction(+ : met)
    {
        const int thread = omp_get_thread_num();
        size_t first, end;
        sph_counting_sort_chunk(w->groups, thread, omp_get_num_threads(), &first, &end);
        verlet_scratch *sc = &w->scratch[thread];
        sc->full = 0;
        size_t used = 0;
        for (size_t g = first; g < end; ++g) {
            uint32_t longest = 0;
            for (size_t i = g * VERLET_LANES; i < n && i < (g + 1) * VERLET_LANES; ++i) {
                w->key[i] = gather_near(w, sc, i, &used, bound, &met);
                longest = w->key[i] > longest ? w->key[i] : longest;
            }
            w->offset[g + 1] = longest;
        }
#pragma omp barrier
#pragma omp single
        {
            int full = 0;
            for (int t = 0; t < omp_get_num_threads(); ++t)
                full |= w->scratch[t].full;
            w->offset[0] = 0;
            for (size_t g = 0; g < w->groups; ++g)
                w->offset[g + 1] += w->offset[g];
            const size_t total = w->offset[w->groups] * VERLET_LANES;
            w->listed = !full && total <= bound;
            if (w->listed && total > w->list_capacity) {
                /* A margin, so that a few growing builds do not each
                 * reallocate. */
                const size_t capacity = total + total / 4 + VERLET_LANES;
                uint32_t *grown = realloc(w->list, capacity * sizeof *grown);
                w->listed = grown != NULL;
                if (grown) {
                    w->list = grown;
                    w->list_capacity = capacity;
                }
            }
        }
        if (w->listed) {
            const uint32_t *from = sc->near;
            for (size_t g = first; g < end; ++g) {
                uint32_t *slots = w->list + w->offset[g] * VERLET_LANES;
                const size_t length = w->offset[g + 1] - w->offset[g];
                for (size_t l = 0; l < VERLET_LANES; ++l) {
                    const size_t i = g * VERLET_LANES + l;
                    const size_t listed = i < n ? w->key[i] : 0;
                    for (size_t k = 0; k < listed; ++k)
                        slots[k * VERLET_LANES + l] = from[k];
                    for (size_t k = listed; k < length; ++k)
                        slots[k * VERLET_LANES + l] = (uint32_t)i;
                    from += listed;
                }
            }
        }
    }
    *checked += met;
}

/* The step's arrays, and a build when the lists no longer hold. */
static void verlet_prepare(sph_state *s, void *workspace)
{
    verlet_workspace *w = workspace;
    const unsigned scheme = sph_scheme_terms_bit(s->params.scheme);
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    if (w->built && refresh(s, w, scheme, &c))
        return;
    sort_by_cell(s, w, scheme, &c);
    sph_pair_counts counts = {.list_builds = 1};
    build_lists(w, s->n, &counts.candidates);
    counts.list_candidates = counts.candidates;
    w->built = 1;
    sph_add_pair_counts(s, &counts);
}

/* i's sums over its pairs. */
typedef struct verlet_sums {
    real rho, ax, ay, drho, max_mu;
    long long checked, real_pairs, coincident;
    real shift_x, shift_y;
} verlet_sums;

#ifdef SPH_PAIR_RECORDS
typedef sph_pair_lanes verlet_lanes;
#else
typedef struct verlet_lanes {
    int none;
} verlet_lanes;
#endif

/* What slot entry j adds to i's sums (lane l of its group): in the
 * acceleration of a build with packed records, from the slot's records as
 * transposed into lanes, else from the arrays. */
SPH_INLINE sph_kept_pair slot_pair(const int density, const unsigned terms,
                                   const sph_kernel_constants *c, const verlet_workspace *w,
                                   size_t i, uint32_t j, const verlet_lanes *lanes, size_t l)
{
#ifdef SPH_PAIR_RECORDS
    if (!density) {
        const sph_pair_self other = SPH_PAIR_SELF_AT(&lanes->f, l);
        return sph_kept_pair_with(0, terms, c, &w->a, i, lanes->f.x[l], lanes->f.y[l], &other,
                                  j != i);
    }
#else
    (void)lanes;
    (void)l;
#endif
    return sph_kept_pair_of(density, terms, c, &w->a, i, j);
}

/* The sums of group g's particles over its slots: slot by slot, the lanes
 * (one particle each) side by side in a vector loop. */
SPH_INLINE void group_sums(const int density, const unsigned terms,
                           const sph_kernel_constants *c, const verlet_workspace *w, size_t g,
                           verlet_sums sums[VERLET_LANES])
{
    const size_t first = g * VERLET_LANES;
    const uint32_t *slots = w->list + w->offset[g] * VERLET_LANES;
    const size_t length = w->offset[g + 1] - w->offset[g];
    real rho[VERLET_LANES] = {0}, ax[VERLET_LANES] = {0}, ay[VERLET_LANES] = {0};
    real drho[VERLET_LANES] = {0}, mu[VERLET_LANES] = {0};
    real shift_x[VERLET_LANES] = {0}, shift_y[VERLET_LANES] = {0};
    int close_pairs[VERLET_LANES] = {0}, coincident[VERLET_LANES] = {0};
    for (size_t k = 0; k < length; ++k) {
        const uint32_t *slot = slots + k * VERLET_LANES;
        verlet_lanes lanes;
#ifdef SPH_PAIR_RECORDS
        /* The density reads j's x and y only: from the arrays. */
        if (!density)
            sph_pair_records_gather(w->records, slot, &lanes);
#endif
#pragma omp simd
        for (size_t l = 0; l < VERLET_LANES; ++l) {
            const sph_kept_pair t = slot_pair(density, terms, c, w, first + l, slot[l], &lanes, l);
            rho[l] += t.rho;
            ax[l] += t.ax;
            ay[l] += t.ay;
            drho[l] += t.drho;
            if (sph_terms_shift(terms)) {
                shift_x[l] += t.shift_x;
                shift_y[l] += t.shift_y;
            }
            mu[l] = t.abs_mu > mu[l] ? t.abs_mu : mu[l];
            close_pairs[l] += t.close;
            coincident[l] += t.coincident;
        }
    }
    for (size_t l = 0; l < VERLET_LANES; ++l)
        sums[l] = (verlet_sums){rho[l],         ax[l],          ay[l],          drho[l],
                                mu[l],          (long long)length, close_pairs[l], coincident[l],
                                shift_x[l],     shift_y[l]};
}

/* The sums of particle i over its build's cells (a build without lists). */
SPH_INLINE verlet_sums stencil_sums(const int density, const unsigned terms,
                                    const sph_kernel_constants *c, const verlet_workspace *w,
                                    size_t i)
{
    const sph_stencil st = stencil_at(w, i);
    verlet_sums sums = {0};
    for (int r = 0; r < st.rows; ++r) {
        sums.checked += (long long)(st.high[r] - st.low[r]);
        for (size_t j = st.low[r]; j < st.high[r]; ++j) {
            const sph_kept_pair t = sph_kept_pair_of(density, terms, c, &w->a, i, j);
            sums.rho += t.rho;
            sums.ax += t.ax;
            sums.ay += t.ay;
            sums.drho += t.drho;
            sums.shift_x += t.shift_x;
            sums.shift_y += t.shift_y;
            sums.max_mu = t.abs_mu > sums.max_mu ? t.abs_mu : sums.max_mu;
            sums.real_pairs += t.close;
            sums.coincident += t.coincident;
        }
    }
    return sums;
}

/* Particle i's sums into its record (and rho into its array). */
SPH_INLINE void store(const int density, const unsigned terms, const sph_kernel_constants *c,
                      verlet_workspace *w, sph_particle *p, size_t i, const verlet_sums *sums)
{
    if (density) {
        w->a.rho[i] = sph_density_self(terms, c) + sums->rho;
        p[i].rho = w->a.rho[i];
#ifdef SPH_PAIR_RECORDS
        w->records[SPH_RECORD_FLOATS * i + SPH_RECORD_RHO] = w->a.rho[i];
#endif
        return;
    }
    sph_pair_sums_store(terms, c, &w->a, i, &p[i], sums->ax, sums->ay, sums->drho, sums->shift_x,
                        sums->shift_y);
}

/* One pass over every particle (density set: the reference density, else
 * the acceleration), by groups over their lists or particle by particle
 * over the build's cells; each particle writes its own record. Called by
 * every thread of a parallel region, with density and terms literal
 * constants. */
SPH_INLINE void verlet_rows(const int density, const unsigned terms, sph_state *s,
                            verlet_workspace *w, const sph_kernel_constants *c,
                            sph_pair_counts *totals)
{
    sph_particle *p = s->particles;
    const size_t n = s->n;
    const long long groups = (long long)w->groups;
    verlet_sums all = {0};
#pragma omp for schedule(static) nowait
    for (long long g = 0; g < groups; ++g) {
        const size_t first = (size_t)g * VERLET_LANES;
        const size_t lanes = n - first < VERLET_LANES ? n - first : VERLET_LANES;
        verlet_sums sums[VERLET_LANES];
        if (w->listed)
            group_sums(density, terms, c, w, (size_t)g, sums);
        for (size_t l = 0; l < lanes; ++l) {
            if (!w->listed)
                sums[l] = stencil_sums(density, terms, c, w, first + l);
            all.checked += sums[l].checked;
            all.real_pairs += sums[l].real_pairs;
            all.coincident += sums[l].coincident;
            all.max_mu = sums[l].max_mu > all.max_mu ? sums[l].max_mu : all.max_mu;
            store(density, terms, c, w, p, first + l, &sums[l]);
        }
    }
#pragma omp critical(verlet_totals)
    {
        totals->candidates += all.checked;
        totals->interactions += all.real_pairs;
        totals->coincident += all.coincident;
        totals->max_mu = all.max_mu > totals->max_mu ? all.max_mu : totals->max_mu;
    }
}

SPH_INLINE void verlet_density_rows(const unsigned terms, sph_state *s, verlet_workspace *w,
                                    const sph_kernel_constants *c, sph_pair_counts *totals)
{
    verlet_rows(1, terms, s, w, c, totals);
}

SPH_DENSITY_FUNCTIONS(verlet_density_terms, verlet_density_rows,
                      (sph_state *s, verlet_workspace *w, sph_kernel_constants c,
                       sph_pair_counts *totals),
                      (s, w, &c, totals))

SPH_INLINE void verlet_accel_rows(const unsigned terms, sph_state *s, verlet_workspace *w,
                                  const sph_kernel_constants *c, sph_pair_counts *totals)
{
    verlet_rows(0, terms, s, w, c, totals);
}

SPH_PAIR_TERM_FUNCTIONS(verlet_accel_terms, verlet_accel_rows,
                        (sph_state *s, verlet_workspace *w, sph_kernel_constants c,
                         sph_pair_counts *totals),
                        (s, w, &c, totals))

/* rho_i = 4m/(pi h^2) + sum_{j listed, r < h} 4m/(pi h^8) (h^2 - r^2)^3. */
static void verlet_density(sph_state *s, void *workspace)
{
    verlet_workspace *w = workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_pair_counts totals = {0};
#pragma omp parallel num_threads(w->threads)
    SPH_DISPATCH_DENSITY(s, verlet_density_terms, s, w, c, &totals);
    sph_add_pair_counts(s, &totals);
}

/* a_i = g + sum_{j listed, r < h} f_ij, and in the wcsph scheme drho_i/dt
 * (the pair terms of core/kernel.h). */
static void verlet_accel(sph_state *s, void *workspace)
{
    verlet_workspace *w = workspace;
    const sph_kernel_constants c = sph_kernel_constants_of(s);
    sph_pair_counts totals = {0};
    s->max_mu = 0;
#pragma omp parallel num_threads(w->threads)
    SPH_DISPATCH_PAIR_TERMS(s, verlet_accel_terms, s, w, c, &totals);
    sph_add_pair_counts(s, &totals);
}

/* Per step: the records' fields copied to arrays (and the displacement),
 * the density and acceleration over the lists; per build (per_sort, once
 * every list_builds of a run): the sort, and the lists packed.
 * The list entries per particle are the reference dam break's ~7 at the
 * default skin (~4.4 within h): 7 words per pair pass. */
static const sph_memory_model memory = {
    .layout = "structure of arrays",
    .terms_per_candidate = 1,
    .note = "Verlet lists of radius h (1 + skin) reused until a particle has moved skin h / 2; "
            "each step copies x, y, vx, vy (rho, p/rho^2) to arrays and evaluates every listed "
            "pair in vector lanes, kept within h (variants/verlet.c)",
    .passes = {
        /* x, y, vx, vy from the record into arrays (write-allocate), the
         * build positions read */
        {"copy + displacement", {1, 6, 0, 0}, {0, 4, 0, 0}, SPH_PASS_PAIRS, 0},
        {"copy rho, p/rho^2", {0, 2, 0, 0}, {0, 2, 0, 0}, SPH_PASS_TAIT_PAIRS, 0},
        /* x, y, the list (~7 entries) and its offset read; rho written to
         * its array (write-allocate) and the record */
        {"density pairs", {1, 3, 7, 8}, {1, 1, 0, 0}, SPH_PASS_DENSITY_PAIRS, 0},
        /* x, y, vx, vy, rho, the list and its offset read; ax, ay (drho)
         * into the record */
        {"accel pairs", {1, 5, 7, 8}, {1, 0, 0, 0}, SPH_PASS_PAIRS, 0},
        {"accel p/rho^2", {0, 1, 0, 0}, {0, 0, 0, 0}, SPH_PASS_TAIT_PAIRS, 0},
        {"accel start", {1, 0, 0, 0}, {1, 0, 0, 0}, SPH_PASS_NO_PAIRS, 0},
#ifdef SPH_PAIR_RECORDS
        /* a float AVX2 build: the packed records (8 floats) written with the
         * arrays (write-allocate) and read by the acceleration */
        {"packed records", {0, 16, 0, 0}, {0, 8, 0, 0}, SPH_PASS_PAIRS, 0},
        {"packed records placed", {0, 8, 0, 0}, {0, 8, 0, 0}, SPH_PASS_PAIRS, 1},
#endif
        SPH_PASS_INTEGRATE,
        /* the build: box, keys, count, the records and the arrays placed;
         * the stencil's x, y read once, each list (~7 entries) written to
         * the thread's scratch and its count to key, then read back into
         * the groups' slots */
        {"sort by cell", {4, 0, 3, 0}, {2, 8, 3, 0}, SPH_PASS_PAIRS, 1},
        {"lists", {0, 2, 8, 16}, {0, 0, 15, 8}, SPH_PASS_PAIRS, 1},
    },
};

const sph_variant sph_variant_verlet = {
    .name = "verlet",
    .description = "Verlet lists of radius h (1 + skin) from a cell sort, reused until a particle "
                   "has moved half the skin; lists kept by groups of 8 particles and evaluated "
                   "across the group in vector lanes; OpenMP over groups",
    .parallel = 1,
    .pair_visits = 2,
    .reorders = 1,
    .skin_lists = 1,
    .memory = &memory,
    .vector_pairs = 1,
    .cost_exponent = 1,
    .create = verlet_create,
    .destroy = verlet_destroy,
    .prepare = verlet_prepare,
    .density = verlet_density,
    .accel = verlet_accel,
};
