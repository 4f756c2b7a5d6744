/* Replays a fuzz corpus (tests/fuzz/corpus/<target>: the seeds, and inputs libFuzzer found
 * interesting or that crashed before their fix) through one harness's LLVMFuzzerTestOneInput
 * without libFuzzer, so that ctest keeps every one of them answered (under ASan + UBSan in the
 * sanitizer build). Exits nonzero if a folder holds no inputs. WL_REPLAY_VERBOSE=1 names each
 * input before it runs, to find the one that fails. */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int main(int argc, char **argv)
{
    size_t runs = 0;
    const int verbose = getenv("WL_REPLAY_VERBOSE") != NULL; /* names each input before its run */
    for (int a = 1; a < argc; a++) {
        DIR *d = opendir(argv[a]);
        if (!d) {
            fprintf(stderr, "replay: cannot open %s\n", argv[a]);
            return 1;
        }
        size_t before = runs;
        struct dirent *de;
        while ((de = readdir(d))) {
            if (de->d_name[0] == '.') continue;
            char path[4096];
            snprintf(path, sizeof path, "%s/%s", argv[a], de->d_name);
            FILE *f = fopen(path, "rb");
            if (!f) continue;
            fseek(f, 0, SEEK_END);
            long n = ftell(f);
            fseek(f, 0, SEEK_SET);
            /* an exact-size copy, so a sanitizer catches reads one byte past the end */
            uint8_t *b = malloc(n > 0 ? (size_t)n : 1);
            if (!b || fread(b, 1, (size_t)n, f) != (size_t)n) {
                fprintf(stderr, "replay: cannot read %s\n", path);
                return 1;
            }
            fclose(f);
            if (verbose) fprintf(stderr, "replay: %s\n", path);
            LLVMFuzzerTestOneInput(b, (size_t)n);
            free(b);
            runs++;
        }
        closedir(d);
        if (runs == before) {
            fprintf(stderr, "replay: %s holds no inputs\n", argv[a]);
            return 1;
        }
    }
    printf("replay: %zu inputs replayed\n", runs);
    return runs ? 0 : 1;
}
