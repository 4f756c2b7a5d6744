/* The I/O layer under every format (lib/io, docs/FORMATS.md): the container's writer and reader
 * (sections streamed interleaved, an open-ended last one, alignment, misuse refused and leaving
 * nothing), atomic files (nothing under the name until commit, no temporary after abort or a
 * failed commit), and the journal (job identity, torn tails, the format's verdicts on resume). */
#define _POSIX_C_SOURCE 200809L
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "io/io.h"
#include "wl_test.h"

static char dir[512];

static int exists(const char *p) { return access(p, F_OK) == 0; }

static int temporaries(void)
{
    DIR *d = opendir(dir);
    int n = 0;
    for (struct dirent *de; d && (de = readdir(d));) n += strstr(de->d_name, ".tmp-") != NULL;
    if (d) closedir(d);
    return n;
}

static const wl_container_spec SPEC = {"WLTESTIO", 7, 16, "a test file", NULL, "write it again", 0};

static void test_container(void)
{
    char path[700];
    snprintf(path, sizeof path, "%s/c.bin", dir);
    remove(path);
    const wl_container_decl decl[3] = {{"AAAA", 10}, {"BBBB", 0}, {"CCCC", WL_CONTAINER_OPEN_ENDED}};
    wl_container_writer *w = NULL;
    wl_io_error e;
    CHECK(wl_container_create(path, "WLTESTIO", 7, 64, decl, 3, &w, &e) == WL_OK);
    CHECK(!exists(path)); /* nothing under the name before the commit */
    /* Interleaved: C's stream before A is complete. */
    wl_container_put(w, 0, "01234", 5);
    wl_container_put(w, 2, "xyz", 3);
    wl_container_put(w, 0, "56789", 5);
    wl_container_zeros(w, 2, 2000000); /* past one stream buffer */
    wl_container_put(w, 2, "!", 1);
    CHECK(wl_container_commit(w, &e) == WL_OK);
    CHECK(temporaries() == 0);
    size_t size = 0;
    uint8_t *b = wl_test_read_file(path, &size);
    wl_container_view v;
    CHECK(b && wl_container_parse(b, size, &SPEC, WL_CONTAINER_CHECK_CRC, &v, &e) == WL_OK);
    const uint8_t *d;
    uint64_t n;
    CHECK(wl_container_get(&v, "AAAA", 10, &d, &n, &e) == WL_OK && !memcmp(d, "0123456789", 10));
    CHECK(wl_container_get(&v, "BBBB", 0, &d, &n, &e) == WL_OK && n == 0);
    CHECK(wl_container_get(&v, "CCCC", WL_CONTAINER_OPEN_ENDED, &d, &n, &e) == WL_OK &&
          n == 2000004 && !memcmp(d, "xyz", 3) && d[2000003] == '!');
    for (unsigned s = 0; s < v.count; s++) CHECK(v.section[s].offset % 64 == 0);
    CHECK(wl_container_get(&v, "DDDD", 1, &d, &n, &e) == WL_ERROR_BAD_DATA && strstr(e.message, "missing"));
    CHECK(wl_container_get(&v, "AAAA", 11, &d, &n, &e) == WL_ERROR_BAD_DATA);
    /* another format, a newer version, an older one with the hint, a journal */
    wl_container_spec other = SPEC;
    other.magic = "WLOTHER!";
    CHECK(wl_container_parse(b, size, &other, 0, &v, &e) == WL_ERROR_BAD_DATA && strstr(e.message, "not a test file"));
    other = SPEC;
    other.version = 6;
    CHECK(wl_container_parse(b, size, &other, 0, &v, &e) == WL_ERROR_UNSUPPORTED && strstr(e.message, "version 7"));
    other.version = 8;
    CHECK(wl_container_parse(b, size, &other, 0, &v, &e) == WL_ERROR_UNSUPPORTED &&
          strstr(e.message, "version 7; this library reads version 8: write it again"));
    memcpy(b, WL_JOURNAL_MAGIC, 8);
    CHECK(wl_container_parse(b, size, &SPEC, 0, &v, &e) == WL_ERROR_BAD_DATA && strstr(e.message, "unfinished"));
    free(b);

    /* Misuse: a section written past or short of its size fails the commit and leaves nothing. */
    remove(path);
    CHECK(wl_container_create(path, "WLTESTIO", 7, 64, decl, 3, &w, &e) == WL_OK);
    wl_container_put(w, 0, "0123456789X", 11);
    CHECK(wl_container_commit(w, &e) == WL_ERROR_INVALID_ARGUMENT);
    CHECK(wl_container_create(path, "WLTESTIO", 7, 64, decl, 3, &w, &e) == WL_OK);
    wl_container_put(w, 0, "01234", 5);
    CHECK(wl_container_commit(w, &e) == WL_ERROR_INVALID_ARGUMENT);
    CHECK(wl_container_create(path, "WLTESTIO", 7, 64, decl, 3, &w, &e) == WL_OK);
    wl_container_abort(w);
    const wl_container_decl open_first[2] = {{"AAAA", WL_CONTAINER_OPEN_ENDED}, {"BBBB", 1}};
    CHECK(wl_container_create(path, "WLTESTIO", 7, 64, open_first, 2, &w, &e) == WL_ERROR_INVALID_ARGUMENT);
    CHECK(!exists(path) && temporaries() == 0);
}

