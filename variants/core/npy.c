#include "npy.h"

#include "periodic.h"
#include "scheme.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <libgen.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "the NPY code assumes a little-endian host"
#endif

#define NPY_MAGIC "\x93NUMPY"
#define NPY_MAGIC_SIZE 6
#define NPY_ALIGN 64
#define NPY_MAX_HEADER 65536

/* ---- atomic output: write to .sph.tmp.PID.K beside PATH, rename when complete ---- */

typedef struct atomic_file {
    FILE *fp;
    char *final_path;
    char *temp_path;
    int error; /* the errno of the first write that failed, 0 while none has */
} atomic_file;

/* fwrite, keeping the reason of the first failure (a later fclose's errno says nothing). */
static void atomic_write(atomic_file *f, const void *data, size_t size)
{
    if (fwrite(data, 1, size, f->fp) != size && !f->error)
        f->error = errno ? errno : EIO;
}

static int atomic_open(atomic_file *f, const char *path, char err[SPH_ERROR_SIZE])
{
    f->fp = NULL;
    f->error = 0;
    f->final_path = strdup(path);
    f->temp_path = malloc(strlen(path) + 32);
    if (!f->final_path || !f->temp_path) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory opening %s", path);
        return -1;
    }
    /* PATH's folder, then a short name of our own, so that a name near
     * NAME_MAX still gets a temporary beside it. */
    static unsigned counter;
    const char *slash = strrchr(path, '/');
    const int folder_length = slash ? (int)(slash - path + 1) : 0;
    sprintf(f->temp_path, "%.*s.sph.tmp.%ld.%u", folder_length, path, (long)getpid(), counter++);
    const int fd = open(f->temp_path, O_WRONLY | O_CREAT | O_EXCL, 0666);
    f->fp = fd >= 0 ? fdopen(fd, "wb") : NULL;
    if (!f->fp) {
        snprintf(err, SPH_ERROR_SIZE, "cannot write %s: %s", path, strerror(errno));
        if (fd >= 0) {
            close(fd);
            remove(f->temp_path);
        }
        return -1;
    }
    return 0;
}

static void atomic_discard(atomic_file *f)
{
    if (f->fp) {
        fclose(f->fp);
        remove(f->temp_path);
    }
    free(f->final_path);
    free(f->temp_path);
    f->fp = NULL;
    f->final_path = f->temp_path = NULL;
}

/* Closes the temporary, complete, and hands its names to *staged; on a
 * write error removes it. */
static int atomic_stage(atomic_file *f, sph_staged *staged, char err[SPH_ERROR_SIZE])
{
    if (fflush(f->fp) != 0 && !f->error)
        f->error = errno;
    if (ferror(f->fp) && !f->error)
        f->error = EIO;
    if (fclose(f->fp) != 0 && !f->error)
        f->error = errno;
    f->fp = NULL;
    if (f->error) {
        snprintf(err, SPH_ERROR_SIZE, "cannot write %s: %s", f->final_path, strerror(f->error));
        remove(f->temp_path);
        free(f->final_path);
        free(f->temp_path);
        f->final_path = f->temp_path = NULL;
        return -1;
    }
    staged->final_path = f->final_path;
    staged->temp_path = f->temp_path;
    f->final_path = f->temp_path = NULL;
    return 0;
}

static void staged_free(sph_staged *staged)
{
    free(staged->final_path);
    free(staged->temp_path);
    staged->final_path = staged->temp_path = NULL;
}

void sph_discard_staged(sph_staged *files, size_t count)
{
    for (size_t i = 0; i < count; ++i) {
        if (files[i].temp_path)
            remove(files[i].temp_path);
        staged_free(&files[i]);
    }
}

/* A second name (a hard link) for the file at files[i]'s path, if there is one, so that a
 * commit that fails later can put it back; NULL where there is none or no link can be made
 * (the commit then still goes ahead, and a failure removes what it put there). */
