/* Non-linear approximation of lighting: the wl_lighting pipeline object (upload, forward Haar,
 * the launches of kernels/wavelet/select.cl), the one-shot wl_light_select, the scheme names, and the
 * sparse-to-cubemap reconstruction. The linear-wavelet scheme (a fixed coarse set) goes through
 * the same pipeline, so the relighting product reads every scheme's selection alike. */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "core/wl_internal.h"

/* The kernel takes the scheme as the public enum's value (WL_SEL_* of kernels/wl_contract.h). */
_Static_assert(WL_SEL_MAGNITUDE == WL_SELECT_MAGNITUDE && WL_SEL_TRANSPORT == WL_SELECT_TRANSPORT &&
                   WL_SEL_AREA == WL_SELECT_AREA,
               "kernels/wl_contract.h and wl_select_scheme disagree");
#define SEL_MIN_PER_GROUP 2048 /* below this a group's fixed costs (histogram, decide) dominate */
#define SEL_MAX_GROUPS 256

struct wl_lighting_t {
    wl_context ctx; /* retained */
    unsigned n;
    size_t total;   /* 6 n^2 */
    unsigned groups;
    cl_mem texels;  /* interleaved RGB, 3 total floats */
    cl_mem coef;    /* planar [3][total] */
    cl_mem weights; /* total floats */
    cl_mem keys;    /* total uints */
    cl_mem hist;    /* [WL_SEL_PASSES][groups][WL_SEL_BINS] */
    cl_mem state;   /* [WL_SEL_PASSES + 1][4]: prefix, mask, remaining */
    cl_mem totals;  /* [groups][2] */
    cl_mem out_index;
    cl_mem out_rgb;
    cl_mem linear_index; /* WL_SELECT_LINEAR: the linear_count coarsest indices, ascending */
    size_t linear_count; /* valid when linear_index is allocated */
    int has_env;
    int has_weights;
    int selected;   /* a selection is queued or done for the current environment */
    size_t count;   /* its size */
};

static const char *const scheme_names[] = {"magnitude", "transport", "area", "linear"};

const char *wl_select_scheme_name(wl_select_scheme s)
{
    if ((unsigned)s < sizeof scheme_names / sizeof scheme_names[0]) return scheme_names[s];
    return "unknown";
}

wl_result wl_select_scheme_parse(const char *name, wl_select_scheme *out)
{
    if (!name || !out)
        return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_select_scheme_parse: NULL argument");
    for (unsigned i = 0; i < sizeof scheme_names / sizeof scheme_names[0]; i++)
        if (strcasecmp(name, scheme_names[i]) == 0) {
            *out = (wl_select_scheme)i;
            return WL_OK;
        }
    return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT,
                   "unknown selection scheme \"%s\" (expected magnitude, transport, area or linear)",
                   name);
}

void wl_sparse_light_free(wl_sparse_light *s)
{
    if (!s) return;
    free(s->index);
    free(s->rgb);
    memset(s, 0, sizeof *s);
}

/* Enough groups to fill the device's compute units a few times over, each big enough to
 * amortize its histogram; a fixed function of (N, device), never of the group size. */
static unsigned choose_groups(wl_context ctx, size_t total)
{
    size_t by_size = total / SEL_MIN_PER_GROUP;
    size_t by_device = 4 * (size_t)(ctx->desc.compute_units ? ctx->desc.compute_units : 1);
    size_t g = by_size < by_device ? by_size : by_device;
    if (g > SEL_MAX_GROUPS) g = SEL_MAX_GROUPS;
    return g ? (unsigned)g : 1u;
}

/* Group size of the per-group kernels (histogram, count, emit). A CPU runs a group in one thread,
 * so more work-items only add local atomics and longer scans: one, unless a test forces the size
 * through WAVELIGHT_LOCAL_SIZE. Results never depend on it. */
static size_t group_local(wl_context ctx, cl_kernel k)
{
    if (ctx->desc.is_cpu && !getenv("WAVELIGHT_LOCAL_SIZE")) return 1;
    size_t local = wl_kernel_group_size(ctx, k);
    return local < WL_SEL_MAX_LOCAL ? local : WL_SEL_MAX_LOCAL;
}

