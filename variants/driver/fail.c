#include "fail.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

void sph_fail(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    fputs("sph: error: ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    exit(SPH_EXIT_BAD_INPUT);
}
