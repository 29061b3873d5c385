/* Replays NPY inputs through the fuzz target's verdict (tests/fuzz/npy_fuzz.c)
 * without libFuzzer: one line per file, "accept PATH" or "reject PATH"; an
 * input that breaks the round-trip invariant aborts. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int npy_fuzz_verdict(const uint8_t *data, size_t size);

int main(int argc, char **argv)
{
    for (int i = 1; i < argc; ++i) {
        FILE *fp = fopen(argv[i], "rb");
        if (!fp) {
            fprintf(stderr, "npy_fuzz_replay: cannot read %s\n", argv[i]);
            return 2;
        }
        fseek(fp, 0, SEEK_END);
        const long size = ftell(fp);
        rewind(fp);
        uint8_t *data = malloc(size ? (size_t)size : 1);
        if (!data || fread(data, 1, (size_t)size, fp) != (size_t)size)
            return 2;
        fclose(fp);
        printf("%s %s\n", npy_fuzz_verdict(data, (size_t)size) ? "accept" : "reject", argv[i]);
        free(data);
    }
    return 0;
}
