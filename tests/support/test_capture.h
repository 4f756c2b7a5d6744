/* Helpers of the tests that run the precompute on the scenes in tests/e2e: the test's folders, and
 * a rows callback that keeps every dense row the precompute hands over (test cases are small). */
#ifndef WL_TEST_CAPTURE_H
#define WL_TEST_CAPTURE_H

#include <string.h>
#include <sys/stat.h>

#include "wl_test.h"

/* e2e: WL_SOURCE_DIR/tests/e2e; tmp: WL_BINARY_DIR/<sub>, created. 0 when ctest's variables are
 * missing (with a message). */
static inline int wl_test_dirs(char *e2e, size_t e2e_cap, char *tmp, size_t tmp_cap, const char *sub)
{
    const char *src = getenv("WL_SOURCE_DIR"), *bin = getenv("WL_BINARY_DIR");
    if (!src || !bin) {
        fprintf(stderr, "WL_SOURCE_DIR and WL_BINARY_DIR must be set (ctest sets them)\n");
        return 0;
    }
    snprintf(e2e, e2e_cap, "%s/tests/e2e", src);
    snprintf(tmp, tmp_cap, "%s/%s", bin, sub);
    mkdir(tmp, 0755);
    return 1;
}

typedef struct capture {
    size_t N, rows, cap;
    float *texels;             /* rows x N, texel basis */
    wl_precompute_row *info;   /* rows */
    uint64_t first_seen;       /* first_row of the first call */
    size_t calls;
} capture;

static inline int capture_rows(void *user, uint64_t first, size_t rows, const float *texels,
                               const wl_precompute_row *info)
{
    capture *c = (capture *)user;
    if (c->calls++ == 0) c->first_seen = first;
    if (c->rows + rows > c->cap) {
        c->cap = (c->rows + rows) * 2;
        c->texels = (float *)realloc(c->texels, c->cap * c->N * sizeof *c->texels);
        c->info = (wl_precompute_row *)realloc(c->info, c->cap * sizeof *c->info);
        if (!c->texels || !c->info) exit(1);
    }
    memcpy(c->texels + c->rows * c->N, texels, rows * c->N * sizeof *texels);
    memcpy(c->info + c->rows, info, rows * sizeof *info);
    c->rows += rows;
    return 0;
}

/* Empties c and makes o hand its rows (cube n) to it. */
static inline void capture_attach(capture *c, unsigned n, wl_precompute_options *o)
{
    memset(c, 0, sizeof *c);
    c->N = (size_t)6 * n * n;
    o->rows = capture_rows;
    o->rows_user = c;
}

static inline void capture_free(capture *c)
{
    free(c->texels);
    free(c->info);
    memset(c, 0, sizeof *c);
}

#endif
