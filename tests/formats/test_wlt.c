/* The .wlt file layer (lib/formats/wlt.c, lib/wavelet/encode.c): half conversion and CRC against references, the
 * threshold rule against a double-precision sort, round trips, resume giving the same bytes, and
 * a loader that rejects every corrupted, truncated or foreign file with a message saying why. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "container_edit.h"
#include "wl_test.h"
#include "formats/wlt.h"
#include <dirent.h>

static char dir[512];

static void path_in(char *out, size_t cap, const char *name)
{
    snprintf(out, cap, "%s/%s", dir, name);
}

static void write_all(const char *path, const uint8_t *b, size_t size)
{
    FILE *f = fopen(path, "wb");
    CHECK(f != NULL);
    if (!f) return;
    CHECK(fwrite(b, 1, size, f) == size);
    fclose(f);
}

static int file_exists(const char *path) { return access(path, F_OK) == 0; }

/* Whether a temporary of the atomic writer (PATH.tmp-*, lib/io/atomic_file.c) is left beside path. */
static int temporary_left(const char *path)
{
    const char *slash = strrchr(path, '/');
    char folder[600], prefix[300];
    snprintf(folder, sizeof folder, "%.*s", slash ? (int)(slash - path) : 1, slash ? path : ".");
    snprintf(prefix, sizeof prefix, "%s.tmp-", slash ? slash + 1 : path);
    DIR *d = opendir(folder);
    if (!d) return 0;
    int found = 0;
    for (struct dirent *de; (de = readdir(d));)
        if (!strncmp(de->d_name, prefix, strlen(prefix))) found = 1;
    closedir(d);
    return found;
}

/* ---- half and CRC ---------------------------------------------------------------------------- */

static double half_value(uint16_t h)
{
    int e = (h >> 10) & 0x1f, m = h & 0x3ff;
    double v = e == 0 ? ldexp(m, -24) : ldexp(1024 + m, e - 25);
    return (h & 0x8000) ? -v : v;
}

/* Nearest half by search over the ordered positive halves, ties to an even mantissa. */
static uint16_t half_reference(float f)
{
    double a = fabs((double)f);
    uint16_t sign = signbit(f) ? 0x8000 : 0;
    if (a >= 65520.0) return sign | 0x7c00;
    unsigned lo = 0, hi = 0x7bff;
    while (lo < hi) { /* largest half <= a */
        unsigned mid = (lo + hi + 1) / 2;
        if (half_value((uint16_t)mid) <= a) lo = mid;
        else hi = mid - 1;
    }
    if (lo == 0x7bff) return sign | 0x7bff;
    double d0 = a - half_value((uint16_t)lo), d1 = half_value((uint16_t)(lo + 1)) - a;
    unsigned pick = d0 < d1 ? lo : d1 < d0 ? lo + 1 : ((lo & 1) ? lo + 1 : lo);
    return sign | (uint16_t)pick;
}

static void test_half_and_crc(void)
{
    int bad = 0;
    for (unsigned h = 0; h < 0x10000; h++) {
        if (((h >> 10) & 0x1f) == 0x1f) continue;
        if ((double)wl_half_to_float((uint16_t)h) != half_value((uint16_t)h)) bad++;
        /* the midpoints between neighbours are the hardest roundings */
        if ((h & 0x7fff) < 0x7bff) {
            double mid = 0.5 * (half_value((uint16_t)h) + half_value((uint16_t)(h + 1)));
            float f = (float)mid;
            if ((double)f == mid && wl_half_from_float(f) != half_reference(f)) bad++;
        }
    }
    CHECK(bad == 0);
    unsigned long long s = 7;
    bad = 0;
    for (int i = 0; i < 200000; i++) {
        float f = (float)((wl_test_rand(&s) - 0.5) * ldexp(1.0, (int)(wl_test_rand(&s) * 50) - 30));
        if (wl_half_from_float(f) != half_reference(f)) bad++;
    }
    CHECK(bad == 0);
    CHECK(wl_half_from_float(1e30f) == 0x7c00);
    CHECK(wl_half_from_float(-0.0f) == 0x8000);
    CHECK(wl_crc32(0, "123456789", 9) == 0xCBF43926u);
    CHECK(wl_crc32(wl_crc32(0, "1234", 4), "56789", 5) == 0xCBF43926u);
}

/* ---- threshold rule -------------------------------------------------------------------------- */

typedef struct ref_item {
    double mag;
    uint32_t index;
} ref_item;

