/* relight reference: the brute-force image that a precompute discretizes (double precision,
 * every texel and sub-cell, no wavelets, no OpenCL), written as a linear EXR; the yardstick for
 * the precompute and the relighting. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char *USAGE =
    "relight reference SCENE.xml --cube N -o REF.exr [--samples S] [--env ENV]\n"
    "       [-D name=value ...] [--threads T] [--device SEL]";

int cmd_reference(int argc, char **argv)
{
    const char *scene_path = NULL, *out = NULL, *device = NULL, *env_path = NULL;
    wl_reference_options ro = WL_REFERENCE_OPTIONS_DEFAULT;
    ro.cube = 0;
    wl_define defs[64];
    char *def_buf[64];
    size_t ndefs = 0;
    int rc = CLI_OK;
    for (int a = 1; a < argc; a++) {
        const char *arg = argv[a];
        int has_value = a + 1 < argc;
        unsigned long long v;
        if (!strcmp(arg, "--help")) {
            printf("usage: %s\n"
                   "Renders SCENE by brute force: per pixel sample, the camera ray's hit point is\n"
                   "lit by every texel of the N x N cubemap of the environment (each of its S x S\n"
                   "sub-cells, with visibility), the background is the environment itself. --env\n"
                   "replaces the scene's environment image (its to_world and scale still apply).\n",
                   USAGE);
            goto done;
        } else if (!strcmp(arg, "--cube") && has_value) {
            if (cli_parse_uint(argv[++a], WL_CUBE_MAX, &v) || v == 0 || (v & (v - 1))) {
                rc = cli_usage("reference", USAGE, "--cube wants a power of two up to %d, not \"%s\"",
                               WL_CUBE_MAX, argv[a]);
                goto done;
            }
            ro.cube = (unsigned)v;
        } else if (!strcmp(arg, "--samples") && has_value) {
            if (cli_parse_uint(argv[++a], WL_MAX_SAMPLES, &v) || v == 0) {
                rc = cli_usage("reference", USAGE, "--samples wants 1 to %d, not \"%s\"",
                               WL_MAX_SAMPLES, argv[a]);
                goto done;
            }
            ro.samples = (unsigned)v;
        } else if (!strcmp(arg, "--threads") && has_value) {
            if (cli_parse_uint(argv[++a], 64, &v) || v == 0) {
                rc = cli_usage("reference", USAGE, "--threads wants 1 to 64, not \"%s\"", argv[a]);
                goto done;
            }
            ro.threads = (unsigned)v;
        } else if (!strcmp(arg, "-D") && has_value) {
            const char *d = argv[++a], *eq = strchr(d, '=');
            if (!eq || eq == d || ndefs == 64) {
                rc = cli_usage("reference", USAGE, "-D wants name=value, not \"%s\"", d);
                goto done;
            }
            def_buf[ndefs] = strdup(d);
            if (!def_buf[ndefs]) {
                rc = CLI_FAIL;
                goto done;
            }
            def_buf[ndefs][eq - d] = 0;
            defs[ndefs].name = def_buf[ndefs];
            defs[ndefs].value = def_buf[ndefs] + (eq - d) + 1;
            ndefs++;
        } else if ((!strcmp(arg, "-o") || !strcmp(arg, "--output")) && has_value) {
            out = argv[++a];
        } else if (!strcmp(arg, "--env") && has_value) {
            env_path = argv[++a];
        } else if (!strcmp(arg, "--device") && has_value) {
            device = argv[++a];
        } else if (arg[0] == '-' && arg[1]) {
            rc = cli_usage("reference", USAGE, "unknown option \"%s\" (or it needs a value)", arg);
            goto done;
        } else if (!scene_path) {
            scene_path = arg;
        } else {
            rc = cli_usage("reference", USAGE, "more than one scene (\"%s\", \"%s\")", scene_path, arg);
            goto done;
        }
    }
    if (!scene_path) {
        rc = cli_usage("reference", USAGE, "no scene");
        goto done;
    }
    if (!ro.cube) {
        rc = cli_usage("reference", USAGE, "--cube N is required");
        goto done;
    }
    if (!out) {
        rc = cli_usage("reference", USAGE, "-o REF.exr is required");
        goto done;
    }

    wl_context ctx;
    if (cli_context(device, &ctx) != CLI_OK) {
        rc = CLI_FAIL;
        goto done;
    }
    wl_scene_options so = WL_SCENE_OPTIONS_DEFAULT;
    so.defines = defs;
    so.define_count = ndefs;
    wl_scene scene = NULL;
    wl_environment env = NULL;
    float *rgb = NULL;
    wl_scene_info info;
    memset(&info, 0, sizeof info);
    info.size = sizeof info;
    wl_result r = wl_scene_load(ctx, scene_path, &so, &scene);
    if (r == WL_OK) cli_scene_notes(scene);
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
        printf("%s: %ux%u, cube 6x%ux%u, %u samples/pixel -> %s\n", scene_path, info.width,
               info.height, ro.cube, ro.cube, ro.samples * ro.samples, out);
    free(rgb);
    wl_environment_release(env);
    wl_scene_release(scene);
    wl_context_release(ctx);
done:
    for (size_t i = 0; i < ndefs; i++) free(def_buf[i]);
    return rc;
}
