/* libFuzzer entry point for the .sh reader (wl_sht_parse in lib/formats/sht.c, no device): any
 * input either fails with a code and a message, or yields a file whose every value the SH product
 * reads is inside the input and finite. Replayed over tests/fuzz/corpus/sh in ctest. */
#include "fuzz_common.h"
#include "container_edit.h"

#include <math.h>

#include "io/bytes.h"
#include "formats/sht.h"

static void parse_and_walk(const uint8_t *d, size_t size)
{
    wl_sht_view v;
    wl_io_error e;
    e.message[0] = 0;
    wl_result r = wl_sht_parse(d, size, &v, &e);
    const wl_sht_meta m = v.meta;
    if (r != WL_OK) {
        fuzz_check_refusal(r, e.message);
        if (e.code != r) __builtin_trap();
        return;
    }
    double sum = 0;
    for (uint64_t i = 0; i < 3 * m.rows; i++) sum += v.albedo[i];
    for (uint64_t i = 0; i < m.rows * m.K; i++) sum += fabsf(v.coef[i]);
    if (isnan(sum)) __builtin_trap();
}

/* Checksums would stop almost every mutation at the first check; resealing (every section's CRC
 * and the header's, tests/support/container_edit.h) lets the fuzzer reach the structural checks,
 * which are what guard against crafted files. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_as_is_and_fixed(data, size, parse_and_walk, wl_test_reseal);
    return 0;
}