static char *keep_earlier(const sph_staged *file)
{
    struct stat there;
    if (lstat(file->final_path, &there) != 0 || !S_ISREG(there.st_mode))
        return NULL;
    char *kept = malloc(strlen(file->temp_path) + 8);
    if (!kept)
        return NULL;
    sprintf(kept, "%s.old", file->temp_path);
    if (link(file->final_path, kept) != 0) {
        free(kept);
        return NULL;
    }
    return kept;
}

int sph_commit_staged(sph_staged *files, size_t count, char err[SPH_ERROR_SIZE])
{
    for (size_t i = 0; i < count; ++i) {
        struct stat there;
        if (files[i].final_path && lstat(files[i].final_path, &there) == 0 &&
            !S_ISREG(there.st_mode)) {
            snprintf(err, SPH_ERROR_SIZE, "cannot write %s: it is not a regular file, and it is "
                     "not replaced", files[i].final_path);
            sph_discard_staged(files, count);
            return -1;
        }
    }
    char *kept[SPH_MAX_STAGED] = {0};
    size_t i = 0;
    int failed = count > SPH_MAX_STAGED;
    if (failed)
        snprintf(err, SPH_ERROR_SIZE, "internal error: %zu outputs, more than %d", count,
                 SPH_MAX_STAGED);
    for (; !failed && i < count; ++i) {
        if (!files[i].final_path)
            continue;
        kept[i] = keep_earlier(&files[i]);
        if (rename(files[i].temp_path, files[i].final_path) != 0) {
            snprintf(err, SPH_ERROR_SIZE, "cannot write %s: %s", files[i].final_path,
                     strerror(errno));
            failed = 1;
            break;
        }
    }
    if (failed) {
        /* All or none: the outputs already renamed give way to the files they replaced (or
         * go), and the rest are discarded. */
        for (size_t j = 0; j < i && j < count; ++j) {
            if (!files[j].final_path)
                continue;
            if (!(kept[j] && rename(kept[j], files[j].final_path) == 0))
                remove(files[j].final_path);
            staged_free(&files[j]);
        }
        sph_discard_staged(files + (i < count ? i : count), count - (i < count ? i : count));
    }
    for (size_t j = 0; j < count && j < SPH_MAX_STAGED; ++j) {
        if (kept[j])
            remove(kept[j]);
        free(kept[j]);
    }
    if (failed)
        return -1;
    for (size_t j = 0; j < count; ++j)
        staged_free(&files[j]);
    return 0;
}

int sph_check_writable(const char *path, char err[SPH_ERROR_SIZE])
{
    if (path[0] == '\0' || path[strlen(path) - 1] == '/') {
        snprintf(err, SPH_ERROR_SIZE, "cannot write '%s': an output needs a file name", path);
        return -1;
    }
    struct stat there;
    if (lstat(path, &there) == 0 && !S_ISREG(there.st_mode)) {
        snprintf(err, SPH_ERROR_SIZE,
                 "cannot write %s: it is %s, not a regular file, and outputs replace only "
                 "regular files",
                 path, S_ISDIR(there.st_mode) ? "a folder" : S_ISLNK(there.st_mode) ? "a symbolic link"
                                                            : "a device, FIFO or socket");
        return -1;
    }
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    if (strlen(base) > NAME_MAX) {
        snprintf(err, SPH_ERROR_SIZE, "cannot write %.64s...: its name has %zu characters, "
                 "more than the %d a file name may have", path, strlen(base), NAME_MAX);
        return -1;
    }
    char *copy = strdup(path);
    if (!copy) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory");
        return -1;
    }
    const char *folder = dirname(copy);
    int ok = access(folder, W_OK | X_OK) == 0;
    if (!ok)
        snprintf(err, SPH_ERROR_SIZE, "cannot write %s: folder %s: %s", path, folder,
                 strerror(errno));
    free(copy);
    /* access() grants root every folder, /proc's and a read-only mount's
     * included: a temporary made and removed is the real test. */
    if (ok) {
        atomic_file probe;
        ok = atomic_open(&probe, path, err) == 0;
        atomic_discard(&probe);
    }
    return ok ? 0 : -1;
}

