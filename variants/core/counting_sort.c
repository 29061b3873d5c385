#include "counting_sort.h"

#include <stdlib.h>
#include <string.h>

#include <omp.h>

int sph_counting_sort_init(sph_counting_sort *sort, size_t key_capacity, int threads)
{
    memset(sort, 0, sizeof *sort);
    sort->key_capacity = key_capacity ? key_capacity : 1;
    sort->threads = threads > 0 ? threads : 1;
    sort->counts = malloc((size_t)sort->threads * sort->key_capacity * sizeof *sort->counts);
    sort->block_sum = malloc(((size_t)sort->threads + 1) * sizeof *sort->block_sum);
    if (!sort->counts || !sort->block_sum) {
        sph_counting_sort_free(sort);
        return -1;
    }
    return 0;
}

void sph_counting_sort_free(sph_counting_sort *sort)
{
    free(sort->counts);
    free(sort->block_sum);
    sort->counts = sort->block_sum = NULL;
}

void sph_counting_sort_chunk(size_t n, int thread, int threads, size_t *first, size_t *end)
{
    *first = n * (size_t)thread / (size_t)threads;
    *end = n * ((size_t)thread + 1) / (size_t)threads;
}

void sph_counting_sort_count(sph_counting_sort *sort, const uint32_t *key, size_t n,
                             uint32_t keys, uint32_t *start)
{
    const int thread = omp_get_thread_num(), threads = omp_get_num_threads();
    const size_t stride = sort->key_capacity;
    uint32_t *mine = sort->counts + (size_t)thread * stride;
    memset(mine, 0, keys * sizeof *mine);
    size_t first, end;
    sph_counting_sort_chunk(n, thread, threads, &first, &end);
    for (size_t i = first; i < end; ++i)
        ++mine[key[i]];
#pragma omp barrier
    /* Each thread owns a block of keys: the (key, thread) starts within
     * its block, relative to the block's first key, and the block's total. */
    size_t key_first, key_end;
    sph_counting_sort_chunk(keys, thread, threads, &key_first, &key_end);
    uint32_t running = 0;
    for (size_t k = key_first; k < key_end; ++k) {
        start[k] = running;
        for (int t = 0; t < threads; ++t) {
            uint32_t *count = &sort->counts[(size_t)t * stride + k];
            const uint32_t c = *count;
            *count = running;
            running += c;
        }
    }
    sort->block_sum[thread + 1] = running;
#pragma omp barrier
#pragma omp single
    {
        sort->block_sum[0] = 0;
        for (int t = 0; t < threads; ++t)
            sort->block_sum[t + 1] += sort->block_sum[t];
        start[keys] = (uint32_t)n;
    }
    const uint32_t offset = sort->block_sum[thread];
    for (size_t k = key_first; k < key_end; ++k) {
        start[k] += offset;
        for (int t = 0; t < threads; ++t)
            sort->counts[(size_t)t * stride + k] += offset;
    }
#pragma omp barrier
}
