/* relight render: one frame of sparse relighting. Environment -> world-frame cubemap -> Haar ->
 * select k -> sparse product with the precomputed transport. Image mode: RGB image, the
 * background taken from the environment through the pixels' missed samples -> EXR (linear) or
 * PNG (sRGB). Vertex mode: one colour per vertex -> the mesh as a PLY with vertex colours, or an
 * image of the mesh ray-cast from the precompute's camera. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "cli.h"

static const char *USAGE =
    "relight render T.wlt [--env ENV] --terms K|P%|all [--select magnitude|transport|area|linear]\n"
    "       [--exposure X] -o OUT.exr|OUT.png|OUT.ply [--device SEL]\n"
    "       vertex mode only: [--size WxH] [--samples S] [--ply-colors float|srgb8]";

static int ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcasecmp(s + a - b, suffix) == 0;
}

/* "WxH" with both in [1, 65536]. */
static int parse_size(const char *s, unsigned *w, unsigned *h)
{
    const char *x = strchr(s, 'x');
    if (!x || x == s || x - s >= 16) return -1;
    char a[16];
    memcpy(a, s, (size_t)(x - s));
    a[x - s] = 0;
    unsigned long long vw, vh;
    if (cli_parse_uint(a, 65536, &vw) || cli_parse_uint(x + 1, 65536, &vh) || !vw || !vh) return -1;
    *w = (unsigned)vw;
    *h = (unsigned)vh;
    return 0;
}

