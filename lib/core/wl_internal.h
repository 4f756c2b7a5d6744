/* Private to the library: the context's OpenCL state, error reporting, and the helpers every
 * module uses to build programs, fetch kernels and launch them. Never installed. */
#ifndef WL_INTERNAL_H
#define WL_INTERNAL_H

#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>
#include <stdarg.h>

#include "wavelight.h"
#include "wl_contract.h" /* constants shared with the kernels */

#ifdef __cplusplus
extern "C" {
#endif

#define WL_MESSAGE_MAX 8192
/* The largest image the library reads (environments): 16384 x 8192, the largest lat-long HDRIs
 * published, is 2^27 pixels; at 4 float channels that is 2 GiB while it is read. */
#define WL_IMAGE_MAX_SIDE 65536u
#define WL_IMAGE_MAX_PIXELS (1u << 27)
#define WL_PI 3.14159265358979323846

typedef struct wl_kernel_slot {
    unsigned program;   /* index into wl_kernel_sources */
    const char *name;   /* static string */
    cl_kernel kernel;
} wl_kernel_slot;

/* What a module keeps per context (wl_module_state): its description is the key. */
typedef struct wl_module_desc {
    const char *name;                             /* the module, for messages */
    size_t size;                                  /* bytes of state, zeroed when created */
    void (*destroy)(wl_context ctx, void *state); /* frees what the state holds (not the state
                                                     itself), at wl_context_release; may be NULL */
} wl_module_desc;

typedef struct wl_module_slot {
    const wl_module_desc *desc;
    void *state;
} wl_module_slot;

/* A context is used by one thread at a time (like an OpenCL command queue owner). */
struct wl_context_t {
    int refcount;
    cl_platform_id platform;
    cl_device_id device;
    cl_context cl;
    cl_command_queue queue;
    wl_device_desc desc;
    cl_program *programs;    /* wl_kernel_source_count, by index into wl_kernel_sources, built lazily */
    wl_kernel_slot *kernels; /* kernel_count of kernel_cap, grown as kernels are first used */
    size_t kernel_count, kernel_cap;
    wl_module_slot *modules; /* module_count of module_cap, in order of creation */
    size_t module_count, module_cap;
    wl_result last_error;
    char message[WL_MESSAGE_MAX];
};

/* The state module m keeps on ctx, created (m->size bytes, zeroed) on first use and released
 * with the context (m->destroy first, modules in reverse order of creation, before the context's
 * kernels, programs and queue). The context knows nothing of what it holds. */
wl_result wl_module_state(wl_context ctx, const wl_module_desc *m, void **out);

struct wl_buffer_t {
    wl_context ctx; /* retained */
    cl_mem mem;
    size_t size;
};

/* Records the error on ctx (or the thread's slot if ctx is NULL) and returns code. */
wl_result wl_fail(wl_context ctx, wl_result code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
wl_result wl_vfail(wl_context ctx, wl_result code, const char *fmt, va_list ap);
/* Maps an OpenCL error to a wavelight error with a message naming the call. */
wl_result wl_cl_fail(wl_context ctx, cl_int err, const char *what);
const char *wl_cl_error_name(cl_int err);

#define WL_CL_CHECK(ctx, call)                                                          \
    do {                                                                                \
        cl_int wl_err_ = (call);                                                        \
        if (wl_err_ != CL_SUCCESS) return wl_cl_fail((ctx), wl_err_, #call);            \
    } while (0)

#define WL_CHECK(call)                                                                  \
    do {                                                                                \
        wl_result wl_r_ = (call);                                                       \
        if (wl_r_ != WL_OK) return wl_r_;                                               \
    } while (0)

/* ---- Structs that start with size_t size (lib/core/options.c; the rule: include/wavelight.h) ----
 * min_size is the size of the struct's first version (offsetof the first field added later, or
 * sizeof the struct when it has had one version); what names the call and argument in messages
 * ("wl_scene_load: opts"), type the struct ("wl_scene_options"). */
/* An input: dst (dst_size bytes) holds the defaults; src, if not NULL, must have a size in
 * [min_size, dst_size], and its fields up to that size replace the defaults (dst->size stays). */
wl_result wl_options_copy(wl_context ctx, const char *what, const char *type, void *dst,
                          size_t dst_size, size_t min_size, const void *src);
/* An output: out must not be NULL and must have a size in [min_size, full_size]. */
wl_result wl_options_check(wl_context ctx, const char *what, const char *type, const void *out,
                           size_t full_size, size_t min_size);
/* Writes full's fields (a whole struct of the library's size) into out up to out->size, which it
 * keeps; call after wl_options_check. */
void wl_options_store(void *out, const void *full);

/* Builds the OpenCL source src (kernels/common.cl prepended) as the program `name`; on failure
 * the message names kernels/<name>.cl and the device, and carries the device's build log. */
wl_result wl_build_program(wl_context ctx, const char *name, const char *src, size_t len,
                           cl_program *out);

/* The kernel `name` from program `program` (a kernels/<program>.cl file), built on first use and
 * cached in the context. */
wl_result wl_get_kernel(wl_context ctx, const char *program, const char *name, cl_kernel *out);

/* Sets kernel arguments from (size, pointer) pairs; returns a wavelight error naming the kernel. */
wl_result wl_set_args(wl_context ctx, cl_kernel k, const char *name, unsigned count, ...);

/* Enqueues a 1-D launch of `global` work-items, rounded up to a multiple of the preferred
 * work-group size multiple (kernels bound-check their id). local = 0 picks it for you. */
wl_result wl_launch_1d(wl_context ctx, cl_kernel k, size_t global, size_t local);
/* The work-group size a 1-D launch of k uses when local = 0. */
size_t wl_kernel_group_size(wl_context ctx, cl_kernel k);

/* Device buffer helpers for internal use. */
wl_result wl_mem_alloc(wl_context ctx, size_t bytes, cl_mem *out);
wl_result wl_mem_write(wl_context ctx, cl_mem m, size_t offset, size_t bytes, const void *src);
wl_result wl_mem_read(wl_context ctx, cl_mem m, size_t offset, size_t bytes, void *dst);
void wl_mem_free(cl_mem m);
/* A buffer's size in bytes; 0 for NULL or when the query fails. */
size_t wl_mem_size(cl_mem m);

/* The whole file at path mapped read-only (lib/io/mapped_file.c): *data stays valid until
 * wl_file_unmap(*data, *size); an empty file gives size 0. Errors name the file. */
wl_result wl_file_map(wl_context ctx, const char *path, const uint8_t **data, size_t *size);
void wl_file_unmap(const uint8_t *data, size_t size);

/* ---- Haar on device memory (lib/wavelet/haar.c) ---- */
/* Forward Haar of `count` signals of 6 n^2 floats. Element e of signal s is read at
 * in[s * in_signal_stride + e * in_elem_stride] (in floats), so interleaved RGB cubemaps are read
 * directly (count 3, strides 1 and 3). Writes planar coefficients: out[s * 6n^2 + index]. */
wl_result wl_haar_forward_mem(wl_context ctx, unsigned n, size_t count, cl_mem in,
                              size_t in_signal_stride, size_t in_elem_stride, cl_mem out);
/* Inverse of the above: planar coefficients in, texels written with the given strides. */
wl_result wl_haar_inverse_mem(wl_context ctx, unsigned n, size_t count, cl_mem in, cl_mem out,
                              size_t out_signal_stride, size_t out_elem_stride);

/* ---- Cubemaps (lib/sphere/cubemap.c) ---- */
struct wl_cubemap_t {
    wl_context ctx; /* retained: errors about the cube go here */
    unsigned n;
    float *data;    /* 6 n^2 RGB texels, layout of wavelight.h */
};
/* Unnormalised direction through face coordinates (a, b) in [-1, 1]^2, a along the column i,
 * b along the row j (docs/CONVENTIONS.md). */
void wl_cube_face_point(unsigned face, double a, double b, double dir[3]);
/* v / |v| into out, scaled by the largest |component| first so that neither tiny nor huge
 * finite vectors underflow or overflow; 0 (out untouched) for a zero or non-finite v. */
int wl_unit_vector(const double v[3], double out[3]);

/* ---- Lighting selection on the device (lib/wavelet/select.c) ---- */
/* The last selection of l, still on the device: *count indices (uint, ascending) in *index and
 * *count RGB triples (interleaved floats) in *rgb. Produced by work queued on the context's queue,
 * so kernels queued after it see it; valid until the next select or set_env on l. */
wl_result wl_lighting_device_selection(wl_lighting l, cl_mem *index, cl_mem *rgb, size_t *count);
/* The context and cube size a lighting pipeline was created with (the relighting product checks
 * them against the transport's). */
wl_context wl_lighting_context(wl_lighting l);
unsigned wl_lighting_cube_size(wl_lighting l);

/* The environment image as Mitsuba 3's envmap interpolates it (lib/sphere/envmap.c): bilinear in
 * (u, v) with column c at u = (c + 0.5) / w, periodic, and row r at v = r / (h - 1), clamped.
 * rgb is w x h interleaved RGB; shared by the cube filter and the reference's lookups. */
void wl_latlong_eval(const float *rgb, unsigned w, unsigned h, double u, double v, double out[3]);

/* Validates a cube size: a power of two in [1, WL_CUBE_MAX]. */
wl_result wl_check_cube_size(wl_context ctx, unsigned n);
/* floor(log2 v) for v >= 1 (0 for v = 0): log2 n of a cube size. */
static inline unsigned wl_log2u(unsigned v)
{
    unsigned l = 0;
    while (v > 1) {
        v >>= 1;
        l++;
    }
    return l;
}

/* Internal image I/O (lib/formats/image_io.cpp, through OpenImageIO). *rgb is malloc'ed, 3 channels,
 * in the working space (linear Rec. 709 / D65). */
wl_result wl_image_read_rgb(wl_context ctx, const char *path, float **rgb, unsigned *width,
                            unsigned *height, unsigned *channels);
/* What wl_image_read_color did to the file's pixels (the colour fields of wl_env_report). */
typedef struct wl_image_color {
    unsigned transfer;         /* WL_TRANSFER_* */
    unsigned conversion;       /* WL_COLOR_* */
    int has_chromaticities;
    float chromaticities[8];
    double matrix[9];          /* row-major; identity when conversion is WL_COLOR_NONE */
} wl_image_color;
/* wl_image_read_rgb that also says which conversion it applied (color may be NULL). */
wl_result wl_image_read_color(wl_context ctx, const char *path, float **rgb, unsigned *width,
                              unsigned *height, unsigned *channels, wl_image_color *color);

/* Monotonic clock in seconds. */
double wl_now(void);

#ifdef __cplusplus
}
#endif

#endif
