/* Reading a ".miss" file through its parser (lib/formats/miss.c) with the context's errors:
 * wl_miss_map (for wl_background_from_misses) and wl_miss_info_read, its public view
 * (include/wavelight.h). In the library target, since it reports through the context. */
#include <stddef.h>
#include <string.h>

#include "core/wl_internal.h"
#include "formats/miss.h"

wl_result wl_miss_map(wl_context ctx, const char *path, wl_miss_view *v, const uint8_t **data,
                      size_t *size)
{
    WL_CHECK(wl_file_map(ctx, path, data, size));
    wl_io_error e;
    wl_result r = wl_miss_parse(*data, *size, v, &e);
    if (r == WL_OK) return WL_OK;
    wl_file_unmap(*data, *size);
    return wl_fail(ctx, r, "%s: %s", path, e.message);
}

wl_result wl_miss_info_read(wl_context ctx, const char *path, wl_miss_info *out)
{
    static const char fn[] = "wl_miss_info_read";
    if (!path) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: path is NULL", fn);
    WL_CHECK(wl_options_check(ctx, "wl_miss_info_read: info", "wl_miss_info", out, sizeof *out,
                              offsetof(wl_miss_info, adaptive)));
    const uint8_t *d;
    size_t size;
    wl_miss_view v;
    WL_CHECK(wl_miss_map(ctx, path, &v, &d, &size));
    wl_miss_info full = {sizeof full, v.width, v.height, v.S, v.job_hash, (int)v.adaptive,
                         v.tolerance};
    wl_options_store(out, &full);
    wl_file_unmap(d, size);
    return WL_OK;
}
