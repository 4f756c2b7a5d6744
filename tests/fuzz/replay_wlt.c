/* Replays the fuzz corpus (tests/fuzz/corpus: inputs libFuzzer found interesting, crashes since
 * fixed) through the fuzz entry point without libFuzzer, so ctest keeps them fixed. Built with
 * AddressSanitizer where the compiler has it. Exits nonzero if the folder holds no inputs. */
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
    for (int a = 1; a < argc; a++) {
        DIR *d = opendir(argv[a]);
        if (!d) {
            fprintf(stderr, "replay_wlt: cannot open %s\n", argv[a]);
            return 1;
        }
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
            uint8_t *b = malloc(n > 0 ? (size_t)n : 1);
            if (!b || fread(b, 1, (size_t)n, f) != (size_t)n) {
                fprintf(stderr, "replay_wlt: cannot read %s\n", path);
                return 1;
            }
            fclose(f);
            /* an exact-size copy, so a sanitizer catches reads one byte past the end */
            uint8_t *exact = malloc(n > 0 ? (size_t)n : 1);
            memcpy(exact, b, (size_t)n);
            LLVMFuzzerTestOneInput(exact, (size_t)n);
            free(exact);
            free(b);
            runs++;
        }
        closedir(d);
    }
    printf("replay_wlt: %zu inputs replayed\n", runs);
    return runs ? 0 : 1;
}