void wl_lighting_release(wl_lighting l)
{
    if (!l) return;
    cl_mem *mems[] = {&l->texels, &l->coef, &l->weights, &l->keys, &l->hist,
                      &l->state, &l->totals, &l->out_index, &l->out_rgb, &l->linear_index};
    for (size_t i = 0; i < sizeof mems / sizeof mems[0]; i++) wl_mem_free(*mems[i]);
    wl_context_release(l->ctx);
    free(l);
}

wl_result wl_lighting_create(wl_context ctx, unsigned n, wl_lighting *out)
{
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_lighting_create: out is NULL");
    *out = NULL;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_lighting_create: ctx is NULL");
    WL_CHECK(wl_check_cube_size(ctx, n));
    wl_lighting l = calloc(1, sizeof *l);
    if (!l) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    wl_context_retain(ctx);
    l->ctx = ctx;
    l->n = n;
    l->total = (size_t)WL_FACES * n * n;
    l->groups = choose_groups(ctx, l->total);
    size_t t = l->total;
    struct {
        cl_mem *mem;
        size_t bytes;
    } allocs[] = {
        {&l->texels, 3 * t * sizeof(float)},
        {&l->coef, 3 * t * sizeof(float)},
        {&l->weights, t * sizeof(float)},
        {&l->keys, t * sizeof(cl_uint)},
        {&l->hist, (size_t)WL_SEL_PASSES * l->groups * WL_SEL_BINS * sizeof(cl_uint)},
        {&l->state, (WL_SEL_PASSES + 1) * 4 * sizeof(cl_uint)},
        {&l->totals, (size_t)l->groups * 2 * sizeof(cl_uint)},
        {&l->out_index, t * sizeof(cl_uint)},
        {&l->out_rgb, 3 * t * sizeof(float)},
    };
    for (size_t i = 0; i < sizeof allocs / sizeof allocs[0]; i++) {
        wl_result r = wl_mem_alloc(ctx, allocs[i].bytes, allocs[i].mem);
        if (r != WL_OK) {
            wl_lighting_release(l);
            return r;
        }
    }
    *out = l;
    return WL_OK;
}

wl_result wl_lighting_set_env(wl_lighting l, wl_cubemap env)
{
    if (!l) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_lighting_set_env: lighting is NULL");
    wl_context ctx = l->ctx;
    if (!env) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_lighting_set_env: env is NULL");
    if (wl_cubemap_size(env) != l->n)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "wl_lighting_set_env: the cubemap is %u^2 but the lighting was created for %u^2",
                       wl_cubemap_size(env), l->n);
    const float *data = wl_cubemap_data(env);
    if (!data) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_lighting_set_env: env has no data");
    /* The old selection no longer describes this environment. */
    l->selected = 0;
    l->has_env = 0;
    WL_CHECK(wl_mem_write(ctx, l->texels, 0, 3 * l->total * sizeof(float), data));
    WL_CHECK(wl_haar_forward_mem(ctx, l->n, 3, l->texels, 1, 3, l->coef));
    l->has_env = 1;
    return WL_OK;
}

/* A validation pass costs as much as the upload; bad weights would silently reorder ties. */
static wl_result check_weights(wl_context ctx, const char *fn, const float *w, size_t total)
{
    for (size_t i = 0; i < total; i++)
        if (!(w[i] >= 0.0f) || isinf(w[i]))
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                           "%s: weights[%zu] = %g; transport weights must be finite and >= 0", fn,
                           i, (double)w[i]);
    return WL_OK;
}

static wl_result check_select_args(wl_context ctx, const char *fn, wl_select_scheme scheme,
                                   const float *weights, int have_cached_weights)
{
    if ((unsigned)scheme > WL_SELECT_LINEAR)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: unknown selection scheme %d (expected WL_SELECT_MAGNITUDE, "
                       "WL_SELECT_TRANSPORT, WL_SELECT_AREA or WL_SELECT_LINEAR)", fn, (int)scheme);
    if (scheme == WL_SELECT_TRANSPORT && !weights && !have_cached_weights)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: the transport scheme needs weights (6 n^2 transport importances)", fn);
    if (scheme != WL_SELECT_TRANSPORT && weights)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: weights are only used by the transport scheme; pass NULL for %s", fn,
                       wl_select_scheme_name(scheme));
    return WL_OK;
}

