/* wl_miss_info_read: the public view of a ".miss" file (include/wavelight.h), through its parser
 * (lib/formats/miss.c). In the library target, since it reports through the context. */
#include <string.h>

#include "core/wl_internal.h"
#include "formats/miss.h"

wl_result wl_miss_info_read(wl_context ctx, const char *path, wl_miss_info *out)
{
    static const char fn[] = "wl_miss_info_read";
    if (!path || !out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: NULL argument", fn);
    if (out->size != sizeof *out)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: info.size is %zu, expected sizeof(wl_miss_info) = %zu", fn, out->size,
                       sizeof *out);
    const uint8_t *d;
    size_t size;
    WL_CHECK(wl_file_map(ctx, path, &d, &size));
    wl_miss_view v;
    wl_io_error e;
    wl_result r = wl_miss_parse(d, size, &v, &e);
    if (r == WL_OK) {
        memset(out, 0, sizeof *out);
        out->size = sizeof *out;
        out->width = v.width;
        out->height = v.height;
        out->samples = v.S;
        out->job_hash = v.job_hash;
    }
    wl_file_unmap(d, size);
    if (r != WL_OK) return wl_fail(ctx, r, "%s: %s", path, e.message);
    return WL_OK;
}
