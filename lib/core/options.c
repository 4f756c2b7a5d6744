/* The one rule for the public structs that start with `size_t size` (include/wavelight.h,
 * "Structs with a size"): any size from the struct's first version up to the library's own is
 * taken; inputs past the caller's size keep their defaults, outputs past it are not written. */
#include <string.h>

#include "core/wl_internal.h"

static wl_result check_size(wl_context ctx, const char *what, const char *type, size_t size,
                            size_t full, size_t min)
{
    if (size < min)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: size is %zu, but even the first %s had %zu bytes: set size = "
                       "sizeof(%s) (its _DEFAULT initializer does)", what, size, type, min, type);
    if (size > full)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: size is %zu, larger than any %s this library knows (%zu bytes): the "
                       "caller was built against a newer wavelight.h than this library (%s)",
                       what, size, type, full, wl_version_string());
    return WL_OK;
}

wl_result wl_options_copy(wl_context ctx, const char *what, const char *type, void *dst,
                          size_t dst_size, size_t min_size, const void *src)
{
    if (!src) return WL_OK;
    size_t size;
    memcpy(&size, src, sizeof size);
    WL_CHECK(check_size(ctx, what, type, size, dst_size, min_size));
    memcpy((char *)dst + sizeof size, (const char *)src + sizeof size, size - sizeof size);
    return WL_OK;
}

wl_result wl_options_check(wl_context ctx, const char *what, const char *type, const void *out,
                           size_t full_size, size_t min_size)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s is NULL", what);
    size_t size;
    memcpy(&size, out, sizeof size);
    return check_size(ctx, what, type, size, full_size, min_size);
}

void wl_options_store(void *out, const void *full)
{
    size_t size;
    memcpy(&size, out, sizeof size);
    memcpy((char *)out + sizeof size, (const char *)full + sizeof size, size - sizeof size);
}
