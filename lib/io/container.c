/* The sectioned container every file format of the library is written in (lib/io/io.h,
 * docs/FORMATS.md): the writer streams declared sections into an atomic file, the reader
 * validates the frame in place, without a device, before a format looks at its sections. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "io/bytes.h"
#include "io/io.h"

#define FIXED 32u
#define ENTRY 32u
#define STREAM_BUFFER (1u << 20)

static uint32_t header_bytes(uint32_t count) { return FIXED + ENTRY * count + 4; }

/* ---- Reader ------------------------------------------------------------------------------- */

wl_result wl_container_parse(const uint8_t *d, size_t size, const wl_container_spec *spec,
                             unsigned flags, wl_container_view *v, wl_io_error *err)
{
    memset(v, 0, sizeof *v);
    if (size >= 8 && memcmp(d, WL_JOURNAL_MAGIC, 8) == 0)
        return wl_io_fail(err, WL_ERROR_BAD_DATA,
                          "is an unfinished precompute journal, not %s (resume the precompute to "
                          "finish it)", spec->what);
    if (spec->old_magic && size >= strlen(spec->old_magic) + 4 &&
        memcmp(d, spec->old_magic, strlen(spec->old_magic)) == 0)
        return wl_io_fail(err, WL_ERROR_UNSUPPORTED,
                          "format version %u (written by an older wavelight); this library reads "
                          "version %u: %s", wl_get32(d, strlen(spec->old_magic)), spec->version,
                          spec->hint);
    if (size < header_bytes(0))
        return wl_io_fail(err, WL_ERROR_BAD_DATA,
                          "%zu bytes is too short for %s (truncated?)", size, spec->what);
    if (memcmp(d, spec->magic, 8) != 0)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "not %s (no %.8s magic)", spec->what, spec->magic);
    v->version = wl_get32(d, 8);
    if (v->version != spec->version)
        return wl_io_fail(err, WL_ERROR_UNSUPPORTED, "format version %u; this library reads version %u%s%s",
                          v->version, spec->version, v->version < spec->version ? ": " : "",
                          v->version < spec->version ? spec->hint : "");
    v->count = wl_get32(d, 12);
    v->align = wl_get32(d, 16);
    if (v->count > WL_CONTAINER_MAX_SECTIONS)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "%u sections, more than %u", v->count,
                          WL_CONTAINER_MAX_SECTIONS);
    if (spec->sections && v->count != spec->sections)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "%u sections, expected %u", v->count, spec->sections);
    const uint32_t hb = header_bytes(v->count);
    if (size < hb)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "%zu bytes is shorter than the %u-byte header (truncated?)",
                          size, hb);
    if (wl_crc32(0, d, hb - 4) != wl_get32(d, hb - 4))
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "header checksum mismatch (corrupted header)");
    if (wl_get32(d, 20) != hb)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "header is %u bytes, expected %u for %u sections",
                          wl_get32(d, 20), hb, v->count);
    if (v->align < 8 || v->align > 4096 || (v->align & (v->align - 1)) || v->align % spec->align)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "alignment %u is not a power of two in [8, 4096] that "
                          "%u divides", v->align, spec->align);
    if (wl_get64(d, 24) != size)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "file is %zu bytes, its header says %llu (truncated or "
                          "extended)", size, (unsigned long long)wl_get64(d, 24));
    uint64_t end = hb;
    for (uint32_t s = 0; s < v->count; s++) {
        const uint8_t *e = d + FIXED + ENTRY * (size_t)s;
        wl_container_section *sec = &v->section[s];
        memcpy(sec->tag, e, 4);
        sec->tag[4] = 0;
        sec->offset = wl_get64(e, 8);
        sec->bytes = wl_get64(e, 16);
        sec->crc = wl_get32(e, 24);
        for (int k = 0; k < 4; k++)
            if (e[k] < 0x20 || e[k] > 0x7e)
                return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %u: tag is not printable", s);
        for (uint32_t t = 0; t < s; t++)
            if (!memcmp(v->section[t].tag, sec->tag, 4))
                return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %s appears twice", sec->tag);
        if (wl_get32(e, 4) || wl_get32(e, 28))
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %s: reserved field is not zero", sec->tag);
        if (sec->offset % v->align)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %s: offset %llu is not %u-byte aligned",
                              sec->tag, (unsigned long long)sec->offset, v->align);
        if (sec->offset < end)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %s: offset %llu overlaps what precedes it",
                              sec->tag, (unsigned long long)sec->offset);
        if (sec->offset > size || sec->bytes > size - sec->offset)
            return wl_io_fail(err, WL_ERROR_BAD_DATA,
                              "section %s: bytes %llu..%llu lie past the end of the %zu-byte file "
                              "(truncated?)", sec->tag, (unsigned long long)sec->offset,
                              (unsigned long long)(sec->offset + sec->bytes), size);
        if (sec->offset - end >= v->align)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %s: a gap of %llu bytes before it",
                              sec->tag, (unsigned long long)(sec->offset - end));
        for (uint64_t i = end; i < sec->offset; i++)
            if (d[i])
                return wl_io_fail(err, WL_ERROR_BAD_DATA, "padding before section %s is not zero",
                                  sec->tag);
        if ((flags & WL_CONTAINER_CHECK_CRC) && wl_crc32(0, d + sec->offset, (size_t)sec->bytes) != sec->crc)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %s: checksum mismatch (corrupted)", sec->tag);
        sec->data = d + sec->offset;
        end = sec->offset + sec->bytes;
    }
    if (end != size)
        return wl_io_fail(err, WL_ERROR_BAD_DATA, "%llu bytes follow the last section",
                          (unsigned long long)(size - end));
    return WL_OK;
}

