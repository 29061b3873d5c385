/* The driver's exit status and its one-line refusal. */
#ifndef SPH_FAIL_H
#define SPH_FAIL_H

enum { SPH_EXIT_OK = 0, SPH_EXIT_BAD_INPUT = 1, SPH_EXIT_UNSTABLE = 3 };

/* "sph: error: ..." on stderr, then exit with SPH_EXIT_BAD_INPUT. */
__attribute__((format(printf, 1, 2), noreturn)) void sph_fail(const char *format, ...);

#endif
