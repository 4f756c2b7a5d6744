/* relight info: what a .wlt transport file holds (mode, sizes, cube, threshold, the precompute's
 * camera and envmap) and its sparsity, with the bytes of each section. Loading validates it. */
#include <stdio.h>
#include <string.h>

#include "cli.h"

static const char *USAGE = "relight info T.wlt [--device SEL]";

int cmd_info(int argc, char **argv)
{
    const char *path = NULL, *device = NULL;
    const cli_value_opt values[] = {{"--device", &device}};
    for (int i = 1; i < argc; i++) {
        if (cli_value_arg(values, CLI_COUNT(values), argc, argv, &i)) continue;
        if (!strcmp(argv[i], "--help")) {
            printf("usage: %s\nValidates a transport file and prints what it holds and its sparsity.\n",
                   USAGE);
            return CLI_OK;
        } else if (argv[i][0] == '-' || path) return cli_usage("info", USAGE, "unexpected argument \"%s\"", argv[i]);
        else path = argv[i];
    }
    if (!path) return cli_usage("info", USAGE, "no transport file given");
    wl_context ctx;
    if (cli_context(device, &ctx)) return CLI_FAIL;
    wl_transport t = NULL;
    wl_result r = wl_transport_load(ctx, path, &t);
    if (r != WL_OK) {
        int rc = cli_fail(ctx, r, "loading the transport");
        wl_context_release(ctx);
        return rc;
    }
    wl_transport_info in;
    memset(&in, 0, sizeof in);
    in.size = sizeof in;
    wl_transport_get_info(t, &in);
    size_t N = 6 * (size_t)in.n * in.n;
    printf("file: %s (%llu bytes)\n", path, (unsigned long long)in.bytes);
    if (in.mode == WL_TRANSPORT_IMAGE)
        printf("mode: image %u x %u\n", in.width, in.height);
    else
        printf("mode: vertex, %u vertices, film %u x %u%s\n", in.width, in.film_width, in.film_height,
               in.film_width ? "" : " (not recorded: render --size WxH)");
    printf("cube: 6 x %u x %u = %zu wavelet terms\n", in.n, in.n, N);
    printf("rows: %zu (%zu of %zu %s have rows), tiles: %zu of %u rows\n", in.rows,
           in.pixels_with_rows, in.pixels, in.mode == WL_TRANSPORT_IMAGE ? "pixels" : "vertices",
           in.tiles, in.tile_rows);
    printf("threshold: %g (relative L2 per row), values: %s, indices: %u bytes\n", in.threshold,
           in.quantization == WL_QUANT_BYTE ? "8-bit slabs x slab scale x row scale (sparse: half)"
                                            : "half x row scale",
           in.index_bytes);
    double dense = (double)in.rows * (double)N;
    printf("nnz: %llu, %.1f per row, %.3f%% of the dense matrix\n", (unsigned long long)in.nnz,
           in.rows ? (double)in.nnz / (double)in.rows : 0.0, dense > 0 ? 100.0 * (double)in.nnz / dense : 0.0);
    printf("camera: fov_x %g degrees, near %g, far %g\n", in.fov_x_degrees, in.near_clip, in.far_clip);
    if (in.mode == WL_TRANSPORT_IMAGE) { /* the pixel pattern, from the .miss beside it */
        char miss[4096];
        wl_miss_info mi = {.size = sizeof mi};
        snprintf(miss, sizeof miss, "%s.miss", path);
        if (wl_miss_info_read(ctx, miss, &mi) != WL_OK || mi.job_hash != in.job_hash)
            printf("pixel samples: unknown (no %s of this precompute)\n", miss);
        else if (mi.adaptive)
            printf("pixel samples: adaptive, 2 or all of a %u x %u grid (tolerance %g)\n", mi.samples,
                   mi.samples, mi.aa_tolerance);
        else
            printf("pixel samples: %u x %u (fixed)\n", mi.samples, mi.samples);
    }
    if (in.has_constant)
        printf("environment: constant radiance %g, %g, %g\n", in.constant_radiance[0],
               in.constant_radiance[1], in.constant_radiance[2]);
    else
        printf("envmap: %s (scale %g)\n", in.envmap[0] ? in.envmap : "(none)", in.envmap_scale);
    printf("sections:\n");
    uint64_t bytes = 0;
    const char *name;
    for (unsigned s = 0; (name = wl_transport_section(t, s, &bytes)); s++)
        printf("  %-12s %14llu bytes  %5.1f%%\n", name, (unsigned long long)bytes,
               in.bytes ? 100.0 * (double)bytes / (double)in.bytes : 0.0);
    wl_transport_release(t);
    wl_context_release(ctx);
    return CLI_OK;
}
