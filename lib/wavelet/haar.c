/* Haar wavelets on the device: plans the tile passes of kernels/wavelet/haar.cl, owns its
 * per-context low-pass scratch images (a wl_module_state slot), validates arguments, and provides
 * the host-memory, wl_buffer and internal cl_mem entry points plus wl_haar_support_area. */
#include <stdint.h>
#include <stdlib.h>

#include "core/wl_internal.h"

/* Levels per pass: a tile of 2^3 x 2^3 keeps 64 floats in registers (no spills on GPUs) and
 * needs only ceil(log2 n / 3) launches: two for n = 64, three for n = 512. */
#define WL_HAAR_MAX_LEVELS 3
#define WL_HAAR_MAX_PASSES 4

static const char *const fwd_names[WL_HAAR_MAX_LEVELS + 1] = {"wl_haar_fwd1", "wl_haar_fwd2",
                                                               "wl_haar_fwd4", "wl_haar_fwd8"};
static const char *const inv_names[WL_HAAR_MAX_LEVELS + 1] = {"wl_haar_inv1", "wl_haar_inv2",
                                                               "wl_haar_inv4", "wl_haar_inv8"};

/* Levels done by each forward pass, finest first; the inverse runs the list backwards. Full
 * passes come first so that the pass over the whole signal (the one that costs bandwidth) does
 * the most levels. */
static unsigned plan_passes(unsigned n, unsigned levels[WL_HAAR_MAX_PASSES])
{
    unsigned k = wl_log2u(n);
    if (k == 0) {
        levels[0] = 0; /* n = 1: a strided copy */
        return 1;
    }
    unsigned passes = 0;
    while (k > 0) {
        unsigned l = k < WL_HAAR_MAX_LEVELS ? k : WL_HAAR_MAX_LEVELS;
        levels[passes++] = l;
        k -= l;
    }
    return passes;
}

/* What the Haar keeps per context: the ping-pong low-pass images between passes. */
typedef struct haar_state {
    cl_mem scratch[2];
} haar_state;

static void haar_state_destroy(wl_context ctx, void *state)
{
    (void)ctx;
    haar_state *h = state;
    for (int i = 0; i < 2; i++) wl_mem_free(h->scratch[i]);
}

static const wl_module_desc haar_module = {"Haar scratch", sizeof(haar_state), haar_state_destroy};

/* Grows ctx's scratch image i to at least need[i] bytes and returns the images in scratch; the
 * queue is in order, so a buffer released here outlives the kernels already queued on it
 * (OpenCL defers the release). */
static wl_result ensure_scratch(wl_context ctx, const size_t need[2], cl_mem scratch[2])
{
    void *state;
    WL_CHECK(wl_module_state(ctx, &haar_module, &state));
    haar_state *h = state;
    for (int i = 0; i < 2; i++) {
        if (need[i] == 0 || wl_mem_size(h->scratch[i]) >= need[i]) continue;
        wl_mem_free(h->scratch[i]);
        h->scratch[i] = NULL;
        WL_CHECK(wl_mem_alloc(ctx, need[i], &h->scratch[i]));
    }
    scratch[0] = h->scratch[0];
    scratch[1] = h->scratch[1];
    return WL_OK;
}

/* a * b + c without wrapping; returns 0 on overflow. */
static int mul_add(size_t a, size_t b, size_t c, size_t *out)
{
    if (b && a > (SIZE_MAX - c) / b) return 0;
    *out = a * b + c;
    return 1;
}

/* Checks a strided signal set of `count` signals (element e of signal s at s sig + e elem) fits
 * in buffer m; writing = 1 also demands that no two elements share a float. */
