/* The device layer: platform and device enumeration and selection, the context and its queue,
 * error messages, the per-context cache of built programs and kernels, and the per-context state
 * slots that modules own (wl_module_state). */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/kernels_embedded.h"
#include "core/wl_internal.h"

/* From cl_ext.h (cl_khr_icd); returned by the ICD loader when no platform is installed. */
#ifndef CL_PLATFORM_NOT_FOUND_KHR
#define CL_PLATFORM_NOT_FOUND_KHR -1001
#endif

#define WL_STR2(x) #x
#define WL_STR(x) WL_STR2(x)

unsigned wl_version_number(void) { return WL_VERSION_NUMBER; }

const char *wl_version_string(void)
{
    return WL_STR(WL_VERSION_MAJOR) "." WL_STR(WL_VERSION_MINOR) "." WL_STR(WL_VERSION_PATCH);
}

const char *wl_result_name(wl_result r)
{
    switch (r) {
    case WL_OK: return "WL_OK";
    case WL_ERROR_INVALID_ARGUMENT: return "WL_ERROR_INVALID_ARGUMENT";
    case WL_ERROR_OUT_OF_MEMORY: return "WL_ERROR_OUT_OF_MEMORY";
    case WL_ERROR_IO: return "WL_ERROR_IO";
    case WL_ERROR_BAD_DATA: return "WL_ERROR_BAD_DATA";
    case WL_ERROR_NO_DEVICE: return "WL_ERROR_NO_DEVICE";
    case WL_ERROR_OPENCL: return "WL_ERROR_OPENCL";
    case WL_ERROR_KERNEL_BUILD: return "WL_ERROR_KERNEL_BUILD";
    case WL_ERROR_UNSUPPORTED: return "WL_ERROR_UNSUPPORTED";
    case WL_ERROR_CANCELLED: return "WL_ERROR_CANCELLED";
    default: return "WL_ERROR_UNKNOWN";
    }
}

/* ---- Errors -------------------------------------------------------------------------------- */

/* Failures that have no context to hold them (context creation, enumeration). */
static _Thread_local wl_result tls_error;
static _Thread_local char tls_message[WL_MESSAGE_MAX];

wl_result wl_vfail(wl_context ctx, wl_result code, const char *fmt, va_list ap)
{
    char *msg = ctx ? ctx->message : tls_message;
    vsnprintf(msg, WL_MESSAGE_MAX, fmt, ap);
    if (ctx)
        ctx->last_error = code;
    else
        tls_error = code;
    return code;
}

wl_result wl_fail(wl_context ctx, wl_result code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    wl_vfail(ctx, code, fmt, ap);
    va_end(ap);
    return code;
}

const char *wl_last_error_message(wl_context ctx) { return ctx ? ctx->message : tls_message; }
wl_result wl_last_error(wl_context ctx) { return ctx ? ctx->last_error : tls_error; }

void wl_clear_error(wl_context ctx)
{
    if (ctx) {
        ctx->last_error = WL_OK;
        ctx->message[0] = 0;
    } else {
        tls_error = WL_OK;
        tls_message[0] = 0;
    }
}

const char *wl_cl_error_name(cl_int err)
{
    switch (err) {
#define E(x) case x: return #x;
        E(CL_DEVICE_NOT_FOUND) E(CL_DEVICE_NOT_AVAILABLE) E(CL_COMPILER_NOT_AVAILABLE)
        E(CL_MEM_OBJECT_ALLOCATION_FAILURE) E(CL_OUT_OF_RESOURCES) E(CL_OUT_OF_HOST_MEMORY)
        E(CL_BUILD_PROGRAM_FAILURE) E(CL_INVALID_VALUE) E(CL_INVALID_DEVICE)
        E(CL_INVALID_CONTEXT) E(CL_INVALID_COMMAND_QUEUE) E(CL_INVALID_MEM_OBJECT)
        E(CL_INVALID_PROGRAM) E(CL_INVALID_PROGRAM_EXECUTABLE) E(CL_INVALID_KERNEL_NAME)
        E(CL_INVALID_KERNEL) E(CL_INVALID_ARG_INDEX) E(CL_INVALID_ARG_VALUE)
        E(CL_INVALID_ARG_SIZE) E(CL_INVALID_KERNEL_ARGS) E(CL_INVALID_WORK_DIMENSION)
        E(CL_INVALID_WORK_GROUP_SIZE) E(CL_INVALID_WORK_ITEM_SIZE) E(CL_INVALID_GLOBAL_OFFSET)
        E(CL_INVALID_BUFFER_SIZE) E(CL_INVALID_GLOBAL_WORK_SIZE) E(CL_PLATFORM_NOT_FOUND_KHR)
        E(CL_INVALID_PLATFORM) E(CL_INVALID_OPERATION) E(CL_INVALID_BUILD_OPTIONS)
#undef E
    default: return "unknown OpenCL error";
    }
}

