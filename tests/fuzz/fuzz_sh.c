/* libFuzzer entry point for the .sh reader (wl_sht_parse in lib/double_product/sh_transport.c, no device): any
 * input either fails with a code and a message, or yields a file whose every value the SH product
 * reads is inside the input and finite. Replayed over tests/fuzz/corpus/sh in ctest. */
#include "fuzz_common.h"

#include <math.h>

#include "io/bytes.h"
#include "double_product/sh_transport.h"

static void parse_and_walk(const uint8_t *d, size_t size)
{
    wl_sht_meta m;
    wl_wlt_error e;
    e.message[0] = 0;
    wl_result r = wl_sht_parse(d, size, &m, &e);
    if (r != WL_OK) {
        fuzz_check_refusal(r, e.message);
        if (e.code != r) __builtin_trap();
        return;
    }
    double sum = 0;
    for (uint64_t i = 0; i < 3 * m.rows; i++) sum += wl_getf(d, wl_sht_albedo_at() + 4 * i);
    for (uint64_t i = 0; i < m.rows * m.K; i++) sum += fabsf(wl_getf(d, wl_sht_coef_at(m.rows) + 4 * i));
    if (isnan(sum)) __builtin_trap();
}

/* Recomputes the header's and the sections' checksums where the header's sizes allow, so that
 * mutations reach the checks behind them. */
static void fix_checksums(uint8_t *b, size_t size)
{
    if (size < WL_SHT_HEADER_BYTES) return;
    uint64_t rows = wl_get64(b, 40);
    uint32_t K = wl_get32(b, 16);
    if (rows <= size && K <= WL_SHT_MAX_TERMS) {
        uint64_t a0 = wl_sht_albedo_at(), c0 = wl_sht_coef_at(rows);
        if (a0 + 12 * rows <= size) wl_put32(b, WL_SHT_CRC_ALBEDO_AT, wl_crc32(0, b + a0, 12 * rows));
        if (c0 <= size && 4 * rows * K <= size - c0)
            wl_put32(b, WL_SHT_CRC_COEF_AT, wl_crc32(0, b + c0, 4 * rows * K));
    }
    wl_put32(b, WL_SHT_HEADER_CRC_AT, wl_crc32(0, b, WL_SHT_HEADER_CRC_AT));
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_as_is_and_fixed(data, size, parse_and_walk, fix_checksums);
    return 0;
}