static wl_result check_strided(wl_context ctx, const char *fn, const char *what, cl_mem m,
                               unsigned n, size_t count, size_t sig, size_t elem, int writing)
{
    size_t elems = (size_t)WL_FACES * n * n;
    if (!m) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: %s buffer is NULL", fn, what);
    if (elem == 0)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: %s element stride is 0", fn, what);
    size_t last = 0, floats = 0;
    if (!mul_add(count - 1, sig, 0, &last) || !mul_add(elems - 1, elem, last, &last) ||
        !mul_add(last, 1, 1, &floats) || floats > SIZE_MAX / sizeof(float))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: %zu signals of 6x%ux%u with strides %zu, %zu overflow the address "
                       "space", fn, count, n, n, sig, elem);
    if (writing && count > 1) {
        int blocked = sig >= (elems - 1) * elem + 1;
        int interleaved = sig >= 1 && sig <= elem / count;
        if (!blocked && !interleaved)
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                           "%s: %s strides %zu (signal) and %zu (element) make signals overlap",
                           fn, what, sig, elem);
    }
    size_t have = wl_mem_size(m);
    if (have < floats * sizeof(float))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: %s buffer holds %zu bytes, %zu signals of 6x%ux%u need %zu", fn, what,
                       have, count, n, n, floats * sizeof(float));
    return WL_OK;
}

/* Common checks; returns WL_OK with *skip set when there is nothing to do (count 0). */
static wl_result check_transform(wl_context ctx, const char *fn, unsigned n, size_t count,
                                 cl_mem in, cl_mem out)
{
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (n == 0 || n > WL_CUBE_MAX || (n & (n - 1)))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: cube size %u is not a power of two between 1 and %d", fn, n,
                       WL_CUBE_MAX);
    if (count == 0) return WL_OK;
    if (in && in == out)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: input and output are the same buffer (the transform is out of place)",
                       fn);
    /* Work-items are indexed in 32 bits; the first pass has count 6 (n/8)^2 of them (count 6 for
     * n = 1), far beyond any device's memory before it overflows. */
    if (count > UINT32_MAX / WL_FACES)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED, "%s: %zu signals in one call exceed %u", fn,
                       count, (unsigned)(UINT32_MAX / WL_FACES));
    return WL_OK;
}

static size_t scratch_bytes(size_t count, unsigned m)
{
    return count * WL_FACES * (size_t)m * m * sizeof(float);
}

wl_result wl_haar_forward_mem(wl_context ctx, unsigned n, size_t count, cl_mem in,
                              size_t in_signal_stride, size_t in_elem_stride, cl_mem out)
{
    static const char fn[] = "wl_haar_forward";
    WL_CHECK(check_transform(ctx, fn, n, count, in, out));
    if (count == 0) return WL_OK;
    WL_CHECK(check_strided(ctx, fn, "input", in, n, count, in_signal_stride, in_elem_stride, 0));
    WL_CHECK(check_strided(ctx, fn, "output", out, n, count, (size_t)WL_FACES * n * n, 1, 1));

    /* Contiguous input (transport rows) starts with the two-level strip kernel, the pass that
     * moves the whole batch; interleaved input (lighting) and the small low-pass images that
     * follow use tiles, which need fewer launches. */
    int strip = in_elem_stride == 1 && n >= 8;
    unsigned levels[WL_HAAR_MAX_PASSES + 1];
    unsigned passes = 0;
    if (strip) levels[passes++] = 2;
    passes += plan_passes(strip ? n >> 2 : n, levels + passes);
    size_t need[2] = {0, 0};
    unsigned m = n;
    for (unsigned p = 0; p + 1 < passes; p++) {
        m >>= levels[p];
        size_t b = scratch_bytes(count, m);
        if (b > need[p % 2]) need[p % 2] = b;
    }
    cl_mem scratch[2];
    WL_CHECK(ensure_scratch(ctx, need, scratch));

    cl_uint cn = n;
    m = n;
    for (unsigned p = 0; p < passes; p++) {
        cl_kernel k;
        int use_strip = strip && p == 0;
        const char *name = use_strip ? "wl_haar_fwd_strip4" : fwd_names[levels[p]];
        WL_CHECK(wl_get_kernel(ctx, "haar", name, &k));
        unsigned mo = m >> levels[p];
        cl_mem src = p == 0 ? in : scratch[(p - 1) % 2];
        cl_ulong src_sig = p == 0 ? in_signal_stride : (cl_ulong)WL_FACES * m * m;
        cl_ulong src_elem = p == 0 ? in_elem_stride : 1;
        int last = p + 1 == passes;
        cl_mem dst = last ? out : scratch[p % 2];
        cl_ulong dst_sig = last ? (cl_ulong)WL_FACES * n * n : (cl_ulong)WL_FACES * mo * mo;
        cl_ulong dst_face = last ? (cl_ulong)n * n : (cl_ulong)mo * mo;
        cl_uint dst_row = last ? n : mo;
        cl_uint cm = m, lt = wl_log2u(mo);
        /* Tiles: one work-item per output texel; strip: one per four input rows of a face. */
        cl_uint tiles = (cl_uint)(count * WL_FACES * (use_strip ? m / 4 : mo * mo));
        WL_CHECK(wl_set_args(ctx, k, name, 12, sizeof(cl_mem), &src, sizeof src_sig, &src_sig,
                             sizeof src_elem, &src_elem, sizeof cm, &cm, sizeof(cl_mem), &out,
                             sizeof cn, &cn, sizeof(cl_mem), &dst, sizeof dst_sig, &dst_sig,
                             sizeof dst_face, &dst_face, sizeof dst_row, &dst_row, sizeof lt, &lt,
                             sizeof tiles, &tiles));
        WL_CHECK(wl_launch_1d(ctx, k, tiles, 0));
        m = mo;
    }
    return WL_OK;
}