wl_result wl_cl_fail(wl_context ctx, cl_int err, const char *what)
{
    wl_result code = WL_ERROR_OPENCL;
    if (err == CL_MEM_OBJECT_ALLOCATION_FAILURE || err == CL_OUT_OF_HOST_MEMORY ||
        err == CL_INVALID_BUFFER_SIZE)
        code = WL_ERROR_OUT_OF_MEMORY;
    return wl_fail(ctx, code, "OpenCL error %d (%s) in %s", (int)err, wl_cl_error_name(err),
                   what);
}

double wl_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- Devices -------------------------------------------------------------------------------- */

typedef struct device_entry {
    cl_platform_id platform;
    cl_device_id device;
} device_entry;

#define WL_MAX_DEVICES 64

/* All devices of all platforms, in a stable order: platforms as the ICD loader lists them,
 * devices as each platform lists them. */
static wl_result list_devices(device_entry *out, unsigned *count)
{
    cl_platform_id platforms[16];
    cl_uint np = 0;
    *count = 0;
    cl_int err = clGetPlatformIDs(16, platforms, &np);
    if (err == CL_PLATFORM_NOT_FOUND_KHR || np == 0)
        return wl_fail(NULL, WL_ERROR_NO_DEVICE,
                       "no OpenCL platform found: install an OpenCL driver (for the CPU: "
                       "Debian's pocl-opencl-icd) and check /etc/OpenCL/vendors");
    if (err != CL_SUCCESS) return wl_cl_fail(NULL, err, "clGetPlatformIDs");
    for (cl_uint p = 0; p < np && np <= 16; p++) {
        cl_device_id devs[WL_MAX_DEVICES];
        cl_uint nd = 0;
        if (clGetDeviceIDs(platforms[p], CL_DEVICE_TYPE_ALL, WL_MAX_DEVICES, devs, &nd) != CL_SUCCESS)
            continue;
        for (cl_uint d = 0; d < nd && *count < WL_MAX_DEVICES; d++) {
            out[*count].platform = platforms[p];
            out[*count].device = devs[d];
            (*count)++;
        }
    }
    if (*count == 0)
        return wl_fail(NULL, WL_ERROR_NO_DEVICE, "OpenCL platforms found, but no devices");
    return WL_OK;
}

/* Copies an info string, truncated to the field (OpenCL refuses a short buffer outright, and
 * PoCL's version string runs past 100 characters). */
static void info_string(cl_platform_id p, cl_device_id d, cl_uint what, char *dst, size_t cap)
{
    char tmp[1024] = "";
    if (p)
        clGetPlatformInfo(p, what, sizeof tmp - 1, tmp, NULL);
    else
        clGetDeviceInfo(d, what, sizeof tmp - 1, tmp, NULL);
    tmp[sizeof tmp - 1] = 0;
    snprintf(dst, cap, "%s", tmp);
}

static void describe(const device_entry *e, unsigned index, wl_device_desc *d)
{
    memset(d, 0, sizeof *d);
    d->index = index;
    info_string(e->platform, NULL, CL_PLATFORM_NAME, d->platform, sizeof d->platform);
    info_string(NULL, e->device, CL_DEVICE_NAME, d->name, sizeof d->name);
    info_string(NULL, e->device, CL_DEVICE_VERSION, d->version, sizeof d->version);
    cl_device_type type = 0;
    clGetDeviceInfo(e->device, CL_DEVICE_TYPE, sizeof type, &type, NULL);
    d->is_cpu = (type & CL_DEVICE_TYPE_CPU) != 0;
    cl_uint cu = 0;
    clGetDeviceInfo(e->device, CL_DEVICE_MAX_COMPUTE_UNITS, sizeof cu, &cu, NULL);
    d->compute_units = cu;
    cl_ulong mem = 0;
    clGetDeviceInfo(e->device, CL_DEVICE_GLOBAL_MEM_SIZE, sizeof mem, &mem, NULL);
    d->global_mem_bytes = mem;
    mem = 0;
    clGetDeviceInfo(e->device, CL_DEVICE_LOCAL_MEM_SIZE, sizeof mem, &mem, NULL);
    d->local_mem_bytes = mem;
    size_t wg = 0;
    clGetDeviceInfo(e->device, CL_DEVICE_MAX_WORK_GROUP_SIZE, sizeof wg, &wg, NULL);
    d->max_work_group_size = wg;
}

