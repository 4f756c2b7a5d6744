/* relight devices: lists every OpenCL platform and device, with the index a selector names. */
#include <stdio.h>
#include <string.h>

#include "cli.h"

static const char *USAGE = "relight devices";

int cmd_devices(int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help")) {
            printf("usage: %s\nLists OpenCL devices; select one with --device or WAVELIGHT_DEVICE.\n", USAGE);
            return CLI_OK;
        }
        return cli_usage("devices", USAGE, "unknown option \"%s\"", argv[i]);
    }
    wl_device_desc devs[64];
    size_t count = 0;
    wl_result r = wl_enumerate_devices(devs, 64, &count);
    if (r != WL_OK) return cli_fail(NULL, r, "listing OpenCL devices");
    const char *last = "";
    for (size_t i = 0; i < count && i < 64; i++) {
        if (strcmp(last, devs[i].platform)) printf("platform: %s\n", devs[i].platform);
        last = devs[i].platform;
        printf("  [%u] %s (%s, %s, %u compute units, %.1f GiB global, %.0f KiB local, max group %zu)\n",
               devs[i].index, devs[i].name, devs[i].is_cpu ? "CPU" : "accelerator", devs[i].version,
               devs[i].compute_units, (double)devs[i].global_mem_bytes / (1u << 30),
               (double)devs[i].local_mem_bytes / 1024.0, devs[i].max_work_group_size);
    }
    return CLI_OK;
}
