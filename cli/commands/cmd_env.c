/* relight env: filters a lat-long HDR image into a cubemap and writes the cubemap back as a
 * lat-long image, to check the import (and the conventions) by eye or against Mitsuba. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

static const char *USAGE =
    "relight env IN --cube N -o OUT.exr [--width W] [--clamp] [--device SEL]";

int cmd_env(int argc, char **argv)
{
    const char *in = NULL, *out = NULL, *device = NULL;
    unsigned long long n = 0, width = 0;
    int clamp = 0;
    const cli_value_opt values[] = {{"-o", &out}, {"--output", &out}, {"--device", &device}};
    for (int a = 1; a < argc; a++) {
        const char *arg = argv[a];
        int has_value = a + 1 < argc;
        if (cli_value_arg(values, CLI_COUNT(values), argc, argv, &a)) continue;
        if (!strcmp(arg, "--help")) {
            printf("usage: %s\n"
                   "Filters IN (lat-long, 2:1, Mitsuba's envmap convention) into an N x N cubemap\n"
                   "(N a power of two up to %d) and writes it as a W x W/2 lat-long image (default\n"
                   "W = 4N, one lat-long pixel per cube texel at the equator). --clamp replaces\n"
                   "NaN/Inf pixels instead of failing. An EXR's chromaticities are converted into\n"
                   "linear Rec. 709 / D65 as Mitsuba 3 converts them; the last line says how.\n",
                   USAGE, WL_CUBE_MAX);
            return CLI_OK;
        } else if (!strcmp(arg, "--cube") && has_value) {
            if (cli_parse_uint(argv[++a], WL_CUBE_MAX, &n) || n == 0 || (n & (n - 1)))
                return cli_usage("env", USAGE, "--cube wants a power of two up to %d, not \"%s\"",
                                 WL_CUBE_MAX, argv[a]);
        } else if (!strcmp(arg, "--width") && has_value) {
            if (cli_parse_uint(argv[++a], 65536, &width) || width < 4 || width % 2)
                return cli_usage("env", USAGE, "--width wants an even number from 4 to 65536, not \"%s\"",
                                 argv[a]);
        } else if (!strcmp(arg, "--clamp")) {
            clamp = 1;
        } else if (cli_positional("env", USAGE, arg, &in, "input") != CLI_OK) {
            return CLI_USAGE;
        }
    }
    if (!in) return cli_usage("env", USAGE, "no input image");
    if (!n) return cli_usage("env", USAGE, "--cube N is required");
    if (!out) return cli_usage("env", USAGE, "-o OUT is required");
    if (!width) width = 4 * n;

    wl_context ctx;
    if (cli_context(device, &ctx) != CLI_OK) return CLI_FAIL;
    wl_env_options opts = WL_ENV_OPTIONS_DEFAULT;
    opts.clamp = clamp;
    wl_env_report rep = WL_ENV_REPORT_DEFAULT;
    wl_cubemap cube = NULL;
    wl_result r = wl_cubemap_load_latlong(ctx, in, (unsigned)n, &opts, &cube, &rep);
    if (r != WL_OK) {
        int rc = cli_fail(ctx, r, "env");
        wl_context_release(ctx);
        return rc;
    }
    cli_env_warnings(in, &rep);
    r = wl_cubemap_save_latlong(cube, out, (unsigned)width);
    if (r != WL_OK) {
        int rc = cli_fail(ctx, r, "env");
        wl_cubemap_release(cube);
        wl_context_release(ctx);
        return rc;
    }
    printf("%s: %ux%u, %u channels, max %.6g -> cube 6x%llux%llu -> %s (%llux%llu)\n", in,
           rep.width, rep.height, rep.channels, rep.max_value, n, n, out, width, width / 2);
    cli_env_color(stdout, &rep);
    wl_cubemap_release(cube);
    wl_context_release(ctx);
    return CLI_OK;
}