wl_result wl_container_get(const wl_container_view *v, const char *tag, uint64_t want_bytes,
                           const uint8_t **data, uint64_t *bytes, wl_io_error *err)
{
    for (uint32_t s = 0; s < v->count; s++) {
        const wl_container_section *sec = &v->section[s];
        if (memcmp(sec->tag, tag, 4)) continue;
        if (want_bytes != WL_CONTAINER_OPEN_ENDED && sec->bytes != want_bytes)
            return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %s: %llu bytes, expected %llu", sec->tag,
                              (unsigned long long)sec->bytes, (unsigned long long)want_bytes);
        *data = sec->data;
        if (bytes) *bytes = sec->bytes;
        return WL_OK;
    }
    return wl_io_fail(err, WL_ERROR_BAD_DATA, "section %.4s is missing", tag);
}

/* ---- Writer ------------------------------------------------------------------------------- */

typedef struct stream {
    char tag[4];
    uint64_t offset, declared, written;
    uint32_t crc;
    uint8_t *buf;
    size_t len;
} stream;

struct wl_container_writer {
    wl_atomic_file file;
    char magic[8];
    uint32_t version, align, count;
    int failed, overrun;
    stream s[WL_CONTAINER_MAX_SECTIONS];
};

void wl_container_abort(wl_container_writer *w)
{
    if (!w) return;
    wl_atomic_abort(&w->file);
    for (uint32_t i = 0; i < w->count; i++) free(w->s[i].buf);
    free(w);
}

wl_result wl_container_create(const char *path, const char *magic, uint32_t version, uint32_t align,
                              const wl_container_decl *decl, unsigned count,
                              wl_container_writer **out, wl_io_error *err)
{
    *out = NULL;
    if (count > WL_CONTAINER_MAX_SECTIONS)
        return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "%u sections, more than %u", count,
                          WL_CONTAINER_MAX_SECTIONS);
    wl_container_writer *w = calloc(1, sizeof *w);
    if (!w) return wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    w->file.fd = -1;
    memcpy(w->magic, magic, 8);
    w->version = version;
    w->align = align;
    w->count = count;
    uint64_t at = header_bytes(count);
    for (unsigned i = 0; i < count; i++) {
        if (decl[i].bytes == WL_CONTAINER_OPEN_ENDED && i + 1 != count) {
            wl_container_abort(w);
            return wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "only the last section may be open-ended");
        }
        memcpy(w->s[i].tag, decl[i].tag, 4);
        w->s[i].offset = wl_align_up(at, align);
        w->s[i].declared = decl[i].bytes;
        at = w->s[i].offset + (decl[i].bytes == WL_CONTAINER_OPEN_ENDED ? 0 : decl[i].bytes);
    }
    wl_result r = wl_atomic_open(&w->file, path, err);
    if (r != WL_OK) {
        wl_container_abort(w);
        return r;
    }
    *out = w;
    return WL_OK;
}

