/* Every file format of the library, corrupted at every byte (docs/FORMATS.md): a small valid file
 * of each format is written by its own writer, then every single byte of it is changed (three
 * ways), the file is cut at every length and extended by a byte, and each variant must be refused
 * with a code and a message, never accepted, never crash (the sanitizer build runs this too).
 * The container's CRCs make that true of every byte, padding and CRCs included. The journals get
 * the same treatment on resume: any corrupted byte is either refused, or cut off as a torn tail,
 * and what is kept finishes into a file that parses. No device: this links the I/O layer and the
 * parsers alone (wl_link_formats). */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "formats/miss.h"
#include "formats/sht.h"
#include "formats/wlt.h"
#include "wl_test.h"

static char dir[512];

typedef wl_result (*parse_fn)(const uint8_t *d, size_t size, wl_io_error *err);

static wl_result parse_wlt(const uint8_t *d, size_t size, wl_io_error *err)
{
    wl_wlt_view v;
    return wl_wlt_parse(d, size, &v, err);
}
static wl_result parse_sht(const uint8_t *d, size_t size, wl_io_error *err)
{
    wl_sht_view v;
    return wl_sht_parse(d, size, &v, err);
}
static wl_result parse_miss(const uint8_t *d, size_t size, wl_io_error *err)
{
    wl_miss_view v;
    return wl_miss_parse(d, size, &v, err);
}

static void write_file(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    CHECK(f && fwrite(b, 1, n, f) == n);
    if (f) fclose(f);
}

/* The refusals of one format: every byte flipped three ways, every truncation, one byte more. */
static void corrupt_every_byte(const char *name, const uint8_t *good, size_t size, parse_fn parse)
{
    wl_io_error e;
    CHECK(parse(good, size, &e) == WL_OK);
    uint8_t *b = malloc(size + 1);
    static const uint8_t masks[3] = {0x01, 0x80, 0xff};
    size_t accepted = 0, silent = 0, variants = 0;
    for (size_t i = 0; i < size; i++)
        for (int k = 0; k < 3; k++) {
            memcpy(b, good, size);
            b[i] ^= masks[k];
            e.message[0] = 0;
            wl_result r = parse(b, size, &e);
            variants++;
            if (r == WL_OK) {
                if (accepted++ < 3) fprintf(stderr, "%s: byte %zu ^ 0x%02x is accepted\n", name, i, masks[k]);
            } else if (!e.message[0] || e.code != r) {
                silent++;
            }
        }
    for (size_t n = 0; n < size; n++) {
        e.message[0] = 0;
        wl_result r = parse(good, n, &e); /* good's first n bytes: a truncated file */
        variants++;
        if (r == WL_OK) {
            if (accepted++ < 3) fprintf(stderr, "%s: cut to %zu bytes is accepted\n", name, n);
        } else if (!e.message[0]) {
            silent++;
        }
    }
    memcpy(b, good, size);
    b[size] = 0;
    CHECK(parse(b, size + 1, &e) != WL_OK);
    variants++;
    CHECK(accepted == 0);
    CHECK(silent == 0);
    printf("%s: %zu bytes, %zu corrupted variants, all refused with a message\n", name, size, variants);
    free(b);
}

static uint8_t *read_all(const char *path, size_t *size)
{
    uint8_t *b = wl_test_read_file(path, size);
    CHECK(b != NULL);
    return b;
}

/* ---- .wlt and its journal ----------------------------------------------------------------- */

static wl_wlt_meta wlt_job(void)
{
    wl_wlt_meta m;
    memset(&m, 0, sizeof m);
    m.mode = WL_TRANSPORT_IMAGE;
    m.n = 2;
    m.width = 3;
    m.height = 2;
    m.tile_rows = 4;
    m.chunk_rows = 2;
    m.threshold = 0.01f;
    m.job_hash = 0x1234;
    m.envmap_scale = 1;
    m.envmap_to_world[0] = m.envmap_to_world[5] = m.envmap_to_world[10] = m.envmap_to_world[15] = 1;
    snprintf(m.envmap, sizeof m.envmap, "sky.exr");
    return m;
}

