/* relight reference: the brute-force image that a precompute discretizes (double precision,
 * every texel and sub-cell, no wavelets, no OpenCL), written as a linear EXR; the yardstick for
 * the precompute and the relighting. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char *USAGE =
    "relight reference SCENE.xml --cube N -o REF.exr [--samples S | --aa-max S --aa-tolerance T]\n"
    "       [--env ENV] [-D name=value ...] [--threads T] [--device SEL]";

int cmd_reference(int argc, char **argv)
{
    const char *scene_path = NULL, *out = NULL, *device = NULL, *env_path = NULL;
    wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
    cli_scene_args sa = {0};
    int rc = CLI_OK;
    const cli_value_opt values[] = {{"-o", &out}, {"--output", &out}, {"--env", &env_path}, {"--device", &device}};
    for (int a = 1; a < argc; a++) {
        const char *arg = argv[a];
        int took = cli_scene_arg("reference", USAGE, argc, argv, &a, &sa, &rc);
        if (took < 0) goto done;
        if (took || cli_value_arg(values, CLI_COUNT(values), argc, argv, &a)) continue;
        if (!strcmp(arg, "--help")) {
            printf("usage: %s\n"
                   "Renders SCENE by brute force: per pixel sample, the camera ray's hit point is\n"
                   "lit by every texel of the N x N cubemap of the environment (each of its S x S\n"
                   "sub-cells, with visibility), the background is the environment itself. The pixel\n"
                   "pattern is the precompute's: adaptive by default (--aa-max, --aa-tolerance), or\n"
                   "--samples S. --env\n"
                   "replaces the scene's environment image (its to_world and scale still apply).\n",
                   USAGE);
            goto done;
        } else if ((rc = cli_positional("reference", USAGE, arg, &scene_path, "scene")) != CLI_OK) {
            goto done;
        }
    }
    if (!scene_path) {
        rc = cli_usage("reference", USAGE, "no scene");
        goto done;
    }
    if (!sa.cube) {
        rc = cli_usage("reference", USAGE, "--cube N is required");
        goto done;
    }
    if (!out) {
        rc = cli_usage("reference", USAGE, "-o REF.exr is required");
        goto done;
    }
    if (sa.samples && (sa.aa_max || sa.aa_tolerance_set)) {
        rc = cli_usage("reference", USAGE, "--samples S is the fixed pattern; --aa-max and "
                       "--aa-tolerance set the adaptive one (the default): give one or the other");
        goto done;
    }

    ro.cube = sa.cube;
    if (sa.samples) ro.samples = sa.samples;
    if (sa.aa_max) ro.aa_max = sa.aa_max;
    if (sa.aa_tolerance_set) ro.aa_tolerance = sa.aa_tolerance;
    if (sa.threads) ro.threads = sa.threads;
    wl_context ctx;
    if (cli_context(device, &ctx) != CLI_OK) {
        rc = CLI_FAIL;
        goto done;
    }
    wl_scene scene = NULL;
    wl_environment env = NULL;
    float *rgb = NULL;
    wl_scene_info info;
    memset(&info, 0, sizeof info);
    info.size = sizeof info;
    wl_result r = cli_scene_load(ctx, scene_path, &sa, &scene);
    if (r == WL_OK) r = wl_scene_get_info(scene, &info);
    if (r == WL_OK) r = wl_environment_from_scene(scene, env_path, &env);
    if (r == WL_OK) {
        rgb = malloc((size_t)info.width * info.height * 3 * sizeof *rgb);
        if (!rgb) {
            fprintf(stderr, "relight: reference: out of memory\n");
            rc = CLI_FAIL;
        }
    }
    if (r == WL_OK && rgb) {
        ro.env = env;
        r = wl_reference_render(scene, &ro, rgb);
    }
    if (r == WL_OK && rgb) r = wl_image_write(ctx, out, rgb, info.width, info.height, 0.0f);
    if (r != WL_OK) rc = cli_fail(ctx, r, "reference");
    else if (rgb)
    {
        if (ro.samples)
            printf("%s: %ux%u, cube 6x%ux%u, %u samples/pixel -> %s\n", scene_path, info.width,
                   info.height, ro.cube, ro.cube, ro.samples * ro.samples, out);
        else
            printf("%s: %ux%u, cube 6x%ux%u, adaptive samples (as precompute's) -> %s\n", scene_path,
                   info.width, info.height, ro.cube, ro.cube, out);
    }
    free(rgb);
    wl_environment_release(env);
    wl_scene_release(scene);
    wl_context_release(ctx);
done:
    cli_scene_args_free(&sa);
    return rc;
}
