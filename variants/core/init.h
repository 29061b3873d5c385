/* Initial fill of fluid regions and the reference mass normalisation. */
#ifndef SPH_INIT_H
#define SPH_INIT_H

#include <stddef.h>

#include "state.h"
#include "variant.h"

typedef enum { SPH_REGION_BOX, SPH_REGION_CIRCLE } sph_region_kind;

/* A box holds min <= p < max (half-open, as the reference's x < 0.5 with the
 * grid starting at 0); a circle holds |p - centre| < radius. */
typedef struct sph_region {
    sph_region_kind kind;
    double a[2]; /* box: min corner; circle: centre */
    double b[2]; /* box: max corner; circle: b[0] is the radius */
} sph_region;

/* The reference dam break: the box [0, 0.5) x [0, 0.5). */
sph_region sph_reference_dam_break(void);

/* The fill points of the scheme's kind (params.h, sph_fill) that lie in the
 * union of the regions: lattice points x = i hh, y = j hh, or cell centres
 * x = x0 + (i + 1/2) hh, y = y0 + (j + 1/2) hh from the union's low corner
 * (x0, y0) (hh = h/spacing_factor; index times spacing, never accumulated;
 * computed in double whatever the build). A point within 1e-6 hh (or 1e-6
 * of the region's size, where smaller) of a region's edge counts as on it,
 * so rounding never adds or drops a line.
 * Each point once, at rest, ordered by i then j, ids 0..n-1. Returns NULL with *n = 0 when no point is inside, with
 * *n = SIZE_MAX when the grid over the regions would hold more points than
 * 32-bit ids can number, and with *n = SIZE_MAX - 1 when memory runs out. */
sph_state *sph_fill_regions(const sph_region *regions, size_t count, double spacing_factor,
                            sph_params params, unsigned effects, size_t *n);

/* With m = 1 compute densities (with the variant's own density), then
 *   m = rho0 sum(rho) / sum(rho^2),
 * the mass that makes the densities closest to rho0 in least squares; the
 * densities are then those of that mass. */
void sph_normalize_mass(sph_state *s, const sph_variant *variant, void *workspace);

#endif
