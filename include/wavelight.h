/* wavelight: all-frequency relighting with Haar wavelets on OpenCL devices.
 * This is the whole public C API. Conventions (frames, lat-long mapping, cubemap faces,
 * wavelet layout) are documented in docs/CONVENTIONS.md; the layers in docs/ARCHITECTURE.md. */
#ifndef WAVELIGHT_H
#define WAVELIGHT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32) && defined(WL_SHARED_BUILD)
#define WL_API __declspec(dllexport)
#elif defined(__GNUC__)
#define WL_API __attribute__((visibility("default")))
#else
#define WL_API
#endif

/* ---- Version ---------------------------------------------------------------------------- */

#define WL_VERSION_MAJOR 0
#define WL_VERSION_MINOR 1
#define WL_VERSION_PATCH 0
#define WL_VERSION_NUMBER (WL_VERSION_MAJOR * 10000 + WL_VERSION_MINOR * 100 + WL_VERSION_PATCH)

WL_API unsigned wl_version_number(void);   /* WL_VERSION_NUMBER of the library actually linked */
WL_API const char *wl_version_string(void); /* "MAJOR.MINOR.PATCH" */

/* ---- Result codes ----------------------------------------------------------------------- */

/* A plain int32 so that new codes never change the ABI; 0 is success. */
typedef int32_t wl_result;

enum {
    WL_OK = 0,
    WL_ERROR_INVALID_ARGUMENT = 1, /* a parameter is out of its documented range */
    WL_ERROR_OUT_OF_MEMORY = 2,    /* host or device allocation failed */
    WL_ERROR_IO = 3,               /* a file is missing, unreadable or unwritable */
    WL_ERROR_BAD_DATA = 4,         /* a file or buffer holds data we refuse (shape, NaN, ...) */
    WL_ERROR_NO_DEVICE = 5,        /* no OpenCL platform/device, or the selector matched none */
    WL_ERROR_OPENCL = 6,           /* an OpenCL call failed; the message names it and its code */
    WL_ERROR_KERNEL_BUILD = 7,     /* a kernel program failed to build; the message has the log */
    WL_ERROR_UNSUPPORTED = 8,      /* valid request the device or build cannot serve */
    WL_ERROR_CANCELLED = 9         /* a caller's callback asked to stop */
};

WL_API const char *wl_result_name(wl_result r); /* static string, e.g. "WL_ERROR_IO" */

/* ---- Structs with a size ------------------------------------------------------------------
 * Option structs (inputs) and info and stats structs (outputs, "set by the caller") start with
 * size_t size = sizeof the struct as the caller's wavelight.h declares it (the _DEFAULT
 * initializers set it). Fields are only ever appended, and one rule holds at every entry point:
 * any size from the struct's first version up to this library's sizeof is accepted; input fields
 * past the caller's size take their defaults, output fields past it are not written. A size
 * smaller than the first version's, or larger than the library knows (a header newer than the
 * library), fails with WL_ERROR_INVALID_ARGUMENT and a message giving both sizes. Fields marked
 * "(later)" were appended after the first version. */

/* ---- Context: one OpenCL device, its queue, its built kernels, its last error ---------- */

typedef struct wl_context_t *wl_context;

typedef struct wl_context_options {
    size_t size;          /* sizeof(wl_context_options); lets fields be added later */
    const char *device;   /* NULL: $WAVELIGHT_DEVICE, else device 0. An index ("1") or a
                             case-insensitive substring of "platform / device" names */
} wl_context_options;

#define WL_CONTEXT_OPTIONS_DEFAULT {sizeof(wl_context_options), NULL}

/* Creates a context on the selected device. On failure *out is NULL and the reason is
 * available from wl_last_error_message(NULL) on the same thread. */
WL_API wl_result wl_context_create(const wl_context_options *opts, wl_context *out);
WL_API void wl_context_retain(wl_context ctx);
WL_API void wl_context_release(wl_context ctx); /* accepts NULL */

/* The message of the last failed call on ctx ("" if none). With ctx == NULL: the last
 * failure of wl_context_create or wl_enumerate_devices on this thread. Valid until the
 * next failing call on the same context. */
WL_API const char *wl_last_error_message(wl_context ctx);
WL_API wl_result wl_last_error(wl_context ctx);
WL_API void wl_clear_error(wl_context ctx);

typedef struct wl_device_desc {
    unsigned index;                /* the index a selector may name */
    char platform[128];
    char name[128];
    char version[64];              /* "OpenCL 1.2 ..." */
    int is_cpu;                    /* CL_DEVICE_TYPE_CPU */
    unsigned compute_units;
    uint64_t global_mem_bytes;
    uint64_t local_mem_bytes;
    size_t max_work_group_size;
} wl_device_desc;

/* Lists every device of every platform, in selector order. Writes at most cap entries,
 * and the total number to *count. */
WL_API wl_result wl_enumerate_devices(wl_device_desc *out, size_t cap, size_t *count);
WL_API wl_result wl_context_device(wl_context ctx, wl_device_desc *out);

/* ---- Cubemaps (host memory) ------------------------------------------------------------- */
/* Six faces of n x n texels, n a power of two in [1, 512]. Data is RGB float, laid out
 * face-major, then row (j, top to bottom), then column (i), channels interleaved:
 * data[((face * n + j) * n + i) * 3 + c]. Face order +X, -X, +Y, -Y, +Z, -Z. */

typedef struct wl_cubemap_t *wl_cubemap;

#define WL_CUBE_MAX 512

WL_API wl_result wl_cubemap_create(wl_context ctx, unsigned n, wl_cubemap *out); /* zeros */
WL_API void wl_cubemap_release(wl_cubemap cube);                                  /* NULL ok */
WL_API unsigned wl_cubemap_size(wl_cubemap cube);
WL_API float *wl_cubemap_data(wl_cubemap cube);             /* 6*n*n*3 floats */
WL_API size_t wl_cubemap_texel_count(wl_cubemap cube);      /* 6*n*n */