static int cmp_ref(const void *a, const void *b)
{
    const ref_item *x = a, *y = b;
    if (x->mag != y->mag) return x->mag < y->mag ? -1 : 1;
    return x->index > y->index ? -1 : x->index < y->index; /* later index dropped first */
}

static void test_threshold_rule(void)
{
    const size_t N = 6 * 16 * 16;
    float *c = malloc(N * sizeof *c);
    uint32_t *idx = malloc(N * sizeof *idx);
    uint16_t *val = malloc(N * sizeof *val);
    uint64_t *scratch = malloc(N * sizeof *scratch);
    ref_item *items = malloc(N * sizeof *items);
    char *keep = malloc(N);
    unsigned long long s = 11;
    const float eps[] = {0.0f, 1e-4f, 1e-3f, 0.01f, 0.05f, 0.3f};
    for (int trial = 0; trial < 24; trial++) {
        float e = eps[trial % 6];
        for (size_t i = 0; i < N; i++) {
            double u = wl_test_rand(&s);
            /* heavy-tailed magnitudes, exact zeros and exact ties, like Haar rows */
            c[i] = (float)((u - 0.5) * pow(10.0, -6.0 * wl_test_rand(&s)));
            if (u < 0.2) c[i] = 0.0f;
            if (u > 0.97) c[i] = 0.125f;
        }
        if (trial == 5) memset(c, 0, N * sizeof *c);
        float scale;
        size_t k = wl_wlt_encode_row(c, N, e, idx, val, &scale, scratch);
        double energy = 0, maxabs = 0;
        for (size_t i = 0; i < N; i++) {
            energy += (double)c[i] * c[i];
            if (fabs(c[i]) > maxabs) maxabs = fabs(c[i]);
            items[i].mag = fabs((double)c[i]);
            items[i].index = (uint32_t)i;
        }
        CHECK((double)scale == maxabs);
        qsort(items, N, sizeof *items, cmp_ref);
        double budget = (double)e * e * energy, dropped = 0;
        memset(keep, 1, N);
        for (size_t i = 0; i < N; i++) {
            double en = items[i].mag * items[i].mag;
            if (items[i].mag != 0 && (budget == 0 || dropped + en > budget)) break;
            dropped += en;
            keep[items[i].index] = 0;
        }
        size_t want = 0;
        int mismatch = 0;
        for (size_t i = 0; i < N; i++) {
            if (!keep[i]) continue;
            uint16_t h = half_reference((float)(c[i] / scale));
            if ((h & 0x7fff) == 0) continue;
            if (want >= k || idx[want] != i || val[want] != h) mismatch++;
            want++;
        }
        CHECK(mismatch == 0);
        CHECK(want == k);
        if (energy > 0) CHECK(dropped <= budget || budget == 0);
    }
    free(c);
    free(idx);
    free(val);
    free(scratch);
    free(items);
    free(keep);
}

/* ---- a synthetic job through the journal ------------------------------------------------------ */

typedef struct job {
    wl_wlt_meta meta;
    size_t rows;
    wl_wlt_row_info *info;
    float *scale;
    uint32_t *nnz, *index;
    uint16_t *value;
    size_t *start; /* first entry of each row */
    double *importance; /* per chunk: N each */
} job;

