/* libFuzzer entry point for environment images (wl_environment_load: OpenImageIO, our size limit
 * before any pixel is read, colour decoding, NaN/Inf refusal). The first byte picks the format
 * (EXR, Radiance HDR, PNG, JPEG by its value mod 4), the rest is the file. Any input either fails
 * with a code and a message naming the file, or gives an environment whose radiance is finite
 * and not negative. Replayed over tests/fuzz/corpus/env in ctest. */
#include "fuzz_common.h"

#include <math.h>


int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1) return 0;
    static const char *const names[4] = {"env.exr", "env.hdr", "env.png", "env.jpg"};
    const char *name = names[data[0] & 3];
    char path[600];
    fuzz_write(name, data + 1, size - 1, path, sizeof path);
    wl_context ctx = fuzz_context();
    wl_environment env = NULL;
    wl_result r = wl_environment_load(ctx, path, 1.0, NULL, &env);
    if (r != WL_OK) {
        fuzz_check_refusal(r, wl_last_error_message(ctx));
        if (!strstr(wl_last_error_message(ctx), name)) __builtin_trap();
        wl_clear_error(ctx);
        return 0;
    }
    static const double dirs[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0.3, -0.4, 0.87}};
    for (int k = 0; k < 6; k++) {
        double rgb[3];
        wl_environment_eval(env, dirs[k], rgb);
        for (int c = 0; c < 3; c++)
            if (!(rgb[c] >= 0) || !isfinite(rgb[c])) __builtin_trap();
    }
    wl_environment_release(env);
    return 0;
}