/* Direction (need not be unit) to the texel that contains it. Returns WL_ERROR_INVALID_ARGUMENT
 * for a zero or non-finite direction. */
WL_API wl_result wl_cube_dir_to_texel(unsigned n, const float dir[3], unsigned *face,
                                      unsigned *i, unsigned *j);
/* Unit direction through the point (i + s, j + t) of a face, s, t in [0, 1]; 0.5 is the centre. */
WL_API void wl_cube_texel_dir(unsigned n, unsigned face, unsigned i, unsigned j, double s,
                              double t, double dir[3]);
/* Exact solid angle of one texel, in steradians; the 6 n^2 texels sum to 4 pi. */
WL_API double wl_cube_texel_solid_angle(unsigned n, unsigned i, unsigned j);

/* Lat-long convention of Mitsuba 3's envmap emitter in its local frame (Y up):
 * u = atan2(d.x, -d.z) / 2pi (wrapped to [0,1)), v = acos(d.y) / pi. */
WL_API void wl_latlong_to_dir(double u, double v, double dir[3]);
WL_API void wl_dir_to_latlong(const double dir[3], double *u, double *v);

/* ---- Environment import and export ------------------------------------------------------ */

typedef struct wl_env_options {
    size_t size;   /* sizeof(wl_env_options) */
    int clamp;     /* nonzero: replace NaN/Inf pixels by 0 (+Inf by the largest finite value)
                      and report them, instead of failing */
} wl_env_options;

#define WL_ENV_OPTIONS_DEFAULT {sizeof(wl_env_options), 0}

/* How an image's pixels were brought into the working space, linear Rec. 709 primaries with a
 * D65 white (Mitsuba 3's RGB variants; docs/CONVENTIONS.md, "Colour"). */
enum {
    WL_TRANSFER_LINEAR = 0, /* float files, and integer ones OIIO calls linear: taken as stored */
    WL_TRANSFER_SRGB = 1    /* 8/16-bit files: decoded with the sRGB EOTF */
};
enum {
    WL_COLOR_NONE = 0,      /* no chromaticities, or Rec. 709 / D65 ones: pixels unchanged */
    WL_COLOR_PRIMARIES = 1, /* an EXR's chromaticities: rgb = color_matrix . file rgb (Mitsuba's
                               conversion through XYZ, no white-point adaptation) */
    WL_COLOR_XYZ = 2        /* chromaticities of CIE XYZ itself: Mitsuba's XYZ -> sRGB matrix */
};

typedef struct wl_env_report {
    size_t size;                  /* sizeof(wl_env_report), set by the caller (or NULL report) */
    unsigned width, height;       /* the source image */
    unsigned channels;            /* channels in the file */
    size_t negative_clamped;      /* pixel channels < 0 set to 0 (after the colour conversion) */
    size_t nonfinite_clamped;     /* NaN/Inf pixel channels replaced (only with clamp) */
    double max_value;             /* largest finite value after clamping */
    unsigned transfer;            /* WL_TRANSFER_* */
    unsigned color_conversion;    /* WL_COLOR_* */
    int has_chromaticities;       /* the file carries chromaticities (EXR): */
    float chromaticities[8];      /*   red x y, green x y, blue x y, white x y as stored */
    double color_matrix[9];       /* row-major 3x3 applied to the file's RGB; identity if none */
} wl_env_report;

#define WL_ENV_REPORT_DEFAULT {sizeof(wl_env_report), 0, 0, 0, 0, 0, 0.0, 0, 0, 0, {0}, {0}}

/* Filters an RGB lat-long image (width = 2 * height, rows top to bottom) into an n x n cubemap:
 * each texel holds the mean radiance over its solid angle of the image as Mitsuba interpolates it. */
WL_API wl_result wl_cubemap_from_latlong(wl_context ctx, const float *rgb, unsigned width,
                                         unsigned height, unsigned n, wl_cubemap *out);
/* Reads .exr/.hdr (linear) or .png/.jpg (sRGB-decoded) through OpenImageIO, converts an EXR with
 * chromaticities into linear Rec. 709 / D65 as Mitsuba 3 does, then filters as above. report may
 * be NULL; else its size must be set (WL_ENV_REPORT_DEFAULT). */
WL_API wl_result wl_cubemap_load_latlong(wl_context ctx, const char *path, unsigned n,
                                         const wl_env_options *opts, wl_cubemap *out,
                                         wl_env_report *report);
/* Samples the cubemap (nearest texel) at the centres of a width x width/2 lat-long image. */
WL_API wl_result wl_cubemap_to_latlong(wl_cubemap cube, unsigned width, float *rgb_out);
/* Writes a lat-long image: linear EXR/HDR, or tone-mapped sRGB for .png/.jpg. The file appears
 * complete or not at all. */
WL_API wl_result wl_image_write(wl_context ctx, const char *path, const float *rgb,
                                unsigned width, unsigned height, float exposure);
WL_API wl_result wl_cubemap_save_latlong(wl_cubemap cube, const char *path, unsigned width);
/* Reads any image as linear RGB (formats, channels and colour conversion as
 * wl_cubemap_load_latlong, no 2:1 rule, no NaN or negative checks): *rgb_out, width x height x 3 floats, is freed with wl_image_free. */
WL_API wl_result wl_image_read(wl_context ctx, const char *path, float **rgb_out, unsigned *width,
                               unsigned *height);
WL_API void wl_image_free(float *rgb); /* NULL ok */

/* ---- Device buffers --------------------------------------------------------------------- */
/* Memory on the context's device, for work that stays there between calls (batched transforms,
 * benchmarks). Reads and writes block; kernels run asynchronously until wl_finish. */

typedef struct wl_buffer_t *wl_buffer;