static void test_atomic(void)
{
    char path[700], missing[700];
    snprintf(path, sizeof path, "%s/a.txt", dir);
    snprintf(missing, sizeof missing, "%s/no/such/folder/a.txt", dir);
    wl_io_error e;
    CHECK(wl_atomic_write(path, "one", 3, &e) == WL_OK);
    CHECK(wl_atomic_write(missing, "one", 3, &e) == WL_ERROR_IO && strstr(e.message, missing));
    wl_atomic_file af;
    CHECK(wl_atomic_open(&af, path, &e) == WL_OK);
    FILE *f = wl_atomic_stream(&af, &e);
    CHECK(f && fputs("two", f) >= 0);
    size_t n = 0;
    uint8_t *b = wl_test_read_file(path, &n);
    CHECK(b && n == 3 && !memcmp(b, "one", 3)); /* the old file until the commit */
    free(b);
    wl_atomic_abort(&af);
    wl_atomic_abort(&af); /* twice is safe */
    CHECK(temporaries() == 0);
    CHECK(wl_atomic_open(&af, path, &e) == WL_OK);
    CHECK(wl_pwrite_all(af.fd, "three", 5, 0) == 0);
    CHECK(wl_atomic_commit(&af, &e) == WL_OK);
    b = wl_test_read_file(path, &n);
    CHECK(b && n == 5 && !memcmp(b, "three", 5));
    free(b);
    char *tmp = wl_atomic_temp_name(path);
    CHECK(tmp && wl_atomic_publish(tmp, path, &e) == WL_ERROR_IO); /* no such temporary */
    free(tmp);
    CHECK(temporaries() == 0);
}

/* A verdict per record: keep counts below `keep_below`, stop at `stop_at`, refuse `refuse_at`. */
typedef struct judge {
    uint32_t stop_at, refuse_at;
    unsigned seen;
} judge;

static wl_journal_verdict check(void *user, uint32_t count, const uint8_t *p, size_t bytes, wl_io_error *err)
{
    judge *j = user;
    j->seen++;
    if (bytes != count || (bytes && p[0] != (uint8_t)count)) return WL_JOURNAL_STOP;
    if (count == j->refuse_at) {
        wl_io_fail(err, WL_ERROR_BAD_DATA, "count %u is refused", count);
        return WL_JOURNAL_REFUSE;
    }
    return count == j->stop_at ? WL_JOURNAL_STOP : WL_JOURNAL_KEEP;
}

static void test_journal(void)
{
    char path[720];
    char target[700];
    snprintf(target, sizeof target, "%s/j", dir);
    snprintf(path, sizeof path, "%s/j.partial", dir);
    judge jd = {0, 0, 0};
    wl_journal_spec spec = {"TEST", 1, "job-a", 5, 64, check, &jd};
    wl_journal *j = NULL;
    wl_io_error e;
    uint64_t records = 9, sum = 9;
    CHECK(wl_journal_open(target, &spec, 1, &j, &records, &sum, &e) == WL_OK && records == 0 && sum == 0);
    uint8_t p[64];
    for (uint32_t c = 1; c <= 4; c++) {
        memset(p, (int)c, c);
        CHECK(wl_journal_append(j, c, p, c, &e) == WL_OK);
    }
    CHECK(wl_journal_append(j, 65, p, 65, &e) == WL_ERROR_INVALID_ARGUMENT); /* over the maximum */
    wl_journal_close(j, 0);
    CHECK(wl_journal_open(target, &spec, 1, &j, &records, &sum, &e) == WL_OK && records == 4 && sum == 10);
    CHECK(wl_journal_rewind(j, &e) == WL_OK);
    uint32_t count;
    const uint8_t *payload;
    size_t bytes;
    unsigned k = 0;
    while (wl_journal_next(j, &count, &payload, &bytes, &e) == 1) k += count == bytes;
    CHECK(k == 4);
    wl_journal_close(j, 0);
    jd.stop_at = 3; /* the format stops at the third: it and the fourth are cut off */
    CHECK(wl_journal_open(target, &spec, 1, &j, &records, &sum, &e) == WL_OK && records == 2 && sum == 3);
    wl_journal_close(j, 0);
    jd.stop_at = 0;
    CHECK(wl_journal_open(target, &spec, 1, &j, &records, &sum, &e) == WL_OK && records == 2);
    wl_journal_close(j, 0);
    /* a torn tail: half a record */
    FILE *f = fopen(path, "ab");
    CHECK(f && fwrite("WLJR\3\0\0", 1, 7, f) == 7);
    if (f) fclose(f);
    CHECK(wl_journal_open(target, &spec, 1, &j, &records, &sum, &e) == WL_OK && records == 2);
    memset(p, 3, 3);
    CHECK(wl_journal_append(j, 3, p, 3, &e) == WL_OK);
    wl_journal_close(j, 0);
    jd.refuse_at = 3;
    CHECK(wl_journal_open(target, &spec, 1, &j, &records, &sum, &e) == WL_ERROR_BAD_DATA &&
          strstr(e.message, "inconsistent at record 2 (count 3 is refused)") && !j);
    jd.refuse_at = 0;
    wl_journal_spec other = spec;
    other.job = "job-b";
    CHECK(wl_journal_open(target, &other, 1, &j, &records, &sum, &e) == WL_ERROR_BAD_DATA &&
          strstr(e.message, "belongs to another job"));
    CHECK(wl_journal_open(target, &other, 0, &j, &records, &sum, &e) == WL_OK && records == 0);
    wl_journal_close(j, 1);
    CHECK(!exists(path));
}

int main(void)
{
    const char *bin = getenv("WL_BINARY_DIR");
    snprintf(dir, sizeof dir, "%s/test_io_files", bin ? bin : ".");
    char cmd[1100];
    snprintf(cmd, sizeof cmd, "rm -rf '%s' && mkdir -p '%s'", dir, dir);
    if (system(cmd) != 0) return 1;
    test_container();
    test_atomic();
    test_journal();
    return wl_test_finish("test_io");
}
