/* Private tool for layout measurements: writes the coefficients of a .wlt again with another
 * dense-slab divisor D, tile size and/or value width (docs/TRANSPORT.md, "File layout"), through
 * the journal, one source tile in memory at a time. Between files of the same width the result
 * relights to the same image (the slab rule and tiling change no bit) and can be timed with
 * `relight bench` against the original; BITS 8 quantizes the dense slabs to bytes (as
 * `relight precompute --bits 8` does), BITS 16 turns a byte file's slabs back into halves.
 * usage: wlt_retile IN.wlt OUT.wlt DIVISOR [TILE_ROWS [BITS [HALF_BAND]]]  (TILE_ROWS 0: keep;
 * BITS 8 | 16, default the input's; HALF_BAND: a byte file's corner kept in halves, default
 * WL_WLT_DEFAULT_HALF_BAND, as the precompute) */
#define _POSIX_C_SOURCE 200809L
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/bytes.h"
#include "formats/wlt.h"

static int fail(const char *what, const char *detail)
{
    fprintf(stderr, "wlt_retile: %s%s%s\n", what, detail ? ": " : "", detail ? detail : "");
    return 1;
}

int main(int argc, char **argv)
{
    if (argc < 4)
        return fail("usage: wlt_retile IN.wlt OUT.wlt DIVISOR [TILE_ROWS [BITS [HALF_BAND]]]", NULL);
    const char *in = argv[1], *out = argv[2];
    unsigned divisor = (unsigned)atoi(argv[3]), tile_rows = argc > 4 ? (unsigned)atoi(argv[4]) : 0;
    unsigned bits = argc > 5 ? (unsigned)atoi(argv[5]) : 0;
    unsigned half_band = argc > 6 ? (unsigned)atoi(argv[6]) : WL_WLT_DEFAULT_HALF_BAND;
    if (bits != 0 && bits != 8 && bits != 16) return fail("BITS must be 8 or 16", argv[5]);
    int fd = open(in, O_RDONLY);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0) return fail(in, "cannot open");
    const uint8_t *data = mmap(NULL, (size_t)st.st_size, PROT_READ, MAP_PRIVATE, fd, 0);
    close(fd);
    if (data == MAP_FAILED) return fail(in, "cannot map");
    wl_wlt_view v;
    wl_io_error e = {0, ""};
    if (wl_wlt_parse(data, (size_t)st.st_size, &v, &e) != WL_OK) return fail(in, e.message);

    wl_wlt_meta m = v.meta;
    m.dense_divisor = divisor;
    if (bits) m.quantization = bits == 8 ? WL_WLT_QUANT_BYTE : WL_WLT_QUANT_HALF;
    if (half_band > m.n) half_band = m.n;
    m.half_band = m.quantization == WL_WLT_QUANT_BYTE ? half_band : 0;
    if (tile_rows) m.tile_rows = tile_rows;
    /* One journal chunk per source tile: every chunk but the last has exactly chunk_rows rows. */
    m.chunk_rows = v.meta.tile_rows;
    wl_wlt_journal *j = NULL;
    size_t done = 0;
    if (wl_wlt_journal_open(out, &m, 0, &j, &done, &e) != WL_OK) return fail(out, e.message);

    const size_t N = (size_t)6 * v.meta.n * v.meta.n, R = v.meta.tile_rows;
    wl_wlt_row_info *info = malloc(R * sizeof *info);
    float *scale = malloc(R * sizeof *scale);
    uint32_t *nnz = malloc(R * sizeof *nnz), *at = malloc(R * sizeof *at);
    uint32_t *index = malloc(R * N * sizeof *index);
    uint16_t *value = malloc(R * N * sizeof *value);
    double *imp = calloc(N, sizeof *imp);
    if (!info || !scale || !nnz || !at || !index || !value || !imp) return fail("out of memory", NULL);
    /* The importance goes with the first chunk (as doubles of the stored floats, the others add
     * zeros), so the new file stores the same floats. */
    for (size_t i = 0; i < N; i++) imp[i] = (double)wl_getf(v.importance_data, 4 * i);

    for (uint32_t t = 0; t < v.tiles; t++) {
        wl_wlt_tile tl;
        wl_wlt_tile_get(&v, t, &tl);
        const size_t row0 = (size_t)t * R;
        /* Pass 1 counts each row's entries, pass 2 places them; the columns ascend, so each row's
         * indices do too. */
        for (int pass = 0; pass < 2; pass++) {
            if (pass) {
                size_t sum = 0;
                for (uint32_t r = 0; r < tl.rows; r++) {
                    at[r] = (uint32_t)sum;
                    sum += nnz[r];
                }
            } else {
                memset(nnz, 0, tl.rows * sizeof *nnz);
            }
            for (uint32_t c = 0; c < tl.columns; c++) {
                uint32_t col, b, en;
                int dense = wl_wlt_tile_column(&tl, c, &col, &b, &en);
                for (uint32_t k = 0; k < (dense ? tl.rows : en - b); k++) {
                    uint32_t r = k, h;
                    if (dense) { /* a half, or a byte's value q x scale rounded to a half */
                        h = wl_half_from_float((float)wl_wlt_slab_value(&tl, b, en, k));
                    } else {
                        uint32_t w = wl_get32(tl.payload, 4 * ((size_t)b + k));
                        r = w >> 16;
                        h = w & 0xffffu;
                    }
                    if (!h) continue; /* a slab's absent row */
                    if (!pass) {
                        nnz[r]++;
                    } else {
                        index[at[r]] = col;
                        value[at[r]++] = (uint16_t)h;
                    }
                }
            }
        }
        for (uint32_t r = 0; r < tl.rows; r++) {
            const uint8_t *p = v.rows_data + 24 * (row0 + r);
            info[r].pixel = wl_get32(p, 0);
            for (int c = 0; c < 3; c++) info[r].albedo[c] = wl_getf(p, 4 + 4 * (size_t)c);
            info[r].coverage = wl_getf(p, 16);
            scale[r] = wl_getf(p, 20);
        }
        wl_wlt_chunk ch = {tl.rows, info, scale, nnz, index, value, imp};
        if (wl_wlt_journal_append(j, &ch, &e) != WL_OK) return fail(out, e.message);
        if (t == 0) memset(imp, 0, N * sizeof *imp);
        if (t % 64 == 0) fprintf(stderr, "\rtile %u / %u", t, v.tiles);
    }
    fprintf(stderr, "\n");
    if (wl_wlt_journal_finish(j, &e) != WL_OK) return fail(out, e.message);
    printf("%s: %u tiles of %u rows re-written as %s with divisor %u, tiles of %u rows, %s values\n",
           in, v.tiles, v.meta.tile_rows, out, divisor, m.tile_rows ? m.tile_rows : v.meta.tile_rows,
           m.quantization == WL_WLT_QUANT_BYTE ? "8-bit" : "16-bit");
    return 0;
}
