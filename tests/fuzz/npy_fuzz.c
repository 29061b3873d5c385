/* libFuzzer target for the NPY particle reader (core/npy.c), with a
 * round-trip invariant: whatever the reader accepts, the writer writes and
 * the reader reads back to the same particles, bit for bit, and the second
 * file is the first written again byte for byte. Built with clang
 * -fsanitize=fuzzer,address,undefined by `make fuzz`; replayed over the
 * committed corpus (tests/fuzz/npy/) by build/tests/npy_fuzz_replay in
 * `make test`, which prints each input's verdict for the test to compare
 * with numpy's. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/npy.h"
#include "core/params.h"

int npy_fuzz_verdict(const uint8_t *data, size_t size);

static char *temp_path(const char *tag)
{
    static char paths[3][64];
    static int next;
    char *path = paths[next++ % 3];
    snprintf(path, sizeof paths[0], "/tmp/sph-npy-fuzz-%ld-%s.npy", (long)getpid(), tag);
    return path;
}

static int same_particles(const sph_state *a, const sph_state *b)
{
    if (a->n != b->n)
        return 0;
    for (size_t i = 0; i < a->n; ++i) {
        const sph_particle *p = &a->particles[i], *q = &b->particles[i];
        if (p->id != q->id || memcmp(&p->x, &q->x, sizeof p->x) || memcmp(&p->y, &q->y, sizeof p->y) ||
            memcmp(&p->vx, &q->vx, sizeof p->vx) || memcmp(&p->vy, &q->vy, sizeof p->vy) ||
            memcmp(&p->rho, &q->rho, sizeof p->rho))
            return 0;
    }
    return 1;
}

static long file_bytes(const char *path, unsigned char **bytes)
{
    FILE *fp = fopen(path, "rb");
    if (!fp)
        return -1;
    fseek(fp, 0, SEEK_END);
    const long size = ftell(fp);
    rewind(fp);
    *bytes = malloc((size_t)size + 1);
    if (!*bytes || fread(*bytes, 1, (size_t)size, fp) != (size_t)size)
        abort();
    fclose(fp);
    return size;
}

/* 1 accepted (and round-tripped), 0 rejected; aborts when the invariant fails. */
int npy_fuzz_verdict(const uint8_t *data, size_t size)
{
    char *input = temp_path("in"), *first = temp_path("first"), *second = temp_path("second");
    FILE *fp = fopen(input, "wb");
    if (!fp || fwrite(data, 1, size, fp) != size || fclose(fp) != 0)
        abort();
    char err[SPH_ERROR_SIZE];
    const sph_params params = sph_default_params();
    sph_state *read = sph_read_particles(input, params, 0, err);
    remove(input);
    if (!read) {
        /* A rejection is one line of printable text. */
        for (const char *c = err; *c; ++c)
            if (*c == '\n' || ((unsigned char)*c < 32 && *c != '\t'))
                abort();
        return 0;
    }
    if (sph_write_particles(first, read, err) != 0)
        abort();
    sph_state *again = sph_read_particles(first, params, 0, err);
    if (!again || !same_particles(read, again) || sph_write_particles(second, again, err) != 0)
        abort();
    unsigned char *a = NULL, *b = NULL;
    const long size_a = file_bytes(first, &a), size_b = file_bytes(second, &b);
    if (size_a < 0 || size_a != size_b || memcmp(a, b, (size_t)size_a) != 0)
        abort();
    free(a);
    free(b);
    remove(first);
    remove(second);
    sph_state_free(read);
    sph_state_free(again);
    return 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    npy_fuzz_verdict(data, size);
    return 0;
}
