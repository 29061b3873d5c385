/* The average pressure of Basa, Quinlan & Lastiwka, "Robustness and
 * accuracy of SPH formulations for viscous flow", Int. J. Numer. Meth.
 * Fluids 60 (2009) 1127-1148 (docs/physics.md, "The average pressure"), as
 * PySPH 1.0b2's EDACScheme applies it with the transport velocity (its
 * bql, on by default: ComputeAveragePressure and the pavg of its
 * MomentumEquationPressureGradient); effect average_pressure, with
 * transport_velocity.
 *
 * A pressure gradient sum_j m S_ij p~_ij F_ij x_ij on a disordered lattice
 * is off by p~ times the lattice's error sum_j m S_ij F_ij x_ij, which is
 * not zero: the larger the pressure, the larger the error. Subtracting each
 * particle's neighbourhood mean from its pair pressures,
 *   a_i -= m sum_j S_ij (p~_ij - pavg_i) F_ij x_ij,
 *   pavg_i = (1/N_i) sum_{j: r_ij < h} p_j  (j = i and the boundary particles included),
 * changes nothing on an ordered lattice (there the error sum is 0 by
 * symmetry) and on a disordered one removes the spurious force that the
 * mean pressure exerts through it. The added term
 *   a_i += pavg_i m sum_j S_ij F_ij x_ij = -(pavg_i / pb) shift_i
 * is the transport velocity's background-pressure sum (shift_i = -pb m
 * sum_j S_ij F_ij x_ij, schemes/edac/pair.h) scaled, so the pair loops are
 * untouched and this pass adds only the neighbourhood mean: which is why the
 * effect needs transport_velocity. pavg_i differs from pavg_j, so the
 * pressure force is no longer antisymmetric in the pair: momentum is
 * conserved only up to it, as in PySPH. */
#ifndef SPH_AVERAGE_PRESSURE_H
#define SPH_AVERAGE_PRESSURE_H

#include "state.h"

typedef struct sph_average_pressure sph_average_pressure;

/* The workspace of a state with the average pressure, NULL without it (the
 * call below then does nothing) or when memory runs out (*ok = 0). */
sph_average_pressure *sph_average_pressure_create(const sph_state *s, int *ok);
void sph_average_pressure_free(sph_average_pressure *average);

/* After the variant's accelerations, a periodic box's images still
 * attached (they are neighbours too): adds the term above to every fluid
 * particle's acceleration; with parallel set, in an OpenMP loop. 0, or -1
 * when memory runs out. */
int sph_average_pressure_apply(sph_average_pressure *average, sph_state *s, int parallel);

#endif
