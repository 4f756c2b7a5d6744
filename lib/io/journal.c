/* The record journal with resume (lib/io/io.h): what a long precompute appends chunk by chunk
 * and reads back when it is resumed or finished. Each format keeps its own payload layout and
 * checks it through wl_journal_spec.check; framing, checksums, torn tails and the job identity
 * are handled here once. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "io/bytes.h"
#include "io/io.h"

#define JOURNAL_VERSION 1u
#define HEADER_FIXED 24u /* magic[8], tag[4], u32 format version, u32 journal version, u32 job bytes */
static const char RECORD_MAGIC[4] = {'W', 'L', 'J', 'R'};

struct wl_journal {
    char *path, *target;
    FILE *f;
    uint64_t header_bytes, max_record_bytes;
    uint8_t *payload;
    size_t cap;
};

const char *wl_journal_path(const wl_journal *j) { return j ? j->path : NULL; }
const char *wl_journal_target(const wl_journal *j) { return j ? j->target : NULL; }

void wl_journal_close(wl_journal *j, int remove_file)
{
    if (!j) return;
    if (j->f) fclose(j->f);
    if (remove_file) remove(j->path);
    free(j->path);
    free(j->target);
    free(j->payload);
    free(j);
}

static wl_result io_fail(wl_io_error *err, const char *what, const char *path)
{
    return wl_io_fail(err, WL_ERROR_IO, "cannot %s %s: %s", what, path, strerror(errno));
}

static uint8_t *encode_header(const wl_journal_spec *s, size_t *bytes)
{
    *bytes = HEADER_FIXED + s->job_bytes + 4;
    uint8_t *h = calloc(1, *bytes);
    if (!h) return NULL;
    memcpy(h, WL_JOURNAL_MAGIC, 8);
    memcpy(h + 8, s->tag, 4);
    wl_put32(h, 12, s->version);
    wl_put32(h, 16, JOURNAL_VERSION);
    wl_put32(h, 20, (uint32_t)s->job_bytes);
    if (s->job_bytes) memcpy(h + HEADER_FIXED, s->job, s->job_bytes);
    wl_put32(h, HEADER_FIXED + s->job_bytes, wl_crc32(0, h, HEADER_FIXED + s->job_bytes));
    return h;
}

/* One record into j->payload: 1 whole and intact, 0 a clean end, -1 torn, foreign or corrupt
 * (a crash mid-append leaves exactly that), -2 out of memory. */
static int read_record(wl_journal *j, uint32_t *count, size_t *bytes)
{
    uint8_t h[WL_JOURNAL_RECORD_BYTES];
    size_t got = fread(h, 1, sizeof h, j->f);
    if (got == 0 && feof(j->f)) return 0;
    if (got != sizeof h || memcmp(h, RECORD_MAGIC, 4) || wl_crc32(0, h, 20) != wl_get32(h, 20))
        return -1;
    uint64_t n = wl_get64(h, 8);
    if (n > j->max_record_bytes) return -1;
    if (n > j->cap) {
        uint8_t *p = realloc(j->payload, (size_t)n);
        if (!p) return -2;
        j->payload = p;
        j->cap = (size_t)n;
    }
    if (n && fread(j->payload, 1, (size_t)n, j->f) != n) return -1;
    if (wl_crc32(0, j->payload, (size_t)n) != wl_get32(h, 16)) return -1;
    *count = wl_get32(h, 4);
    *bytes = (size_t)n;
    return 1;
}

