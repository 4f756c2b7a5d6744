/* The C API contract: versions, result names, context creation and its errors, device
 * buffers and their bounds, the one rule for structs with a size, and that failures leave a
 * message instead of crashing. */
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "test_capture.h"
#include "wl_test.h"

static void test_version(void)
{
    CHECK(wl_version_number() == WL_VERSION_NUMBER);
    char expect[32];
    snprintf(expect, sizeof expect, "%d.%d.%d", WL_VERSION_MAJOR, WL_VERSION_MINOR, WL_VERSION_PATCH);
    CHECK(strcmp(wl_version_string(), expect) == 0);
}

static void test_result_names(void)
{
    CHECK(strcmp(wl_result_name(WL_OK), "WL_OK") == 0);
    CHECK(strcmp(wl_result_name(WL_ERROR_IO), "WL_ERROR_IO") == 0);
    CHECK(strcmp(wl_result_name(12345), "WL_ERROR_UNKNOWN") == 0);
    for (wl_result r = 0; r <= WL_ERROR_UNSUPPORTED; r++) CHECK(strcmp(wl_result_name(r), "WL_ERROR_UNKNOWN") != 0);
}

static void test_bad_selector(void)
{
    wl_context_options opts = WL_CONTEXT_OPTIONS_DEFAULT;
    opts.device = "no-such-device-xyz";
    wl_context ctx = (wl_context)1;
    CHECK_ERR(NULL, wl_context_create(&opts, &ctx), WL_ERROR_NO_DEVICE);
    CHECK(ctx == NULL);
    CHECK(wl_last_error(NULL) == WL_ERROR_NO_DEVICE);
    CHECK(strstr(wl_last_error_message(NULL), "no-such-device-xyz") != NULL);
    CHECK(strstr(wl_last_error_message(NULL), "0:") != NULL); /* lists the devices */
    opts.device = "999";
    CHECK_ERR(NULL, wl_context_create(&opts, &ctx), WL_ERROR_NO_DEVICE);
    CHECK_ERR(NULL, wl_context_create(NULL, NULL), WL_ERROR_INVALID_ARGUMENT);
    wl_clear_error(NULL);
    CHECK(wl_last_error(NULL) == WL_OK && wl_last_error_message(NULL)[0] == 0);
}

static void test_selector_by_index_and_name(void)
{
    wl_device_desc devs[8];
    size_t count = 0;
    CHECK_OK(NULL, wl_enumerate_devices(devs, 8, &count));
    CHECK(count >= 1);
    wl_context_options opts = WL_CONTEXT_OPTIONS_DEFAULT;
    opts.device = "0";
    wl_context ctx = NULL;
    CHECK_OK(NULL, wl_context_create(&opts, &ctx));
    wl_device_desc d;
    CHECK_OK(ctx, wl_context_device(ctx, &d));
    CHECK(strcmp(d.name, devs[0].name) == 0);
    wl_context_release(ctx);
    /* A case-changed piece of the name selects the same device. */
    char piece[8] = {0};
    for (int i = 0; i < 4 && devs[0].name[i]; i++)
        piece[i] = (char)((devs[0].name[i] >= 'a' && devs[0].name[i] <= 'z') ? devs[0].name[i] - 32 : devs[0].name[i]);
    opts.device = piece;
    CHECK_OK(NULL, wl_context_create(&opts, &ctx));
    wl_context_release(ctx);
}

