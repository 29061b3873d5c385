/* Monotonic wall clock for timing the step loop. */
#ifndef SPH_TIMER_H
#define SPH_TIMER_H

#include <time.h>

static inline double sph_seconds_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#endif