wl_result wl_enumerate_devices(wl_device_desc *out, size_t cap, size_t *count)
{
    if (!count) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_enumerate_devices: count is NULL");
    device_entry devs[WL_MAX_DEVICES];
    unsigned n = 0;
    *count = 0;
    WL_CHECK(list_devices(devs, &n));
    for (unsigned i = 0; i < n && i < cap; i++) describe(&devs[i], i, &out[i]);
    *count = n;
    return WL_OK;
}

static int contains_nocase(const char *hay, const char *needle)
{
    size_t nl = strlen(needle);
    for (const char *h = hay; *h; h++) {
        size_t k = 0;
        while (k < nl && h[k] && tolower((unsigned char)h[k]) == tolower((unsigned char)needle[k])) k++;
        if (k == nl) return 1;
    }
    return nl == 0;
}

/* Resolves a selector (index or name substring) to one entry; the error lists the devices. */
static wl_result select_device(const char *selector, const device_entry *devs, unsigned n,
                               unsigned *chosen)
{
    if (!selector || !*selector) {
        *chosen = 0;
        return WL_OK;
    }
    char *end = NULL;
    unsigned long idx = strtoul(selector, &end, 10);
    if (end != selector && *end == 0) {
        if (idx < n) {
            *chosen = (unsigned)idx;
            return WL_OK;
        }
    } else {
        for (unsigned i = 0; i < n; i++) {
            wl_device_desc d;
            describe(&devs[i], i, &d);
            char full[300];
            snprintf(full, sizeof full, "%s / %s", d.platform, d.name);
            if (contains_nocase(full, selector)) {
                *chosen = i;
                return WL_OK;
            }
        }
    }
    char list[2048] = "";
    size_t used = 0;
    for (unsigned i = 0; i < n && used < sizeof list - 300; i++) {
        wl_device_desc d;
        describe(&devs[i], i, &d);
        used += (size_t)snprintf(list + used, sizeof list - used, "\n  %u: %s / %s", i, d.platform, d.name);
    }
    return wl_fail(NULL, WL_ERROR_NO_DEVICE, "no OpenCL device matches \"%s\"; devices are:%s",
                   selector, list);
}

