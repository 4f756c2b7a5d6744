/* Writes the inputs of the relight env CLI tests into the folder given as argv[1]: env-neg.exr
 * (a procedural sky with 5 negative values) and env-nan.exr (the same with 2 NaN values). */
#include <string.h>

#include "wl_test.h"

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: make_env_fixture DIR\n");
        return 2;
    }
    enum { W = 64, H = 32 };
    static float img[W * H * 3];
    CHECK_OK(NULL, wl_procedural_sky(W, img));
    for (int k = 0; k < 5; k++) img[(k * 97 + 11) * 3 + 1] = -0.5f;
    wl_context ctx = wl_test_context();
    char path[4096];
    snprintf(path, sizeof path, "%s/env-neg.exr", argv[1]);
    CHECK_OK(ctx, wl_image_write(ctx, path, img, W, H, 0.0f));
    img[(3 * W + 5) * 3] = NAN;
    img[(9 * W + 1) * 3 + 2] = NAN;
    snprintf(path, sizeof path, "%s/env-nan.exr", argv[1]);
    CHECK_OK(ctx, wl_image_write(ctx, path, img, W, H, 0.0f));
    wl_context_release(ctx);
    return wl_test_finish("make_env_fixture");
}
