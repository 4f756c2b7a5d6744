/* relight precompute: ray-traces a scene's light transport into a .wlt file (image or vertex
 * mode), with a progress bar on a terminal, Ctrl-C that leaves a resumable journal, and the
 * occlusion-ray benchmark against raw Embree (--bench-rays). */
#define _POSIX_C_SOURCE 200809L
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"

static const char *USAGE =
    "relight precompute SCENE.xml -o T.wlt [--cube N] [--samples S | --aa-max S --aa-tolerance T]\n"
    "       [--threshold E] [--mode image|vertex] [--resume] [-D name=value ...] [--threads T]\n"
    "       [--bench-rays] [--sh K] [--bits 8|16] [--device SEL]";

int cmd_precompute(int argc, char **argv)
{
    const char *scene_path = NULL, *out = NULL, *device = NULL;
    wl_precompute_options po = WL_PRECOMPUTE_OPTIONS_DEFAULT;
    cli_scene_args sa = {0};
    int bench = 0;
    int rc = CLI_OK;
    const cli_value_opt values[] = {{"-o", &out}, {"--output", &out}, {"--device", &device}};
    for (int a = 1; a < argc; a++) {
        const char *arg = argv[a];
        int has_value = a + 1 < argc;
        int took = cli_scene_arg("precompute", USAGE, argc, argv, &a, &sa, &rc);
        if (took < 0) goto done;
        if (took || cli_value_arg(values, CLI_COUNT(values), argc, argv, &a)) continue;
        if (!strcmp(arg, "--help")) {
            printf("usage: %s\n"
                   "Traces the transport of SCENE (Mitsuba 3 XML) with Embree: image mode (the\n"
                   "scene's camera, S x S samples per pixel, diffuse and roughconductor) or vertex\n"
                   "mode (one row per mesh vertex, diffuse). Writes T.wlt and T.wlt.miss (image)\n"
                   "or T.wlt.ply (vertex). Defaults: --cube 32 --threshold 0.0015 --bits 8\n"
                   "(docs/TRANSPORT.md), and adaptive pixel samples: 2 of an --aa-max x --aa-max (4)\n"
                   "grid per pixel, all of them at silhouettes and material edges and where the 2\n"
                   "rows differ by more than --aa-tolerance (0.05, relative L1); --samples S fixes\n"
                   "S x S per pixel (docs/PRECOMPUTE.md). Vertex mode: --samples S sub-cells per texel\n"
                   "edge (1).\n"
                   "--sh K also projects every row onto K = L^2 spherical harmonics (K <= 1024) into\n"
                   "T.wlt.sh, the SH baseline (wl_relight_sh).\n"
                   "--bits 8 (the default) stores the dense slabs as bytes with a scale per slab\n"
                   "(each face's coarsest 4 x 4 terms as half floats), --bits 16 all as half\n"
                   "floats (docs/TRANSPORT.md, \"8-bit slabs\").\n"
                   "Ctrl-C stops after the current chunk; --resume continues.\n",
                   USAGE);
            rc = CLI_OK;
            goto done;
        } else if (!strcmp(arg, "--threshold") && has_value) {
            if (cli_parse_double(argv[++a], &po.threshold) || po.threshold < 0 || po.threshold > 1) {
                rc = cli_usage("precompute", USAGE, "--threshold wants a number in [0, 1], not \"%s\"",
                               argv[a]);
                goto done;
            }
        } else if (!strcmp(arg, "--mode") && has_value) {
            const char *m = argv[++a];
            if (!strcmp(m, "image"))
                po.mode = WL_TRANSPORT_IMAGE;
            else if (!strcmp(m, "vertex"))
                po.mode = WL_TRANSPORT_VERTEX;
            else {
                rc = cli_usage("precompute", USAGE, "--mode wants image or vertex, not \"%s\"", m);
                goto done;
            }
        } else if (!strcmp(arg, "--sh") && has_value) {
            unsigned long long K = 0, L = 0;
            if (!cli_parse_uint(argv[++a], 1024, &K))
                while (L * L < K) L++;
            if (K == 0 || L * L != K) {
                rc = cli_usage("precompute", USAGE,
                               "--sh wants K = L^2, a perfect square from 1 to 1024 (got \"%s\")",
                               argv[a]);
                goto done;
            }
            po.sh_terms = (unsigned)K;
        } else if (!strcmp(arg, "--bits") && has_value) {
            const char *b = argv[++a];
            if (strcmp(b, "8") && strcmp(b, "16")) {
                rc = cli_usage("precompute", USAGE, "--bits wants 8 or 16, not \"%s\"", b);
                goto done;
            }
            po.bits = (unsigned)atoi(b);
        } else if (!strcmp(arg, "--resume")) {
            po.resume = 1;
        } else if (!strcmp(arg, "--bench-rays")) {
            bench = 1;
        } else if ((rc = cli_positional("precompute", USAGE, arg, &scene_path, "scene")) != CLI_OK) {
            goto done;
        }
    }
    if (!scene_path) {
        rc = cli_usage("precompute", USAGE, "no scene");
        goto done;
    }
    if (!out) {
        rc = cli_usage("precompute", USAGE, "-o T.wlt is required");
        goto done;
    }
    if (sa.samples && (sa.aa_max || sa.aa_tolerance_set)) {
        rc = cli_usage("precompute", USAGE, "--samples S is the fixed pattern; --aa-max and "
                       "--aa-tolerance set the adaptive one (the default): give one or the other");
        goto done;
    }

    if (sa.cube) po.cube = sa.cube;
    if (sa.samples) po.samples = sa.samples;
    if (sa.aa_max) po.aa_max = sa.aa_max;
    if (sa.aa_tolerance_set) po.aa_tolerance = sa.aa_tolerance;
    if (sa.threads) po.threads = sa.threads;
    wl_context ctx;
    if (cli_context(device, &ctx) != CLI_OK) {
        rc = CLI_FAIL;
        goto done;
    }
    wl_scene scene = NULL;
    wl_result r = cli_scene_load(ctx, scene_path, &sa, &scene);
    if (r != WL_OK) {
        rc = cli_fail(ctx, r, "precompute");
        wl_context_release(ctx);
        goto done;
    }
    cli_progress pg;
    cli_progress_precompute(&pg, &po);
    wl_precompute_stats st;
    memset(&st, 0, sizeof st);
    st.size = sizeof st;
    r = wl_precompute(scene, out, &po, &st);
    cli_progress_end(&pg);
    if (r == WL_ERROR_CANCELLED) {
        fprintf(stderr, "relight: precompute interrupted; %s.partial is kept, run again with "
                        "--resume to continue\n", out);
        rc = CLI_FAIL;
    } else if (r != WL_OK) {
        rc = cli_fail(ctx, r, "precompute");
    } else {
        double rays_rate = st.trace_s > 0 ? st.occlusion_rays / st.trace_s : 0;
        printf("%s: %llu rows (%llu resumed), cube 6x%ux%u, ", scene_path,
               (unsigned long long)st.rows, (unsigned long long)st.rows_resumed,
               po.cube ? po.cube : 32, po.cube ? po.cube : 32);
        if (po.samples || po.mode == WL_TRANSPORT_VERTEX)
            printf("%u samples/pixel -> %s", (po.samples ? po.samples : 1) * (po.samples ? po.samples : 1), out);
        else
            printf("adaptive samples -> %s", out);
        if (po.sh_terms) printf(" + %s.sh (%u SH terms per row)", out, po.sh_terms);
        printf("\n");
        if (!po.samples && po.mode == WL_TRANSPORT_IMAGE) {
            unsigned m = po.aa_max ? po.aa_max : 4;
            printf("adaptive (tolerance %g): %llu pixels from 2 of %ux%u samples, %llu refined to all "
                   "%u; %llu edge pixels with all %u\n", po.aa_tolerance < 0 ? 0.05 : po.aa_tolerance,
                   (unsigned long long)(st.probe_pixels - st.refined_pixels), m, m,
                   (unsigned long long)st.refined_pixels, m * m, (unsigned long long)st.edge_pixels,
                   m * m);
        }
        printf("rays: %llu camera, %llu occlusion; %.3g occlusion rays/s over the row computation, "
               "%.3g over the whole run\n",
               (unsigned long long)st.camera_rays, (unsigned long long)st.occlusion_rays,
               rays_rate, st.total_s > 0 ? st.occlusion_rays / st.total_s : 0);
        struct rusage ru;
        getrusage(RUSAGE_SELF, &ru);
        printf("time: prepass %.2f s, rows %.2f s, encode%s %.2f s, total %.2f s wall; %.2f s CPU\n",
               st.prepass_s, st.trace_s, po.sh_terms ? " + SH projection" : "", st.encode_s, st.total_s,
               ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec +
                   ru.ru_stime.tv_usec * 1e-6);
    }
    if (rc == CLI_OK && bench) {
        wl_ray_bench b;
        memset(&b, 0, sizeof b);
        b.size = sizeof b;
        po.progress = NULL;
        r = wl_bench_rays(scene, &po, 0, &b);
        if (r != WL_OK) {
            rc = cli_fail(ctx, r, "bench-rays");
        } else {
            char pattern[32];
            if (po.samples || po.mode == WL_TRANSPORT_VERTEX)
                snprintf(pattern, sizeof pattern, "S %u", po.samples ? po.samples : 1);
            else
                snprintf(pattern, sizeof pattern, "adaptive");
            printf("bench-rays: relight precompute %s --bench-rays (cube %u, %s), %u threads, "
                   "first %llu pixels, %llu occlusion rays\n",
                   scene_path, po.cube ? po.cube : 32, pattern, b.threads,
                   (unsigned long long)b.pixels, (unsigned long long)b.rays);
            printf("bench-rays: precompute %.4g rays/s (%.3f s), raw rtcOccluded1 loop %.4g rays/s "
                   "(%.3f s): %.1f%% of raw\n",
                   b.precompute_rate, b.precompute_s, b.raw_rate, b.raw_s,
                   b.raw_rate > 0 ? 100.0 * b.precompute_rate / b.raw_rate : 0.0);
            double pc = b.precompute_cpu_s > 0 ? b.rays / b.precompute_cpu_s : 0;
            double rc_ = b.raw_cpu_s > 0 ? b.rays / b.raw_cpu_s : 0;
            printf("bench-rays: per CPU second: precompute %.4g rays/s, raw %.4g rays/s: %.1f%% of raw\n",
                   pc, rc_, rc_ > 0 ? 100.0 * pc / rc_ : 0.0);
        }
    }
    wl_scene_release(scene);
    wl_context_release(ctx);
done:
    cli_scene_args_free(&sa);
    return rc;
}