WL_API wl_result wl_buffer_create(wl_context ctx, size_t bytes, wl_buffer *out);
WL_API void wl_buffer_release(wl_buffer buf); /* NULL ok */
WL_API size_t wl_buffer_size(wl_buffer buf);
WL_API wl_result wl_buffer_write(wl_buffer buf, size_t offset, size_t bytes, const void *src);
WL_API wl_result wl_buffer_read(wl_buffer buf, size_t offset, size_t bytes, void *dst);
WL_API wl_result wl_finish(wl_context ctx); /* waits for all work queued on the context */

/* ---- Haar wavelets on the device -------------------------------------------------------- */
/* Orthonormal non-standard 2D Haar per face. A signal is 6 n^2 floats (face-major cubemap, one
 * channel). Coefficient layout per face: index (y, x) in the usual pyramid ("Mallat") layout:
 * (0,0) the scaling coefficient, then for each band size h = 1, 2, ..., n/2 three detail bands
 * at (y, x + h), (y + h, x), (y + h, x + h), 0 <= x, y < h. Global index = face n^2 + y n + x. */

/* Forward transform of `count` signals, in place, on host memory (upload, transform, download). */
WL_API wl_result wl_haar_forward(wl_context ctx, unsigned n, size_t count, float *signals);
WL_API wl_result wl_haar_inverse(wl_context ctx, unsigned n, size_t count, float *signals);
/* The same on device buffers of count * 6 n^2 floats, out of place (in is left unchanged and
 * may not alias out). Queued; wl_finish or a read waits for it. */
WL_API wl_result wl_haar_forward_buffer(wl_context ctx, unsigned n, size_t count, wl_buffer in,
                                        wl_buffer out);
WL_API wl_result wl_haar_inverse_buffer(wl_context ctx, unsigned n, size_t count, wl_buffer in,
                                        wl_buffer out);
/* Support of coefficient `index` as a fraction of its face's area, in (0, 1]. */
WL_API double wl_haar_support_area(unsigned n, uint32_t index);

/* ---- Non-linear approximation of lighting ----------------------------------------------- */

typedef enum wl_select_scheme {
    WL_SELECT_MAGNITUDE = 0, /* |c| */
    WL_SELECT_TRANSPORT = 1, /* |c| * w_i, w supplied by the caller (transport importance) */
    WL_SELECT_AREA = 2,      /* |c| * support area (wl_haar_support_area) */
    WL_SELECT_LINEAR = 3     /* the k coarsest coefficients (wl_haar_linear_index ranks 0..k-1), a
                                fixed set independent of the lighting: the paper's "linear wavelets" */
} wl_select_scheme;

WL_API const char *wl_select_scheme_name(wl_select_scheme s);
WL_API wl_result wl_select_scheme_parse(const char *name, wl_select_scheme *out);

/* A sparse RGB lighting vector in the wavelet basis, ascending index. */
typedef struct wl_sparse_light {
    size_t count;      /* number of kept coefficients */
    uint32_t *index;   /* count indices, ascending */
    float *rgb;        /* count * 3 values */
} wl_sparse_light;

WL_API void wl_sparse_light_free(wl_sparse_light *s); /* frees the arrays, zeroes the struct */

/* Wavelet lighting: forward Haar of the cubemap's three channels, then keeps exactly
 * min(k, 6 n^2) coefficients of largest priority |c|_2 * weight (|c|_2 the Euclidean norm of
 * the RGB coefficient), ties to the lower index. weights: 6 n^2 values for WL_SELECT_TRANSPORT,
 * NULL otherwise. Ranking uses the square of the priority, ((r r + g g) + b b)(w w), evaluated
 * in float with correctly rounded operations only (no sqrt, no contraction), so the result is
 * bit-identical on every device and work-group size. WL_SELECT_LINEAR keeps the min(k, 6 n^2)
 * coarsest coefficients whatever their values, as wl_light_select_linear. */
WL_API wl_result wl_light_select(wl_context ctx, wl_cubemap env, size_t k,
                                 wl_select_scheme scheme, const float *weights,
                                 wl_sparse_light *out);
/* The same steps kept on the device, for a sequence of frames: create once for a cube size,
 * then per frame set the environment and select. The selection stays on the device (for the
 * relighting product) until fetched. */
typedef struct wl_lighting_t *wl_lighting;

WL_API wl_result wl_lighting_create(wl_context ctx, unsigned n, wl_lighting *out);
WL_API void wl_lighting_release(wl_lighting l); /* NULL ok */
WL_API wl_result wl_lighting_set_env(wl_lighting l, wl_cubemap env);   /* upload + forward Haar */
WL_API wl_result wl_lighting_select(wl_lighting l, size_t k, wl_select_scheme scheme,
                                    const float *weights); /* queued, see wl_light_select */
WL_API wl_result wl_lighting_get(wl_lighting l, wl_sparse_light *out); /* waits, downloads */

/* Transport importance of an unoccluded white diffuse receiver with the given normal (world
 * frame, need not be unit), for WL_SELECT_TRANSPORT when there is no scene: the receiver's
 * transport row max(0, n.d) dOmega / pi over the texels, Haar-transformed on the device;
 * weights[i] = |T_i|, 6 n^2 values. */
WL_API wl_result wl_receiver_importance(wl_context ctx, unsigned n, const double normal[3],
                                        float *weights);
/* Rebuilds a cubemap from sparse wavelet lighting (inverse Haar on the device). */
WL_API wl_result wl_light_reconstruct(wl_context ctx, const wl_sparse_light *s, unsigned n,
                                      wl_cubemap *out);
/* Relative L2 error of approx against exact, weighted by texel solid angle, over all three
 * channels: sqrt(sum w |a - e|^2 / sum w |e|^2), in double precision. 0 if both are zero. */
WL_API wl_result wl_cubemap_rel_l2(wl_cubemap exact, wl_cubemap approx, double *out);

