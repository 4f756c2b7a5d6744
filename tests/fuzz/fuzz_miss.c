/* libFuzzer entry point for the .miss reader (wl_miss_parse in lib/formats/miss.c, no device): any input
 * either fails with a code and a message, or yields a camera whose rays are finite and start
 * where Embree accepts them, and masks inside the input. Replayed over tests/fuzz/corpus/miss. */
#include "fuzz_common.h"

#include <math.h>

#include "io/bytes.h"
#include "precompute/precompute_internal.h"

static void parse_and_walk(const uint8_t *d, size_t size)
{
    wl_miss_view v;
    wl_wlt_error e;
    e.message[0] = 0;
    wl_result r = wl_miss_parse(d, size, &v, &e);
    if (r != WL_OK) {
        fuzz_check_refusal(r, e.message);
        return;
    }
    uint64_t bits = 0, pixels = (uint64_t)v.width * v.height;
    for (uint64_t p = 0; p < pixels; p++) bits += (uint64_t)__builtin_popcountll(wl_get64(v.masks, 8 * p));
    (void)bits;
    const double px[4] = {0, v.width, 0, v.width}, py[4] = {0, 0, v.height, v.height};
    for (unsigned j = 0; j < 4; j++) {
        double o[3], dir[3];
        wl_camera_ray(&v.camera, px[j], py[j], o, dir);
        for (int k = 0; k < 3; k++)
            if (!isfinite(dir[k]) || !(fabs(o[k]) <= 1.8e18)) __builtin_trap();
    }
}

/* The checksum is the file's last 4 bytes, over everything before them. */
static void fix_checksum(uint8_t *b, size_t size)
{
    if (size >= 4) wl_put32(b, size - 4, wl_crc32(0, b, size - 4));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_as_is_and_fixed(data, size, parse_and_walk, fix_checksum);
    return 0;
}