/* ---- headers ---- */

static const char *particle_descr(const char *float_type, char *buf, size_t size)
{
    snprintf(buf, size,
             "[('id', '<u4'), ('x', '%s'), ('y', '%s'), ('vx', '%s'), ('vy', '%s'), ('rho', '%s')]",
             float_type, float_type, float_type, float_type, float_type);
    return buf;
}

/* The header numpy itself writes: the dict, spaces, and a newline, padded so
 * that the data starts at a multiple of 64 bytes. */
static void write_header(atomic_file *f, const char *descr, const char *shape)
{
    char dict[1024];
    int length = snprintf(dict, sizeof dict, "{'descr': %s, 'fortran_order': False, 'shape': %s, }",
                          descr, shape);
    size_t total = NPY_MAGIC_SIZE + 2 + 2 + (size_t)length + 1;
    size_t padding = (NPY_ALIGN - total % NPY_ALIGN) % NPY_ALIGN;
    size_t header_length = (size_t)length + padding + 1;
    unsigned char preamble[10] = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0,
                                  (unsigned char)(header_length & 0xff),
                                  (unsigned char)(header_length >> 8)};
    char tail[NPY_ALIGN + 1];
    memset(tail, ' ', padding);
    tail[padding] = '\n';
    atomic_write(f, preamble, sizeof preamble);
    atomic_write(f, dict, (size_t)length);
    atomic_write(f, tail, padding + 1);
}

/* ---- records ---- */

static void put_u32(unsigned char **out, uint32_t value)
{
    memcpy(*out, &value, sizeof value);
    *out += sizeof value;
}

static void put_real(unsigned char **out, real value)
{
    memcpy(*out, &value, sizeof value);
    *out += sizeof value;
}

#define PARTICLE_RECORD_SIZE (sizeof(uint32_t) + 5 * sizeof(real))
#define FORCE_RECORD_SIZE (sizeof(uint32_t) + 4 * sizeof(real))

/* A position along a periodic axis wrapped into the box (between builds
 * of its images a particle may be up to skin h / 2 past a side,
 * core/periodic.h). */
static real written_position(real x, unsigned periodic, unsigned axis)
{
    if (!(periodic & axis))
        return x;
    return (real)sph_periodic_wrap(x, SPH_BOX_MIN, SPH_BOX_MAX - SPH_BOX_MIN);
}

/* Packs the fluid particles into id order (boundary particles, ids from
 * fluid_count on, are made by the driver and never written). */
static void pack_particles(const sph_state *s, unsigned char *buffer)
{
    const unsigned periodic = s->params.periodic;
    double (*const file_density)(const sph_params *, const sph_particle *) =
        sph_scheme_of_state(s)->file_density;
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        if (p->id >= s->fluid_count)
            continue;
        unsigned char *out = buffer + (size_t)p->id * PARTICLE_RECORD_SIZE;
        put_u32(&out, p->id);
        put_real(&out, written_position(p->x, periodic, SPH_PERIODIC_X));
        put_real(&out, written_position(p->y, periodic, SPH_PERIODIC_Y));
        put_real(&out, p->vx);
        put_real(&out, p->vy);
        put_real(&out, file_density ? (real)file_density(&s->params, p) : p->rho);
    }
}

static int write_records(const char *path, const char *descr, size_t n, size_t record_size,
                         const unsigned char *buffer, sph_staged *staged,
                         char err[SPH_ERROR_SIZE])
{
    atomic_file f;
    if (atomic_open(&f, path, err) != 0) {
        atomic_discard(&f);
        return -1;
    }
    char shape[64];
    snprintf(shape, sizeof shape, "(%zu,)", n);
    write_header(&f, descr, shape);
    atomic_write(&f, buffer, record_size * n);
    return atomic_stage(&f, staged, err);
}