/* The linear-wavelet set of `count` terms on the device, computed on the host once per count:
 * ranks 0 .. count - 1 of wl_haar_linear_index, in ascending index order. */
static wl_result linear_set(wl_lighting l, size_t count)
{
    wl_context ctx = l->ctx;
    if (l->linear_index && l->linear_count == count) return WL_OK;
    if (!l->linear_index) WL_CHECK(wl_mem_alloc(ctx, l->total * sizeof(cl_uint), &l->linear_index));
    l->linear_count = 0;
    unsigned char *kept = calloc(l->total, 1);
    cl_uint *index = malloc(count * sizeof *index);
    wl_result r = kept && index ? WL_OK : wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    for (size_t q = 0; r == WL_OK && q < count; q++) {
        uint32_t i = 0;
        r = wl_haar_linear_index(l->n, (uint32_t)q, &i);
        if (r != WL_OK) r = wl_fail(ctx, r, "wl_lighting_select: %s", wl_last_error_message(NULL));
        else kept[i] = 1;
    }
    if (r == WL_OK) {
        size_t j = 0;
        for (size_t i = 0; i < l->total; i++)
            if (kept[i]) index[j++] = (cl_uint)i;
        r = wl_mem_write(ctx, l->linear_index, 0, count * sizeof *index, index);
    }
    if (r == WL_OK) l->linear_count = count;
    free(kept);
    free(index);
    return r;
}

wl_result wl_lighting_select(wl_lighting l, size_t k, wl_select_scheme scheme,
                             const float *weights)
{
    static const char fn[] = "wl_lighting_select";
    if (!l) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: lighting is NULL", fn);
    wl_context ctx = l->ctx;
    /* NULL weights with the transport scheme reuse the last ones uploaded. */
    WL_CHECK(check_select_args(ctx, fn, scheme, weights, l->has_weights));
    if (!l->has_env)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: no environment (wl_lighting_set_env)", fn);
    if (weights) {
        WL_CHECK(check_weights(ctx, fn, weights, l->total));
        l->has_weights = 0;
        WL_CHECK(wl_mem_write(ctx, l->weights, 0, l->total * sizeof(float), weights));
        l->has_weights = 1;
    }
    l->selected = 0;
    size_t count = k < l->total ? k : l->total;
    if (count > 0 && scheme == WL_SELECT_LINEAR) {
        WL_CHECK(linear_set(l, count));
        cl_kernel kg;
        WL_CHECK(wl_get_kernel(ctx, "select", "wl_select_gather", &kg));
        cl_uint total = (cl_uint)l->total, ck = (cl_uint)count;
        WL_CHECK(wl_set_args(ctx, kg, "wl_select_gather", 6, sizeof(cl_mem), &l->coef, sizeof total,
                             &total, sizeof(cl_mem), &l->linear_index, sizeof ck, &ck,
                             sizeof(cl_mem), &l->out_index, sizeof(cl_mem), &l->out_rgb));
        WL_CHECK(wl_launch_1d(ctx, kg, count, 0));
    } else if (count > 0) {
        cl_kernel kk, kh, kc, ke;
        WL_CHECK(wl_get_kernel(ctx, "select", "wl_select_keys", &kk));
        WL_CHECK(wl_get_kernel(ctx, "select", "wl_select_hist", &kh));
        WL_CHECK(wl_get_kernel(ctx, "select", "wl_select_count", &kc));
        WL_CHECK(wl_get_kernel(ctx, "select", "wl_select_emit", &ke));
        cl_uint n = l->n, total = (cl_uint)l->total, ck = (cl_uint)count, sch = (cl_uint)scheme;
        size_t g = l->groups;
        /* Kernels size their slices from their own group size, so each may differ. */
        size_t lh = group_local(ctx, kh), lc = group_local(ctx, kc), le = group_local(ctx, ke);
        WL_CHECK(wl_set_args(ctx, kk, "wl_select_keys", 6, sizeof(cl_mem), &l->coef,
                             sizeof(cl_mem), &l->weights, sizeof n, &n, sizeof total, &total,
                             sizeof sch, &sch, sizeof(cl_mem), &l->keys));
        WL_CHECK(wl_launch_1d(ctx, kk, l->total, 0));
        for (cl_uint pass = 0; pass < WL_SEL_PASSES; pass++) {
            WL_CHECK(wl_set_args(ctx, kh, "wl_select_hist", 6, sizeof(cl_mem), &l->keys,
                                 sizeof total, &total, sizeof ck, &ck, sizeof pass, &pass,
                                 sizeof(cl_mem), &l->hist, sizeof(cl_mem), &l->state));
            WL_CHECK(wl_launch_1d(ctx, kh, g * lh, lh));
        }
        WL_CHECK(wl_set_args(ctx, kc, "wl_select_count", 6, sizeof(cl_mem), &l->keys,
                             sizeof total, &total, sizeof ck, &ck, sizeof(cl_mem), &l->hist,
                             sizeof(cl_mem), &l->state, sizeof(cl_mem), &l->totals));
        WL_CHECK(wl_launch_1d(ctx, kc, g * lc, lc));
        WL_CHECK(wl_set_args(ctx, ke, "wl_select_emit", 7, sizeof(cl_mem), &l->coef,
                             sizeof(cl_mem), &l->keys, sizeof total, &total, sizeof(cl_mem),
                             &l->state, sizeof(cl_mem), &l->totals, sizeof(cl_mem), &l->out_index,
                             sizeof(cl_mem), &l->out_rgb));
        WL_CHECK(wl_launch_1d(ctx, ke, g * le, le));
    }
    l->count = count;
    l->selected = 1;
    return WL_OK;
}