static void job_make(job *j, unsigned n, unsigned width, unsigned height, unsigned tile_rows,
                     unsigned chunk_rows, unsigned long long seed)
{
    memset(j, 0, sizeof *j);
    j->meta.mode = WL_TRANSPORT_IMAGE;
    j->meta.n = n;
    j->meta.width = width;
    j->meta.height = height;
    j->meta.tile_rows = tile_rows;
    j->meta.chunk_rows = chunk_rows;
    j->meta.threshold = 0.01f;
    j->meta.job_hash = 0x1234567890abcdefull;
    for (int i = 0; i < 16; i++) j->meta.camera_to_world[i] = (i % 5 == 0) ? 1.0 : 0.0;
    j->meta.fov_x = 0.7;
    j->meta.near_clip = 0.01;
    j->meta.far_clip = 1000;
    j->meta.envmap_scale = 2.0;
    for (int i = 0; i < 16; i++) j->meta.envmap_to_world[i] = (i % 5 == 0) ? 1.0 : 0.0;
    strcpy(j->meta.envmap, "envmap.exr");
    size_t N = 6ull * n * n, pixels = (size_t)width * height;
    j->info = malloc(2 * pixels * sizeof *j->info);
    j->scale = malloc(2 * pixels * sizeof *j->scale);
    j->nnz = malloc(2 * pixels * sizeof *j->nnz);
    j->start = malloc((2 * pixels + 1) * sizeof *j->start);
    j->index = malloc(2 * pixels * N * sizeof *j->index);
    j->value = malloc(2 * pixels * N * sizeof *j->value);
    unsigned long long s = seed;
    size_t at = 0;
    for (size_t p = 0; p < pixels; p++) {
        double u = wl_test_rand(&s);
        int count = u < 0.15 ? 0 : u > 0.85 ? 2 : 1; /* background, material edge */
        for (int r = 0; r < count; r++) {
            size_t row = j->rows++;
            j->info[row].pixel = (uint32_t)p;
            for (int c = 0; c < 3; c++) j->info[row].albedo[c] = (float)(0.2 + 0.7 * wl_test_rand(&s));
            j->info[row].coverage = count == 2 ? 0.5f : 1.0f;
            j->scale[row] = (float)(0.01 + wl_test_rand(&s));
            j->start[row] = at;
            uint32_t k = 0;
            for (uint32_t i = 0; i < N; i++)
                if (wl_test_rand(&s) < (i < 24 ? 0.9 : 0.1)) {
                    j->index[at + k] = i;
                    j->value[at + k] = wl_half_from_float((float)(wl_test_rand(&s) * 2 - 1));
                    k++;
                }
            if (p == 3) k = 0; /* a row whose transport is all zero */
            j->nnz[row] = k;
            at += k;
        }
    }
    j->start[j->rows] = at;
    size_t chunks = (j->rows + chunk_rows - 1) / chunk_rows;
    j->importance = malloc((chunks ? chunks : 1) * N * sizeof *j->importance);
    for (size_t i = 0; i < chunks * N; i++) j->importance[i] = wl_test_rand(&s) / 3.0;
}

static void job_free(job *j)
{
    free(j->info);
    free(j->scale);
    free(j->nnz);
    free(j->start);
    free(j->index);
    free(j->value);
    free(j->importance);
}

/* Appends chunks [c0, c1) of the job. */
static void job_append(wl_wlt_journal *jr, const job *j, size_t c0, size_t c1)
{
    size_t N = 6ull * j->meta.n * j->meta.n;
    for (size_t c = c0; c < c1; c++) {
        size_t r0 = c * j->meta.chunk_rows, r1 = r0 + j->meta.chunk_rows;
        if (r1 > j->rows) r1 = j->rows;
        wl_wlt_chunk ch = {r1 - r0, j->info + r0, j->scale + r0, j->nnz + r0,
                           j->index + j->start[r0], j->value + j->start[r0], j->importance + c * N};
        wl_io_error e = {0, ""};
        wl_result r = wl_wlt_journal_append(jr, &ch, &e);
        if (r != WL_OK) fprintf(stderr, "append: %s\n", e.message);
        CHECK(r == WL_OK);
    }
}

static size_t job_chunks(const job *j) { return (j->rows + j->meta.chunk_rows - 1) / j->meta.chunk_rows; }

static void write_job(const job *j, const char *path)
{
    wl_wlt_journal *jr = NULL;
    wl_io_error e = {0, ""};
    size_t done = 99;
    CHECK(wl_wlt_journal_open(path, &j->meta, 0, &jr, &done, &e) == WL_OK);
    CHECK(done == 0);
    if (!jr) return;
    job_append(jr, j, 0, job_chunks(j));
    wl_result r = wl_wlt_journal_finish(jr, &e);
    if (r != WL_OK) fprintf(stderr, "finish: %s\n", e.message);
    CHECK(r == WL_OK);
}

