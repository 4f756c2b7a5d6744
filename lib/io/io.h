/* Private to the library: the I/O layer every file format stands on (docs/FORMATS.md).
 *
 *   errors      wl_io_error: a code and a message that the caller prefixes with the file name
 *   codecs      CRC-32 (zlib's), IEEE half <-> float (io/codec.c); little-endian fields: io/bytes.h
 *   atomic      a file that appears whole under its name or not at all: temporary, fsync, rename,
 *               fsync of the folder (io/atomic_file.c); for every writer, images and PLY included
 *   journal     an append-only file of checksummed records with resume: a torn tail is cut off,
 *               records are checked again by the format when read back (io/journal.c)
 *   container   the sectioned file: magic, version, a table of tagged sections with offsets,
 *               sizes and CRCs, aligned; its writer streams sections, its reader needs no device
 *               (io/container.c)
 *
 * Nothing here needs OpenCL or a context: the parsers built on it can be fuzzed alone. Paths in
 * messages are the ones the caller passed. */
#ifndef WL_IO_H
#define WL_IO_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "wavelight.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- Errors ------------------------------------------------------------------------------- */

typedef struct wl_io_error {
    wl_result code;
    char message[512];
} wl_io_error;

/* Fills err (if not NULL) with code and the printf-formatted message; returns code. */
wl_result wl_io_fail(wl_io_error *err, wl_result code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* ---- Codecs (io/codec.c) -------------------------------------------------------------------- */

uint32_t wl_crc32(uint32_t crc, const void *data, size_t bytes); /* zlib's CRC-32 */
uint16_t wl_half_from_float(float f); /* round to nearest even, like vstore_half_rte */
float wl_half_to_float(uint16_t h);   /* exact, like vload_half */
static inline uint64_t wl_align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }
/* a followed by b in a new string (a path and its suffix: ".partial", ".sh"); NULL if out of memory. */
char *wl_path_join(const char *a, const char *b);

/* ---- Atomic files (io/atomic_file.c) ------------------------------------------------------- */

/* A file written under a temporary name beside its target (PATH.tmp-<pid>-<serial>) and
 * published by commit: flush, fsync, rename over PATH, fsync of the folder. Until then PATH is
 * untouched; abort (or a crash) leaves no PATH and, except after a crash, no temporary. */
typedef struct wl_atomic_file {
    char *path, *tmp;
    int fd;
    FILE *stream; /* wl_atomic_stream's, closed by commit or abort */
} wl_atomic_file;

wl_result wl_atomic_open(wl_atomic_file *af, const char *path, wl_io_error *err);
/* A stdio stream on the temporary, for writers that print (PLY headers). */
FILE *wl_atomic_stream(wl_atomic_file *af, wl_io_error *err);
/* Writes bytes at offset `at` of the temporary, retrying short writes; 0 on success. */
int wl_pwrite_all(int fd, const void *data, size_t bytes, uint64_t at);
wl_result wl_atomic_commit(wl_atomic_file *af, wl_io_error *err); /* frees af's strings */
void wl_atomic_abort(wl_atomic_file *af);                          /* frees; safe twice */
/* The whole of a small file in one call. */
wl_result wl_atomic_write(const char *path, const void *data, size_t bytes, wl_io_error *err);
/* For libraries that open files by name themselves (OpenImageIO): a temporary name beside
 * path (malloc'd, NULL if out of memory), then publish = fsync it, rename, fsync the folder;
 * on failure the temporary is removed. */
char *wl_atomic_temp_name(const char *path);
wl_result wl_atomic_publish(const char *tmp, const char *path, wl_io_error *err);

/* ---- Journals (io/journal.c) ------------------------------------------------------------------
 *
 * PATH.partial: a header (WL_JOURNAL_MAGIC, the format's tag and version, the job's bytes, a CRC)
 * and records, each a 24-byte header (magic "WLJR", u32 count, u64 payload bytes, u32 payload
 * CRC, u32 CRC of the first 20 bytes) and its payload. A journal is resumed only by a job whose
 * header bytes are equal. */
#define WL_JOURNAL_MAGIC "WLJOURNL"
#define WL_JOURNAL_RECORD_BYTES 24u
#define WL_JOURNAL_HEADER_BYTES(job_bytes) (24u + (job_bytes) + 4u)

typedef struct wl_journal wl_journal;

/* What a format says of a record read back on resume: keep it, stop before it (it and what
 * follows are cut off and computed again), or refuse the journal (err filled). */
typedef enum { WL_JOURNAL_KEEP, WL_JOURNAL_STOP, WL_JOURNAL_REFUSE } wl_journal_verdict;
typedef wl_journal_verdict (*wl_journal_check_fn)(void *user, uint32_t count, const uint8_t *payload,
                                                  size_t bytes, wl_io_error *err);

typedef struct wl_journal_spec {
    const char *tag;         /* 4 characters: the format ("WLT ", "WLSH") */
    uint32_t version;        /* the format's version */
    const void *job;         /* bytes that identify the job; a resume needs them equal */
    size_t job_bytes;
    uint64_t max_record_bytes; /* larger records are torn or foreign */
    wl_journal_check_fn check; /* NULL: keep every whole record */
    void *user;
} wl_journal_spec;