/* ---- Spherical harmonics and linear baselines ------------------------------------------ */
/* Linear approximations of lighting, to compare with the non-linear wavelets above. Real
 * orthonormal spherical harmonics Y_lm, 0 <= l < L, |m| <= l, without the Condon-Shortley phase,
 * with their pole along world +Y: SH frame (x', y', z') = world (z, x, y), so Y_1,-1, Y_1,0,
 * Y_1,1 are sqrt(3 / 4pi) times world x, y, z. K = L^2 terms, index l^2 + l + m; RGB coefficient
 * arrays are K x 3 floats, interleaved: c[3 i + channel]. docs/CONVENTIONS.md has the formulas. */

#define WL_SH_MAX_ORDER 32 /* the largest L: K <= 1024 */

/* All L^2 values Y_i(dir) in double (dir need not be unit; zero or non-finite is refused). */
WL_API wl_result wl_sh_eval(unsigned L, const double dir[3], double *out);

/* The basis of one cube size and K = L^2: texel directions and solid angles on the device, and,
 * from the first projection on, the table Y_i(d_t) Omega_t (K x 6 n^2 floats) it streams. */
typedef struct wl_sh_basis_t *wl_sh_basis;

WL_API wl_result wl_sh_basis_create(wl_context ctx, unsigned n, size_t K, wl_sh_basis *out);
WL_API void wl_sh_basis_release(wl_sh_basis b); /* NULL ok */
WL_API size_t wl_sh_basis_table_bytes(wl_sh_basis b); /* the table's size in bytes */
/* c_i = sum over texels t of Omega_t L_t Y_i(d_t), d_t the texel centre, in float on the device
 * with a fixed summation tree: bit-identical for every work-group size. */
WL_API wl_result wl_sh_basis_project(wl_sh_basis b, wl_cubemap env, float *coeffs_rgb);
/* L_t = sum_i c_i Y_i(d_t) at every texel centre, on the device, into a new cubemap. */
WL_API wl_result wl_sh_basis_reconstruct(wl_sh_basis b, const float *coeffs_rgb, wl_cubemap *out);
/* One-shot versions (a basis made and released per call). */
WL_API wl_result wl_sh_project(wl_context ctx, wl_cubemap env, size_t K, float *coeffs_rgb);
WL_API wl_result wl_sh_reconstruct(wl_context ctx, const float *coeffs_rgb, size_t K, unsigned n,
                                   wl_cubemap *out);

/* Linear wavelets: the Haar coefficient of a fixed coarse-to-fine rank, independent of the
 * lighting. Ranks 0-5: the faces' scaling coefficients; then band sizes h = 1, 2, ..., n/2 in
 * turn, within one by face, then band ((y, x + h), (y + h, x), (y + h, x + h)), then row-major
 * position (y, x) in [0, h)^2. The first 6 h^2 ranks span exactly the cubemap averaged to h x h. */
WL_API wl_result wl_haar_linear_index(unsigned n, uint32_t rank, uint32_t *index);
/* Keeps the min(k, 6 n^2) coefficients of lowest rank (ascending index in *out, as
 * wl_light_select), for wl_light_reconstruct. */
WL_API wl_result wl_light_select_linear(wl_context ctx, wl_cubemap env, size_t k,
                                        wl_sparse_light *out);

/* ---- Diagnostics ------------------------------------------------------------------------ */

/* Device memory bandwidth by a STREAM triad a[i] = b[i] + s c[i] over three buffers of `bytes`
 * each, median over reps runs; counts 3 * bytes moved per run. */
WL_API wl_result wl_measure_bandwidth(wl_context ctx, size_t bytes, unsigned reps, double *gbps);

/* ---- Built-in environments ------------------------------------------------------------- */

/* Procedural sky: a blue-to-white gradient with a ground, and a small sun of angular radius
 * ~0.5 degrees and radiance ~1e4x the sky, written as a width x width/2 lat-long RGB image. */
WL_API wl_result wl_procedural_sky(unsigned width, float *rgb_out);

/* ---- Scenes ---------------------------------------------------------------------------- */
/* A subset of Mitsuba 3's XML scene format, read with Mitsuba 3's semantics: perspective sensor
 * + hdrfilm; obj, ply, rectangle, cube and sphere shapes;
 * diffuse, twosided and roughconductor bsdfs; envmap and constant emitters. Elements that would
 * change the image but are not supported fail the load; ones that would not (integrator, sampler,
 * rfilter) are ignored and leave a note. The library never prints: read the notes. */

typedef struct wl_scene_t *wl_scene;

typedef struct wl_define {
    const char *name;  /* without the '$' */
    const char *value;
} wl_define;

typedef struct wl_scene_options {
    size_t size;               /* sizeof(wl_scene_options) */
    const wl_define *defines;  /* like mitsuba -D name=value: take precedence over <default> */
    size_t define_count;
    double sphere_max_error;   /* sphere tessellation: max distance to the true sphere, relative
                                  to the radius, in [1e-6, 0.5]; 0 means 1e-3 */
} wl_scene_options;

#define WL_SCENE_OPTIONS_DEFAULT {sizeof(wl_scene_options), NULL, 0, 0.0}

/* Loads a scene file; relative file names in it resolve against its folder, then the current
 * folder, as Mitsuba does. opts may be NULL. On failure *out is NULL and the message names the
 * file, and the element and line where there is one. */
WL_API wl_result wl_scene_load(wl_context ctx, const char *path, const wl_scene_options *opts,
                               wl_scene *out);
WL_API void wl_scene_release(wl_scene scene); /* NULL ok */

enum {
    WL_SCENE_EMITTER_NONE = 0,
    WL_SCENE_EMITTER_ENVMAP = 1,
    WL_SCENE_EMITTER_CONSTANT = 2
};