wl_result wl_lighting_get(wl_lighting l, wl_sparse_light *out)
{
    static const char fn[] = "wl_lighting_get";
    if (!out) return wl_fail(l ? l->ctx : NULL, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    memset(out, 0, sizeof *out);
    if (!l) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: lighting is NULL", fn);
    wl_context ctx = l->ctx;
    if (!l->selected)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: nothing selected for the current environment (wl_lighting_select)", fn);
    wl_sparse_light s = {l->count, NULL, NULL};
    if (s.count) {
        s.index = malloc(s.count * sizeof *s.index);
        s.rgb = malloc(3 * s.count * sizeof *s.rgb);
        if (!s.index || !s.rgb) {
            wl_sparse_light_free(&s);
            return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "%s: out of host memory", fn);
        }
        wl_result r = wl_mem_read(ctx, l->out_index, 0, s.count * sizeof *s.index, s.index);
        if (r == WL_OK) r = wl_mem_read(ctx, l->out_rgb, 0, 3 * s.count * sizeof *s.rgb, s.rgb);
        if (r != WL_OK) {
            wl_sparse_light_free(&s);
            return r;
        }
    }
    *out = s;
    return WL_OK;
}

wl_result wl_lighting_device_selection(wl_lighting l, cl_mem *index, cl_mem *rgb, size_t *count)
{
    if (!l || !index || !rgb || !count)
        return wl_fail(l ? l->ctx : NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_lighting_device_selection: NULL argument");
    if (!l->selected)
        return wl_fail(l->ctx, WL_ERROR_INVALID_ARGUMENT,
                       "nothing selected for the current environment (wl_lighting_select)");
    *index = l->out_index;
    *rgb = l->out_rgb;
    *count = l->count;
    return WL_OK;
}

wl_context wl_lighting_context(wl_lighting l) { return l ? l->ctx : NULL; }
unsigned wl_lighting_cube_size(wl_lighting l) { return l ? l->n : 0; }

wl_result wl_light_select(wl_context ctx, wl_cubemap env, size_t k, wl_select_scheme scheme,
                          const float *weights, wl_sparse_light *out)
{
    static const char fn[] = "wl_light_select";
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    memset(out, 0, sizeof *out);
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (!env) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: env is NULL", fn);
    /* Argument errors before any device work. */
    WL_CHECK(check_select_args(ctx, fn, scheme, weights, 0));
    wl_lighting l = NULL;
    WL_CHECK(wl_lighting_create(ctx, wl_cubemap_size(env), &l));
    wl_result r = wl_lighting_set_env(l, env);
    if (r == WL_OK) r = wl_lighting_select(l, k, scheme, weights);
    if (r == WL_OK) r = wl_lighting_get(l, out);
    wl_lighting_release(l);
    return r;
}

wl_result wl_light_reconstruct(wl_context ctx, const wl_sparse_light *s, unsigned n,
                               wl_cubemap *out)
{
    static const char fn[] = "wl_light_reconstruct";
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    *out = NULL;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (!s) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: sparse light is NULL", fn);
    WL_CHECK(wl_check_cube_size(ctx, n));
    size_t total = (size_t)WL_FACES * n * n;
    if (s->count > total)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: %zu coefficients, but a %u^2 cubemap has only %zu", fn, s->count, n,
                       total);
    if (s->count && (!s->index || !s->rgb))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: index or rgb is NULL", fn);
    for (size_t j = 0; j < s->count; j++) {
        if (s->index[j] >= total)
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                           "%s: index[%zu] = %u is outside the %zu coefficients", fn, j,
                           (unsigned)s->index[j], total);
        if (j > 0 && s->index[j] <= s->index[j - 1])
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                           "%s: indices must ascend strictly (index[%zu] = %u after %u)", fn, j,
                           (unsigned)s->index[j], (unsigned)s->index[j - 1]);
    }

    cl_kernel k;
    WL_CHECK(wl_get_kernel(ctx, "select", "wl_select_scatter", &k));
    wl_cubemap cube = NULL;
    WL_CHECK(wl_cubemap_create(ctx, n, &cube));
    cl_mem planar = NULL, texels = NULL, idx = NULL, rgb = NULL;
    wl_result r = wl_mem_alloc(ctx, 3 * total * sizeof(float), &planar);
    if (r == WL_OK) r = wl_mem_alloc(ctx, 3 * total * sizeof(float), &texels);
    if (r == WL_OK) r = wl_mem_alloc(ctx, s->count * sizeof(cl_uint), &idx);
    if (r == WL_OK) r = wl_mem_alloc(ctx, 3 * s->count * sizeof(float), &rgb);
    if (r == WL_OK) {
        float zero = 0.0f;
        cl_int err = clEnqueueFillBuffer(ctx->queue, planar, &zero, sizeof zero, 0,
                                         3 * total * sizeof(float), 0, NULL, NULL);
        if (err != CL_SUCCESS) r = wl_cl_fail(ctx, err, "clEnqueueFillBuffer");
    }
    if (r == WL_OK) r = wl_mem_write(ctx, idx, 0, s->count * sizeof(cl_uint), s->index);
    if (r == WL_OK) r = wl_mem_write(ctx, rgb, 0, 3 * s->count * sizeof(float), s->rgb);
    cl_uint count = (cl_uint)s->count, ct = (cl_uint)total;
    if (r == WL_OK)
        r = wl_set_args(ctx, k, "wl_select_scatter", 5, sizeof(cl_mem), &idx, sizeof(cl_mem), &rgb,
                        sizeof count, &count, sizeof ct, &ct, sizeof(cl_mem), &planar);
    if (r == WL_OK) r = wl_launch_1d(ctx, k, s->count, 0);
    if (r == WL_OK) r = wl_haar_inverse_mem(ctx, n, 3, planar, texels, 1, 3);
    if (r == WL_OK) r = wl_mem_read(ctx, texels, 0, 3 * total * sizeof(float), wl_cubemap_data(cube));
    wl_mem_free(planar);
    wl_mem_free(texels);
    wl_mem_free(idx);
    wl_mem_free(rgb);
    if (r != WL_OK) {
        wl_cubemap_release(cube);
        return r;
    }
    *out = cube;
    return WL_OK;
}
