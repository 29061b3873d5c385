#include "npy.h"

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

/* ---- atomic output: write to PATH.tmp.PID, rename when complete ---- */

typedef struct atomic_file {
    FILE *fp;
    char *final_path;
    char *temp_path;
} atomic_file;

static int atomic_open(atomic_file *f, const char *path, char err[SPH_ERROR_SIZE])
{
    f->fp = NULL;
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

static int atomic_commit(atomic_file *f, char err[SPH_ERROR_SIZE])
{
    int failed = ferror(f->fp) != 0;
    failed |= fclose(f->fp) != 0;
    f->fp = NULL;
    struct stat there;
    if (!failed && lstat(f->final_path, &there) == 0 && !S_ISREG(there.st_mode)) {
        snprintf(err, SPH_ERROR_SIZE, "cannot write %s: it is not a regular file, and it is "
                 "not replaced", f->final_path);
        remove(f->temp_path);
        free(f->final_path);
        free(f->temp_path);
        f->final_path = f->temp_path = NULL;
        return -1;
    }
    if (!failed && rename(f->temp_path, f->final_path) == 0) {
        free(f->final_path);
        free(f->temp_path);
        f->final_path = f->temp_path = NULL;
        return 0;
    }
    snprintf(err, SPH_ERROR_SIZE, "cannot write %s: %s", f->final_path, strerror(errno));
    remove(f->temp_path);
    free(f->final_path);
    free(f->temp_path);
    f->final_path = f->temp_path = NULL;
    return -1;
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
static int write_header(FILE *fp, const char *descr, const char *shape)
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
    fwrite(preamble, 1, sizeof preamble, fp);
    fwrite(dict, 1, (size_t)length, fp);
    for (size_t i = 0; i < padding; ++i)
        fputc(' ', fp);
    fputc('\n', fp);
    return ferror(fp) ? -1 : 0;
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

/* Packs the fluid particles into id order (boundary particles, ids from
 * fluid_count on, are made by the driver and never written). */
static void pack_particles(const sph_state *s, unsigned char *buffer)
{
    for (size_t i = 0; i < s->n; ++i) {
        const sph_particle *p = &s->particles[i];
        if (p->id >= s->fluid_count)
            continue;
        unsigned char *out = buffer + (size_t)p->id * PARTICLE_RECORD_SIZE;
        put_u32(&out, p->id);
        put_real(&out, p->x);
        put_real(&out, p->y);
        put_real(&out, p->vx);
        put_real(&out, p->vy);
        put_real(&out, p->rho);
    }
}

static int write_records(const char *path, const char *descr, size_t n, size_t record_size,
                         const unsigned char *buffer, char err[SPH_ERROR_SIZE])
{
    atomic_file f;
    if (atomic_open(&f, path, err) != 0) {
        atomic_discard(&f);
        return -1;
    }
    char shape[64];
    snprintf(shape, sizeof shape, "(%zu,)", n);
    write_header(f.fp, descr, shape);
    fwrite(buffer, record_size, n, f.fp);
    return atomic_commit(&f, err);
}

int sph_write_particles(const char *path, const sph_state *s, char err[SPH_ERROR_SIZE])
{
    unsigned char *buffer = malloc((s->fluid_count ? s->fluid_count : 1) * PARTICLE_RECORD_SIZE);
    if (!buffer) {
        snprintf(err, SPH_ERROR_SIZE, "out of memory writing %s", path);
        return -1;
    }
    pack_particles(s, buffer);
    char descr[256];
    int status = write_records(path, particle_descr(SPH_NPY_FLOAT, descr, sizeof descr), s->fluid_count,
                               PARTICLE_RECORD_SIZE, buffer, err);
    free(buffer);
    return status;
}

int sph_write_forces(const char *path, const sph_state *s, char err[SPH_ERROR_SIZE])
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
    int status = write_records(path, descr, s->fluid_count, FORCE_RECORD_SIZE, buffer, err);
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
    write_header(w->file.fp, particle_descr(SPH_NPY_FLOAT, descr, sizeof descr), shape);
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

int sph_frames_commit(sph_frames_writer *w, char err[SPH_ERROR_SIZE])
{
    int status;
    if (w->frames_written != w->frames_declared) {
        snprintf(err, SPH_ERROR_SIZE, "internal error: %zu of %zu frames written to %s",
                 w->frames_written, w->frames_declared, w->file.final_path);
        atomic_discard(&w->file);
        status = -1;
    } else {
        status = atomic_commit(&w->file, err);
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

/* Copies src without white space into dst. */
static void strip_spaces(const char *src, size_t length, char *dst, size_t size)
{
    size_t out = 0;
    for (size_t i = 0; i < length && out + 1 < size; ++i)
        if (src[i] != ' ' && src[i] != '\t' && src[i] != '\n')
            dst[out++] = src[i];
    dst[out] = '\0';
}

/* The text of the header's value for key, up to the matching close bracket
 * of its opening one ('[' or '('), or up to the next comma for a word. */
static const char *header_value(const char *header, const char *key, size_t *length)
{
    const char *at = strstr(header, key);
    if (!at)
        return NULL;
    at += strlen(key);
    while (*at == ' ')
        ++at;
    if (*at == '[' || *at == '(') {
        const char open = *at, close = open == '[' ? ']' : ')';
        int depth = 0;
        for (const char *c = at; *c; ++c) {
            depth += (*c == open) - (*c == close);
            if (depth == 0) {
                *length = (size_t)(c - at + 1);
                return at;
            }
        }
        return NULL;
    }
    const char *end = at;
    while (*end && *end != ',' && *end != '}')
        ++end;
    *length = (size_t)(end - at);
    return at;
}

typedef struct npy_layout {
    size_t data_offset;
    size_t shape[2];
    int dimensions;
    int float_size; /* 4 or 8 */
} npy_layout;

static int parse_shape(const char *text, size_t length, npy_layout *layout)
{
    char shape[128];
    strip_spaces(text, length, shape, sizeof shape);
    layout->dimensions = 0;
    const char *c = shape + 1;
    while (*c && *c != ')') {
        char *end;
        errno = 0;
        unsigned long long value = strtoull(c, &end, 10);
        if (end == c || errno || layout->dimensions == 2)
            return -1;
        layout->shape[layout->dimensions++] = (size_t)value;
        c = end;
        if (*c == ',')
            ++c;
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
    const int major = preamble[NPY_MAGIC_SIZE];
    unsigned char length_bytes[4] = {0, 0, 0, 0};
    const size_t length_size = major == 1 ? 2 : 4;
    if (major < 1 || major > 3 || fread(length_bytes, 1, length_size, fp) != length_size) {
        snprintf(err, SPH_ERROR_SIZE, "%s has an unsupported or corrupt NPY header", path);
        return -1;
    }
    const size_t header_length = (size_t)length_bytes[0] | (size_t)length_bytes[1] << 8 |
                                 (size_t)length_bytes[2] << 16 | (size_t)length_bytes[3] << 24;
    if (header_length == 0 || header_length > NPY_MAX_HEADER) {
        snprintf(err, SPH_ERROR_SIZE, "%s has a corrupt NPY header (length %zu)", path,
                 header_length);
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

    size_t length = 0;
    const char *descr = header_value(header, "'descr':", &length);
    char found[512], expected[256], wanted[256];
    int status = 0;
    strip_spaces(descr ? descr : "", descr ? length : 0, found, sizeof found);
    layout->float_size = 0;
    const char *float_types[2] = {"<f4", "<f8"};
    for (int i = 0; i < 2; ++i) {
        particle_descr(float_types[i], expected, sizeof expected);
        strip_spaces(expected, strlen(expected), wanted, sizeof wanted);
        if (strcmp(found, wanted) == 0)
            layout->float_size = 4 << i;
    }
    const char *order = header_value(header, "'fortran_order':", &length);
    const char *shape = header_value(header, "'shape':", &length);
    if (!layout->float_size) {
        snprintf(err, SPH_ERROR_SIZE,
                 "%s has dtype %.200s; expected the particle records id <u4, x y vx vy rho as <f4 "
                 "or <f8",
                 path, descr ? found : "(none)");
        status = -1;
    } else if (!order || strncmp(order, "False", 5) != 0) {
        snprintf(err, SPH_ERROR_SIZE, "%s is in Fortran order; expected C order", path);
        status = -1;
    } else if (!shape || parse_shape(shape, length, layout) != 0) {
        snprintf(err, SPH_ERROR_SIZE, "%s has a corrupt shape in its NPY header", path);
        status = -1;
    }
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