wl_result wl_journal_open(const char *target, const wl_journal_spec *spec, int resume,
                          wl_journal **out, uint64_t *records, uint64_t *count_sum,
                          wl_io_error *err)
{
    *out = NULL;
    if (records) *records = 0;
    if (count_sum) *count_sum = 0;
    wl_journal *j = calloc(1, sizeof *j);
    size_t hb = 0;
    uint8_t *hdr = j ? encode_header(spec, &hb) : NULL;
    if (j) {
        j->path = wl_path_join(target, ".partial");
        j->target = wl_path_join(target, "");
    }
    if (!j || !hdr || !j->path || !j->target) {
        free(hdr);
        wl_journal_close(j, 0);
        return wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    const char *journal_path = j->path;
    j->header_bytes = hb;
    j->max_record_bytes = spec->max_record_bytes;
    wl_result r = WL_OK;
    if (resume && (j->f = fopen(journal_path, "r+b"))) {
        uint8_t *old = malloc(hb);
        int same = old && fread(old, 1, hb, j->f) == hb && memcmp(old, hdr, hb) == 0;
        free(old);
        if (!same) {
            r = wl_io_fail(err, WL_ERROR_BAD_DATA,
                           "journal %s belongs to another job (its header differs); remove it or "
                           "start without resume", journal_path);
            goto done;
        }
        long good = (long)hb;
        uint64_t kept = 0, sum = 0;
        for (;;) {
            uint32_t count = 0;
            size_t bytes = 0;
            int rc = read_record(j, &count, &bytes);
            if (rc == -2) {
                r = wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
                goto done;
            }
            if (rc != 1) break; /* the end, or a torn tail: cut off below */
            wl_io_error why;
            why.message[0] = 0;
            wl_journal_verdict v =
                spec->check ? spec->check(spec->user, count, j->payload, bytes, &why) : WL_JOURNAL_KEEP;
            if (v == WL_JOURNAL_REFUSE) {
                r = wl_io_fail(err, WL_ERROR_BAD_DATA,
                               "journal %s is inconsistent at record %llu (%s); remove it",
                               journal_path, (unsigned long long)kept, why.message);
                goto done;
            }
            if (v == WL_JOURNAL_STOP) break;
            kept++;
            sum += count;
            good = ftell(j->f);
            if (good < 0) break;
        }
        /* A torn record (killed mid-write) is dropped: its chunk is computed again. */
        if (good < 0 || fflush(j->f) || ftruncate(fileno(j->f), good) || fseek(j->f, good, SEEK_SET)) {
            r = io_fail(err, "truncate", journal_path);
            goto done;
        }
        if (records) *records = kept;
        if (count_sum) *count_sum = sum;
    } else {
        if (j->f) fclose(j->f);
        j->f = fopen(journal_path, "w+b");
        if (!j->f || fwrite(hdr, 1, hb, j->f) != hb || fflush(j->f)) r = io_fail(err, "write", journal_path);
    }
done:
    free(hdr);
    if (r != WL_OK) {
        wl_journal_close(j, 0);
        return r;
    }
    *out = j;
    return WL_OK;
}

wl_result wl_journal_append(wl_journal *j, uint32_t count, const void *payload, size_t bytes,
                            wl_io_error *err)
{
    if (bytes > j->max_record_bytes)
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "a record of %zu bytes exceeds the %llu allowed",
                          bytes, (unsigned long long)j->max_record_bytes);
    uint8_t h[WL_JOURNAL_RECORD_BYTES];
    memcpy(h, RECORD_MAGIC, 4);
    wl_put32(h, 4, count);
    wl_put64(h, 8, bytes);
    wl_put32(h, 16, wl_crc32(0, payload, bytes));
    wl_put32(h, 20, wl_crc32(0, h, 20));
    if (fwrite(h, 1, sizeof h, j->f) != sizeof h || (bytes && fwrite(payload, 1, bytes, j->f) != bytes) ||
        fflush(j->f))
        return io_fail(err, "append to", j->path);
    return WL_OK;
}

wl_result wl_journal_rewind(wl_journal *j, wl_io_error *err)
{
    if (fflush(j->f) || fseek(j->f, (long)j->header_bytes, SEEK_SET)) return io_fail(err, "read", j->path);
    return WL_OK;
}

int wl_journal_next(wl_journal *j, uint32_t *count, const uint8_t **payload, size_t *bytes,
                    wl_io_error *err)
{
    int rc = read_record(j, count, bytes);
    if (rc == 1) {
        *payload = j->payload;
        return 1;
    }
    if (rc == 0) return 0;
    wl_io_fail(err, rc == -2 ? WL_ERROR_OUT_OF_MEMORY : WL_ERROR_BAD_DATA,
               rc == -2 ? "out of host memory reading %s" : "journal %s changed or is corrupt",
               j->path);
    return -1;
}
