/* --list-variants: the registry and each variant's properties, as a table
 * for people or as JSON for the harness. */
#ifndef SPH_LISTING_H
#define SPH_LISTING_H

#include <stdio.h>

void sph_print_variants(FILE *out, int json);

#endif
