/* libFuzzer entry point for the .wlt journal on resume (wl_wlt_journal_open with resume, then
 * wl_wlt_journal_finish, lib/formats/wlt.c, no device): the input is the journal's records after the
 * header of a small fixed job (4 x 2 pixels, cube 2, chunks of 4 rows). Any input is either
 * refused with a code and a message, or resumed; a resumed journal either fails to finish with a
 * message, or finishes into a file that the .wlt parser accepts, and no temporary file is left
 * behind either way. Replayed over tests/fuzz/corpus/journal in ctest. */
#include "fuzz_common.h"

#include <dirent.h>

#include "io/bytes.h"
#include "formats/wlt.h"

static wl_wlt_meta job(void)
{
    wl_wlt_meta m;
    memset(&m, 0, sizeof m);
    m.mode = WL_TRANSPORT_IMAGE;
    m.n = 2;
    m.width = 4;
    m.height = 2;
    m.tile_rows = 4;
    m.chunk_rows = 4;
    m.threshold = 0.01f;
    m.job_hash = 0x5eed;
    return m;
}

/* Records are magic, u32 rows, u64 bytes, u32 payload CRC, u32 CRC of the first 20 bytes, then
 * the payload (lib/io/journal.c): recomputing both CRCs lets mutations reach the checks behind
 * them. */
static void fix_records(uint8_t *b, size_t size)
{
    for (size_t at = 0; at + 24 <= size;) {
        uint64_t bytes = wl_get64(b, at + 8);
        if (bytes > size - at - 24) return;
        wl_put32(b, at + 16, wl_crc32(0, b + at + 24, (size_t)bytes));
        wl_put32(b, at + 20, wl_crc32(0, b + at, 20));
        at += 24 + (size_t)bytes;
    }
}

static void no_temporaries(void)
{
    DIR *d = opendir(fuzz_dir());
    if (!d) abort();
    struct dirent *de;
    while ((de = readdir(d)))
        if (strstr(de->d_name, ".tmp")) __builtin_trap(); /* a failed finish left a file */
    closedir(d);
}

static void resume(const uint8_t *records, size_t size)
{
    static uint8_t header[WL_JOURNAL_HEADER_BYTES(WL_WLT_META_BYTES)];
    static int have_header;
    char path[600], jpath[640];
    snprintf(path, sizeof path, "%s/j.wlt", fuzz_dir());
    snprintf(jpath, sizeof jpath, "%s.partial", path);
    const wl_wlt_meta meta = job();
    wl_io_error e;
    wl_wlt_journal *j;
    if (!have_header) { /* the job's own journal header, as a fresh journal writes it */
        if (wl_wlt_journal_open(path, &meta, 0, &j, NULL, &e) != WL_OK) abort();
        wl_wlt_journal_abort(j);
        FILE *f = fopen(jpath, "rb");
        if (!f || fread(header, 1, sizeof header, f) != sizeof header) abort();
        fclose(f);
        have_header = 1;
    }
    FILE *f = fopen(jpath, "wb");
    if (!f || fwrite(header, 1, sizeof header, f) != sizeof header ||
        (size && fwrite(records, 1, size, f) != size) || fclose(f) != 0)
        abort();
    remove(path);
    e.message[0] = 0;
    size_t rows = 0;
    wl_result r = wl_wlt_journal_open(path, &meta, 1, &j, &rows, &e);
    if (r != WL_OK) {
        fuzz_check_refusal(r, e.message);
        return;
    }
    (void)rows;
    e.message[0] = 0;
    r = wl_wlt_journal_finish(j, &e);
    no_temporaries();
    if (r != WL_OK) {
        fuzz_check_refusal(r, e.message);
        return;
    }
    size_t n;
    FILE *out = fopen(path, "rb");
    if (!out) __builtin_trap();
    fseek(out, 0, SEEK_END);
    n = (size_t)ftell(out);
    fseek(out, 0, SEEK_SET);
    uint8_t *b = malloc(n ? n : 1);
    if (!b || fread(b, 1, n, out) != n) abort();
    fclose(out);
    wl_wlt_view v;
    if (wl_wlt_parse(b, n, &v, &e) != WL_OK) {
        fprintf(stderr, "fuzz_journal: the journal finished into a file the parser refuses: %s\n",
                e.message);
        __builtin_trap();
    }
    free(b);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_as_is_and_fixed(data, size, resume, fix_records);
    return 0;
}