/* Decodes the view back into per-row (index, value) lists and compares with the job. */
static void test_round_trip(void)
{
    job j;
    job_make(&j, 4, 23, 17, 32, 50, 5);
    char path[600];
    path_in(path, sizeof path, "round.wlt");
    write_job(&j, path);
    char partial[700];
    snprintf(partial, sizeof partial, "%s.partial", path);
    CHECK(!file_exists(partial));
    size_t size = 0;
    uint8_t *data = wl_test_read_file(path, &size);
    CHECK(data != NULL);
    if (!data) return;
    wl_wlt_view v;
    wl_io_error e = {0, ""};
    wl_result r = wl_wlt_parse(data, size, &v, &e);
    if (r != WL_OK) fprintf(stderr, "parse: %s\n", e.message);
    CHECK(r == WL_OK);
    CHECK(v.rows == j.rows);
    CHECK(v.pixels == 23 * 17);
    CHECK(v.tiles == (j.rows + 31) / 32);
    CHECK(v.index_bytes == 2);
    CHECK(v.meta.job_hash == j.meta.job_hash);
    CHECK(strcmp(v.meta.envmap, "envmap.exr") == 0);
    CHECK(v.meta.fov_x == 0.7);
    CHECK(v.nnz == j.start[j.rows]);
    for (unsigned s = 0; s < WL_WLT_SECTIONS; s++) CHECK(v.sec_offset[s] % 64 == 0);
    size_t N = 6 * 16;
    /* importance: float of the double sum over chunks, in chunk order */
    int bad = 0;
    for (size_t i = 0; i < N; i++) {
        double sum = 0;
        for (size_t c = 0; c < job_chunks(&j); c++) sum += j.importance[c * N + i];
        float f;
        memcpy(&f, v.importance_data + 4 * i, 4);
        if (f != (float)sum) bad++;
    }
    CHECK(bad == 0);
    /* every stored entry is one of the job's and each appears once */
    size_t found = 0;
    bad = 0;
    size_t dense_cols = 0, sparse_cols = 0;
    for (uint32_t t = 0; t < v.tiles; t++) {
        wl_wlt_tile tl;
        wl_wlt_tile_get(&v, t, &tl);
        CHECK(tl.rows == (t + 1 < v.tiles ? 32 : j.rows - 32 * (size_t)t));
        CHECK(tl.slab_halves % 16 == 0 && tl.slab_halves >= tl.rows && tl.slab_halves < tl.rows + 16);
        for (uint32_t c = 0; c < tl.columns; c++) {
            uint32_t col, begin, end, count = 0;
            int dense = wl_wlt_tile_column(&tl, c, &col, &begin, &end);
            for (uint32_t e2 = 0; e2 < (dense ? tl.rows : end - begin); e2++) {
                uint16_t h;
                uint32_t rr = e2;
                if (dense) {
                    memcpy(&h, tl.payload + 4 * (size_t)begin + 2 * (size_t)e2, 2);
                    if (!h) continue;
                } else {
                    uint32_t w;
                    memcpy(&w, tl.payload + 4 * (size_t)(begin + e2), 4);
                    rr = w >> 16;
                    h = (uint16_t)w;
                }
                count++;
                size_t row = (size_t)t * 32 + rr;
                int hit = 0;
                for (uint32_t q = 0; q < j.nnz[row]; q++)
                    if (j.index[j.start[row] + q] == col) hit = j.value[j.start[row] + q] == h;
                bad += !hit;
                found++;
            }
            /* the divisor rule decides the layout: dense iff entries x D > rows */
            CHECK(dense == ((uint64_t)count * WL_WLT_DEFAULT_DENSE_DIVISOR > tl.rows));
            if (dense) {
                dense_cols++;
                CHECK(2 * (end - begin) == tl.slab_halves);
            } else {
                sparse_cols++;
            }
        }
    }
    CHECK(dense_cols > 0 && sparse_cols > 0); /* both layouts are exercised */
    CHECK(bad == 0);
    CHECK(found == j.start[j.rows]);
    /* rows and pixel ranges */
    bad = 0;
    for (size_t r2 = 0; r2 < j.rows; r2++) {
        uint32_t pix;
        float sc;
        memcpy(&pix, v.rows_data + 24 * r2, 4);
        memcpy(&sc, v.rows_data + 24 * r2 + 20, 4);
        bad += pix != j.info[r2].pixel || sc != j.scale[r2];
    }
    CHECK(bad == 0);
    free(data);
    job_free(&j);
}

