/* libFuzzer entry point for the .miss reader (wl_miss_parse in lib/formats/miss.c, no device): any input
 * either fails with a code and a message, or yields a camera whose rays are finite and start
 * where Embree accepts them, and masks inside the input. Replayed over tests/fuzz/corpus/miss. */
#include "fuzz_common.h"
#include "container_edit.h"

#include <math.h>

#include "io/bytes.h"
#include "formats/miss.h"

static void parse_and_walk(const uint8_t *d, size_t size)
{
    wl_miss_view v;
    wl_io_error e;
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

/* Checksums would stop almost every mutation at the first check; resealing (every section's CRC
 * and the header's, tests/support/container_edit.h) lets the fuzzer reach the structural checks,
 * which are what guard against crafted files. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_as_is_and_fixed(data, size, parse_and_walk, wl_test_reseal);
    return 0;
}