/* Six pixels, one row each except pixel 4 (none), in chunks of two rows; entries of both kinds. */
static void wlt_append_all(wl_wlt_journal *j, size_t from_chunk)
{
    static const uint32_t pixels[5] = {0, 1, 2, 3, 5};
    double imp[24];
    for (size_t c = from_chunk; c < 3; c++) {
        size_t r0 = 2 * c, rows = r0 + 2 <= 5 ? 2 : 5 - r0;
        wl_wlt_row_info info[2];
        float scale[2];
        uint32_t nnz[2], index[8];
        uint16_t value[8];
        size_t e = 0;
        for (size_t r = 0; r < rows; r++) {
            info[r].pixel = pixels[r0 + r];
            info[r].albedo[0] = 0.5f, info[r].albedo[1] = 0.25f, info[r].albedo[2] = 1.0f;
            info[r].coverage = r0 + r == 4 ? 0.5f : 1.0f;
            scale[r] = 2.0f + (float)r;
            nnz[r] = (uint32_t)(1 + (r0 + r) % 4);
            for (uint32_t k = 0; k < nnz[r]; k++, e++) {
                index[e] = k * 5 + (uint32_t)r;
                value[e] = wl_half_from_float(0.25f * (float)(k + 1));
            }
        }
        for (int t = 0; t < 24; t++) imp[t] = 0.125 * (double)(t + c);
        wl_wlt_chunk ch = {rows, info, scale, nnz, index, value, imp};
        wl_io_error err;
        CHECK(wl_wlt_journal_append(j, &ch, &err) == WL_OK);
    }
}

static void test_wlt(void)
{
    char path[700], jpath[720];
    snprintf(path, sizeof path, "%s/small.wlt", dir);
    snprintf(jpath, sizeof jpath, "%s.partial", path);
    wl_wlt_meta m = wlt_job();
    wl_wlt_journal *j = NULL;
    wl_io_error e;
    size_t done = 0;
    CHECK(wl_wlt_journal_open(path, &m, 0, &j, &done, &e) == WL_OK);
    if (!j) return;
    wlt_append_all(j, 0);
    wl_wlt_journal_abort(j);
    size_t jsize = 0, size = 0;
    uint8_t *journal = read_all(jpath, &jsize);
    CHECK(wl_wlt_journal_open(path, &m, 1, &j, &done, &e) == WL_OK && done == 5);
    CHECK(j && wl_wlt_journal_finish(j, &e) == WL_OK);
    uint8_t *good = read_all(path, &size);
    if (good) corrupt_every_byte(".wlt", good, size, parse_wlt);

    /* The journal: each byte of its records changed is refused, or cut off with what follows (a
     * torn tail); what was kept finishes into the same file when the rest is appended again. */
    const size_t header = WL_JOURNAL_HEADER_BYTES(WL_WLT_META_BYTES);
    size_t refused = 0, cut = 0, same = 0, total = 0;
    uint8_t *b = malloc(jsize);
    for (size_t i = 0; journal && b && i < jsize; i++) {
        memcpy(b, journal, jsize);
        b[i] ^= 0x10;
        write_file(jpath, b, jsize);
        remove(path);
        total++;
        if (wl_wlt_journal_open(path, &m, 1, &j, &done, &e) != WL_OK) {
            CHECK(e.message[0] != 0);
            refused++;
            continue;
        }
        CHECK(i >= header); /* a changed job header is another job's journal */
        CHECK(done == 0 || done == 2 || done == 4 || done == 5);
        cut += done < 5;
        wlt_append_all(j, done / 2);
        CHECK(wl_wlt_journal_finish(j, &e) == WL_OK);
        size_t n = 0;
        uint8_t *again = wl_test_read_file(path, &n);
        if (again && n == size && !memcmp(again, good, n)) same++;
        free(again);
    }
    CHECK(same == total - refused);
    printf(".wlt journal: %zu bytes changed one at a time: %zu refused, %zu cut off as a torn tail "
           "and traced again, every kept journal finished into the same file\n", total, refused, cut);
    remove(jpath);
    free(b);
    free(journal);
    free(good);
}

