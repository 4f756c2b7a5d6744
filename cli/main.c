/* relight: the command-line driver. Dispatches to one subcommand per file (cli/cmd_*.c). */
#include <stdio.h>
#include <string.h>

#include "cli.h"

typedef struct command {
    const char *name;
    wl_cmd_fn fn;
    const char *summary;
} command;

static const command commands[] = {
    {"demo", cmd_demo, "approximate a built-in sky with 0.1% and 1% of its wavelet terms"},
    {"devices", cmd_devices, "list OpenCL platforms and devices"},
    {"env", cmd_env, "filter a lat-long HDR image into a cubemap, write it back as lat-long"},
    {"approx", cmd_approx, "wavelet, SH or linear-wavelet approximation of an environment, with its error"},
    {"bench-lighting", cmd_bench_lighting, "benchmark: lighting transform + selection, bandwidth"},
    {"render", cmd_render, "relight a precomputed transport under an environment (one frame)"},
    {"bench", cmd_bench, "benchmark: speed against error of sparse relighting, with baselines"},
    {"info", cmd_info, "what a .wlt transport file holds, and its sparsity"},
    {"bench-sh", cmd_bench_sh, "benchmark: SH projection of a cubemap against bandwidth"},
    {"precompute", cmd_precompute, "ray-trace a scene's transport into a .wlt file (Embree)"},
    {"reference", cmd_reference, "brute-force reference image of the precompute's integral"},
    {"report", cmd_report, "speed against error of every method under several environments: CSV, plots, report.md"},
};

static void usage(FILE *f)
{
    fprintf(f, "relight %s: all-frequency relighting with Haar wavelets\n\nusage: relight <command> [options]\n\ncommands:\n",
            wl_version_string());
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        fprintf(f, "  %-16s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\nEvery command takes --device SEL (index or name substring; default $WAVELIGHT_DEVICE, else 0)\n"
               "and --help.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return CLI_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
        usage(stdout);
        return CLI_OK;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("relight %s\n", wl_version_string());
        return CLI_OK;
    }
    for (size_t i = 0; i < sizeof commands / sizeof commands[0]; i++)
        if (!strcmp(argv[1], commands[i].name)) return commands[i].fn(argc - 1, argv + 1);
    fprintf(stderr, "relight: unknown command \"%s\"\n\n", argv[1]);
    usage(stderr);
    return CLI_USAGE;
}
