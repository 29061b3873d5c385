/* The one floating-point type of a build: float by default, double when
 * compiled with -DSPH_DOUBLE (bin/sph-double, the oracle build). */
#ifndef SPH_REAL_H
#define SPH_REAL_H

#include <math.h>

#ifdef SPH_DOUBLE
typedef double real;
#define SPH_PRECISION "double"
#define SPH_NPY_FLOAT "<f8"
#define real_sqrt sqrt
#define real_fabs fabs
#else
typedef float real;
#define SPH_PRECISION "float"
#define SPH_NPY_FLOAT "<f4"
#define real_sqrt sqrtf
#define real_fabs fabsf
#endif

#endif