/* ---- .sh ------------------------------------------------------------------------------------ */

static void test_sht(void)
{
    char path[700];
    snprintf(path, sizeof path, "%s/small.wlt.sh", dir);
    const wl_sht_meta m = {4, 2, WL_TRANSPORT_IMAGE, 3, 2, 2, 5, 0x1234};
    wl_sht_journal *j = NULL;
    wl_io_error e;
    uint64_t done = 0;
    CHECK(wl_sht_journal_open(path, &m, 0, 0, &j, &done, &e) == WL_OK);
    if (!j) return;
    float albedo[15], coef[20];
    for (int i = 0; i < 15; i++) albedo[i] = 0.1f * (float)i;
    for (int i = 0; i < 20; i++) coef[i] = (float)i - 7.5f;
    for (uint64_t r = 0; r < 5; r += 2) {
        size_t rows = r + 2 <= 5 ? 2 : 1;
        CHECK(wl_sht_journal_append(j, r, rows, albedo + 3 * r, coef + 4 * r, &e) == WL_OK);
    }
    CHECK(wl_sht_journal_finish(j, &e) == WL_OK);
    size_t size = 0;
    uint8_t *good = read_all(path, &size);
    wl_sht_view v;
    CHECK(good && wl_sht_parse(good, size, &v, &e) == WL_OK && v.meta.rows == 5 &&
          !memcmp(v.albedo, albedo, sizeof albedo) && !memcmp(v.coef, coef, sizeof coef));
    if (good) corrupt_every_byte(".sh", good, size, parse_sht);
    free(good);
}

/* ---- .miss ---------------------------------------------------------------------------------- */

static void test_miss(void)
{
    char path[700];
    snprintf(path, sizeof path, "%s/small.wlt.miss", dir);
    uint64_t masks[6] = {0, 1, 0xf, 0, 0x9, 0xe};
    wl_miss_view v;
    memset(&v, 0, sizeof v);
    v.width = 3;
    v.height = 2;
    v.S = 2;
    v.adaptive = 1; /* the adaptive pattern on a 2 x 2 grid */
    v.tolerance = 0.05;
    v.job_hash = 0x1234;
    double to_world[16] = {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 4, 0, 0, 0, 1};
    memcpy(v.camera.to_world, to_world, sizeof to_world);
    v.camera.fov_x = 0.7;
    v.camera.near_clip = 0.01;
    v.camera.far_clip = 100;
    v.masks = (const uint8_t *)masks;
    wl_io_error e;
    CHECK(wl_miss_write(path, &v, &e) == WL_OK);
    size_t size = 0;
    uint8_t *good = read_all(path, &size);
    wl_miss_view back;
    CHECK(good && wl_miss_parse(good, size, &back, &e) == WL_OK && back.S == 2 &&
          back.adaptive == 1 && back.tolerance == 0.05 &&
          !memcmp(back.masks, masks, sizeof masks) && back.camera.fov_x == 0.7);
    if (good) corrupt_every_byte(".miss", good, size, parse_miss);
    free(good);
}

int main(void)
{
    const char *bin = getenv("WL_BINARY_DIR");
    snprintf(dir, sizeof dir, "%s/test_formats_files", bin ? bin : ".");
    char cmd[600];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", dir);
    if (system(cmd) != 0) return 1;
    test_wlt();
    test_sht();
    test_miss();
    return wl_test_finish("test_formats");
}
