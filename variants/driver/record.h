/* The driver's one JSON line: what ran, the figure of merit (ns per
 * particle-step), the phases, the self-check of observables and the pair
 * counts (docs/driver.md lists every key). */
#ifndef SPH_RECORD_H
#define SPH_RECORD_H

#include <stdio.h>

#include "core/observe.h"
#include "core/run.h"
#include "core/variant.h"

void sph_print_record(FILE *out, const sph_variant *variant, const sph_run_config *config,
                      const sph_state *s, const sph_run_result *r);
/* A run that stopped: its JSON line on out, and on stderr the reason, the
 * step and the particle. */
void sph_print_unstable(FILE *out, const sph_variant *variant, const sph_run_config *config,
                        const sph_state *s, const sph_run_result *r);

#endif