typedef struct wl_scene_info {
    size_t size;                 /* sizeof(wl_scene_info), set by the caller */
    unsigned width, height;      /* film */
    double fov_x_degrees;        /* horizontal field of view after fov_axis */
    size_t shape_count, material_count, vertex_count, triangle_count;
    int32_t emitter;             /* WL_SCENE_EMITTER_* */
    const char *envmap_path;     /* absolute; NULL unless envmap. Lives as long as the scene */
    double envmap_scale;
    double envmap_to_world[16];  /* row-major, column vectors; identity unless envmap */
    double constant_radiance[3];
} wl_scene_info;

WL_API wl_result wl_scene_get_info(wl_scene scene, wl_scene_info *out);
WL_API size_t wl_scene_note_count(wl_scene scene);
WL_API const char *wl_scene_note(wl_scene scene, size_t i); /* NULL past the end */

/* World-space geometry, all shapes concatenated; pointers live as long as the scene.
 * Geometric normal of a triangle: normalize(cross(p1 - p0, p2 - p0)) (flip_normals applied);
 * shading normal: the normalised barycentric blend of the vertex normals. */
typedef struct wl_scene_geometry {
    size_t vertex_count, triangle_count;
    const float *positions;        /* 3 per vertex */
    const float *normals;          /* 3 per vertex, unit */
    const uint32_t *indices;       /* 3 per triangle */
    const uint32_t *triangle_shape;/* per triangle */
} wl_scene_geometry;

WL_API wl_result wl_scene_get_geometry(wl_scene scene, wl_scene_geometry *out);

typedef struct wl_scene_shape {
    const char *id;                /* XML id or "" */
    const char *type;              /* "obj", "ply", "rectangle", "cube", "sphere" */
    uint32_t material;
    uint32_t first_triangle, triangle_count;
    uint32_t first_vertex, vertex_count;
    double chord_error;            /* sphere: achieved max error relative to the radius */
} wl_scene_shape;

WL_API wl_result wl_scene_get_shape(wl_scene scene, size_t index, wl_scene_shape *out);

/* Mitsuba's BSDF::eval for material `material`: f(wi, wo) cos(theta_o), wi towards the viewer,
 * wo towards the light, n the unit shading normal, all world-space unit vectors. */
WL_API wl_result wl_scene_eval_bsdf(wl_scene scene, size_t material, const double n[3],
                                    const double wi[3], const double wo[3], double rgb[3]);

/* The camera ray through film position (px, py) in pixels, (0, 0) the top-left corner of the
 * film and (width, height) the bottom-right, exactly as Mitsuba's perspective sensor's
 * sample_ray with position_sample = (px / width, py / height): dir is unit, and origin lies on
 * the near clip plane (camera position + dir * near_clip / cos), as Mitsuba starts its rays. */
WL_API wl_result wl_scene_camera_ray(wl_scene scene, double px, double py, double origin[3],
                                     double dir[3]);

/* ---- Transport and relighting ------------------------------------------------------------ */
/* A precomputed transport (a .wlt file, docs/TRANSPORT.md): rows of Haar coefficients, one per
 * pixel (or vertex) and material group, thresholded and stored as half with a per-row scale.
 * A frame is B_p = sum over p's rows of albedo * scale * (T~_row . L~) + (1 - coverage_p) * bg_p,
 * L~ the lighting's selected wavelet coefficients. */

enum {
    WL_TRANSPORT_IMAGE = 0, /* rows belong to pixels y * width + x */
    WL_TRANSPORT_VERTEX = 1 /* rows belong to vertices; width = vertex count, height = 1 */
};

#define WL_QUANT_HALF 1 /* values: IEEE half of coefficient / row scale (row scale: max |c|) */
#define WL_QUANT_BYTE 2 /* dense slabs: signed bytes x a per-slab scale; sparse entries: half */

typedef struct wl_transport_t *wl_transport;

typedef struct wl_transport_info {
    size_t size;                 /* sizeof(wl_transport_info), set by the caller */
    int32_t mode;                /* WL_TRANSPORT_* */
    unsigned n;                  /* cube size of the lighting it takes */
    unsigned width, height;
    size_t rows, pixels, pixels_with_rows, tiles;
    unsigned tile_rows;          /* rows per tile (one work-group each) */
    uint64_t nnz;                /* stored coefficients */
    uint64_t bytes;              /* file size */
    double threshold;            /* relative L2 error budget per row */
    int32_t quantization;        /* WL_QUANT_HALF or WL_QUANT_BYTE */
    unsigned index_bytes;        /* 2 when 6 n^2 <= 65536, else 4 */
    double camera_to_world[16];  /* the precompute's camera (row-major), as it stored it */
    double fov_x_degrees, near_clip, far_clip; /* fov_x in degrees (the file stores radians) */
    const char *envmap;          /* the scene's envmap file or ""; lives as long as t */
    double envmap_scale;
    double envmap_to_world[16];
    uint64_t job_hash;           /* the precompute's checksum of its inputs */
    /* (later) from here on */
    unsigned film_width, film_height; /* vertex mode: the scene's film (0 x 0 in files of earlier
                                         builds); image mode: 0 (the film is width x height) */
    int32_t has_constant;        /* 1: the scene's environment is constant_radiance (a constant
                                    emitter; none gives 0); 0: the envmap above (or not recorded) */
    double constant_radiance[3];
    double principal_offset[2];  /* the camera's principal point offset, fractions of the film */
} wl_transport_info;

/* Maps and validates the whole file (sizes, offsets, checksums, every index), then uploads it to
 * the device once. A truncated, corrupted or foreign file fails with WL_ERROR_BAD_DATA (a newer
 * format version with WL_ERROR_UNSUPPORTED) and a message naming the file and the problem. */
