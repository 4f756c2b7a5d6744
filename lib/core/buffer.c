/* Device buffers: the public wl_buffer handle and the cl_mem helpers the modules share. */
#include <stdlib.h>

#include "core/wl_internal.h"

wl_result wl_mem_alloc(wl_context ctx, size_t bytes, cl_mem *out)
{
    *out = NULL;
    if (bytes == 0) bytes = 4; /* OpenCL refuses empty buffers; callers never read past size */
    if (bytes > ctx->desc.global_mem_bytes)
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY,
                       "device buffer of %zu bytes exceeds the device's %llu bytes", bytes,
                       (unsigned long long)ctx->desc.global_mem_bytes);
    cl_int err;
    *out = clCreateBuffer(ctx->cl, CL_MEM_READ_WRITE, bytes, NULL, &err);
    if (err != CL_SUCCESS) return wl_cl_fail(ctx, err, "clCreateBuffer");
    return WL_OK;
}

wl_result wl_mem_write(wl_context ctx, cl_mem m, size_t offset, size_t bytes, const void *src)
{
    if (bytes == 0) return WL_OK;
    WL_CL_CHECK(ctx, clEnqueueWriteBuffer(ctx->queue, m, CL_TRUE, offset, bytes, src, 0, NULL, NULL));
    return WL_OK;
}

wl_result wl_mem_read(wl_context ctx, cl_mem m, size_t offset, size_t bytes, void *dst)
{
    if (bytes == 0) return WL_OK;
    WL_CL_CHECK(ctx, clEnqueueReadBuffer(ctx->queue, m, CL_TRUE, offset, bytes, dst, 0, NULL, NULL));
    return WL_OK;
}

void wl_mem_free(cl_mem m)
{
    if (m) clReleaseMemObject(m);
}

size_t wl_mem_size(cl_mem m)
{
    size_t size = 0;
    if (m && clGetMemObjectInfo(m, CL_MEM_SIZE, sizeof size, &size, NULL) != CL_SUCCESS) size = 0;
    return size;
}

wl_result wl_buffer_create(wl_context ctx, size_t bytes, wl_buffer *out)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_buffer_create: out is NULL");
    *out = NULL;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_buffer_create: ctx is NULL");
    wl_buffer b = calloc(1, sizeof *b);
    if (!b) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_result r = wl_mem_alloc(ctx, bytes, &b->mem);
    if (r != WL_OK) {
        free(b);
        return r;
    }
    b->ctx = ctx;
    b->size = bytes;
    wl_context_retain(ctx);
    *out = b;
    return WL_OK;
}

void wl_buffer_release(wl_buffer buf)
{
    if (!buf) return;
    wl_mem_free(buf->mem);
    wl_context_release(buf->ctx);
    free(buf);
}

size_t wl_buffer_size(wl_buffer buf) { return buf ? buf->size : 0; }

static wl_result check_range(wl_buffer buf, size_t offset, size_t bytes, const void *p, const char *fn)
{
    if (!buf) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: buffer is NULL", fn);
    if (!p && bytes) return wl_fail(buf->ctx, WL_ERROR_INVALID_ARGUMENT, "%s: pointer is NULL", fn);
    if (offset > buf->size || bytes > buf->size - offset)
        return wl_fail(buf->ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: range [%zu, %zu) is outside the buffer of %zu bytes", fn, offset,
                       offset + bytes, buf->size);
    return WL_OK;
}

wl_result wl_buffer_write(wl_buffer buf, size_t offset, size_t bytes, const void *src)
{
    WL_CHECK(check_range(buf, offset, bytes, src, "wl_buffer_write"));
    return wl_mem_write(buf->ctx, buf->mem, offset, bytes, src);
}

wl_result wl_buffer_read(wl_buffer buf, size_t offset, size_t bytes, void *dst)
{
    WL_CHECK(check_range(buf, offset, bytes, dst, "wl_buffer_read"));
    return wl_mem_read(buf->ctx, buf->mem, offset, bytes, dst);
}