int sph_write_particles(const char *path, const sph_state *s, char err[SPH_ERROR_SIZE])
{
    sph_staged staged = {0};
    if (sph_stage_particles(path, s, &staged, err) != 0)
        return -1;
    return sph_commit_staged(&staged, 1, err);
}

int sph_stage_particles(const char *path, const sph_state *s, sph_staged *staged,
                        char err[SPH_ERROR_SIZE])
{
    unsigned char *buffer = malloc((s->fluid_count ? s->fluid_count : 1) * PARTICLE_RECORD_SIZE);
    if (!buffer) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory writing %s", path);
        return -1;
    }
    pack_particles(s, buffer);
    char descr[256];
    int status = write_records(path, particle_descr(SPH_NPY_FLOAT, descr, sizeof descr),
                               s->fluid_count, PARTICLE_RECORD_SIZE, buffer, staged, err);
    free(buffer);
    return status;
}

int sph_stage_forces(const char *path, const sph_state *s, sph_staged *staged,
                     char err[SPH_ERROR_SIZE])
{
    unsigned char *buffer = malloc((s->fluid_count ? s->fluid_count : 1) * FORCE_RECORD_SIZE);
    if (!buffer) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory writing %s", path);
        return -1;
    }
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        if (p->id >= s->fluid_count)
            continue;
        unsigned char *out = buffer + (size_t)p->id * FORCE_RECORD_SIZE;
        put_u32(&out, p->id);
        put_real(&out, p->rho);
        put_real(&out, p->ax);
        put_real(&out, p->ay);
        put_real(&out, p->drho);
    }
    char descr[256];
    snprintf(descr, sizeof descr,
             "[('id', '<u4'), ('rho', '%s'), ('ax', '%s'), ('ay', '%s'), ('drho', '%s')]",
             SPH_NPY_FLOAT, SPH_NPY_FLOAT, SPH_NPY_FLOAT, SPH_NPY_FLOAT);
    int status =
        write_records(path, descr, s->fluid_count, FORCE_RECORD_SIZE, buffer, staged, err);
    free(buffer);
    return status;
}

/* ---- frames ---- */

struct sph_frames_writer {
    atomic_file file;
    size_t n;
    size_t frames_declared;
    size_t frames_written;
    unsigned char *buffer;
};

sph_frames_writer *sph_frames_open(const char *path, size_t n, size_t frames,
                                   char err[SPH_ERROR_SIZE])
{
    sph_frames_writer *w = calloc(1, sizeof *w);
    if (!w) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory opening %s", path);
        return NULL;
    }
    w->n = n;
    w->frames_declared = frames;
    w->buffer = malloc(n * PARTICLE_RECORD_SIZE);
    if (!w->buffer || atomic_open(&w->file, path, err) != 0) {
        if (!w->buffer)
            snprintf(err, SPH_ERROR_SIZE, "out of memory opening %s", path);
        sph_frames_abort(w);
        return NULL;
    }
    char descr[256], shape[64];
    snprintf(shape, sizeof shape, "(%zu, %zu)", frames, n);
    write_header(&w->file, particle_descr(SPH_NPY_FLOAT, descr, sizeof descr), shape);
    return w;
}

int sph_frames_append(sph_frames_writer *w, const sph_state *s, char err[SPH_ERROR_SIZE])
{
    if (w->frames_written >= w->frames_declared) {
        snprintf(err, SPH_ERROR_SIZE, "internal error: more frames than declared in %s",
                 w->file.final_path);
        return -1;
    }
    pack_particles(s, w->buffer);
    if (fwrite(w->buffer, PARTICLE_RECORD_SIZE, w->n, w->file.fp) != w->n) {
        snprintf(err, SPH_ERROR_SIZE, "cannot write %s: %s", w->file.final_path, strerror(errno));
        return -1;
    }
    ++w->frames_written;
    return 0;
}