WL_API wl_result wl_transport_load(wl_context ctx, const char *path, wl_transport *out);
WL_API void wl_transport_release(wl_transport t); /* NULL ok */
WL_API wl_result wl_transport_get_info(wl_transport t, wl_transport_info *out);
/* Transport importance for WL_SELECT_TRANSPORT: w_i = sum over rows |T_ri| luminance(albedo_r),
 * 6 n^2 floats, living as long as t. */
WL_API const float *wl_transport_importance(wl_transport t);
/* Name and size of the file's section i ("rows", "pixels", ...); NULL past the last. */
WL_API const char *wl_transport_section(wl_transport t, unsigned i, uint64_t *bytes);

typedef struct wl_relight_stats {
    size_t size;           /* sizeof(wl_relight_stats), set by the caller */
    size_t terms;          /* lighting coefficients used */
    uint64_t nnz_touched;  /* transport entries streamed by the product */
    double product_ms;     /* the sparse product kernel (it also writes the pixels one tile holds) */
    double resolve_ms;     /* the pixels the product leaves: background only, or rows in two
                              tiles (the product writes the others) */
    double total_ms;       /* the whole call, transfers included */
    uint64_t bytes_streamed; /* (later) by the product: slabs, entries and matched column descriptors,
                                row factors read, and the pixels or row sums written */
} wl_relight_stats;

/* One frame: the product of t with the last selection of l (same context and cube size; k = 6 n^2
 * gives the exact product of the stored rows), plus the background (width x height RGB, the
 * environment seen through each pixel; NULL: black). out_rgb: width x height x 3 floats, rows
 * top to bottom. stats may be NULL; with stats, each stage is waited for and timed. */
WL_API wl_result wl_relight(wl_transport t, wl_lighting l, const float *background_rgb,
                            float *out_rgb, wl_relight_stats *stats);
/* The same on device buffers (background may be NULL), queued unless stats is given. */
WL_API wl_result wl_relight_buffer(wl_transport t, wl_lighting l, wl_buffer background,
                                   wl_buffer out, wl_relight_stats *stats);

/* The spherical-harmonic baseline of the same transport: its rows projected onto K = L^2 real SH
 * (wl_sh_eval's basis) by the precompute, t_ri = sum_t T_r(t) Y_i(d_t) at the texel centres (T
 * holds the solid angle), in out_path + ".sh" (wl_precompute_options.sh_terms; docs/TRANSPORT.md).
 * The loader validates the file (size, magic, version, checksums, finite values) and, when the
 * .wlt it was written beside (path without ".sh") is there, that it belongs to it. */
typedef struct wl_sh_transport_t *wl_sh_transport;

WL_API wl_result wl_sh_transport_load(wl_context ctx, const char *path, wl_sh_transport *out);
WL_API void wl_sh_transport_release(wl_sh_transport s); /* NULL ok */
WL_API size_t wl_sh_transport_terms(wl_sh_transport s);  /* K stored */
/* One frame with SH lighting coeffs_rgb (K x 3 interleaved, from wl_sh_basis_project at the same
 * cube size and the same K or more), using the first K (1 <= K <= stored terms): per row
 * albedo * sum_{i<K} t_ri c_i, then rows to pixels as wl_relight (coverage, background). s must
 * come from t's precompute (same job hash and rows). stats as wl_relight: product_ms is the dense
 * K-term product, nnz_touched = rows * K, bytes_streamed its coefficients and row traffic. */
WL_API wl_result wl_relight_sh(wl_transport t, wl_sh_transport s, const float *coeffs_rgb,
                               size_t K, const float *background_rgb, float *out_rgb,
                               wl_relight_stats *stats);

/* ---- Precompute and reference ----------------------------------------------------------- */
/* The transport precompute (Embree ray tracing, rows into a .wlt file) and the brute-force
 * reference renderer that checks it. Sampling patterns, offsets and the companion files are in
 * docs/PRECOMPUTE.md. */

#define WL_MAX_SAMPLES 8 /* S: S x S samples per pixel and sub-cells per texel; S^2 <= 64 */

/* Film position (px, py) in pixels of sample j (0 <= j < S^2) of pixel (x, y) of a film `width`
 * wide: stratum (j mod S, j / S) of the pixel's S x S grid, jittered by a hash of
 * (y * width + x, j). Deterministic; shared by the precompute, the reference and backgrounds. */
WL_API void wl_pixel_sample(unsigned x, unsigned y, unsigned width, unsigned S, unsigned j,
                            double *px, double *py);
/* Sub-cell (0 .. S^2 - 1, row-major in the texel) that pixel sample j uses for texel `texel`
 * (face n^2 + j n + i): a bijection of j for each texel, decorrelated between texels. */
WL_API unsigned wl_texel_stratum(uint32_t texel, unsigned S, unsigned j);

/* Progress: rows done and total. A nonzero return stops the run: WL_ERROR_CANCELLED, with the
 * journal kept for a resume. */
typedef int (*wl_progress_fn)(void *user, uint64_t done, uint64_t total);

/* One dense row as the precompute hands it to the encoder. */
typedef struct wl_precompute_row {
    uint32_t pixel;   /* y * width + x, or the vertex id */
    float albedo[3];  /* the row's albedo group */
    float coverage;   /* fraction of the pixel's samples in the group, k / S^2 */
} wl_precompute_row;

/* Sees every chunk of dense rows (rows x 6 n^2 floats, texel basis) before it is encoded, rows
 * first_row .. first_row + rows - 1. A nonzero return stops the run like the progress callback. */
typedef int (*wl_rows_fn)(void *user, uint64_t first_row, size_t rows, const float *texels,
                          const wl_precompute_row *info);

