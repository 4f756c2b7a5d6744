/* libFuzzer entry point for the .wlt parser (lib/formats/wlt.c): any input either fails with a message
 * or yields a view whose every access the relight kernel makes stays inside the input. The same
 * function is replayed over tests/fuzz/corpus/wlt by tests/fuzz/replay.c in ctest. */
#include "fuzz_common.h"
#include "container_edit.h"
#include "formats/wlt.h"

#include <math.h>



/* The kernel's reads for a k = 6 n^2 frame, on the host, so a sanitizer sees any overrun:
 * whole slabs (padding included, as the float16 loads read them) and packed entries. */
static uint64_t walk(const wl_wlt_view *v)
{
    uint64_t sum = 0;
    const uint32_t R = v->meta.tile_rows;
    for (uint32_t t = 0; t < v->tiles; t++) {
        wl_wlt_tile tl;
        wl_wlt_tile_get(v, t, &tl);
        for (uint32_t c = 0; c < tl.columns; c++) {
            uint32_t col, begin, end;
            int dense = wl_wlt_tile_column(&tl, c, &col, &begin, &end);
            if (dense) {
                const uint32_t words = end - begin;
                if (words != wl_wlt_slab_words(tl.rows, 0) &&
                    (tl.quantization != WL_WLT_QUANT_BYTE || words != wl_wlt_slab_words(tl.rows, 1)))
                    __builtin_trap();
                for (uint32_t k = 0; k < words; k++) { /* every word, a byte slab's scale too */
                    uint32_t w;
                    memcpy(&w, tl.payload + 4 * ((size_t)begin + k), 4);
                    sum += w;
                }
                for (uint32_t r = 0; r < tl.slab_halves; r++) {
                    double x = wl_wlt_slab_value(&tl, begin, end, r);
                    if (x != 0.0 && t * R + r >= v->rows) __builtin_trap();
                    if (!(fabs(x) <= 65504.0)) __builtin_trap(); /* finite, in the half range */
                    sum += (uint64_t)(x != 0.0) + col;
                }
                continue;
            }
            for (uint32_t e = begin; e < end; e++) {
                uint32_t w;
                memcpy(&w, tl.payload + 4 * (size_t)e, 4);
                uint32_t row = t * R + (w >> 16);
                if (row >= v->rows || (w >> 16) >= R) __builtin_trap();
                sum += (w & 0xffff) + col;
            }
        }
    }
    for (uint64_t p = 0; p < v->pixels; p++) {
        uint32_t first, count;
        memcpy(&first, v->pixels_data + 8 * p, 4);
        memcpy(&count, v->pixels_data + 8 * p + 4, 4);
        for (uint32_t r = first; r < first + count; r++) sum += v->rows_data[24 * (size_t)r];
    }
    return sum;
}

static void parse_and_walk(const uint8_t *data, size_t size)
{
    wl_wlt_view v;
    wl_io_error e;
    e.message[0] = 0;
    wl_result r = wl_wlt_parse(data, size, &v, &e);
    if (r != WL_OK && (e.code != r || !e.message[0])) __builtin_trap(); /* a failure says why */
    if (r == WL_OK) {
        volatile uint64_t sink = walk(&v);
        (void)sink;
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