int sph_frames_stage(sph_frames_writer *w, sph_staged *staged, char err[SPH_ERROR_SIZE])
{
    int status;
    if (w->frames_written != w->frames_declared) {
        snprintf(err, SPH_ERROR_SIZE, "internal error: %zu of %zu frames written to %s",
                 w->frames_written, w->frames_declared, w->file.final_path);
        atomic_discard(&w->file);
        status = -1;
    } else {
        status = atomic_stage(&w->file, staged, err);
    }
    free(w->buffer);
    free(w);
    return status;
}

void sph_frames_abort(sph_frames_writer *w)
{
    if (!w)
        return;
    atomic_discard(&w->file);
    free(w->buffer);
    free(w);
}

/* ---- reading ---- */

typedef struct npy_layout {
    size_t data_offset;
    size_t shape[2];
    int dimensions;
    int float_size; /* 4 or 8 */
} npy_layout;

/* The header is a Python dict literal, as numpy's reader (ast.literal_eval)
 * takes it: {'descr': [...], 'fortran_order': BOOL, 'shape': (...)}, keys in
 * any order, each exactly once, optional trailing commas, white space
 * anywhere between tokens, nothing but white space after the closing brace.
 * Deliberate exceptions, forms numpy reads but never writes: strings with
 * backslash escapes, integers other than plain decimals (hex, underscores,
 * a sign) and duplicate keys are refused. */
typedef struct header_cursor {
    const char *at, *end;
} header_cursor;

static void skip_space(header_cursor *c)
{
    while (c->at < c->end && (*c->at == ' ' || *c->at == '\t' || *c->at == '\n' ||
                              *c->at == '\r' || *c->at == '\f' || *c->at == '\v'))
        ++c->at;
}

static int take(header_cursor *c, char wanted)
{
    skip_space(c);
    if (c->at < c->end && *c->at == wanted) {
        ++c->at;
        return 1;
    }
    return 0;
}

/* A quoted string without escapes into out. */
static int take_string(header_cursor *c, char *out, size_t size)
{
    skip_space(c);
    if (c->at >= c->end || (*c->at != '\'' && *c->at != '"'))
        return 0;
    const char quote = *c->at++;
    size_t used = 0;
    while (c->at < c->end && *c->at != quote) {
        if (*c->at == '\\' || *c->at == '\n' || used + 1 >= size)
            return 0;
        out[used++] = *c->at++;
    }
    if (c->at >= c->end)
        return 0;
    ++c->at;
    out[used] = '\0';
    return 1;
}

static int take_word(header_cursor *c, const char *word)
{
    skip_space(c);
    const size_t length = strlen(word);
    if ((size_t)(c->end - c->at) < length || strncmp(c->at, word, length) != 0)
        return 0;
    const char next = c->at + length < c->end ? c->at[length] : '\0';
    if ((next >= 'a' && next <= 'z') || (next >= 'A' && next <= 'Z') || (next >= '0' && next <= '9') ||
        next == '_')
        return 0;
    c->at += length;
    return 1;
}

/* A plain decimal integer (no leading zeros, as Python requires). */
static int take_count(header_cursor *c, unsigned long long *value)
{
    skip_space(c);
    const char *start = c->at;
    while (c->at < c->end && *c->at >= '0' && *c->at <= '9')
        ++c->at;
    const size_t digits = (size_t)(c->at - start);
    if (digits == 0 || (digits > 1 && *start == '0') || digits > 19)
        return 0;
    *value = 0;
    for (const char *d = start; d < c->at; ++d)
        *value = *value * 10 + (unsigned long long)(*d - '0');
    return 1;
}

/* The shape tuple: (), (N,) or (N, M), a one-element tuple needing its comma. */
static int take_shape(header_cursor *c, npy_layout *layout)
{
    if (!take(c, '('))
        return 0;
    layout->dimensions = 0;
    int commas = 0;
    while (!take(c, ')')) {
        unsigned long long value;
        if (layout->dimensions == 2 || !take_count(c, &value))
            return 0;
        layout->shape[layout->dimensions++] = (size_t)value;
        if (take(c, ','))
            ++commas;
        else if (!take(c, ')'))
            return 0;
        else
            break;
    }
    return layout->dimensions != 1 || commas == 1;
}

