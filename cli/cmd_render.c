/* relight render: one frame of sparse relighting. Environment -> world-frame cubemap -> Haar ->
 * select k -> sparse product with the precomputed transport -> RGB image, the background taken
 * from the environment through the pixels' missed samples -> EXR (linear) or PNG (sRGB). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char *USAGE =
    "relight render T.wlt [--env ENV] --terms K|P%|all [--select magnitude|transport|area]\n"
    "       [--exposure X] -o OUT.exr|OUT.png [--device SEL]";

int cmd_render(int argc, char **argv)
{
    const char *path = NULL, *env_path = NULL, *out = NULL, *terms = NULL, *select = "magnitude",
               *device = NULL;
    double exposure = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (!strcmp(a, "--help")) {
            printf("usage: %s\nWithout --env the scene's own envmap is used, with its to_world and scale;\n"
                   "--env replaces the image and keeps the scene's transform. --terms all keeps every\n"
                   "lighting coefficient (the exact product of the stored transport).\n", USAGE);
            return CLI_OK;
        } else if (!strcmp(a, "--env") && has) env_path = argv[++i];
        else if (!strcmp(a, "-o") && has) out = argv[++i];
        else if (!strcmp(a, "--terms") && has) terms = argv[++i];
        else if (!strcmp(a, "--select") && has) select = argv[++i];
        else if (!strcmp(a, "--device") && has) device = argv[++i];
        else if (!strcmp(a, "--exposure") && has) {
            if (cli_parse_double(argv[++i], &exposure)) return cli_usage("render", USAGE, "bad --exposure \"%s\"", argv[i]);
        } else if (a[0] == '-' || path) return cli_usage("render", USAGE, "unexpected argument \"%s\"", a);
        else path = a;
    }
    if (!path) return cli_usage("render", USAGE, "no transport file given");
    if (!out) return cli_usage("render", USAGE, "-o OUT is required");
    if (!terms) return cli_usage("render", USAGE, "--terms K|all is required");
    wl_select_scheme scheme;
    if (wl_select_scheme_parse(select, &scheme) != WL_OK)
        return cli_usage("render", USAGE, "--select must be magnitude, transport or area, not \"%s\"", select);

    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    int rc = CLI_FAIL;
    cli_frame_inputs fi;
    wl_lighting light = NULL;
    float *img = NULL;
    wl_result r;
    if (cli_frame_inputs_open(ctx, "render", path, env_path, &fi) != CLI_OK) goto done;
    const wl_transport_info *info = &fi.info;
    size_t total = 6 * (size_t)info->n * info->n, k;
    if (!strcmp(terms, "all")) k = total;
    else if (cli_parse_terms(terms, total, &k)) {
        fprintf(stderr, "relight render: bad --terms \"%s\"\n", terms);
        rc = CLI_USAGE;
        goto done;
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
    if ((r = wl_image_write(ctx, out, img, info->width, info->height, (float)exposure)) != WL_OK) {
        cli_fail(ctx, r, "writing the image");
        goto done;
    }
    printf("rendered %s: %ux%u, %zu of %zu terms (%s), %llu transport entries touched, product %.2f ms\n", out,
           info->width, info->height, st.terms, total, wl_select_scheme_name(scheme),
           (unsigned long long)st.nnz_touched, st.product_ms);
    rc = CLI_OK;
done:
    free(img);
    wl_lighting_release(light);
    cli_frame_inputs_close(&fi);
    wl_context_release(ctx);
    return rc;
}