static void flush(wl_container_writer *w, stream *s)
{
    if (s->len && !w->failed &&
        wl_pwrite_all(w->file.fd, s->buf, s->len, s->offset + s->written - s->len) != 0)
        w->failed = errno ? errno : EIO;
    s->len = 0;
}

void wl_container_put(wl_container_writer *w, unsigned i, const void *data, size_t bytes)
{
    stream *s = &w->s[i];
    if (s->declared != WL_CONTAINER_OPEN_ENDED && bytes > s->declared - s->written) {
        w->overrun = 1;
        return;
    }
    if (!s->buf && !(s->buf = malloc(STREAM_BUFFER))) {
        w->failed = ENOMEM;
        return;
    }
    const uint8_t *p = data;
    s->crc = wl_crc32(s->crc, p, bytes);
    while (bytes) {
        size_t n = STREAM_BUFFER - s->len < bytes ? STREAM_BUFFER - s->len : bytes;
        memcpy(s->buf + s->len, p, n);
        s->len += n;
        s->written += n;
        p += n;
        bytes -= n;
        if (s->len == STREAM_BUFFER) flush(w, s);
    }
}

void wl_container_zeros(wl_container_writer *w, unsigned i, size_t bytes)
{
    static const uint8_t z[256];
    while (bytes) {
        size_t n = bytes < sizeof z ? bytes : sizeof z;
        wl_container_put(w, i, z, n);
        bytes -= n;
    }
}

wl_result wl_container_commit(wl_container_writer *w, wl_io_error *err)
{
    const uint32_t hb = header_bytes(w->count);
    uint8_t *h = calloc(1, hb);
    wl_result r = WL_OK;
    for (uint32_t i = 0; i < w->count; i++) flush(w, &w->s[i]);
    if (!h) {
        r = wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
        goto done;
    }
    for (uint32_t i = 0; i < w->count && !w->overrun; i++)
        if (w->s[i].declared != WL_CONTAINER_OPEN_ENDED && w->s[i].written != w->s[i].declared)
            w->overrun = 1;
    if (w->overrun) {
        r = wl_io_fail(err, WL_ERROR_INVALID_ARGUMENT, "%s: a section's bytes differ from its declared size",
                       w->file.path);
        goto done;
    }
    if (w->failed) {
        r = wl_io_fail(err, WL_ERROR_IO, "cannot write %s: %s", w->file.tmp, strerror(w->failed));
        goto done;
    }
    uint64_t end = w->count ? w->s[w->count - 1].offset + w->s[w->count - 1].written : hb;
    memcpy(h, w->magic, 8);
    wl_put32(h, 8, w->version);
    wl_put32(h, 12, w->count);
    wl_put32(h, 16, w->align);
    wl_put32(h, 20, hb);
    wl_put64(h, 24, end);
    for (uint32_t i = 0; i < w->count; i++) {
        uint8_t *e = h + FIXED + ENTRY * (size_t)i;
        memcpy(e, w->s[i].tag, 4);
        wl_put64(e, 8, w->s[i].offset);
        wl_put64(e, 16, w->s[i].written);
        wl_put32(e, 24, w->s[i].crc);
    }
    wl_put32(h, hb - 4, wl_crc32(0, h, hb - 4));
    /* Padding between sections was never written: ftruncate makes it (and any hole) zeros. */
    if (wl_pwrite_all(w->file.fd, h, hb, 0) != 0 || ftruncate(w->file.fd, (off_t)end) != 0) {
        r = wl_io_fail(err, WL_ERROR_IO, "cannot write %s: %s", w->file.tmp, strerror(errno));
        goto done;
    }
    r = wl_atomic_commit(&w->file, err);
done:
    free(h);
    wl_container_abort(w);
    return r;
}
