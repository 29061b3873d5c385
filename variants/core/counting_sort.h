/* A stable counting sort by key, in parallel: particle i of key k goes to
 *   start[k] + (the particles of key k before i),
 * so particles keep their array order within a key and the result is the
 * same on any number of threads. Each thread counts its own static chunk
 * of the array (a histogram per thread), the start of every (key, thread)
 * is a prefix sum over keys and threads (two-level, in parallel), and each
 * thread then walks its chunk again to place its particles. Shared by the
 * parallel cell lists (parallel3's bins, gather's cells). */
#ifndef SPH_COUNTING_SORT_H
#define SPH_COUNTING_SORT_H

#include <stddef.h>
#include <stdint.h>

typedef struct sph_counting_sort {
    uint32_t *counts;    /* threads x key_capacity: per-thread counts, then starts */
    uint32_t *block_sum; /* threads + 1: the prefix sum's per-thread totals */
    size_t key_capacity;
    int threads;
} sph_counting_sort;

/* For up to key_capacity keys on `threads` threads; 0, or -1 when out of memory. */
int sph_counting_sort_init(sph_counting_sort *sort, size_t key_capacity, int threads);
void sph_counting_sort_free(sph_counting_sort *sort);

/* The thread of the calling (parallel) region, and the chunk [*first, *end)
 * of n it owns: the same split in every pass of a sort. */
void sph_counting_sort_chunk(size_t n, int thread, int threads, size_t *first, size_t *end);

/* Inside an `omp parallel` region of sort->threads threads (every thread
 * calls it): counts key[0..n) into this thread's histogram, then writes
 * start[0..keys] (start[keys] = n) and leaves each thread's running
 * position in sort->counts for sph_counting_sort_place. */
void sph_counting_sort_count(sph_counting_sort *sort, const uint32_t *key, size_t n,
                             uint32_t keys, uint32_t *start);

/* The destination of particle i (of this thread's chunk, called in array
 * order): increments the thread's running position of key k. */
static inline uint32_t sph_counting_sort_place(sph_counting_sort *sort, int thread, uint32_t k)
{
    return sort->counts[(size_t)thread * sort->key_capacity + k]++;
}

#endif
