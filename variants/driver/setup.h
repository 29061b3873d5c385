/* The driver's set-up, between the parsed options and the run: the outputs
 * checked, the initial state (a file or a fill) checked and set up by its
 * scheme's row (core/scheme.h), and the variant's workspace. Each problem
 * ends the driver with one line (fail.h). */
#ifndef SPH_SETUP_H
#define SPH_SETUP_H

#include "core/transport_corrections.h"
#include "core/generalized_walls.h"
#include "core/periodic.h"
#include "core/variant.h"
#include "options.h"

/* Every output can be written, and no two outputs are one file. */
void sph_check_outputs(const sph_options *o);

/* The initial state, set up by its scheme up to its mass, with the
 * variant's workspace in *workspace and, in a periodic box, its images in
 * *images, with generalized walls their workspace in *walls, with the
 * transport velocity's corrections (the average pressure, the artificial
 * stress) their workspace in *corrections (each else NULL). */
sph_state *sph_set_up(const sph_options *o, const sph_variant *variant,
                      const sph_run_config *config, void **workspace, sph_images **images,
                      sph_walls **walls, sph_transport_corrections **corrections);

#endif