static void test_buffers(void)
{
    wl_context ctx = wl_test_context();
    wl_buffer b = NULL;
    CHECK_OK(ctx, wl_buffer_create(ctx, 1024, &b));
    CHECK(wl_buffer_size(b) == 1024);
    float src[256], dst[256];
    for (int i = 0; i < 256; i++) src[i] = (float)i * 0.5f;
    CHECK_OK(ctx, wl_buffer_write(b, 0, sizeof src, src));
    CHECK_OK(ctx, wl_buffer_read(b, 0, sizeof dst, dst));
    CHECK(memcmp(src, dst, sizeof src) == 0);
    CHECK_ERR(ctx, wl_buffer_read(b, 1000, 100, dst), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "outside") != NULL);
    CHECK_ERR(ctx, wl_buffer_write(b, 0, 8, NULL), WL_ERROR_INVALID_ARGUMENT);
    /* The buffer keeps the context alive after the caller releases it. */
    wl_context_release(ctx);
    CHECK_OK(NULL, wl_buffer_read(b, 0, 16, dst));
    wl_buffer_release(b);
    wl_buffer_release(NULL);
    wl_context_release(NULL);
}

static void test_huge_buffer_fails_cleanly(void)
{
    wl_context ctx = wl_test_context();
    wl_buffer b = (wl_buffer)1;
    CHECK_ERR(ctx, wl_buffer_create(ctx, (size_t)1 << 62, &b), WL_ERROR_OUT_OF_MEMORY);
    CHECK(b == NULL);
    wl_context_release(ctx);
}

static void test_bandwidth(void)
{
    wl_context ctx = wl_test_context();
    double gbps = 0;
    CHECK_OK(ctx, wl_measure_bandwidth(ctx, 1 << 20, 3, &gbps));
    CHECK(gbps > 0.01 && gbps < 1e5);
    CHECK_ERR(ctx, wl_measure_bandwidth(ctx, 1 << 20, 0, &gbps), WL_ERROR_INVALID_ARGUMENT);
    wl_context_release(ctx);
}

/* ---- Structs with a size (include/wavelight.h): older structs are taken, fields past their
 * size take defaults (inputs) or stay untouched (outputs); too small or too large is refused ---- */

/* A struct with room behind it, so that a caller can claim a newer, larger version. */
#define WL_BIGGER(type)       \
    struct {                  \
        type s;               \
        unsigned char more[64]; \
    }

/* Bytes [from, to) of p all hold b: an output the library must not have written. */
static int untouched(const void *p, size_t from, size_t to, unsigned char b)
{
    const unsigned char *c = p;
    for (size_t i = from; i < to; i++)
        if (c[i] != b) return 0;
    return 1;
}

static int refused(wl_context ctx, wl_result r, const char *type, const char *why)
{
    const char *msg = wl_last_error_message(ctx);
    return r == WL_ERROR_INVALID_ARGUMENT && strstr(msg, type) && strstr(msg, why);
}

static void test_struct_sizes_context(void)
{
    wl_context c = NULL;
    wl_context_options co = WL_CONTEXT_OPTIONS_DEFAULT;
    CHECK_OK(NULL, wl_context_create(&co, &c));
    wl_context_release(c);
    c = NULL;
    co.size = sizeof(size_t); /* less than its first version */
    CHECK(refused(NULL, wl_context_create(&co, &c), "wl_context_options", "first") && !c);
    WL_BIGGER(wl_context_options) big;
    memset(&big, 0, sizeof big);
    big.s.size = sizeof big;
    CHECK(refused(NULL, wl_context_create(&big.s, &c), "wl_context_options", "newer") && !c);
}

