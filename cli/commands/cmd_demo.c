/* relight demo: the built-in default. Precomputes a small built-in scene (a glossy sphere and a
 * diffuse box on a ground plane) under the procedural sky (a small, very bright sun), relights
 * it with 0.1%, 1% and all of the lighting's wavelet terms under each selection scheme, prints
 * the lighting and image errors, and writes a comparison image: columns all terms, 0.1%, 1%;
 * one row per scheme. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"

static const char *USAGE = "relight demo [-o OUT.png|OUT.exr] [--size W] [--cube N] [--exposure X] [--device SEL]";

/* The scene, in Mitsuba 3's format so that Mitsuba renders the same file; $res and $sky are
 * filled in with -D-style defines. */
static const char *SCENE_XML =
    "<scene version=\"3.0.0\">\n"
    "  <default name=\"res\" value=\"128\"/>\n"
    "  <sensor type=\"perspective\">\n"
    "    <float name=\"fov\" value=\"38\"/>\n"
    "    <transform name=\"to_world\"><lookat origin=\"0.2, 1.6, 4.2\" target=\"0.1, 0.35, 0\" up=\"0, 1, 0\"/></transform>\n"
    "    <film type=\"hdrfilm\"><integer name=\"width\" value=\"$res\"/><integer name=\"height\" value=\"$res\"/></film>\n"
    "  </sensor>\n"
    "  <shape type=\"rectangle\">\n"
    "    <transform name=\"to_world\"><scale value=\"4\"/><rotate x=\"1\" angle=\"-90\"/></transform>\n"
    "    <bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.5, 0.5, 0.5\"/></bsdf>\n"
    "  </shape>\n"
    "  <shape type=\"sphere\">\n"
    "    <point name=\"center\" x=\"-0.35\" y=\"0.5\" z=\"0\"/><float name=\"radius\" value=\"0.5\"/>\n"
    "    <bsdf type=\"roughconductor\"><string name=\"distribution\" value=\"ggx\"/>\n"
    "      <float name=\"alpha\" value=\"0.25\"/><string name=\"material\" value=\"none\"/>\n"
    "      <rgb name=\"specular_reflectance\" value=\"0.9, 0.75, 0.5\"/></bsdf>\n"
    "  </shape>\n"
    "  <shape type=\"cube\">\n"
    "    <transform name=\"to_world\"><scale value=\"0.3\"/><rotate y=\"1\" angle=\"30\"/><translate x=\"0.7\" y=\"0.3\" z=\"0.4\"/></transform>\n"
    "    <bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.7, 0.2, 0.15\"/></bsdf>\n"
    "  </shape>\n"
    "  <emitter type=\"envmap\"><string name=\"filename\" value=\"$sky\"/></emitter>\n"
    "</scene>\n";

static int write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (!f) return -1;
    int bad = fputs(text, f) < 0;
    bad |= fclose(f) != 0;
    return bad ? -1 : 0;
}

#define GAP 2u

/* Copies a w x h RGB image into cell (col, row) of the comparison image. */
static void blit(float *dst, unsigned dst_w, unsigned col, unsigned row, const float *src, unsigned w, unsigned h)
{
    for (unsigned y = 0; y < h; y++)
        memcpy(dst + ((size_t)(row * (h + GAP) + y) * dst_w + col * (w + GAP)) * 3, src + (size_t)y * w * 3,
               (size_t)w * 3 * sizeof *src);
}