/* Opens the journal of the file `target` (target + ".partial"). resume = 0 (or no journal there)
 * starts an empty one; otherwise whole records are read back in order through spec->check, a
 * torn or stopped tail is cut off, and *records / *count_sum say what was kept. A journal of
 * another job is refused (BAD_DATA). */
wl_result wl_journal_open(const char *target, const wl_journal_spec *spec, int resume,
                          wl_journal **out, uint64_t *records, uint64_t *count_sum,
                          wl_io_error *err);
/* Appends one record and flushes it to the file (not fsync'd: a crash may tear the last one). */
wl_result wl_journal_append(wl_journal *j, uint32_t count, const void *payload, size_t bytes,
                            wl_io_error *err);
/* Reading the records again, in order (for the finish): rewind, then next until it returns 0.
 * next: 1 with *payload (valid until the next call) and its count and bytes; 0 at the end; -1
 * if the journal changed under us (err filled). */
wl_result wl_journal_rewind(wl_journal *j, wl_io_error *err);
int wl_journal_next(wl_journal *j, uint32_t *count, const uint8_t **payload, size_t *bytes,
                    wl_io_error *err);
const char *wl_journal_path(const wl_journal *j);   /* target + ".partial" */
const char *wl_journal_target(const wl_journal *j); /* the file it becomes */
/* Closes j and frees it; remove = 1 also deletes the file (the job is finished). NULL ok. */
void wl_journal_close(wl_journal *j, int remove);

/* ---- Containers (io/container.c) --------------------------------------------------------------
 *
 * bytes 0..7 the format's magic, u32 version at 8, u32 section count at 12, u32 alignment at 16,
 * u32 header bytes at 20 (32 + 32 x count + 4), u64 file bytes at 24; then per section a 32-byte
 * entry: 4-character tag, u32 zero, u64 offset, u64 bytes, u32 CRC-32 of its bytes, u32 zero;
 * then the CRC-32 of everything before it. Sections follow in table order at multiples of the
 * alignment, zero bytes between them; the file ends where the last one ends. */
#define WL_CONTAINER_MAX_SECTIONS 32u
#define WL_CONTAINER_OPEN_ENDED UINT64_MAX /* a last section whose size the writer learns */

typedef struct wl_container_section {
    char tag[5];
    uint64_t offset, bytes;
    uint32_t crc;
    const uint8_t *data; /* parse: into the caller's bytes */
} wl_container_section;

typedef struct wl_container_view {
    uint32_t version, count, align;
    wl_container_section section[WL_CONTAINER_MAX_SECTIONS];
} wl_container_view;

/* What a format expects: its magic, the version it reads, what it is called in messages, and
 * (optionally) the magic its older versions began with, so their files get a clear error. */
typedef struct wl_container_spec {
    const char *magic;   /* 8 bytes */
    uint32_t version;
    uint32_t align;      /* the alignment the format needs (a divisor of the file's) */
    const char *what;    /* "a transport file" */
    const char *old_magic; /* NULL, or a prefix of files of versions before the container */
    const char *hint;    /* what to do with an old file ("precompute again") */
    uint32_t sections;   /* how many sections the format has (0: any) */
} wl_container_spec;

enum { WL_CONTAINER_CHECK_CRC = 1 }; /* parse flags: verify every section's CRC */

/* Validates the frame (header, table, order, alignment, padding, size, CRCs if asked) and fills
 * v; a journal (WL_JOURNAL_MAGIC) is named as an unfinished precompute. */
wl_result wl_container_parse(const uint8_t *data, size_t size, const wl_container_spec *spec,
                             unsigned flags, wl_container_view *v, wl_io_error *err);
/* The section tagged tag; with want_bytes != WL_CONTAINER_OPEN_ENDED its size must equal it. */
wl_result wl_container_get(const wl_container_view *v, const char *tag, uint64_t want_bytes,
                           const uint8_t **data, uint64_t *bytes, wl_io_error *err);

/* The writer: the sections are declared up front (tags and sizes, the last one may be
 * WL_CONTAINER_OPEN_ENDED), then each is streamed in order through its own buffer, several at
 * once if need be (a format may fill two sections in one pass), and commit checks the sizes,
 * writes the table and publishes the file atomically. */
typedef struct wl_container_writer wl_container_writer;
typedef struct wl_container_decl {
    const char *tag;
    uint64_t bytes;
} wl_container_decl;

wl_result wl_container_create(const char *path, const char *magic, uint32_t version, uint32_t align,
                              const wl_container_decl *decl, unsigned count,
                              wl_container_writer **out, wl_io_error *err);
/* Appends to section s (in its order; failures are remembered and reported by commit). */
void wl_container_put(wl_container_writer *w, unsigned s, const void *data, size_t bytes);
void wl_container_zeros(wl_container_writer *w, unsigned s, size_t bytes);
wl_result wl_container_commit(wl_container_writer *w, wl_io_error *err); /* frees w */
void wl_container_abort(wl_container_writer *w);                           /* frees w; NULL ok */

#ifdef __cplusplus
}
#endif

#endif