/* The particle records' descr: [('id', U4), ('x', F), ...] with U4 and F in
 * little-endian or native order ('<', '=' or '|'); float_size 4 or 8. */
static int take_descr(header_cursor *c, int *float_size)
{
    static const char *const names[6] = {"id", "x", "y", "vx", "vy", "rho"};
    if (!take(c, '['))
        return 0;
    *float_size = 0;
    for (int field = 0; field < 6; ++field) {
        char name[16], type[16];
        if (!take(c, '(') || !take_string(c, name, sizeof name) || !take(c, ',') ||
            !take_string(c, type, sizeof type))
            return 0;
        take(c, ',');
        if (!take(c, ')') || strcmp(name, names[field]) != 0 || strlen(type) != 3 ||
            (type[0] != '<' && type[0] != '=' && type[0] != '|'))
            return 0;
        if (field == 0 && strcmp(type + 1, "u4") != 0)
            return 0;
        if (field > 0) {
            const int size = strcmp(type + 1, "f4") == 0 ? 4 : strcmp(type + 1, "f8") == 0 ? 8 : 0;
            if (size == 0 || (*float_size && size != *float_size))
                return 0;
            *float_size = size;
        }
        if (field < 5 && !take(c, ','))
            return 0;
    }
    take(c, ',');
    return take(c, ']');
}

/* Header text for a message: printable ASCII, the rest as '?', at most 120 characters. */
static void printable(const char *text, size_t length, char *out, size_t size)
{
    size_t used = 0;
    for (size_t i = 0; i < length && used + 4 < size && used < 120; ++i)
        out[used++] = text[i] >= 32 && text[i] < 127 ? text[i] : '?';
    if (length > 120 && used + 4 < size) {
        memcpy(out + used, "...", 3);
        used += 3;
    }
    out[used] = '\0';
}

/* 0, or -1 with err naming what is wrong with the header text. */
static int parse_header(const char *header, size_t length, npy_layout *layout, const char *path,
                        char err[SPH_ERROR_SIZE])
{
    header_cursor c = {header, header + length};
    int seen[3] = {0, 0, 0}, fortran_order = 0;
    const char *problem = NULL;
    if (!take(&c, '{'))
        problem = "is not a dict";
    while (!problem && !take(&c, '}')) {
        char key[32];
        if (!take_string(&c, key, sizeof key) || !take(&c, ':')) {
            problem = "has a malformed key";
            break;
        }
        const int which = strcmp(key, "descr") == 0 ? 0 : strcmp(key, "fortran_order") == 0 ? 1
                        : strcmp(key, "shape") == 0 ? 2 : -1;
        if (which < 0 || seen[which]) {
            problem = which < 0 ? "has a key other than descr, fortran_order and shape"
                                : "repeats a key";
            break;
        }
        seen[which] = 1;
        if (which == 0 && !take_descr(&c, &layout->float_size)) {
            char shown[160];
            printable(c.at, (size_t)(c.end - c.at), shown, sizeof shown);
            snprintf(err, SPH_ERROR_SIZE,
                     "%s has dtype %s; expected the particle records id <u4, x y vx vy rho as <f4 "
                     "or <f8",
                     path, shown);
            return -1;
        }
        if (which == 1 && !(take_word(&c, "True") ? (fortran_order = 1) : take_word(&c, "False"))) {
            problem = "has a fortran_order that is neither True nor False";
            break;
        }
        if (which == 2 && !take_shape(&c, layout)) {
            problem = "has a corrupt shape";
            break;
        }
        if (!take(&c, ',') && !take(&c, '}')) {
            problem = "is not a dict";
            break;
        }
        if (c.at[-1] == '}')
            break;
    }
    if (!problem && !(seen[0] && seen[1] && seen[2]))
        problem = "lacks one of descr, fortran_order and shape";
    skip_space(&c);
    if (!problem && c.at != c.end)
        problem = "has text after its dict";
    /* Fortran order of a 1-D (or empty) array is its C order. */
    if (!problem && fortran_order && layout->dimensions > 1)
        problem = "is in Fortran order; expected C order";
    if (problem) {
        snprintf(err, SPH_ERROR_SIZE, "%s %s in its NPY header", path, problem);
        return -1;
    }
    return 0;
}