int cmd_demo(int argc, char **argv)
{
    const char *out = "demo.png", *device = NULL;
    unsigned long long n = 32, res = 128;
    double exposure = 0;
    const cli_value_opt values[] = {{"-o", &out}, {"--device", &device}};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (cli_value_arg(values, CLI_COUNT(values), argc, argv, &i)) continue;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\nDefaults: --size 128 --cube 32. The scene and the sky are written to a\n"
                   "temporary folder and removed afterwards.\n", USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "--cube") && has) {
            if (cli_parse_uint(argv[++i], WL_CUBE_MAX, &n)) return cli_usage("demo", USAGE, "bad --cube \"%s\"", argv[i]);
        } else if (!strcmp(a, "--size") && has) {
            if (cli_parse_uint(argv[++i], 4096, &res) || res == 0) return cli_usage("demo", USAGE, "bad --size \"%s\"", argv[i]);
        } else if (!strcmp(a, "--exposure") && has) {
            if (cli_parse_double(argv[++i], &exposure)) return cli_usage("demo", USAGE, "bad --exposure \"%s\"", argv[i]);
        } else return cli_usage("demo", USAGE, "unexpected argument \"%s\"", a);
    }

    char dir[] = "/tmp/relight-demo-XXXXXX";
    if (!mkdtemp(dir)) {
        perror("relight demo: cannot make a temporary folder");
        return CLI_FAIL;
    }
    char sky_path[256], scene_path[256], wlt_path[256], miss_path[300];
    snprintf(sky_path, sizeof sky_path, "%s/sky.exr", dir);
    snprintf(scene_path, sizeof scene_path, "%s/scene.xml", dir);
    snprintf(wlt_path, sizeof wlt_path, "%s/demo.wlt", dir);
    snprintf(miss_path, sizeof miss_path, "%s.miss", wlt_path);

    wl_context ctx = NULL;
    int rc = CLI_FAIL;
    const unsigned sky_w = 1024;
    float *sky = malloc((size_t)sky_w * (sky_w / 2) * 3 * sizeof(float));
    float *ref = NULL, *img = NULL, *shown = NULL;
    wl_scene scene = NULL;
    cli_frame_inputs fi = {0};
    wl_cubemap approx = NULL;
    wl_lighting light = NULL;
    wl_result r;
    if (cli_context(device, &ctx)) goto cleanup;
    if (!sky || (r = wl_procedural_sky(sky_w, sky)) != WL_OK ||
        (r = wl_image_write(ctx, sky_path, sky, sky_w, sky_w / 2, 0)) != WL_OK || write_text(scene_path, SCENE_XML)) {
        fprintf(stderr, "relight demo: cannot write the built-in scene to %s: %s\n", dir, wl_last_error_message(ctx));
        goto cleanup;
    }
    char res_s[32];
    snprintf(res_s, sizeof res_s, "%llu", res);
    wl_define defs[2] = {{"res", res_s}, {"sky", sky_path}};
    wl_scene_options so = WL_SCENE_OPTIONS_DEFAULT;
    so.defines = defs;
    so.define_count = 2;
    if ((r = wl_scene_load(ctx, scene_path, &so, &scene)) != WL_OK) {
        cli_fail(ctx, r, "loading the built-in scene");
        goto cleanup;
    }

    printf("relight demo: a glossy sphere and a box on a plane under the procedural sky (a small sun)\n");
    wl_precompute_options po = WL_PRECOMPUTE_OPTIONS_DEFAULT;
    po.cube = (unsigned)n;
    po.samples = 1;
    cli_progress pg;
    cli_progress_precompute(&pg, &po);
    wl_precompute_stats ps = {0};
    ps.size = sizeof ps;
    r = wl_precompute(scene, wlt_path, &po, &ps);
    cli_progress_end(&pg);
    if (r != WL_OK) {
        cli_fail(ctx, r, "precomputing the built-in scene");
        goto cleanup;
    }
    /* The scene's own envmap: the sky written above. */
    if (cli_frame_inputs_open(ctx, "demo", wlt_path, NULL, &fi) != CLI_OK) goto cleanup;
    wl_transport t = fi.t;
    const wl_transport_info info = fi.info;
    wl_cubemap cube = fi.cube;
    const float *bg = fi.background;
    size_t total = 6 * (size_t)info.n * info.n, pix = (size_t)info.width * info.height;
    printf("precompute: %llux%llu pixels, cube 6x%llux%llu, %zu rows, %.2f%% non-zero, %.1f MiB, %.1f s (%.1f M occlusion rays/s)\n",
           res, res, n, n, info.rows, 100.0 * (double)info.nnz / ((double)info.rows * (double)total),
           (double)info.bytes / (1 << 20), ps.total_s, ps.trace_s > 0 ? 1e-6 * (double)ps.occlusion_rays / ps.trace_s : 0);
    ref = malloc(pix * 3 * sizeof *ref);
    img = malloc(pix * 3 * sizeof *img);
    const unsigned cw = info.width, ch = info.height, mw = 3 * cw + 2 * GAP, mh = 3 * ch + 2 * GAP;
    shown = calloc((size_t)mw * mh * 3, sizeof *shown);
    if (!ref || !img || !shown) {
        fprintf(stderr, "relight demo: out of memory\n");
        goto cleanup;
    }
    if ((r = wl_lighting_create(ctx, info.n, &light)) != WL_OK || (r = wl_lighting_set_env(light, cube)) != WL_OK ||
        (r = wl_lighting_select(light, total, WL_SELECT_MAGNITUDE, NULL)) != WL_OK ||
        (r = wl_relight(t, light, bg, ref, NULL)) != WL_OK) {
        cli_fail(ctx, r, "relighting");
        goto cleanup;
    }
    const double shares[2] = {0.001, 0.01};
    const wl_select_scheme schemes[3] = {WL_SELECT_MAGNITUDE, WL_SELECT_TRANSPORT, WL_SELECT_AREA};
    printf("%-10s %7s %7s %16s %16s %10s\n", "select", "terms", "share", "lighting_rel_l2", "image_rel_l2", "frame_ms");
    for (int s = 0; s < 3; s++)
        for (int p = 0; p < 2; p++) {
            size_t k = (size_t)(shares[p] * (double)total + 0.5);
            if (k == 0) k = 1;
            wl_relight_stats st = {0};
            st.size = sizeof st;
            wl_sparse_light sparse = {0};
            double lerr = 0;
            r = wl_lighting_select(light, k, schemes[s], schemes[s] == WL_SELECT_TRANSPORT ? wl_transport_importance(t) : NULL);
            if (r == WL_OK) r = wl_relight(t, light, bg, img, &st);
            if (r == WL_OK) r = wl_lighting_get(light, &sparse);
            if (r == WL_OK) r = wl_light_reconstruct(ctx, &sparse, info.n, &approx);
            if (r == WL_OK) r = wl_cubemap_rel_l2(cube, approx, &lerr);
            wl_sparse_light_free(&sparse);
            wl_cubemap_release(approx);
            approx = NULL;
            if (r != WL_OK) {
                cli_fail(ctx, r, "relighting");
                goto cleanup;
            }
            if (p == 0) blit(shown, mw, 0, (unsigned)s, ref, cw, ch);
            blit(shown, mw, (unsigned)p + 1, (unsigned)s, img, cw, ch);
            printf("%-10s %7zu %6.1f%% %16.6g %16.6g %10.2f\n", wl_select_scheme_name(schemes[s]), k, 100 * shares[p], lerr,
                   cli_image_rel_l2(img, ref, pix * 3), st.total_ms);
        }
    if ((r = wl_image_write(ctx, out, shown, mw, mh, (float)exposure)) != WL_OK) {
        cli_fail(ctx, r, "writing the image");
        goto cleanup;
    }
    printf("wrote %s: columns all %zu terms | 0.1%% | 1%%; rows magnitude, transport, area\n", out, total);
    rc = CLI_OK;
cleanup:
    free(sky);
    free(ref);
    free(img);
    free(shown);
    wl_lighting_release(light);
    cli_frame_inputs_close(&fi);
    wl_scene_release(scene);
    wl_context_release(ctx);
    /* The temporary folder holds only what we wrote; leave nothing behind. */
    const char *mine[] = {sky_path, scene_path, wlt_path, miss_path};
    for (size_t i = 0; i < sizeof mine / sizeof mine[0]; i++) remove(mine[i]);
    if (rmdir(dir) != 0) fprintf(stderr, "relight demo: warning: could not remove %s\n", dir);
    return rc;
}