static void test_resume(void)
{
    job j;
    job_make(&j, 4, 31, 9, 16, 20, 9);
    char one[600], two[600], partial[700];
    path_in(one, sizeof one, "one.wlt");
    path_in(two, sizeof two, "two.wlt");
    snprintf(partial, sizeof partial, "%s.partial", two);
    remove(two); /* left by an earlier run */
    remove(partial);
    write_job(&j, one);

    size_t chunks = job_chunks(&j), half = chunks / 2;
    wl_wlt_journal *jr = NULL;
    wl_io_error e = {0, ""};
    size_t done = 0;
    CHECK(wl_wlt_journal_open(two, &j.meta, 1, &jr, &done, &e) == WL_OK); /* nothing to resume */
    CHECK(done == 0);
    job_append(jr, &j, 0, half);
    wl_wlt_journal_abort(jr);
    CHECK(file_exists(partial));
    CHECK(!file_exists(two));
    /* killed mid-write: a torn record at the end is dropped on resume */
    FILE *f = fopen(partial, "ab");
    CHECK(f != NULL);
    if (f) {
        fwrite("WLJR\x14\x00\x00\x00garbage", 1, 15, f);
        fclose(f);
    }
    /* another job's parameters must not resume this journal */
    wl_wlt_meta other = j.meta;
    other.threshold = 0.02f;
    CHECK(wl_wlt_journal_open(two, &other, 1, &jr, &done, &e) == WL_ERROR_BAD_DATA);
    CHECK(strstr(e.message, "another job") != NULL);
    CHECK(wl_wlt_journal_open(two, &j.meta, 1, &jr, &done, &e) == WL_OK);
    CHECK(done == half * j.meta.chunk_rows);
    job_append(jr, &j, half, chunks);
    CHECK(wl_wlt_journal_finish(jr, &e) == WL_OK);
    CHECK(!file_exists(partial));
    CHECK(!temporary_left(two));
    size_t sa = 0, sb = 0;
    uint8_t *a = wl_test_read_file(one, &sa), *b = wl_test_read_file(two, &sb);
    CHECK(a && b && sa == sb && memcmp(a, b, sa) == 0);
    free(a);
    free(b);

    /* refused input leaves the journal usable: rows of a pixel must be consecutive */
    CHECK(wl_wlt_journal_open(two, &j.meta, 0, &jr, &done, &e) == WL_OK);
    wl_wlt_row_info info[3] = {{1, {1, 1, 1}, 1}, {2, {1, 1, 1}, 1}, {1, {1, 1, 1}, 1}};
    float scale[3] = {1, 1, 1};
    uint32_t nnz[3] = {0, 0, 0};
    double *imp = calloc(96, sizeof *imp);
    wl_wlt_chunk ch = {3, info, scale, nnz, NULL, NULL, imp};
    CHECK(wl_wlt_journal_append(jr, &ch, &e) == WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(e.message, "not consecutive") != NULL);
    ch.rows = 2;
    CHECK(wl_wlt_journal_append(jr, &ch, &e) == WL_OK);
    free(imp);
    wl_wlt_journal_abort(jr);
    remove(partial);
    job_free(&j);
}

/* A journal is a file like any other: a record whose checksums are right but whose values are
 * not is refused on resume, and finite importances that sum past a float fail the finish, which
 * then leaves no file (fuzz_journal found the first). Records (lib/io/journal.c): 24-byte header
 * (payload CRC at 16, header CRC at 20), then 28 bytes per row, indices, values, importance (N
 * doubles, 8-aligned). */
static void resign(uint8_t *rec, size_t payload_bytes)
{
    uint32_t c = wl_crc32(0, rec + 24, payload_bytes);
    memcpy(rec + 16, &c, 4);
    c = wl_crc32(0, rec, 20);
    memcpy(rec + 20, &c, 4);
}