int cmd_render(int argc, char **argv)
{
    const char *path = NULL, *env_path = NULL, *out = NULL, *terms = NULL, *select = "magnitude",
               *device = NULL, *ply_colors = NULL;
    double exposure = 0;
    unsigned width = 0, height = 0, samples = 0;
    const cli_value_opt values[] = {{"--env", &env_path}, {"-o", &out},         {"--terms", &terms},
                                    {"--select", &select}, {"--device", &device}, {"--ply-colors", &ply_colors}};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (cli_value_arg(values, CLI_COUNT(values), argc, argv, &i)) continue;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\nWithout --env the scene's own envmap is used, with its to_world and scale (or the\n"
                   "constant environment the file records); --env replaces the image and keeps the scene's\n"
                   "transform. --terms all keeps every lighting coefficient (the exact product of the stored\n"
                   "transport).\n"
                   "A vertex-mode transport (precompute --mode vertex) gives one colour per vertex: -o OUT.ply\n"
                   "writes its mesh (T.wlt.ply) with them as float linear RGB (--ply-colors srgb8: 8-bit, the\n"
                   "PNG tone mapping: x 2^exposure, clipped to [0, 1], sRGB); -o OUT.exr|png ray-casts the\n"
                   "mesh from the precompute's camera and film (--size WxH overrides the film) through SxS\n"
                   "samples per pixel (--samples, default 2), interpolating the colours across triangles,\n"
                   "with the environment behind.\n", USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "--exposure") && has) {
            if (cli_parse_double(argv[++i], &exposure)) return cli_usage("render", USAGE, "bad --exposure \"%s\"", argv[i]);
        } else if (!strcmp(a, "--size") && has) {
            if (parse_size(argv[++i], &width, &height))
                return cli_usage("render", USAGE, "--size wants WxH (1 to 65536 each), not \"%s\"", argv[i]);
        } else if (!strcmp(a, "--samples") && has) {
            unsigned long long v;
            if (cli_parse_uint(argv[++i], WL_MAX_SAMPLES, &v) || v == 0)
                return cli_usage("render", USAGE, "--samples wants 1 to %d, not \"%s\"", WL_MAX_SAMPLES, argv[i]);
            samples = (unsigned)v;
        } else if (a[0] == '-' || path) return cli_usage("render", USAGE, "unexpected argument \"%s\"", a);
        else path = a;
    }
    if (!path) return cli_usage("render", USAGE, "no transport file given");
    if (!out) return cli_usage("render", USAGE, "-o OUT is required");
    if (!terms) return cli_usage("render", USAGE, "--terms K|all is required");
    wl_select_scheme scheme;
    if (wl_select_scheme_parse(select, &scheme) != WL_OK)
        return cli_usage("render", USAGE, "--select must be magnitude, transport, area or linear, not \"%s\"", select);
    int32_t ply_format = WL_PLY_FLOAT;
    if (ply_colors && !strcmp(ply_colors, "srgb8")) ply_format = WL_PLY_SRGB8;
    else if (ply_colors && strcmp(ply_colors, "float"))
        return cli_usage("render", USAGE, "--ply-colors must be float or srgb8, not \"%s\"", ply_colors);
    int to_ply = ends_with(out, ".ply");

    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    int rc = CLI_FAIL;
    cli_frame_inputs fi;
    wl_lighting light = NULL;
    wl_vertex_view view = NULL;
    float *img = NULL, *image = NULL;
    wl_result r;
    if (cli_frame_inputs_open_any(ctx, "render", path, env_path, 1, &fi) != CLI_OK) goto done;
    const wl_transport_info *info = &fi.info;
    int vertex = info->mode == WL_TRANSPORT_VERTEX;
    if (!vertex && (to_ply || width || samples || ply_colors)) {
        fprintf(stderr, "relight render: %s is an image-mode transport: %s needs a vertex-mode one "
                        "(relight precompute --mode vertex); write OUT.exr or OUT.png\n", path,
                to_ply ? "-o OUT.ply" : width ? "--size" : samples ? "--samples" : "--ply-colors");
        rc = CLI_USAGE;
        goto done;
    }
    if (vertex && !to_ply && ply_colors) {
        fprintf(stderr, "relight render: --ply-colors is for -o OUT.ply\n");
        rc = CLI_USAGE;
        goto done;
    }
    if (vertex && to_ply && (width || samples)) {
        fprintf(stderr, "relight render: --size and --samples are for images, not -o OUT.ply\n");
        rc = CLI_USAGE;
        goto done;
    }
    size_t total = 6 * (size_t)info->n * info->n, k;
    if (!strcmp(terms, "all")) k = total;
    else if (cli_parse_terms(terms, total, &k)) {
        fprintf(stderr, "relight render: bad --terms \"%s\"\n", terms);
        rc = CLI_USAGE;
        goto done;
    }
    char mesh[4096];
    snprintf(mesh, sizeof mesh, "%s.ply", path);
    if (vertex && !to_ply) {
        /* The ray cast first: a missing mesh or film size fails before any relighting. */
        if ((r = wl_vertex_view_create(fi.t, mesh, width, height, samples ? samples : 2, &view)) != WL_OK) {
            cli_fail(ctx, r, "ray-casting the mesh");
            goto done;
        }
        wl_vertex_view_size(view, &width, &height);
        if (!(image = malloc((size_t)width * height * 3 * sizeof *image))) {
            fprintf(stderr, "relight render: out of memory\n");
            goto done;
        }
    }
    if (!(img = malloc((size_t)info->width * info->height * 3 * sizeof *img))) {
        fprintf(stderr, "relight render: out of memory\n");
        goto done;
    }
    wl_relight_stats st = {0};
    st.size = sizeof st;
    if ((r = wl_lighting_create(ctx, info->n, &light)) != WL_OK ||
        (r = wl_lighting_set_env(light, fi.cube)) != WL_OK ||
        (r = wl_lighting_select(light, k, scheme,
                                scheme == WL_SELECT_TRANSPORT ? wl_transport_importance(fi.t) : NULL)) != WL_OK ||
        (r = wl_relight(fi.t, light, fi.background, img, &st)) != WL_OK) {
        cli_fail(ctx, r, "relighting");
        goto done;
    }
    if (!vertex) {
        if ((r = wl_image_write(ctx, out, img, info->width, info->height, (float)exposure)) != WL_OK) {
            cli_fail(ctx, r, "writing the image");
            goto done;
        }
        printf("rendered %s: %ux%u, ", out, info->width, info->height);
    } else if (to_ply) {
        if ((r = wl_vertex_mesh_write(fi.t, mesh, img, ply_format, (float)exposure, out)) != WL_OK) {
            cli_fail(ctx, r, "writing the mesh");
            goto done;
        }
        printf("rendered %s: %u vertices with %s colours, ", out, info->width,
               ply_format == WL_PLY_FLOAT ? "float linear RGB" : "8-bit sRGB");
    } else {
        if ((r = wl_vertex_view_render(view, img, fi.env, image)) != WL_OK ||
            (r = wl_image_write(ctx, out, image, width, height, (float)exposure)) != WL_OK) {
            cli_fail(ctx, r, "writing the image");
            goto done;
        }
        printf("rendered %s: %ux%u from %u vertices (%ux%u samples/pixel), ", out, width, height,
               info->width, samples ? samples : 2, samples ? samples : 2);
    }
    printf("%zu of %zu terms (%s), %llu transport entries touched, product %.2f ms\n", st.terms,
           total, wl_select_scheme_name(scheme), (unsigned long long)st.nnz_touched, st.product_ms);
    rc = CLI_OK;
done:
    free(img);
    free(image);
    wl_vertex_view_release(view);
    wl_lighting_release(light);
    cli_frame_inputs_close(&fi);
    wl_context_release(ctx);
    return rc;
}