wl_result wl_haar_inverse_mem(wl_context ctx, unsigned n, size_t count, cl_mem in, cl_mem out,
                              size_t out_signal_stride, size_t out_elem_stride)
{
    static const char fn[] = "wl_haar_inverse";
    WL_CHECK(check_transform(ctx, fn, n, count, in, out));
    if (count == 0) return WL_OK;
    WL_CHECK(check_strided(ctx, fn, "input", in, n, count, (size_t)WL_FACES * n * n, 1, 0));
    WL_CHECK(check_strided(ctx, fn, "output", out, n, count, out_signal_stride, out_elem_stride, 1));

    unsigned levels[WL_HAAR_MAX_PASSES];
    unsigned passes = plan_passes(n, levels);
    /* size[p]: the image forward pass p reads, which inverse pass p writes. */
    unsigned size[WL_HAAR_MAX_PASSES + 1];
    size[0] = n;
    for (unsigned p = 0; p < passes; p++) size[p + 1] = size[p] >> levels[p];
    size_t need[2] = {0, 0};
    for (unsigned p = 1; p < passes; p++) {
        size_t b = scratch_bytes(count, size[p]);
        if (b > need[(p - 1) % 2]) need[(p - 1) % 2] = b;
    }
    cl_mem scratch[2];
    WL_CHECK(ensure_scratch(ctx, need, scratch));

    cl_uint cn = n;
    for (unsigned p = passes; p-- > 0;) {
        cl_kernel k;
        const char *name = inv_names[levels[p]];
        WL_CHECK(wl_get_kernel(ctx, "haar", name, &k));
        unsigned m = size[p], mi = size[p + 1];
        int coarsest = p + 1 == passes, finest = p == 0;
        cl_mem lo = coarsest ? in : scratch[p % 2];
        cl_ulong lo_sig = coarsest ? (cl_ulong)WL_FACES * n * n : (cl_ulong)WL_FACES * mi * mi;
        cl_ulong lo_face = coarsest ? (cl_ulong)n * n : (cl_ulong)mi * mi;
        cl_uint lo_row = coarsest ? n : mi;
        cl_mem dst = finest ? out : scratch[(p - 1) % 2];
        cl_ulong dst_sig = finest ? out_signal_stride : (cl_ulong)WL_FACES * m * m;
        cl_ulong dst_elem = finest ? out_elem_stride : 1;
        cl_uint cm = m, lt = wl_log2u(mi);
        cl_uint tiles = (cl_uint)(count * WL_FACES * mi * mi);
        WL_CHECK(wl_set_args(ctx, k, name, 12, sizeof(cl_mem), &lo, sizeof lo_sig, &lo_sig,
                             sizeof lo_face, &lo_face, sizeof lo_row, &lo_row, sizeof(cl_mem), &in,
                             sizeof cn, &cn, sizeof(cl_mem), &dst, sizeof dst_sig, &dst_sig,
                             sizeof dst_elem, &dst_elem, sizeof cm, &cm, sizeof lt, &lt,
                             sizeof tiles, &tiles));
        WL_CHECK(wl_launch_1d(ctx, k, tiles, 0));
    }
    return WL_OK;
}

