/* NPY files of our particle records (numpy's own format, version 1.0):
 *   id <u4, x, y, vx, vy, rho  as <f4 (float build) or <f8 (double build).
 * Every file is written in id order, to a temporary name that is renamed
 * into place only when complete, so a failed run leaves nothing half-written. */
#ifndef SPH_NPY_H
#define SPH_NPY_H

#include <stdio.h>

#include "state.h"

#define SPH_ERROR_SIZE 512
/* The largest magnitude a particle file's x, y, vx, vy or rho may have: far
 * beyond any physical scene, and far enough inside the float range that
 * extents, squares of speeds and bin counts stay finite. */
#define SPH_VALUE_LIMIT 1e30

/* Reads a 1-D particle file (either float width is accepted and converted
 * to real). Ids must be a permutation of 0..n-1; the particles are placed in
 * id order. Returns NULL and a one-line message in err on any problem. */
sph_state *sph_read_particles(const char *path, sph_params params, unsigned effects,
                              char err[SPH_ERROR_SIZE]);

/* An output written in full under its temporary name, waiting to be
 * renamed into place with the run's other outputs (sph_commit_staged), so
 * that a run leaves all of its outputs or none. */
typedef struct sph_staged {
    char *final_path, *temp_path; /* NULL: nothing staged */
} sph_staged;

/* Renames every staged file into place (at most SPH_MAX_STAGED), or, when
 * one cannot be (something other than a regular file at its path, a failed
 * rename), none: the temporaries are removed, and the outputs already renamed
 * give way to the files they replaced (kept under a second name, a hard link,
 * until the commit ends), or, where there were none, are removed. Returns 0,
 * or -1 with err. */
#define SPH_MAX_STAGED 8
int sph_commit_staged(sph_staged *files, size_t count, char err[SPH_ERROR_SIZE]);
/* Removes the staged temporaries (a run that failed later). */
void sph_discard_staged(sph_staged *files, size_t count);

/* Writes the state's fluid particles (ids 0..fluid_count-1), in id order,
 * and renames the file into place. Returns 0, or -1 with err. */
int sph_write_particles(const char *path, const sph_state *s, char err[SPH_ERROR_SIZE]);
/* The same, staged. */
int sph_stage_particles(const char *path, const sph_state *s, sph_staged *staged,
                        char err[SPH_ERROR_SIZE]);

/* Stages the last computed forces of the fluid particles: records
 * id <u4, rho, ax, ay, drho (real; drho is 0 in the reference scheme). */
int sph_stage_forces(const char *path, const sph_state *s, sph_staged *staged,
                     char err[SPH_ERROR_SIZE]);

/* A frames file of shape (frames, n) of the fluid particles (n = fluid_count),
 * one frame appended at a time. */
typedef struct sph_frames_writer sph_frames_writer;
sph_frames_writer *sph_frames_open(const char *path, size_t n, size_t frames,
                                   char err[SPH_ERROR_SIZE]);
int sph_frames_append(sph_frames_writer *w, const sph_state *s, char err[SPH_ERROR_SIZE]);
/* Closes the file once all frames are written, staged; frees the writer. */
int sph_frames_stage(sph_frames_writer *w, sph_staged *staged, char err[SPH_ERROR_SIZE]);
/* Removes the temporary file (for a run that failed). */
void sph_frames_abort(sph_frames_writer *w);

/* Whether a file could be created at path: a file name (not "" or a
 * folder), nothing but a regular file there already (a device node, FIFO,
 * symbolic link or folder is never replaced), a name that fits NAME_MAX,
 * and a folder in which a temporary can be made (made and removed: root
 * passes access() everywhere); checked before a run so that it does not
 * fail at the end. */
int sph_check_writable(const char *path, char err[SPH_ERROR_SIZE]);

#endif