static int read_layout(FILE *fp, const char *path, npy_layout *layout, char err[SPH_ERROR_SIZE])
{
    unsigned char preamble[NPY_MAGIC_SIZE + 2];
    if (fread(preamble, 1, sizeof preamble, fp) != sizeof preamble ||
        memcmp(preamble, NPY_MAGIC, NPY_MAGIC_SIZE) != 0) {
        snprintf(err, SPH_ERROR_SIZE, "%s is not an NPY file (no NPY magic at its start)", path);
        return -1;
    }
    /* numpy reads versions 1.0, 2.0 and 3.0 only. */
    const int major = preamble[NPY_MAGIC_SIZE], minor = preamble[NPY_MAGIC_SIZE + 1];
    unsigned char length_bytes[4] = {0, 0, 0, 0};
    const size_t length_size = major == 1 ? 2 : 4;
    if (major < 1 || major > 3 || minor != 0) {
        snprintf(err, SPH_ERROR_SIZE, "%s has NPY format version %d.%d; numpy writes 1.0, 2.0 and 3.0",
                 path, major, minor);
        return -1;
    }
    if (fread(length_bytes, 1, length_size, fp) != length_size) {
        snprintf(err, SPH_ERROR_SIZE, "%s is truncated inside its NPY header", path);
        return -1;
    }
    const size_t header_length = (size_t)length_bytes[0] | (size_t)length_bytes[1] << 8 |
                                 (size_t)length_bytes[2] << 16 | (size_t)length_bytes[3] << 24;
    if (header_length == 0 || header_length > NPY_MAX_HEADER) {
        snprintf(err, SPH_ERROR_SIZE, "%s has an NPY header of %zu bytes; at most %d are read",
                 path, header_length, NPY_MAX_HEADER);
        return -1;
    }
    char *header = malloc(header_length + 1);
    if (!header || fread(header, 1, header_length, fp) != header_length) {
        snprintf(err, SPH_ERROR_SIZE, "%s is truncated inside its NPY header", path);
        free(header);
        return -1;
    }
    header[header_length] = '\0';
    layout->data_offset = NPY_MAGIC_SIZE + 2 + length_size + header_length;
    if (memchr(header, '\0', header_length)) {
        free(header);
        snprintf(err, SPH_ERROR_SIZE, "%s has a NUL byte in its NPY header", path);
        return -1;
    }
    layout->float_size = 0;
    layout->dimensions = 0;
    const int status = parse_header(header, header_length, layout, path, err);
    free(header);
    return status;
}

static double get_float(const unsigned char *in, int float_size)
{
    if (float_size == 4) {
        float value;
        memcpy(&value, in, sizeof value);
        return value;
    }
    double value;
    memcpy(&value, in, sizeof value);
    return value;
}

static int check_file_size(FILE *fp, const char *path, size_t expected, char err[SPH_ERROR_SIZE])
{
    const long here = ftell(fp);
    if (here < 0 || fseek(fp, 0, SEEK_END) != 0) {
        snprintf(err, SPH_ERROR_SIZE, "cannot read %s: %s", path, strerror(errno));
        return -1;
    }
    const long end = ftell(fp);
    fseek(fp, here, SEEK_SET);
    const size_t available = (size_t)(end - here);
    if (available < expected) {
        snprintf(err, SPH_ERROR_SIZE, "%s is truncated: %zu bytes of records, %zu expected", path,
                 available, expected);
        return -1;
    }
    if (available > expected) {
        snprintf(err, SPH_ERROR_SIZE, "%s has %zu bytes after its last record", path,
                 available - expected);
        return -1;
    }
    return 0;
}

