/* The passes over the particles that several variants make, as rows of a
 * variant's memory model (core/variant.h, sph_memory_model; the model is
 * docs/roofline.md's). A variant's own file lists its passes, these and its
 * own, in the order one step makes them. Traffic is per particle:
 * {records, reals, 32-bit words, raw bytes}. */
#ifndef SPH_TRAFFIC_H
#define SPH_TRAFFIC_H

#include "variant.h"

#define SPH_RECORDS(count) {(count), 0, 0, 0}
#define SPH_NOTHING {0, 0, 0, 0}

/* The shared code (core/kernel.c, core/integrate.c). */
#define SPH_PASS_DENSITY_START                                                            \
    {"density start", SPH_RECORDS(1), SPH_RECORDS(1), SPH_PASS_DENSITY_PAIRS, 0}
#define SPH_PASS_DENSITY {"density pairs", SPH_RECORDS(1), SPH_RECORDS(1), SPH_PASS_DENSITY_PAIRS, 0}
#define SPH_PASS_ACCEL_START {"accel start", SPH_RECORDS(1), SPH_RECORDS(1), SPH_PASS_ALWAYS, 0}
#define SPH_PASS_ACCEL {"accel pairs", SPH_RECORDS(1), SPH_RECORDS(1), SPH_PASS_PAIRS, 0}
/* One pass moves each particle, reflects it off the walls and checks it. */
#define SPH_PASS_INTEGRATE                                                                \
    {"leapfrog + walls + stability check", SPH_RECORDS(1), SPH_RECORDS(1), SPH_PASS_ALWAYS, 0}

/* The serial cell list (core/bins.c). */
#define SPH_PASS_BOUNDING_BOX {"bounding box (bins)", SPH_RECORDS(1), SPH_NOTHING, SPH_PASS_PAIRS, 0}
/* x, y read and `next` written in the record; bin_of written
 * (write-allocate), head read and written. */
#define SPH_PASS_BIN_INSERT {"bin insert", {1, 0, 2, 0}, {1, 0, 2, 0}, SPH_PASS_PAIRS, 0}
/* The counting sort by bin: bin_of counted and read, records copied to the
 * spare array (write-allocate), then the bins rebuilt (bounding box and
 * insert again). */
#define SPH_PASS_CELL_SORT {"counting sort + rebin", {4, 0, 4, 0}, {2, 0, 2, 0}, SPH_PASS_PAIRS, 1}

/* The pair-once variants' seen flags (variants/symmetric.h): cleared
 * (write-allocate), read and set in the pair pass. */
#define SPH_PASS_SEEN_DENSITY                                                             \
    {"seen flags (density)", {0, 0, 0, 2}, {0, 0, 0, 2}, SPH_PASS_DENSITY_PAIRS, 0}
#define SPH_PASS_SEEN_ACCEL {"seen flags (accel)", {0, 0, 0, 2}, {0, 0, 0, 2}, SPH_PASS_PAIRS, 0}

/* What a cell list costs in flops beyond the pair terms: the bin lookup per
 * particle and pair pass, and its bin, (x - x0)/w, (y - y0)/w, per particle
 * and step. */
#define SPH_CELL_LOOKUP_FLOPS 11
#define SPH_CELL_PREPARE_FLOPS 4

#endif