typedef struct wl_precompute_options {
    size_t size;            /* sizeof(wl_precompute_options) */
    int32_t mode;           /* WL_TRANSPORT_IMAGE or WL_TRANSPORT_VERTEX */
    unsigned cube;          /* n: a power of two; 0 means 32 */
    unsigned samples;       /* S in [1, WL_MAX_SAMPLES]: the fixed S x S pattern; 0: adaptive */
    double threshold;       /* relative L2 budget per row; < 0 means the file default */
    int resume;             /* keep the rows of an interrupted run of the same job */
    unsigned threads;       /* 0: one per core */
    unsigned chunk_rows;    /* rows per encoder call, at most 256; 0 means 256 */
    wl_progress_fn progress;
    void *progress_user;
    wl_rows_fn rows;        /* may be NULL */
    void *rows_user;
    unsigned sh_terms;      /* (later) K = L^2 <= 1024: also project every row onto K real SH into
                               out_path + ".sh" (wl_sh_transport_load); 0: no ".sh" */
    unsigned bits;          /* (later) 16: half values; 8: dense slabs in bytes but each face's
                               coarsest 4 x 4 (WL_QUANT_BYTE, docs/TRANSPORT.md); 0: 8 */
    /* The adaptive pattern (samples 0, image mode; docs/PRECOMPUTE.md): 2 samples of the
     * aa_max x aa_max grid per pixel, all of them at silhouettes and material edges and where
     * the two samples' rows differ by more than aa_tolerance (relative L1). */
    unsigned aa_max;        /* M in [2, WL_MAX_SAMPLES]; 0 means 4 */
    double aa_tolerance;    /* < 0 means 0.05 */
} wl_precompute_options;

#define WL_PRECOMPUTE_OPTIONS_DEFAULT \
    {sizeof(wl_precompute_options), WL_TRANSPORT_IMAGE, 0, 0, -1.0, 0, 0, 0, NULL, NULL, NULL, NULL, 0, 0, 0, -1.0}

typedef struct wl_precompute_stats {
    size_t size;               /* sizeof(wl_precompute_stats), set by the caller */
    uint64_t rows;             /* rows in the file */
    uint64_t rows_resumed;     /* rows kept from the journal */
    uint64_t camera_rays, occlusion_rays; /* traced by this run */
    double prepass_s;          /* camera rays that fix the row layout */
    double trace_s;            /* wall time of the row phase: tracing, overlapped with encoding */
    double encode_s;           /* time in the encoder and the journal (overlaps trace_s) */
    double total_s;
    /* The adaptive pattern, over the pixels this run traced (docs/PRECOMPUTE.md): */
    uint64_t probe_pixels;     /* covered by one albedo: started from the two probe samples */
    uint64_t refined_pixels;   /* of those, the ones whose probes disagreed: all M x M samples */
    uint64_t edge_pixels;      /* with rows but not one albedo throughout: all M x M samples */
} wl_precompute_stats;

/* Precomputes the transport of scene into out_path (a .wlt, written atomically by the file
 * layer; image mode also writes out_path + ".miss", vertex mode out_path + ".ply", the mesh;
 * with sh_terms, out_path + ".sh", resumed alongside the .wlt's journal). out_path may be
 * NULL: nothing is written and only the rows callback sees the rows. stats may be NULL. Fails
 * naming the material for a non-factorable BSDF (image mode) or a non-diffuse one (vertex mode). */
WL_API wl_result wl_precompute(wl_scene scene, const char *out_path,
                               const wl_precompute_options *opts, wl_precompute_stats *stats);

typedef struct wl_ray_bench {
    size_t size;               /* sizeof(wl_ray_bench), set by the caller */
    unsigned threads;          /* used by both measurements */
    uint64_t pixels, rays;     /* the occlusion rays of the precompute's first pixels */
    double precompute_s;       /* the precompute's row computation over those pixels */
    double raw_s;              /* a plain rtcOccluded1 loop over the same rays */
    double precompute_rate, raw_rate; /* rays per second of wall time */
    double precompute_cpu_s, raw_cpu_s; /* thread CPU time of each, summed over threads */
} wl_ray_bench;

/* Occlusion-ray rate of the precompute against raw Embree, on the rays of the first pixels (in
 * the precompute's order) until about max_rays rays (0: 4 M). opts as for wl_precompute (mode,
 * cube, samples, threads are used). */
WL_API wl_result wl_bench_rays(wl_scene scene, const wl_precompute_options *opts,
                               uint64_t max_rays, wl_ray_bench *out);

/* An environment as Mitsuba's emitters show it: radiance from world direction d is
 * scale * bilinear(image, latlong(to_world^-1 d)) (envmap), or a constant. */
typedef struct wl_environment_t *wl_environment;

/* What an image-mode precompute's side file T.wlt.miss records, as its reader validates it (no
 * device): the film, the samples per pixel edge S of the precompute, and the job it belongs to
 * (equal to wl_transport_info.job_hash of its .wlt). ctx may be NULL (errors then go to the
 * thread's slot, as for wl_context_create). */
typedef struct wl_miss_info {
    size_t size; /* sizeof(wl_miss_info), set by the caller */
    unsigned width, height, samples; /* samples: S, or the adaptive pattern's grid M */
    uint64_t job_hash;
    int adaptive;                    /* 1: the adaptive pixel pattern; 0: fixed S x S */
    double aa_tolerance;             /* the adaptive pattern's tolerance (0 when fixed) */
} wl_miss_info;
WL_API wl_result wl_miss_info_read(wl_context ctx, const char *path, wl_miss_info *out);

/* Reads a lat-long image (see wl_cubemap_load_latlong: the same colour conversion; NaN/Inf
 * refused, negatives clamped). to_world: row-major 4x4 whose rotation part is used (NULL:
 * identity). */
WL_API wl_result wl_environment_load(wl_context ctx, const char *path, double scale,
                                     const double to_world[16], wl_environment *out);
WL_API wl_result wl_environment_constant(wl_context ctx, const double rgb[3], wl_environment *out);
/* The scene's emitter; env_path, if not NULL, replaces its image (keeping to_world and scale of
 * an envmap emitter; identity and 1 for a scene without one). */
