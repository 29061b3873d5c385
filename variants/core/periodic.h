/* Periodic boxes by images (docs/physics.md, "Periodic boxes"): the
 * particles within a band of a periodic side are copied, shifted by the
 * box's length, behind the opposite side for each force evaluation, so that
 * every variant's own neighbour search, whatever its cells or lists, finds a
 * pair across a seam as an ordinary pair, and nothing of a variant changes.
 * DualSPHysics makes its periodic boundaries the same way (periodic
 * particles, Dominguez et al., Comp. Part. Mech. 9, 2022).
 *
 * The rules that make it exact:
 * - An image is read, never written: what the pair loops add to an image
 *   is dropped when the images go. A gather variant sums each particle's
 *   pairs over the particles and images round it; a pair-once variant adds
 *   the pair (i, image of j) to i and the pair (image of i, j) to j, so
 *   each particle gets each of its pairs exactly once.
 * - A particle must never meet a neighbour and that neighbour's image, nor
 *   its own image: the cut-off h must stay below half the periodic side;
 *   and no pair may need a shift of two sides, which positions drifting
 *   skin h / 2 past the seams between builds could ask: h (1 + skin) must
 *   stay below the side (sph_periodic_check).
 * - The band is h (1 + skin), and the images are rebuilt once a particle
 *   has moved skin h / 2 since the last build (the Verlet variants' own
 *   rule, core/variant.h): two particles then closer than h were closer
 *   than h (1 + skin) at the build, so one of them, or its image, was in
 *   the band. A scheme that sums its density sums the images' too, so its
 *   band reaches h further: the images that meet a particle have all their
 *   own neighbours. Between builds the same images follow their sources and
 *   go back to the places in the array the last evaluation left them at
 *   (a variant that reorders may have sorted them among the particles), so
 *   a variant that keeps its lists across steps (verlet, cluster) finds the
 *   array as it left it and keeps them; a build makes the variant's
 *   workspace anew.
 * - Positions wrap into the box at each build, so a particle is at most
 *   skin h / 2 past a periodic side between builds; the particle files
 *   write it wrapped (core/npy.c). */
#ifndef SPH_PERIODIC_H
#define SPH_PERIODIC_H

#include <stddef.h>
#include <stdint.h>

#include "npy.h"
#include "state.h"
#include "variant.h"

typedef struct sph_images sph_images;

/* "x", "y", "x,y" (either order) or "none" into a mask of SPH_PERIODIC_*;
 * 0 on success, -1 for any other text. */
int sph_parse_periodic(const char *text, unsigned *axes);
/* "x,y", "x", "y" or "none". */
const char *sph_periodic_name(unsigned axes);

/* Whether the parameters, the effects and the run's skin allow the
 * periodic axes: the cut-off below half of each periodic side and h (1 +
 * skin) below it, no wall on a periodic box (the walls and boundary
 * particles line all four sides), and no gravity along a periodic y (the
 * fluid would fall for ever, its potential energy jumping at each wrap).
 * 0, or -1 with one line in err. */
int sph_periodic_check(const sph_params *params, unsigned effects, double skin,
                       char err[SPH_ERROR_SIZE]);

/* x wrapped into [low, low + length) along a periodic axis. */
double sph_periodic_wrap(double x, double low, double length);

/* The images of a state whose parameters name periodic axes, with the
 * band of a run of this skin; NULL without periodic axes (every call below
 * then does nothing) or when memory runs out (*ok = 0). */
sph_images *sph_images_create(const sph_state *s, double skin, int *ok);
void sph_images_free(sph_images *images);

/* Before a force evaluation (before the variant's prepare): when due, wraps
 * the particles into the box, chooses the images anew and makes the
 * variant's workspace anew for the new count (*workspace replaced); then
 * appends the images behind the particles, each a copy of its source
 * shifted by the box. s->n counts them until sph_images_detach. 0, or -1
 * when memory runs out. */
int sph_images_attach(sph_images *images, sph_state *s, const sph_variant *variant,
                      const sph_run_config *config, void **workspace);
/* After a density pass: each image takes its source's density. */
void sph_images_mirror_density(sph_images *images, sph_state *s);
/* After the acceleration: the images go, with whatever was added to them;
 * the particles keep their order. */
void sph_images_detach(sph_images *images, sph_state *s);
/* Image builds so far. */
long long sph_images_builds(const sph_images *images);

#endif