/* ---- Public entry points -------------------------------------------------------------------- */

static wl_result check_buffers(wl_context ctx, const char *fn, wl_buffer in, wl_buffer out)
{
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (!in || !out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: buffer is NULL", fn);
    if (in->ctx != ctx || out->ctx != ctx)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: buffer belongs to another context", fn);
    return WL_OK;
}

wl_result wl_haar_forward_buffer(wl_context ctx, unsigned n, size_t count, wl_buffer in,
                                 wl_buffer out)
{
    WL_CHECK(check_buffers(ctx, "wl_haar_forward_buffer", in, out));
    return wl_haar_forward_mem(ctx, n, count, in->mem, (size_t)WL_FACES * n * n, 1, out->mem);
}

wl_result wl_haar_inverse_buffer(wl_context ctx, unsigned n, size_t count, wl_buffer in,
                                 wl_buffer out)
{
    WL_CHECK(check_buffers(ctx, "wl_haar_inverse_buffer", in, out));
    return wl_haar_inverse_mem(ctx, n, count, in->mem, out->mem, (size_t)WL_FACES * n * n, 1);
}

/* Host memory: one upload, the device transform out of place, one blocking download. */
static wl_result host_transform(wl_context ctx, const char *fn, unsigned n, size_t count,
                                float *signals, int inverse)
{
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    WL_CHECK(check_transform(ctx, fn, n, count, NULL, NULL));
    if (count == 0) return WL_OK;
    if (!signals) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: signals is NULL", fn);
    size_t elems = (size_t)WL_FACES * n * n;
    if (count > SIZE_MAX / sizeof(float) / elems)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: %zu signals overflow size_t", fn, count);
    size_t bytes = count * elems * sizeof(float);
    cl_mem a = NULL, b = NULL;
    wl_result r = wl_mem_alloc(ctx, bytes, &a);
    if (r == WL_OK) r = wl_mem_alloc(ctx, bytes, &b);
    if (r == WL_OK) r = wl_mem_write(ctx, a, 0, bytes, signals);
    if (r == WL_OK)
        r = inverse ? wl_haar_inverse_mem(ctx, n, count, a, b, elems, 1)
                    : wl_haar_forward_mem(ctx, n, count, a, elems, 1, b);
    if (r == WL_OK) r = wl_mem_read(ctx, b, 0, bytes, signals);
    wl_mem_free(a);
    wl_mem_free(b);
    return r;
}

wl_result wl_haar_forward(wl_context ctx, unsigned n, size_t count, float *signals)
{
    return host_transform(ctx, "wl_haar_forward", n, count, signals, 0);
}

wl_result wl_haar_inverse(wl_context ctx, unsigned n, size_t count, float *signals)
{
    return host_transform(ctx, "wl_haar_inverse", n, count, signals, 1);
}

double wl_haar_support_area(unsigned n, uint32_t index)
{
    if (n == 0 || n > WL_CUBE_MAX || (n & (n - 1))) return 0.0;
    uint32_t face_size = n * n;
    if (index >= WL_FACES * face_size) return 0.0;
    uint32_t local = index % face_size, y = local / n, x = local % n;
    uint32_t c = x > y ? x : y;
    if (c == 0) return 1.0;
    /* Band size h is the largest power of two <= max(x, y); such a coefficient spans n/h
     * texels per side. */
    uint32_t h = 1;
    while (h * 2 <= c) h *= 2;
    return 1.0 / ((double)h * (double)h);
}