/* Unpacks the records into id order, checking ids and values. */
static int unpack_particles(const unsigned char *data, const npy_layout *layout, sph_state *s,
                            const char *path, char err[SPH_ERROR_SIZE])
{
    const size_t record_size = 4 + 5 * (size_t)layout->float_size;
    unsigned char *seen = calloc(s->n, 1);
    if (!seen) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory reading %s", path);
        return -1;
    }
    int status = 0;
    for (size_t i = 0; i < s->n && status == 0; ++i) {
        const unsigned char *in = data + i * record_size;
        uint32_t id;
        memcpy(&id, in, sizeof id);
        if (id >= s->n || seen[id]) {
            snprintf(err, SPH_ERROR_SIZE,
                     "%s: record %zu has id %u; ids must be a permutation of 0..%zu", path, i, id,
                     s->n - 1);
            status = -1;
            break;
        }
        seen[id] = 1;
        static const char *const names[5] = {"x", "y", "vx", "vy", "rho"};
        double values[5];
        for (int field = 0; field < 5 && status == 0; ++field) {
            values[field] = get_float(in + 4 + (size_t)field * layout->float_size,
                                      layout->float_size);
            /* Checked as the build will hold it: a <f8 1e39 is inf in float. */
            const double held = (double)(real)values[field];
            if (!isfinite(held)) {
                snprintf(err, SPH_ERROR_SIZE, "%s: particle %u has %s = %g, %s", path, id,
                         names[field], values[field],
                         isfinite(values[field]) ? "beyond the range of " SPH_PRECISION
                                                 : "a non-finite value");
                status = -1;
            } else if (fabs(values[field]) > SPH_VALUE_LIMIT) {
                snprintf(err, SPH_ERROR_SIZE,
                         "%s: particle %u has %s = %g, beyond the limit of +-%g on a particle's "
                         "values",
                         path, id, names[field], values[field], SPH_VALUE_LIMIT);
                status = -1;
            }
        }
        if (status != 0)
            break;
        sph_particle *p = &s->particles[id];
        p->id = id;
        p->x = (real)values[0];
        p->y = (real)values[1];
        p->vx = (real)values[2];
        p->vy = (real)values[3];
        p->rho = (real)values[4];
    }
    free(seen);
    return status;
}

sph_state *sph_read_particles(const char *path, sph_params params, unsigned effects,
                              char err[SPH_ERROR_SIZE])
{
    FILE *fp = fopen(path, "rb");
    if (!fp) {
        snprintf(err, SPH_ERROR_SIZE, "cannot read %s: %s", path, strerror(errno));
        return NULL;
    }
    npy_layout layout;
    sph_state *s = NULL;
    unsigned char *data = NULL;
    if (read_layout(fp, path, &layout, err) != 0)
        goto done;
    if (layout.dimensions != 1) {
        snprintf(err, SPH_ERROR_SIZE, "%s holds a %d-D array; expected a 1-D array of particles",
                 path, layout.dimensions);
        goto done;
    }
    const size_t n = layout.shape[0];
    if (n == 0) {
        snprintf(err, SPH_ERROR_SIZE, "%s holds no particles", path);
        goto done;
    }
    if (n > UINT32_MAX) {
        snprintf(err, SPH_ERROR_SIZE, "%s holds more particles than ids can number", path);
        goto done;
    }
    const size_t bytes = n * (4 + 5 * (size_t)layout.float_size);
    if (check_file_size(fp, path, bytes, err) != 0)
        goto done;
    data = malloc(bytes);
    s = sph_state_create(n, params, effects);
    if (!data || !s) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory reading %s", path);
        sph_state_free(s);
        s = NULL;
        goto done;
    }
    if (fread(data, 1, bytes, fp) != bytes || unpack_particles(data, &layout, s, path, err) != 0) {
        if (ferror(fp))
            snprintf(err, SPH_ERROR_SIZE, "cannot read %s: %s", path, strerror(errno));
        sph_state_free(s);
        s = NULL;
    }
done:
    free(data);
    fclose(fp);
    return s;
}
