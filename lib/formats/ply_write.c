/* Binary little-endian PLY output with vertex colours (8-bit sRGB or linear float): the mesh of a
 * vertex-mode precompute and relit vertex colours. Written to a temporary in the same folder and
 * published through lib/io/atomic_file.c, so the file appears whole or not at all. Writing only; meshes are read by lib/scene/mesh.c. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "core/wl_internal.h"
#include "io/io.h"

static unsigned char srgb8(float linear, float gain)
{
    double v = (double)linear * gain;
    if (!(v > 0)) return 0; /* NaN too */
    if (v >= 1) return 255;
    double e = v <= 0.0031308 ? 12.92 * v : 1.055 * pow(v, 1.0 / 2.4) - 0.055;
    return (unsigned char)lround(e * 255.0);
}

/* PLY is little-endian by declaration; the bytes are assembled explicitly so a big-endian host
 * writes the same file. */
static void le32(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)v;
    b[1] = (unsigned char)(v >> 8);
    b[2] = (unsigned char)(v >> 16);
    b[3] = (unsigned char)(v >> 24);
}

static void lef(unsigned char *b, float f)
{
    uint32_t v;
    memcpy(&v, &f, 4);
    le32(b, v);
}

wl_result wl_ply_write(wl_context ctx, const char *path, size_t vertex_count,
                       const float *positions, const float *normals, const float *rgb,
                       float exposure, size_t triangle_count, const uint32_t *indices)
{
    return wl_ply_write_colors(ctx, path, vertex_count, positions, normals, rgb, WL_PLY_SRGB8,
                               exposure, triangle_count, indices);
}

wl_result wl_ply_write_colors(wl_context ctx, const char *path, size_t vertex_count,
                              const float *positions, const float *normals, const float *rgb,
                              int32_t format, float exposure, size_t triangle_count,
                              const uint32_t *indices)
{
    if (!path || !positions || (triangle_count && !indices))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_ply_write: NULL argument");
    if (format != WL_PLY_SRGB8 && format != WL_PLY_FLOAT)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_ply_write: unknown colour format %d",
                       (int)format);
    if (!isfinite(exposure))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_ply_write: exposure is not finite");
    if (vertex_count > UINT32_MAX || triangle_count > UINT32_MAX)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_ply_write: more than 2^32 - 1 elements");
    for (size_t t = 0; t < 3 * triangle_count; t++)
        if (indices[t] >= vertex_count)
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                           "wl_ply_write: triangle %zu names vertex %u of %zu", t / 3, indices[t],
                           vertex_count);
    wl_atomic_file af;
    wl_io_error e;
    if (wl_atomic_open(&af, path, &e) != WL_OK) return wl_fail(ctx, e.code, "%s", e.message);
    FILE *f = wl_atomic_stream(&af, &e);
    if (!f) {
        wl_atomic_abort(&af);
        return wl_fail(ctx, e.code, "%s", e.message);
    }
    int ok = fprintf(f,
                     "ply\nformat binary_little_endian 1.0\ncomment written by wavelight %s\n"
                     "element vertex %zu\nproperty float x\nproperty float y\nproperty float z\n"
                     "%s"
                     "%s"
                     "element face %zu\nproperty list uchar uint vertex_indices\nend_header\n",
                     wl_version_string(), vertex_count,
                     normals ? "property float nx\nproperty float ny\nproperty float nz\n" : "",
                     format == WL_PLY_FLOAT
                         ? "comment red green blue: linear radiance (float, unclipped)\n"
                           "property float red\nproperty float green\nproperty float blue\n"
                         : "property uchar red\nproperty uchar green\nproperty uchar blue\n",
                     triangle_count) > 0;
    float gain = (float)exp2(exposure);
    unsigned char rec[36];
    for (size_t v = 0; ok && v < vertex_count; v++) {
        size_t at = 0;
        for (int k = 0; k < 3; k++, at += 4) lef(rec + at, positions[3 * v + k]);
        if (normals)
            for (int k = 0; k < 3; k++, at += 4) lef(rec + at, normals[3 * v + k]);
        if (format == WL_PLY_FLOAT)
            for (int k = 0; k < 3; k++, at += 4) lef(rec + at, rgb ? rgb[3 * v + k] * gain : 1.0f);
        else
            for (int k = 0; k < 3; k++) rec[at++] = rgb ? srgb8(rgb[3 * v + k], gain) : 255;
        ok = fwrite(rec, 1, at, f) == at;
    }
    unsigned char face[13];
    face[0] = 3;
    for (size_t t = 0; ok && t < triangle_count; t++) {
        for (int k = 0; k < 3; k++) le32(face + 1 + 4 * k, indices[3 * t + k]);
        ok = fwrite(face, 1, sizeof face, f) == sizeof face;
    }
    if (!ok) {
        wl_atomic_abort(&af);
        return wl_fail(ctx, WL_ERROR_IO, "cannot write %s", path);
    }
    if (wl_atomic_commit(&af, &e) != WL_OK) return wl_fail(ctx, e.code, "%s", e.message);
    return WL_OK;
}
