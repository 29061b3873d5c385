#include "pair_cache.h"

#include <stdlib.h>

/* Every array of a, as one list, for allocating, freeing and copying. */
#define SPH_SCHEME_ARRAY_SLOTS(NAME, name, ...) SPH_##NAME##_PAIR_FIELDS(SPH_ARRAY_SLOT, NAME)
#define SPH_ARRAY_SLOT(field, ...) &a->field,
#define SPH_PAIR_ARRAY_SLOTS(a)                                                           \
    {&a->x, &a->y, &a->vx, &a->vy, &a->rho, SPH_EACH_SCHEME(SPH_SCHEME_ARRAY_SLOTS)}

int sph_pair_arrays_create(sph_pair_arrays *a, size_t n, size_t spare)
{
    real **slots[] = SPH_PAIR_ARRAY_SLOTS(a);
    int failed = 0;
    for (size_t k = 0; k < sizeof slots / sizeof slots[0]; ++k) {
        *slots[k] = malloc((n + spare) * sizeof(real));
        failed |= *slots[k] == NULL;
        for (size_t j = 0; *slots[k] && j < n + spare; ++j)
            (*slots[k])[j] = 1;
    }
    if (failed)
        sph_pair_arrays_free(a);
    return failed ? -1 : 0;
}

void sph_pair_arrays_free(sph_pair_arrays *a)
{
    real **slots[] = SPH_PAIR_ARRAY_SLOTS(a);
    for (size_t k = 0; k < sizeof slots / sizeof slots[0]; ++k) {
        free(*slots[k]);
        *slots[k] = NULL;
    }
}

void sph_pair_arrays_copy(const sph_pair_arrays *a, size_t to, size_t from)
{
    real *const *slots[] = SPH_PAIR_ARRAY_SLOTS(a);
    for (size_t k = 0; k < sizeof slots / sizeof slots[0]; ++k)
        (*slots[k])[to] = (*slots[k])[from];
}

#ifdef SPH_PAIR_RECORDS
float *sph_pair_records_create(size_t n, size_t spare)
{
    const size_t floats = (n + spare) * SPH_RECORD_FLOATS;
    /* A whole number of records: aligned_alloc's size is a multiple of its
     * alignment, a record's 32 bytes. */
    float *records = aligned_alloc(sizeof(__m256), floats * sizeof *records);
    for (size_t k = 0; records && k < floats; ++k)
        records[k] = 1;
    return records;
}
#endif