static void test_resume_tampered(void)
{
    job j;
    job_make(&j, 1, 2, 2, 4, 4, 5); /* N = 6; every pixel one row here or none */
    char path[600], partial[700];
    path_in(path, sizeof path, "tampered.wlt");
    snprintf(partial, sizeof partial, "%s.partial", path);
    remove(path);
    wl_wlt_journal *jr = NULL;
    wl_io_error e = {0, ""};
    size_t done = 0;
    CHECK(wl_wlt_journal_open(path, &j.meta, 0, &jr, &done, &e) == WL_OK);
    job_append(jr, &j, 0, job_chunks(&j));
    wl_wlt_journal_abort(jr);
    size_t size = 0;
    uint8_t *good = wl_test_read_file(partial, &size), *b = malloc(size);
    size_t nnz = 0;
    for (size_t r = 0; r < j.rows && r < 4; r++) nnz += j.nnz[r];
    const size_t rows = j.rows < 4 ? j.rows : 4, rec = WL_JOURNAL_HEADER_BYTES(WL_WLT_META_BYTES);
    size_t imp_at = rec + 24 + ((28 * rows + 6 * nnz + 7) / 8 * 8);
    size_t payload = imp_at - rec - 24 + 8 * 6;
    static const struct { int what; const char *words; } cases[] = {
        {0, "importance 2 is negative or not finite"},
        {1, "albedo, coverage or scale out of range"},
        {2, "pixel 9 out of range"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        memcpy(b, good, size);
        double nan = NAN;
        float neg = -1.0f;
        uint32_t pix = 9;
        if (cases[i].what == 0) memcpy(b + imp_at + 16, &nan, 8);
        if (cases[i].what == 1) memcpy(b + rec + 24 + 4, &neg, 4);
        if (cases[i].what == 2) memcpy(b + rec + 24, &pix, 4);
        resign(b + rec, payload);
        write_all(partial, b, size);
        CHECK(wl_wlt_journal_open(path, &j.meta, 1, &jr, &done, &e) == WL_ERROR_BAD_DATA);
        if (!strstr(e.message, "inconsistent at record 0") || !strstr(e.message, cases[i].words)) {
            fprintf(stderr, "tampered case %zu: \"%s\" lacks \"%s\"\n", i, e.message, cases[i].words);
            wl_test_failures++;
        }
    }
    /* Each importance finite, their float sum not: the finish fails and leaves nothing. */
    memcpy(b, good, size);
    double big = 1e300;
    memcpy(b + imp_at, &big, 8);
    resign(b + rec, payload);
    write_all(partial, b, size);
    CHECK(wl_wlt_journal_open(path, &j.meta, 1, &jr, &done, &e) == WL_OK);
    if (jr) {
        CHECK(wl_wlt_journal_finish(jr, &e) == WL_ERROR_BAD_DATA);
        CHECK(strstr(e.message, "importance 0 overflows a float") != NULL);
    }
    CHECK(!file_exists(path) && !temporary_left(path));
    remove(partial);
    free(b);
    free(good);
    job_free(&j);
}

/* ---- the loader refuses bad files ------------------------------------------------------------- */

/* A field of the META section (lib/formats/wlt.c: M_*), in a copy of a good file. */
static size_t meta_at(const uint8_t *b, size_t size, size_t field)
{
    size_t at = wl_test_section(b, size, "META", NULL);
    CHECK(at != WL_TEST_NO_SECTION);
    return at + field;
}

/* Loads bytes from a file and expects code with a message containing want and the path. */
static void expect_load(wl_context ctx, const uint8_t *b, size_t size, wl_result code,
                        const char *want, int line)
{
    char path[600];
    path_in(path, sizeof path, "bad.wlt");
    write_all(path, b, size);
    wl_transport t = NULL;
    wl_result r = wl_transport_load(ctx, path, &t);
    const char *msg = wl_last_error_message(ctx);
    if (r != code || !strstr(msg, path) || (want && !strstr(msg, want))) {
        fprintf(stderr, "line %d: load gave %s \"%s\", expected %s with \"%s\"\n", line,
                wl_result_name(r), msg, wl_result_name(code), want ? want : "");
        wl_test_failures++;
    }
    CHECK(t == NULL || r == WL_OK);
    wl_transport_release(t);
}

static void test_rejects(wl_context ctx)
{
    job j;
    job_make(&j, 4, 13, 11, 16, 64, 21);
    char path[600];
    path_in(path, sizeof path, "good.wlt");
    write_job(&j, path);
    size_t size = 0;
    uint8_t *good = wl_test_read_file(path, &size), *b = malloc(size);
    CHECK(good && b);
    if (!good || !b) return;
    wl_transport t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, path, &t));
    wl_transport_info info;
    memset(&info, 0, sizeof info);
    info.size = sizeof info;
    CHECK_OK(ctx, wl_transport_get_info(t, &info));
    CHECK(info.rows == j.rows && info.width == 13 && info.height == 11 && info.n == 4);
    CHECK(info.bytes == size && info.nnz == j.start[j.rows]);
    uint64_t total = 0, bytes = 0;
    for (unsigned s = 0; wl_transport_section(t, s, &bytes); s++) total += bytes;
    CHECK(total <= size && total + 1024 + 5 * 64 > size);
    wl_transport_release(t);

    wl_wlt_view v;
    wl_io_error e;
    CHECK(wl_wlt_parse(good, size, &v, &e) == WL_OK);
    /* a flipped byte anywhere in a section is caught by its checksum */
    for (unsigned s = 0; s < WL_WLT_SECTIONS; s++) {
        if (!v.sec_bytes[s]) continue;
        for (int k = 0; k < 3; k++) {
            memcpy(b, good, size);
            size_t at = (size_t)v.sec_offset[s] + (size_t)(v.sec_bytes[s] * (2 * k + 1) / 6);
            b[at] ^= 0x10;
            char want[64];
            snprintf(want, sizeof want, "checksum mismatch");
            expect_load(ctx, b, size, WL_ERROR_BAD_DATA, want, __LINE__);
        }
    }
    memcpy(b, good, size);
    b[20] ^= 1;
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "header checksum", __LINE__);
    memcpy(b, good, size);
    b[meta_at(b, size, 40)] ^= 1; /* the dense divisor */
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "section META: checksum", __LINE__);
    /* truncation at many lengths, and trailing garbage */
    for (size_t cut = 0; cut < size; cut += 1 + size / 97)
        expect_load(ctx, good, cut, WL_ERROR_BAD_DATA, cut < 36 ? "too short" : NULL, __LINE__);
    expect_load(ctx, good, size - 1, WL_ERROR_BAD_DATA, "truncated", __LINE__);
    uint8_t *longer = calloc(1, size + 64);
    memcpy(longer, good, size);
    expect_load(ctx, longer, size + 64, WL_ERROR_BAD_DATA, "truncated or extended", __LINE__);
    free(longer);
    /* an older or newer version, a foreign file, a journal */
    memcpy(b, good, size);
    b[8] = 4;
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_UNSUPPORTED, "version 4", __LINE__);
    memcpy(b, good, size);
    b[8] = 1;
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_UNSUPPORTED, "version 1", __LINE__);
    memcpy(b, good, size); /* a version-2 file, from before the container */
    memcpy(b, "WLT1\x02\0\0\0", 8);
    expect_load(ctx, b, size, WL_ERROR_UNSUPPORTED, "format version 2 (written by an older", __LINE__);
    memcpy(b, good, size);
    memcpy(b, "RIFF", 4);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "not a wavelight transport", __LINE__);
    memcpy(b, good, size);
    memcpy(b, WL_JOURNAL_MAGIC, 8);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "unfinished", __LINE__);

    /* corruptions with valid checksums: the structural checks must catch them */
    uint64_t roff = v.sec_offset[WL_WLT_SEC_ROWS], boff = v.sec_offset[WL_WLT_SEC_BLOCKS];
    memcpy(b, good, size);
    uint32_t big = 100000;
    memcpy(b + roff + 24 * 5, &big, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "out of range", __LINE__);
    memcpy(b, good, size);
    float neg = -0.5f;
    memcpy(b + roff + 24 * 2 + 16, &neg, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "coverage", __LINE__);
    memcpy(b, good, size);
    uint32_t rowcount = 1000;
    memcpy(b + v.sec_offset[WL_WLT_SEC_PIXELS] + 8 * 7 + 4, &rowcount, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "pixel 7", __LINE__);
    /* tile 0's second column descriptor made equal to the first's: not monotonic */
    wl_wlt_tile tl;
    wl_wlt_tile_get(&v, 0, &tl);
    uint64_t desc_at, payload_at;
    wl_wlt_block_parts(tl.columns, 2, &desc_at, &payload_at);
    size_t dat = (size_t)(tl.block - good) + (size_t)desc_at, pat = (size_t)(tl.payload - good);
    uint32_t first_dense = UINT32_MAX, first_sparse = UINT32_MAX, fd_begin = 0, fs_begin = 0;
    for (uint32_t c = 0; c < tl.columns; c++) {
        uint32_t col, bg, en;
        int dense = wl_wlt_tile_column(&tl, c, &col, &bg, &en);
        if (dense && first_dense == UINT32_MAX) first_dense = c, fd_begin = bg;
        if (!dense && first_sparse == UINT32_MAX) first_sparse = c, fs_begin = bg;
    }
    CHECK(first_dense != UINT32_MAX && first_sparse != UINT32_MAX);
    memcpy(b, good, size);
    uint32_t d0;
    memcpy(&d0, b + dat, 4);
    memcpy(b + dat + 4, &d0, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "not monotonic", __LINE__);
    /* a slab (the last column's end) pointing past the tile's payload */
    memcpy(b, good, size);
    uint32_t past;
    memcpy(&past, b + dat + 4 * (size_t)(tl.columns - 1), 4);
    past += 8;
    memcpy(b + dat + 4 * (size_t)(tl.columns - 1), &past, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "past", __LINE__);
    /* the tile directory claiming more payload than the section holds */
    memcpy(b, good, size);
    uint32_t words = (uint32_t)(v.sec_bytes[WL_WLT_SEC_BLOCKS] / 4);
    memcpy(b + v.sec_offset[WL_WLT_SEC_TILES] + 16 * (v.tiles - 1) + 12, &words, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "tile", __LINE__);
    /* dense and sparse flags that contradict the stored data */
    memcpy(b, good, size);
    uint32_t w;
    memcpy(&w, b + dat + 4 * (size_t)first_sparse, 4);
    w |= WL_WLT_DENSE_FLAG;
    memcpy(b + dat + 4 * (size_t)first_sparse, &w, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "flagged dense but its slab", __LINE__);
    memcpy(b, good, size);
    memcpy(&w, b + dat + 4 * (size_t)first_dense, 4);
    w &= ~WL_WLT_DENSE_FLAG;
    memcpy(b + dat + 4 * (size_t)first_dense, &w, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "flagged sparse", __LINE__);
    /* a dense slab emptied below the break-even must have been sparse */
    memcpy(b, good, size);
    memset(b + pat + 4 * (size_t)fd_begin, 0, tl.slab_halves * 2);
    b[pat + 4 * (size_t)fd_begin] = 1; /* one entry: 1 x D <= rows */
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "it must be sparse", __LINE__);
    memcpy(b, good, size);
    uint16_t inf = 0x7c00;
    memcpy(b + pat + 4 * (size_t)fd_begin + 2, &inf, 2);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "non-finite", __LINE__);
    memcpy(b, good, size);
    b[pat + 4 * (size_t)fs_begin + 2] = 200; /* a sparse entry's row past the tile */
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "row 200", __LINE__);
    memcpy(b, good, size);
    memcpy(b + pat + 4 * (size_t)fs_begin, &inf, 2);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "non-finite", __LINE__);
    memcpy(b, good, size);
    uint16_t col = 0xffff;
    memcpy(b + boff, &col, 2);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "out of range or not ascending", __LINE__);
    /* a value in the padding rows of the last tile's slab (it has fewer rows than 16) */
    wl_wlt_tile last;
    wl_wlt_tile_get(&v, v.tiles - 1, &last);
    CHECK(last.rows % 16 != 0);
    for (uint32_t c = 0; c < last.columns; c++) {
        uint32_t cl, bg, en;
        if (!wl_wlt_tile_column(&last, c, &cl, &bg, &en)) continue;
        memcpy(b, good, size);
        uint16_t one = 0x3c00;
        memcpy(b + (size_t)(last.payload - good) + 4 * (size_t)bg + 2 * (size_t)(last.slab_halves - 1),
               &one, 2);
        wl_test_reseal(b, size);
        expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "padding row", __LINE__);
        break;
    }
    /* a header dense divisor out of range */
    memcpy(b, good, size);
    memset(b + meta_at(b, size, 40), 0, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "dense divisor 0", __LINE__);
    memcpy(b, good, size);
    uint64_t badoff = 8;
    memcpy(b + v.sec_offset[WL_WLT_SEC_TILES] + 16, &badoff, 8);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "tile 1: block at 8", __LINE__);
    memcpy(b, good, size);
    uint64_t misaligned = v.sec_offset[WL_WLT_SEC_PIXELS] + 4;
    memcpy(b + wl_test_section_entry(b, size, "PIXL") + 8, &misaligned, 8);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "aligned", __LINE__);
    memcpy(b, good, size);
    uint32_t tiles_wrong = v.tiles + 1;
    memcpy(b + meta_at(b, size, 20), &tiles_wrong, 4);
    wl_test_reseal(b, size);
    expect_load(ctx, b, size, WL_ERROR_BAD_DATA, "tile count", __LINE__);
    /* a missing file */
    path_in(path, sizeof path, "missing.wlt");
    CHECK_ERR(ctx, wl_transport_load(ctx, path, &t), WL_ERROR_IO);
    CHECK(strstr(wl_last_error_message(ctx), "missing.wlt") != NULL);
    free(good);
    free(b);
    job_free(&j);
}

int main(void)
{
    const char *bin = getenv("WL_BINARY_DIR");
    snprintf(dir, sizeof dir, "%s/test_wlt_files", bin ? bin : ".");
    char cmd[600];
    snprintf(cmd, sizeof cmd, "mkdir -p '%s'", dir);
    if (system(cmd) != 0) return 1;
    test_half_and_crc();
    test_threshold_rule();
    test_round_trip();
    test_resume();
    test_resume_tampered();
    wl_context ctx = wl_test_context();
    test_rejects(ctx);
    wl_context_release(ctx);
    return wl_test_finish("test_wlt");
}
