/* Files that appear whole or not at all (lib/io/io.h): every writer of the library goes through
 * here, so a crash or a full disk never leaves a partial file under the name a user asked for. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/io.h"

static atomic_uint temp_serial;

char *wl_atomic_temp_name(const char *path)
{
    size_t cap = strlen(path) + 64;
    char *tmp = malloc(cap);
    if (!tmp) return NULL;
    /* pid and a serial: two writers of one process (threads, tests) never share a name */
    snprintf(tmp, cap, "%s.tmp-%ld-%u", path, (long)getpid(), atomic_fetch_add(&temp_serial, 1));
    return tmp;
}

/* The folder's entry is what makes a rename durable; failure to sync it is not an error of the
 * write (some file systems refuse fsync on folders). */
static void sync_folder_of(const char *path)
{
    size_t n = strlen(path);
    char *dir = malloc(n + 2);
    if (!dir) return;
    memcpy(dir, path, n + 1);
    char *slash = strrchr(dir, '/');
    if (!slash) strcpy(dir, ".");
    else if (slash == dir) slash[1] = 0;
    else *slash = 0;
    int fd = open(dir, O_RDONLY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    free(dir);
}

wl_result wl_atomic_open(wl_atomic_file *af, const char *path, wl_io_error *err)
{
    memset(af, 0, sizeof *af);
    af->fd = -1;
    size_t n = strlen(path);
    af->path = malloc(n + 1);
    af->tmp = wl_atomic_temp_name(path);
    if (!af->path || !af->tmp) {
        wl_atomic_abort(af);
        return wl_io_fail(err, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    memcpy(af->path, path, n + 1);
    af->fd = open(af->tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (af->fd < 0) {
        int e = errno;
        free(af->tmp); /* nothing was created: abort must not remove a stranger's file */
        af->tmp = NULL;
        wl_atomic_abort(af);
        return wl_io_fail(err, WL_ERROR_IO, "cannot create a file beside %s: %s", path, strerror(e));
    }
    return WL_OK;
}

FILE *wl_atomic_stream(wl_atomic_file *af, wl_io_error *err)
{
    if (!af->stream) {
        af->stream = fdopen(af->fd, "wb");
        if (!af->stream) wl_io_fail(err, WL_ERROR_IO, "cannot write %s: %s", af->tmp, strerror(errno));
    }
    return af->stream;
}

int wl_pwrite_all(int fd, const void *data, size_t bytes, uint64_t at)
{
    const uint8_t *p = data;
    while (bytes) {
        ssize_t k = pwrite(fd, p, bytes, (off_t)at);
        if (k < 0 && errno == EINTR) continue;
        if (k <= 0) return -1;
        p += k;
        at += (uint64_t)k;
        bytes -= (size_t)k;
    }
    return 0;
}

void wl_atomic_abort(wl_atomic_file *af)
{
    if (af->stream) fclose(af->stream); /* closes fd too */
    else if (af->fd >= 0) close(af->fd);
    if (af->tmp) remove(af->tmp);
    free(af->tmp);
    free(af->path);
    memset(af, 0, sizeof *af);
    af->fd = -1;
}

wl_result wl_atomic_commit(wl_atomic_file *af, wl_io_error *err)
{
    int ok = 1, e = 0;
    if (af->stream) {
        ok = fflush(af->stream) == 0 && fsync(af->fd) == 0;
        if (!ok) e = errno;
        if (fclose(af->stream) != 0 && ok) {
            ok = 0;
            e = errno;
        }
        af->stream = NULL;
    } else {
        ok = fsync(af->fd) == 0;
        if (!ok) e = errno;
        if (close(af->fd) != 0 && ok) {
            ok = 0;
            e = errno;
        }
    }
    af->fd = -1;
    wl_result r = WL_OK;
    if (!ok)
        r = wl_io_fail(err, WL_ERROR_IO, "cannot write %s: %s", af->tmp, strerror(e));
    else if (rename(af->tmp, af->path) != 0)
        r = wl_io_fail(err, WL_ERROR_IO, "cannot rename %s to %s: %s", af->tmp, af->path,
                       strerror(errno));
    if (r == WL_OK) {
        sync_folder_of(af->path);
        free(af->tmp);
        af->tmp = NULL;
    }
    wl_atomic_abort(af); /* removes the temporary if it is still there */
    return r;
}

wl_result wl_atomic_write(const char *path, const void *data, size_t bytes, wl_io_error *err)
{
    wl_atomic_file af;
    wl_result r = wl_atomic_open(&af, path, err);
    if (r != WL_OK) return r;
    if (bytes && wl_pwrite_all(af.fd, data, bytes, 0) != 0) {
        r = wl_io_fail(err, WL_ERROR_IO, "cannot write %s: %s", af.tmp, strerror(errno));
        wl_atomic_abort(&af);
        return r;
    }
    return wl_atomic_commit(&af, err);
}

wl_result wl_atomic_publish(const char *tmp, const char *path, wl_io_error *err)
{
    int fd = open(tmp, O_RDONLY);
    int ok = fd >= 0 && fsync(fd) == 0;
    int e = errno;
    if (fd >= 0) close(fd);
    wl_result r = WL_OK;
    if (!ok)
        r = wl_io_fail(err, WL_ERROR_IO, "cannot write %s: %s", tmp, strerror(e));
    else if (rename(tmp, path) != 0)
        r = wl_io_fail(err, WL_ERROR_IO, "cannot rename %s to %s: %s", tmp, path, strerror(errno));
    if (r != WL_OK) {
        remove(tmp);
        return r;
    }
    sync_folder_of(path);
    return WL_OK;
}