static void test_struct_sizes(void)
{
    char e2e[1024], tmp[1024], path[1200], wlt[1200];
    if (!wl_test_dirs(e2e, sizeof e2e, tmp, sizeof tmp, "api-tests")) {
        wl_test_failures++;
        return;
    }
    wl_context ctx = wl_test_context();

    /* wl_cubemap_load_latlong: a missing file fails after the size check, with WL_ERROR_IO. */
    snprintf(path, sizeof path, "%s/no-such-environment.exr", tmp);
    wl_cubemap cube = NULL;
    wl_env_options eo = WL_ENV_OPTIONS_DEFAULT;
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, path, 4, &eo, &cube, NULL), WL_ERROR_IO);
    eo.size = sizeof(size_t);
    CHECK(refused(ctx, wl_cubemap_load_latlong(ctx, path, 4, &eo, &cube, NULL), "wl_env_options",
                  "first"));
    WL_BIGGER(wl_env_options) ebig;
    memset(&ebig, 0, sizeof ebig);
    ebig.s.size = sizeof ebig;
    CHECK(refused(ctx, wl_cubemap_load_latlong(ctx, path, 4, &ebig.s, &cube, NULL),
                  "wl_env_options", "newer"));
    /* Its report (an output): the first version is the one with the colour fields. */
    wl_env_report er = WL_ENV_REPORT_DEFAULT;
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, path, 4, NULL, &cube, &er), WL_ERROR_IO);
    er.size = sizeof er - 1;
    CHECK(refused(ctx, wl_cubemap_load_latlong(ctx, path, 4, NULL, &cube, &er), "wl_env_report",
                  "first"));
    WL_BIGGER(wl_env_report) erbig;
    memset(&erbig, 0, sizeof erbig);
    erbig.s.size = sizeof erbig;
    CHECK(refused(ctx, wl_cubemap_load_latlong(ctx, path, 4, NULL, &cube, &erbig.s),
                  "wl_env_report", "newer"));

    /* wl_scene_load, wl_scene_get_info. */
    snprintf(path, sizeof path, "%s/plane.xml", e2e);
    wl_scene s = NULL;
    wl_scene_options so = WL_SCENE_OPTIONS_DEFAULT;
    so.size = sizeof(size_t);
    CHECK(refused(ctx, wl_scene_load(ctx, path, &so, &s), "wl_scene_options", "first") && !s);
    WL_BIGGER(wl_scene_options) sbig;
    memset(&sbig, 0, sizeof sbig);
    sbig.s.size = sizeof sbig;
    CHECK(refused(ctx, wl_scene_load(ctx, path, &sbig.s, &s), "wl_scene_options", "newer") && !s);
    so.size = sizeof so;
    CHECK_OK(ctx, wl_scene_load(ctx, path, &so, &s));
    if (!s) {
        wl_context_release(ctx);
        return;
    }
    WL_BIGGER(wl_scene_info) si;
    memset(&si, 0, sizeof si);
    si.s.size = sizeof(size_t);
    CHECK(refused(ctx, wl_scene_get_info(s, &si.s), "wl_scene_info", "first"));
    si.s.size = sizeof si;
    CHECK(refused(ctx, wl_scene_get_info(s, &si.s), "wl_scene_info", "newer"));
    si.s.size = sizeof si.s;
    CHECK_OK(ctx, wl_scene_get_info(s, &si.s));
    CHECK(si.s.size == sizeof si.s && si.s.width == 8 && si.s.height == 8);

    /* wl_reference_render. */
    float *rgb = calloc(8 * 8 * 3, sizeof *rgb);
    wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
    ro.cube = 4;
    ro.size = sizeof(size_t);
    CHECK(refused(ctx, wl_reference_render(s, &ro, rgb), "wl_reference_options", "first"));
    WL_BIGGER(wl_reference_options) rbig;
    memset(&rbig, 0, sizeof rbig);
    rbig.s = ro;
    rbig.s.size = sizeof rbig;
    CHECK(refused(ctx, wl_reference_render(s, &rbig.s, rgb), "wl_reference_options", "newer"));
    ro.size = sizeof ro;
    CHECK_OK(ctx, wl_reference_render(s, &ro, rgb));
    CHECK(rgb[0] > 0.0f);

    /* wl_precompute and wl_bench_rays: the first version had no sh_terms; what lies past the
     * caller's size (here a K that is not a square) must not be read. */
    snprintf(wlt, sizeof wlt, "%s/sizes.wlt", tmp);
    WL_BIGGER(wl_precompute_options) po;
    memset(&po, 0, sizeof po);
    wl_precompute_options pdef = WL_PRECOMPUTE_OPTIONS_DEFAULT;
    po.s = pdef;
    po.s.cube = 4;
    po.s.sh_terms = 77;
    po.s.size = sizeof po;
    CHECK(refused(ctx, wl_precompute(s, wlt, &po.s, NULL), "", "size"));
    WL_BIGGER(wl_precompute_stats) pst;
    memset(&pst, 0, sizeof pst);
    pst.s.size = sizeof pst;
    po.s.size = offsetof(wl_precompute_options, sh_terms);
    CHECK(refused(ctx, wl_precompute(s, wlt, &po.s, &pst.s), "", "size"));
    WL_BIGGER(wl_ray_bench) rb;
    memset(&rb, 0, sizeof rb);
    rb.s.size = sizeof rb;
    CHECK(refused(ctx, wl_bench_rays(s, &po.s, 1000, &rb.s), "", "size"));
    pst.s.size = sizeof pst.s;
    po.s.size = offsetof(wl_precompute_options, sh_terms) - 4; /* smaller than any version */
    CHECK(refused(ctx, wl_precompute(s, wlt, &po.s, &pst.s), "wl_precompute_options", "first"));
    po.s.size = offsetof(wl_precompute_options, sh_terms);
    pst.s.size = sizeof(size_t);
    CHECK(refused(ctx, wl_precompute(s, wlt, &po.s, &pst.s), "wl_precompute_stats", "first"));
    rb.s.size = sizeof(size_t);
    CHECK(refused(ctx, wl_bench_rays(s, &po.s, 1000, &rb.s), "wl_ray_bench", "first"));
    pst.s.size = sizeof pst.s;
    CHECK_OK(ctx, wl_precompute(s, wlt, &po.s, &pst.s));
    CHECK(pst.s.rows == 64);

    /* wl_miss_info_read: the .miss beside it; too small and too large refused. */
    char miss[1400];
    snprintf(miss, sizeof miss, "%s.miss", wlt);
    WL_BIGGER(wl_miss_info) mi;
    memset(&mi, 0, sizeof mi);
    mi.s.size = sizeof mi;
    CHECK(refused(ctx, wl_miss_info_read(ctx, miss, &mi.s), "wl_miss_info", "newer"));
    mi.s.size = sizeof(size_t);
    CHECK(refused(ctx, wl_miss_info_read(ctx, miss, &mi.s), "wl_miss_info", "first"));
    /* The first version ended at job_hash: the pattern fields past it are not written. */
    mi.s.size = offsetof(wl_miss_info, adaptive);
    mi.s.adaptive = -7;
    CHECK_OK(ctx, wl_miss_info_read(ctx, miss, &mi.s));
    CHECK(mi.s.samples == 4 && mi.s.adaptive == -7);
    mi.s.size = sizeof mi.s;
    CHECK_OK(ctx, wl_miss_info_read(ctx, miss, &mi.s));
    /* the default precompute: the adaptive pattern on its 4 x 4 grid, tolerance 0.05 */
    CHECK(mi.s.samples == 4 && mi.s.adaptive == 1 && mi.s.aa_tolerance == 0.05 &&
          mi.s.width * mi.s.height > 0);

    /* wl_transport_get_info: the first version ended at job_hash. */
    wl_transport t = NULL;
    CHECK_OK(ctx, wl_transport_load(ctx, wlt, &t));
    if (!t) {
        free(rgb);
        wl_scene_release(s);
        wl_context_release(ctx);
        return;
    }
    const size_t info_v1 = offsetof(wl_transport_info, film_width);
    WL_BIGGER(wl_transport_info) ti;
    memset(&ti, 0xab, sizeof ti);
    ti.s.size = info_v1;
    CHECK_OK(ctx, wl_transport_get_info(t, &ti.s));
    CHECK(ti.s.size == info_v1 && ti.s.n == 4 && ti.s.width == 8 && ti.s.rows == 64);
    CHECK(ti.s.camera_to_world[15] == 1.0 && ti.s.near_clip > 0.0);
    CHECK(untouched(&ti, info_v1, sizeof ti, 0xab));
    ti.s.size = info_v1 - 1;
    CHECK(refused(ctx, wl_transport_get_info(t, &ti.s), "wl_transport_info", "first"));
    ti.s.size = sizeof ti;
    CHECK(refused(ctx, wl_transport_get_info(t, &ti.s), "wl_transport_info", "newer"));
    ti.s.size = sizeof ti.s;
    CHECK_OK(ctx, wl_transport_get_info(t, &ti.s));
    CHECK(ti.s.film_width == 0 && ti.s.has_constant == 1 && ti.s.constant_radiance[0] == 1.0);
    CHECK(ti.s.camera_to_world[15] == 1.0 && ti.s.envmap_to_world[0] == 1.0);

    /* wl_relight and wl_relight_buffer: the first stats had no bytes_streamed. */
    wl_cubemap env = NULL;
    wl_lighting l = NULL;
    CHECK_OK(ctx, wl_cubemap_create(ctx, 4, &env));
    CHECK_OK(ctx, wl_lighting_create(ctx, 4, &l));
    if (env && l) {
        float *texels = wl_cubemap_data(env);
        for (size_t i = 0; i < 6 * 4 * 4 * 3; i++) texels[i] = 1.0f;
        CHECK_OK(ctx, wl_lighting_set_env(l, env));
        CHECK_OK(ctx, wl_lighting_select(l, 96, WL_SELECT_MAGNITUDE, NULL));
        const size_t stats_v1 = offsetof(wl_relight_stats, bytes_streamed);
        WL_BIGGER(wl_relight_stats) st;
        memset(&st, 0xab, sizeof st);
        st.s.size = stats_v1;
        CHECK_OK(ctx, wl_relight(t, l, NULL, rgb, &st.s));
        CHECK(st.s.size == stats_v1 && st.s.terms == 96 && untouched(&st, stats_v1, sizeof st, 0xab));
        st.s.size = sizeof(size_t);
        CHECK(refused(ctx, wl_relight(t, l, NULL, rgb, &st.s), "wl_relight_stats", "first"));
        st.s.size = sizeof st;
        CHECK(refused(ctx, wl_relight(t, l, NULL, rgb, &st.s), "wl_relight_stats", "newer"));
        st.s.size = sizeof st.s;
        CHECK_OK(ctx, wl_relight(t, l, NULL, rgb, &st.s));
        CHECK(st.s.bytes_streamed > 0);

        wl_buffer out = NULL;
        CHECK_OK(ctx, wl_buffer_create(ctx, 8 * 8 * 3 * sizeof(float), &out));
        memset(&st, 0xab, sizeof st);
        st.s.size = stats_v1;
        CHECK_OK(ctx, wl_relight_buffer(t, l, NULL, out, &st.s));
        CHECK(st.s.terms == 96 && untouched(&st, stats_v1, sizeof st, 0xab));
        st.s.size = stats_v1 - 1;
        CHECK(refused(ctx, wl_relight_buffer(t, l, NULL, out, &st.s), "wl_relight_stats", "first"));
        st.s.size = sizeof st;
        CHECK(refused(ctx, wl_relight_buffer(t, l, NULL, out, &st.s), "wl_relight_stats", "newer"));
        wl_buffer_release(out);
    }
    wl_lighting_release(l);
    wl_cubemap_release(env);
    wl_transport_release(t);
    free(rgb);
    wl_scene_release(s);
    wl_context_release(ctx);
}

int main(void)
{
    test_version();
    test_result_names();
    test_bad_selector();
    test_selector_by_index_and_name();
    test_buffers();
    test_huge_buffer_fails_cleanly();
    test_bandwidth();
    test_struct_sizes_context();
    test_struct_sizes();
    return wl_test_finish("test_api");
}
