/* relight demo: the built-in default. Approximates the procedural sky (a small, very bright
 * sun) with 0.1% and 1% of its wavelet terms under each selection scheme, prints the lighting
 * errors and writes a comparison image (columns: exact, 0.1%, 1%; one row per scheme). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char *USAGE = "relight demo [-o OUT.png|OUT.exr] [--cube N] [--exposure X] [--device SEL]";

#define PANEL_W 256u
#define PANEL_H (PANEL_W / 2)
#define GAP 4u

static void blit(float *img, unsigned img_w, unsigned x0, unsigned y0, const float *panel)
{
    for (unsigned y = 0; y < PANEL_H; y++)
        memcpy(img + ((size_t)(y0 + y) * img_w + x0) * 3, panel + (size_t)y * PANEL_W * 3,
               PANEL_W * 3 * sizeof(float));
}

int cmd_demo(int argc, char **argv)
{
    const char *out = "demo.png", *device = NULL;
    unsigned long long n = 64;
    double exposure = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\n", USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "-o") && has) out = argv[++i];
        else if (!strcmp(a, "--device") && has) device = argv[++i];
        else if (!strcmp(a, "--cube") && has) {
            if (cli_parse_uint(argv[++i], WL_CUBE_MAX, &n)) return cli_usage("demo", USAGE, "bad --cube \"%s\"", argv[i]);
        } else if (!strcmp(a, "--exposure") && has) {
            if (cli_parse_double(argv[++i], &exposure)) return cli_usage("demo", USAGE, "bad --exposure \"%s\"", argv[i]);
        } else return cli_usage("demo", USAGE, "unexpected argument \"%s\"", a);
    }

    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    int rc = CLI_FAIL;
    const unsigned sky_w = 1024;
    const double shares[2] = {0.001, 0.01};
    const wl_select_scheme schemes[3] = {WL_SELECT_MAGNITUDE, WL_SELECT_TRANSPORT, WL_SELECT_AREA};
    const unsigned img_w = 3 * PANEL_W + 2 * GAP, img_h = 3 * PANEL_H + 2 * GAP;
    size_t total = 6 * (size_t)n * n;
    float *sky = malloc((size_t)sky_w * (sky_w / 2) * 3 * sizeof(float));
    float *panel = malloc((size_t)PANEL_W * PANEL_H * 3 * sizeof(float));
    float *approx_panel = malloc((size_t)PANEL_W * PANEL_H * 3 * sizeof(float));
    float *img = calloc((size_t)img_w * img_h * 3, sizeof(float));
    float *weights = NULL;
    wl_cubemap cube = NULL;
    wl_result r = (sky && panel && approx_panel && img) ? WL_OK : WL_ERROR_OUT_OF_MEMORY;
    if (r == WL_OK) r = wl_procedural_sky(sky_w, sky);
    if (r == WL_OK) r = wl_cubemap_from_latlong(ctx, sky, sky_w, sky_w / 2, (unsigned)n, &cube);
    /* Transport-weighted selection without a scene: an upward-facing diffuse receiver. */
    const double up[3] = {0, 1, 0};
    if (r == WL_OK && !(weights = malloc(total * sizeof *weights))) r = WL_ERROR_OUT_OF_MEMORY;
    if (r == WL_OK) r = wl_receiver_importance(ctx, (unsigned)n, up, weights);
    if (r == WL_OK) r = wl_cubemap_to_latlong(cube, PANEL_W, panel);
    if (r != WL_OK) {
        cli_fail(ctx, r, "building the demo environment");
        goto done;
    }
    printf("relight demo: procedural sky with a small sun, as a 6x%llux%llu cubemap (%zu wavelet terms)\n", n, n, total);
    printf("%-10s %7s %7s %16s\n", "select", "terms", "share", "lighting_rel_l2");
    for (int s = 0; s < 3; s++) {
        blit(img, img_w, 0, (unsigned)s * (PANEL_H + GAP), panel);
        for (int p = 0; p < 2; p++) {
            size_t k = (size_t)llround(shares[p] * (double)total);
            if (k == 0) k = 1;
            wl_sparse_light sparse = {0};
            wl_cubemap approx = NULL;
            double err = 0;
            r = wl_light_select(ctx, cube, k, schemes[s], schemes[s] == WL_SELECT_TRANSPORT ? weights : NULL, &sparse);
            if (r == WL_OK) r = wl_light_reconstruct(ctx, &sparse, (unsigned)n, &approx);
            if (r == WL_OK) r = wl_cubemap_rel_l2(cube, approx, &err);
            if (r == WL_OK) r = wl_cubemap_to_latlong(approx, PANEL_W, approx_panel);
            if (r == WL_OK)
                blit(img, img_w, (unsigned)(p + 1) * (PANEL_W + GAP), (unsigned)s * (PANEL_H + GAP),
                     approx_panel);
            wl_cubemap_release(approx);
            wl_sparse_light_free(&sparse);
            if (r != WL_OK) {
                cli_fail(ctx, r, "approximating the lighting");
                goto done;
            }
            printf("%-10s %7zu %6.1f%% %16.6g\n", wl_select_scheme_name(schemes[s]), k, 100 * shares[p], err);
        }
    }
    if ((r = wl_image_write(ctx, out, img, img_w, img_h, (float)exposure)) != WL_OK) {
        cli_fail(ctx, r, "writing the comparison image");
        goto done;
    }
    printf("wrote %s: columns exact | 0.1%% | 1%% of the terms; rows magnitude, transport "
           "(upward diffuse receiver), area\n", out);
    rc = CLI_OK;
done:
    free(sky);
    free(panel);
    free(approx_panel);
    free(img);
    free(weights);
    wl_cubemap_release(cube);
    wl_context_release(ctx);
    return rc;
}