WL_API wl_result wl_environment_from_scene(wl_scene scene, const char *env_path,
                                           wl_environment *out);
WL_API void wl_environment_release(wl_environment env); /* NULL ok */
WL_API void wl_environment_eval(wl_environment env, const double dir[3], double rgb[3]);
/* The cubemap of the relighting, in the WORLD frame: each texel is the solid-angle mean of
 * wl_environment_eval over it (the filter of wl_cubemap_from_latlong, rotated), times scale. */
WL_API wl_result wl_environment_cubemap(wl_environment env, unsigned n, wl_cubemap *out);
/* The background of a precomputed image (its ".miss" file): per pixel the mean radiance of env
 * along the camera rays of the samples that missed the scene (all samples where none hit), as
 * wl_relight's background_rgb wants it. rgb_out: width x height x 3 floats. */
WL_API wl_result wl_background_from_misses(wl_environment env, const char *miss_path,
                                           unsigned width, unsigned height, float *rgb_out);

typedef struct wl_reference_options {
    size_t size;            /* sizeof(wl_reference_options) */
    unsigned cube;          /* n: power of two */
    unsigned samples;       /* S in [1, WL_MAX_SAMPLES], or 0: the adaptive pattern */
    wl_environment env;     /* NULL: the scene's emitter */
    wl_cubemap lighting;    /* NULL: env filtered by wl_environment_cubemap; else used as is */
    unsigned threads;       /* 0: one per core */
    unsigned aa_max;        /* the adaptive pattern's, as in wl_precompute_options */
    double aa_tolerance;
} wl_reference_options;

#define WL_REFERENCE_OPTIONS_DEFAULT {sizeof(wl_reference_options), 32, 0, NULL, NULL, 0, 0, -1.0}

/* The image the precompute discretizes, by brute force in double precision, with the
 * precompute's per-pixel pattern (fixed or adaptive, the same rule): per pixel sample,
 * hit: sum over texels and their S^2 sub-cells of V f(wi, w) Omega_sub L_cube(texel) (the full
 * RGB BSDF); miss: env along the camera ray; averaged over the S^2 samples. No wavelets, no
 * thresholds, no OpenCL. rgb_out: width x height x 3 floats, rows top to bottom. */
WL_API wl_result wl_reference_render(wl_scene scene, const wl_reference_options *opts,
                                     float *rgb_out);

/* Writes a binary little-endian PLY (x y z nx ny nz float, red green blue uchar: rgb linear,
 * times 2^exposure, sRGB-encoded; NULL rgb: white), atomically. normals may be NULL. */
WL_API wl_result wl_ply_write(wl_context ctx, const char *path, size_t vertex_count,
                              const float *positions, const float *normals, const float *rgb,
                              float exposure, size_t triangle_count, const uint32_t *indices);

enum {
    WL_PLY_SRGB8 = 0, /* uchar red green blue: rgb x 2^exposure, clipped to [0, 1], sRGB-encoded
                         and rounded (the tone mapping of PNG output) */
    WL_PLY_FLOAT = 1  /* float red green blue: linear rgb x 2^exposure, unclipped */
};
/* wl_ply_write with the colour properties chosen by format (WL_PLY_*); NULL rgb: white (1). */
WL_API wl_result wl_ply_write_colors(wl_context ctx, const char *path, size_t vertex_count,
                                     const float *positions, const float *normals,
                                     const float *rgb, int32_t format, float exposure,
                                     size_t triangle_count, const uint32_t *indices);

/* ---- Vertex mode: the relit mesh as the precompute's camera sees it ----------------------- */
/* wl_relight of a vertex-mode transport gives one RGB radiance per vertex (width x 1, albedo x
 * irradiance / pi). A vertex view turns such colours into images of the mesh (docs/PRECOMPUTE.md,
 * "Vertex mode"): it reads the mesh (mesh_ply: the T.wlt.ply the precompute wrote, through Assimp
 * in the file's vertex order, which is the row order; its vertex count must be t's width),
 * ray-casts it with Embree from the camera stored in t (to_world, fov_x, near/far clip, principal
 * point offset) through S x S samples per pixel (wl_pixel_sample, a box filter as image mode's),
 * and keeps per pixel the barycentric weights of the vertices the samples hit and the samples
 * that missed. width x height: the film; 0 x 0 takes the one t recorded (film_width x
 * film_height; fails when t has none). The aspect ratio follows the film, fov_x stays. */
typedef struct wl_vertex_view_t *wl_vertex_view;

WL_API wl_result wl_vertex_view_create(wl_transport t, const char *mesh_ply, unsigned width,
                                       unsigned height, unsigned samples, wl_vertex_view *out);
WL_API void wl_vertex_view_release(wl_vertex_view v); /* NULL ok */
WL_API void wl_vertex_view_size(wl_vertex_view v, unsigned *width, unsigned *height);
/* One image: per pixel (1 / S^2) x [sum over hitting samples of the barycentric blend of
 * vertex_rgb (t's width x 3 floats) at the hit + sum over missing samples of env along the camera
 * ray] (env NULL: black), so partly covered pixels blend with the environment as image mode's
 * do. out_rgb: width x height x 3 floats, rows top to bottom. Host only, in double. */
WL_API wl_result wl_vertex_view_render(wl_vertex_view v, const float *vertex_rgb,
                                       wl_environment env, float *out_rgb);
/* Writes the mesh of mesh_ply (read as above, checked against t) with vertex_rgb as its vertex
 * colours into out_path, as wl_ply_write_colors does (format WL_PLY_*). */
WL_API wl_result wl_vertex_mesh_write(wl_transport t, const char *mesh_ply, const float *vertex_rgb,
                                      int32_t format, float exposure, const char *out_path);

#ifdef __cplusplus
}
#endif

#endif /* WAVELIGHT_H */