wl_result wl_context_create(const wl_context_options *opts, wl_context *out)
{
    if (!out) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_context_create: out is NULL");
    *out = NULL;
    wl_context_options o = WL_CONTEXT_OPTIONS_DEFAULT;
    WL_CHECK(wl_options_copy(NULL, "wl_context_create: opts", "wl_context_options", &o, sizeof o,
                             sizeof o, opts));
    const char *selector = o.device ? o.device : getenv("WAVELIGHT_DEVICE");

    device_entry devs[WL_MAX_DEVICES];
    unsigned n = 0, chosen = 0;
    WL_CHECK(list_devices(devs, &n));
    WL_CHECK(select_device(selector, devs, n, &chosen));

    wl_context ctx = calloc(1, sizeof *ctx);
    if (ctx) ctx->programs = calloc(wl_kernel_source_count, sizeof *ctx->programs);
    if (!ctx || !ctx->programs) {
        free(ctx);
        return wl_fail(NULL, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    ctx->refcount = 1;
    ctx->platform = devs[chosen].platform;
    ctx->device = devs[chosen].device;
    describe(&devs[chosen], chosen, &ctx->desc);

    cl_int err = CL_SUCCESS;
    cl_context_properties props[] = {CL_CONTEXT_PLATFORM, (cl_context_properties)ctx->platform, 0};
    ctx->cl = clCreateContext(props, 1, &ctx->device, NULL, NULL, &err);
    if (err == CL_SUCCESS) ctx->queue = clCreateCommandQueue(ctx->cl, ctx->device, 0, &err);
    if (err != CL_SUCCESS) {
        wl_cl_fail(NULL, err, "creating the OpenCL context and queue");
        wl_context_release(ctx);
        return WL_ERROR_OPENCL;
    }
    *out = ctx;
    return WL_OK;
}

void wl_context_retain(wl_context ctx)
{
    if (ctx) ctx->refcount++;
}

void wl_context_release(wl_context ctx)
{
    if (!ctx || --ctx->refcount > 0) return;
    for (size_t i = ctx->module_count; i-- > 0;) {
        const wl_module_slot *m = &ctx->modules[i];
        if (m->desc->destroy) m->desc->destroy(ctx, m->state);
        free(m->state);
    }
    free(ctx->modules);
    for (size_t i = 0; i < ctx->kernel_count; i++) clReleaseKernel(ctx->kernels[i].kernel);
    free(ctx->kernels);
    for (unsigned i = 0; i < wl_kernel_source_count; i++)
        if (ctx->programs[i]) clReleaseProgram(ctx->programs[i]);
    free(ctx->programs);
    if (ctx->queue) {
        clFinish(ctx->queue);
        clReleaseCommandQueue(ctx->queue);
    }
    if (ctx->cl) clReleaseContext(ctx->cl);
    free(ctx);
}

wl_result wl_context_device(wl_context ctx, wl_device_desc *out)
{
    if (!ctx || !out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_context_device: NULL argument");
    *out = ctx->desc;
    return WL_OK;
}

wl_result wl_finish(wl_context ctx)
{
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_finish: ctx is NULL");
    WL_CL_CHECK(ctx, clFinish(ctx->queue));
    return WL_OK;
}

wl_result wl_check_cube_size(wl_context ctx, unsigned n)
{
    if (n == 0 || n > WL_CUBE_MAX || (n & (n - 1)))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "cube size %u is not a power of two between 1 and %d", n, WL_CUBE_MAX);
    return WL_OK;
}

/* ---- Programs and kernels ------------------------------------------------------------------ */

static int find_source(const char *name)
{
    for (unsigned i = 0; i < wl_kernel_source_count; i++)
        if (strcmp(wl_kernel_sources[i].name, name) == 0) return (int)i;
    return -1;
}

wl_result wl_build_program(wl_context ctx, const char *name, const char *src, size_t len,
                           cl_program *out)
{
    /* The prelude (kernels/wl_contract.h, kernels/common.cl) in front of the program; a prelude
     * file built as a program gets only the ones before it. */
    const char **srcs = malloc((wl_kernel_prelude_count + 1) * sizeof *srcs);
    size_t *lens = malloc((wl_kernel_prelude_count + 1) * sizeof *lens);
    if (!srcs || !lens) {
        free(srcs);
        free(lens);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    cl_uint ns = 0;
    for (unsigned i = 0; i < wl_kernel_prelude_count && strcmp(name, wl_kernel_sources[i].name) != 0;
         i++) {
        srcs[ns] = (const char *)wl_kernel_sources[i].data;
        lens[ns++] = wl_kernel_sources[i].size;
    }
    srcs[ns] = src;
    lens[ns++] = len;

    cl_int err;
    cl_program prog = clCreateProgramWithSource(ctx->cl, ns, srcs, lens, &err);
    free(srcs);
    free(lens);
    if (err != CL_SUCCESS) return wl_cl_fail(ctx, err, "clCreateProgramWithSource");
    /* WL_HAS_FMA: the device fuses multiply-adds in hardware (kernels/double_product/sparse_product.cl uses fma() then;
     * a software fma would be slow). */
    cl_device_fp_config fp = 0;
    clGetDeviceInfo(ctx->device, CL_DEVICE_SINGLE_FP_CONFIG, sizeof fp, &fp, NULL);
    const char *opts = (fp & CL_FP_FMA) && !(fp & CL_FP_SOFT_FLOAT) ? "-cl-std=CL1.2 -DWL_HAS_FMA=1"
                                                                    : "-cl-std=CL1.2";
    err = clBuildProgram(prog, 1, &ctx->device, opts, NULL, NULL);
    if (err != CL_SUCCESS) {
        size_t log_size = 0;
        clGetProgramBuildInfo(prog, ctx->device, CL_PROGRAM_BUILD_LOG, 0, NULL, &log_size);
        char *log = malloc(log_size + 1);
        if (log) {
            log[0] = 0;
            clGetProgramBuildInfo(prog, ctx->device, CL_PROGRAM_BUILD_LOG, log_size, log, NULL);
            log[log_size] = 0;
        }
        wl_fail(ctx, WL_ERROR_KERNEL_BUILD, "building kernels/%s.cl for %s failed (%s):\n%s", name,
                ctx->desc.name, wl_cl_error_name(err), log ? log : "(no build log)");
        free(log);
        clReleaseProgram(prog);
        return WL_ERROR_KERNEL_BUILD;
    }
    *out = prog;
    return WL_OK;
}

/* Makes room for one more element in a table of *cap elements of `size` bytes (doubling). */
static int grow(void **table, size_t *cap, size_t count, size_t size)
{
    if (count < *cap) return 1;
    size_t want = *cap ? 2 * *cap : 16;
    if (want > SIZE_MAX / size) return 0;
    void *t = realloc(*table, want * size);
    if (!t) return 0;
    *table = t;
    *cap = want;
    return 1;
}

wl_result wl_get_kernel(wl_context ctx, const char *program, const char *name, cl_kernel *out)
{
    int index = find_source(program);
    if (index < 0)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "no kernel program \"%s\" is embedded", program);
    for (size_t i = 0; i < ctx->kernel_count; i++)
        if (ctx->kernels[i].program == (unsigned)index && strcmp(ctx->kernels[i].name, name) == 0) {
            *out = ctx->kernels[i].kernel;
            return WL_OK;
        }
    if (!ctx->programs[index])
        WL_CHECK(wl_build_program(ctx, wl_kernel_sources[index].name,
                                  (const char *)wl_kernel_sources[index].data,
                                  wl_kernel_sources[index].size, &ctx->programs[index]));
    void *table = ctx->kernels;
    int grown = grow(&table, &ctx->kernel_cap, ctx->kernel_count, sizeof *ctx->kernels);
    ctx->kernels = table;
    if (!grown) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for kernel %s", name);
    cl_int err;
    cl_kernel k = clCreateKernel(ctx->programs[index], name, &err);
    if (err != CL_SUCCESS) return wl_cl_fail(ctx, err, name);
    ctx->kernels[ctx->kernel_count].program = (unsigned)index;
    ctx->kernels[ctx->kernel_count].name = name;
    ctx->kernels[ctx->kernel_count].kernel = k;
    ctx->kernel_count++;
    *out = k;
    return WL_OK;
}

/* ---- Per-context module state --------------------------------------------------------------- */

wl_result wl_module_state(wl_context ctx, const wl_module_desc *m, void **out)
{
    for (size_t i = 0; i < ctx->module_count; i++)
        if (ctx->modules[i].desc == m) {
            *out = ctx->modules[i].state;
            return WL_OK;
        }
    void *table = ctx->modules;
    int grown = grow(&table, &ctx->module_cap, ctx->module_count, sizeof *ctx->modules);
    ctx->modules = table;
    void *state = grown ? calloc(1, m->size ? m->size : 1) : NULL;
    if (!state)
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for the %s state", m->name);
    ctx->modules[ctx->module_count].desc = m;
    ctx->modules[ctx->module_count].state = state;
    ctx->module_count++;
    *out = state;
    return WL_OK;
}

wl_result wl_set_args(wl_context ctx, cl_kernel k, const char *name, unsigned count, ...)
{
    va_list ap;
    va_start(ap, count);
    for (unsigned i = 0; i < count; i++) {
        size_t size = va_arg(ap, size_t);
        const void *ptr = va_arg(ap, const void *);
        cl_int err = clSetKernelArg(k, i, size, ptr);
        if (err != CL_SUCCESS) {
            va_end(ap);
            char what[160];
            snprintf(what, sizeof what, "clSetKernelArg(%s, %u)", name, i);
            return wl_cl_fail(ctx, err, what);
        }
    }
    va_end(ap);
    return WL_OK;
}

size_t wl_kernel_group_size(wl_context ctx, cl_kernel k)
{
    size_t max_wg = 1, multiple = 1;
    clGetKernelWorkGroupInfo(k, ctx->device, CL_KERNEL_WORK_GROUP_SIZE, sizeof max_wg, &max_wg, NULL);
    clGetKernelWorkGroupInfo(k, ctx->device, CL_KERNEL_PREFERRED_WORK_GROUP_SIZE_MULTIPLE,
                             sizeof multiple, &multiple, NULL);
    if (multiple == 0) multiple = 1;
    /* WAVELIGHT_LOCAL_SIZE lets tests prove results do not depend on the group size. */
    const char *env = getenv("WAVELIGHT_LOCAL_SIZE");
    size_t want = env ? (size_t)strtoul(env, NULL, 10) : 0;
    if (want == 0) want = 4 * multiple; /* a few vector lanes' worth: enough to amortize a group */
    if (want > max_wg) want = max_wg;
    return want ? want : 1;
}

wl_result wl_launch_1d(wl_context ctx, cl_kernel k, size_t global, size_t local)
{
    if (global == 0) return WL_OK;
    if (local == 0) local = wl_kernel_group_size(ctx, k);
    size_t rounded = (global + local - 1) / local * local;
    cl_int err = clEnqueueNDRangeKernel(ctx->queue, k, 1, NULL, &rounded, &local, 0, NULL, NULL);
    if (err != CL_SUCCESS) {
        char name[128] = "kernel";
        clGetKernelInfo(k, CL_KERNEL_FUNCTION_NAME, sizeof name - 1, name, NULL);
        char what[200];
        snprintf(what, sizeof what, "clEnqueueNDRangeKernel(%s, global %zu, local %zu)", name,
                 rounded, local);
        return wl_cl_fail(ctx, err, what);
    }
    return WL_OK;
}
