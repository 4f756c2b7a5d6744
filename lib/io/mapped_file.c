/* Read-only mappings of whole files, for the loaders that validate a file in place before
 * anything is copied (lib/double_product/transport.c: .wlt; lib/double_product/sh_transport.c: .sh). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/wl_internal.h"

wl_result wl_file_map(wl_context ctx, const char *path, const uint8_t **data, size_t *size)
{
    static const uint8_t empty[1]; /* an empty file maps to a valid pointer and size 0 */
    *data = empty;
    *size = 0;
    int fd = open(path, O_RDONLY);
    if (fd < 0) return wl_fail(ctx, WL_ERROR_IO, "cannot open %s: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) || !S_ISREG(st.st_mode)) {
        close(fd);
        return wl_fail(ctx, WL_ERROR_IO, "%s is not a regular file", path);
    }
    size_t bytes = (size_t)st.st_size;
    if (bytes) {
        void *m = mmap(NULL, bytes, PROT_READ, MAP_PRIVATE, fd, 0);
        if (m == MAP_FAILED) {
            int e = errno;
            close(fd);
            return wl_fail(ctx, WL_ERROR_IO, "cannot map %s: %s", path, strerror(e));
        }
        *data = m;
        *size = bytes;
    }
    close(fd);
    return WL_OK;
}

void wl_file_unmap(const uint8_t *data, size_t size)
{
    if (size) munmap((void *)data, size);
}
