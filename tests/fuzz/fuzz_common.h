/* What the libFuzzer harnesses of tests/fuzz share: a private folder for the files a loader must
 * read from disk, one context for the loaders that report through one, and the property every
 * harness checks of a refusal (a known code and a message that says why). */
#ifndef WL_FUZZ_COMMON_H
#define WL_FUZZ_COMMON_H

#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "wavelight.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* A folder of this process's own under $TMPDIR (made on first use, kept: its files are
 * rewritten by every input). */
static inline const char *fuzz_dir(void)
{
    static char dir[512];
    if (!dir[0]) {
        const char *tmp = getenv("TMPDIR");
        snprintf(dir, sizeof dir, "%s/wl-fuzz-XXXXXX", tmp && *tmp ? tmp : "/tmp");
        if (!mkdtemp(dir)) abort();
    }
    return dir;
}

/* Writes bytes to fuzz_dir()/name; the path goes to path (cap bytes). */
static inline void fuzz_write(const char *name, const void *data, size_t size, char *path, size_t cap)
{
    snprintf(path, cap, "%s/%s", fuzz_dir(), name);
    FILE *f = fopen(path, "wb");
    if (!f || (size && fwrite(data, 1, size, f) != size) || fclose(f) != 0) abort();
}

/* One context for the whole run: creating it is the expensive part, loading never touches the
 * device. */
static inline wl_context fuzz_context(void)
{
    static wl_context ctx;
    if (!ctx && wl_context_create(NULL, &ctx) != WL_OK) {
        fprintf(stderr, "fuzz: no OpenCL context: %s\n", wl_last_error_message(NULL));
        abort();
    }
    return ctx;
}

/* A refusal must carry one of the library's codes and a message. */
static inline void fuzz_check_refusal(wl_result r, const char *message)
{
    if (r <= WL_OK || r > WL_ERROR_CANCELLED || !message || !message[0]) __builtin_trap();
}

/* Runs an input as it is, then again after fix (which recomputes its checksums in a copy), so
 * that a harness reaches both the checksum checks and the checks behind them. */
static inline void fuzz_as_is_and_fixed(const uint8_t *data, size_t size,
                                        void (*run)(const uint8_t *, size_t),
                                        void (*fix)(uint8_t *, size_t))
{
    run(data, size);
    uint8_t *fixed = malloc(size ? size : 1);
    if (!fixed) return;
    memcpy(fixed, data, size);
    fix(fixed, size);
    run(fixed, size);
    free(fixed);
}

#endif
