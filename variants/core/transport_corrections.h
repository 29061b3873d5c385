/* The two corrections that PySPH 1.0b2's EDACScheme adds to the transport
 * velocity (docs/physics.md, "The transport velocity's corrections"),
 * computed in one pass of the core's after the variant's accelerations, so
 * that no pair term and no variant changes. Each is an effect of its own,
 * with transport_velocity.
 *
 * The average pressure (effect average_pressure): Basa, Quinlan &
 * Lastiwka, "Robustness and accuracy of SPH formulations for viscous flow",
 * Int. J. Numer. Meth. Fluids 60 (2009) 1127-1148, PySPH's bql (its
 * ComputeAveragePressure and the pavg of its
 * MomentumEquationPressureGradient). A pressure gradient sum_j m S_ij p~_ij
 * F_ij x_ij on a disordered lattice is off by p~ times the lattice's error
 * sum_j m S_ij F_ij x_ij, which is not zero: the larger the pressure, the
 * larger the error. Subtracting each particle's neighbourhood mean from its
 * pair pressures,
 *   a_i -= m sum_j S_ij (p~_ij - pavg_i) F_ij x_ij,
 *   pavg_i = (1/N_i) sum_{j: r_ij < h} p_j  (j = i and the boundary particles included),
 * adds
 *   a_i += pavg_i m sum_j S_ij F_ij x_ij = -(pavg_i / pb) shift_i,
 * the transport velocity's background-pressure sum scaled (shift_i = -pb m
 * sum_j S_ij F_ij x_ij, schemes/edac/pair.h): this pass adds only the mean.
 *
 * The artificial stress (effect artificial_stress): Adami, Hu & Adams,
 * J. Comput. Phys. 241 (2013) 292-307, eq. 10 and the tensor A = rho v (v~ -
 * v) of their momentum equation in the frame moving with v~, PySPH's
 * MomentumEquationArtificialStress:
 *   a_i += m sum_j S_ij F_ij (A_i + A_j) x_ij / 2,  (A x)_a = rho v_a (d . x),
 * d = v~ - v the transport velocity's lead, j the fluid's particles (not
 * the boundary's). x moves with vh + shift dt (core/integrate.c), so at a
 * force evaluation d is the last step's shift times its dt: kept per id
 * here before the variant's prepare, since the accelerations overwrite the
 * records' shift and a sorting variant moves the records.
 *
 * Both make the pair force asymmetric (pavg_i != pavg_j, A_i != A_j), so
 * momentum is no longer conserved exactly, as in PySPH. */
#ifndef SPH_TRANSPORT_CORRECTIONS_H
#define SPH_TRANSPORT_CORRECTIONS_H

#include "state.h"

typedef struct sph_transport_corrections sph_transport_corrections;

/* The workspace of a state with either correction, NULL without them (the
 * calls below then do nothing) or when memory runs out (*ok = 0). s is
 * the state as set up: its particles are the fluid and the boundary's. */
sph_transport_corrections *sph_transport_corrections_create(const sph_state *s, int *ok);
void sph_transport_corrections_free(sph_transport_corrections *corrections);

/* Before the variant's prepare, a periodic box's images attached: with the
 * artificial stress, keeps every particle's lead d = shift dt_previous by
 * id (0 at the first step: the set-up leaves the shift 0). 0, or -1 when memory
 * runs out. */
int sph_transport_corrections_keep(sph_transport_corrections *corrections, const sph_state *s);

/* After the variant's accelerations, the images still attached (they are
 * neighbours too): adds the terms above to every fluid particle's
 * acceleration; with parallel set, in an OpenMP loop. 0, or -1 when memory
 * runs out. */
int sph_transport_corrections_apply(sph_transport_corrections *corrections, sph_state *s,
                                    int parallel);

#endif
