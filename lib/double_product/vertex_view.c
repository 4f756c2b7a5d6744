/* Vertex mode's images and meshes: the mesh of a vertex-mode transport (its .wlt.ply, read in the
 * file's vertex order, which is the row order) ray-cast once from the precompute's camera into
 * per-pixel vertex weights and miss masks; then each frame's vertex colours blended into an image
 * with the environment behind; and the mesh written back with relit colours. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "trace/rays.h"
#include "scene/scene.h"
#include "core/parallel.h"
#include "core/wl_internal.h"
#include "formats/wlt.h"

/* One vertex's share of a pixel: sum over the pixel's hitting samples of its barycentric weight,
 * divided by S^2. */
typedef struct vertex_weight {
    uint32_t vertex;
    float weight;
} vertex_weight;

struct wl_vertex_view_t {
    wl_context ctx;          /* retained */
    size_t vertices;         /* the transport's width */
    unsigned width, height, S, L;
    wl_camera cam;
    uint64_t *first;         /* width x height + 1 offsets into weights */
    vertex_weight *weights;
    uint64_t *miss;          /* per pixel: bit j set = sample j missed the mesh */
};

/* The transport's mesh, as float arrays; checked against the transport. */
typedef struct vmesh {
    size_t vertices, triangles;
    float *positions, *normals; /* normals NULL when the file has none */
    uint32_t *indices;
} vmesh;

static void vmesh_free(vmesh *m)
{
    free(m->positions);
    free(m->normals);
    free(m->indices);
    memset(m, 0, sizeof *m);
}

static wl_result check_transport(wl_context ctx, const char *fn, const wl_wlt_meta *meta)
{
    if (meta->mode != WL_TRANSPORT_VERTEX)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: the transport is an image-mode one (%u x %u pixels), not vertex mode",
                       fn, meta->width, meta->height);
    return WL_OK;
}

static wl_result vmesh_load(wl_context ctx, const wl_wlt_meta *meta, const char *path, vmesh *out)
{
    memset(out, 0, sizeof *out);
    wl_mesh m;
    WL_CHECK(wl_mesh_load_file_ordered(ctx, path, &m));
    wl_result r = WL_OK;
    if (m.vertex_count != meta->width)
        r = wl_fail(ctx, WL_ERROR_BAD_DATA,
                    "mesh file \"%s\" has %zu vertices, the transport %u rows: not its mesh", path,
                    m.vertex_count, meta->width);
    size_t nv = m.vertex_count, nt = m.triangle_count;
    if (r == WL_OK) {
        out->positions = malloc(nv * 3 * sizeof *out->positions);
        out->normals = m.normals ? malloc(nv * 3 * sizeof *out->normals) : NULL;
        out->indices = malloc(nt * 3 * sizeof *out->indices);
        if (!out->positions || (m.normals && !out->normals) || !out->indices)
            r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for the mesh of \"%s\"",
                        path);
    }
    if (r == WL_OK) {
        out->vertices = nv;
        out->triangles = nt;
        /* The file holds the scene's float positions, so this gives back the very floats the
         * precompute traced. */
        for (size_t k = 0; k < 3 * nv; k++) {
            out->positions[k] = (float)m.positions[k];
            if (out->normals) out->normals[k] = (float)m.normals[k];
        }
        for (size_t k = 0; k < 3 * nt; k++) {
            out->indices[k] = m.indices[k];
            if (m.indices[k] >= nv)
                r = wl_fail(ctx, WL_ERROR_BAD_DATA, "mesh file \"%s\": triangle %zu names vertex "
                            "%u of %zu", path, k / 3, m.indices[k], nv);
        }
    }
    wl_mesh_free(&m);
    if (r != WL_OK) vmesh_free(out);
    return r;
}

/* ---- The ray cast ---------------------------------------------------------------------------- */

typedef struct cast_job {
    wl_vertex_view v;
    const wl_rays *rays;
    const vmesh *mesh;
    vertex_weight **row_weights; /* per film row, malloc'ed by the worker */
    atomic_uint next;
    int failed;
} cast_job;

static void cast_worker(void *shared, unsigned k)
{
    (void)k;
    cast_job *cj = shared;
    wl_vertex_view v = cj->v;
    const unsigned W = v->width, L = v->L;
    /* At most three vertices per sample. */
    vertex_weight *row = NULL;
    size_t cap = 0;
    struct {
        uint32_t vertex;
        double weight;
    } px[3 * 64];
    for (;;) {
        unsigned y = atomic_fetch_add(&cj->next, 1);
        if (y >= v->height) break;
        size_t used = 0;
        for (unsigned x = 0; x < W; x++) {
            size_t p = (size_t)y * W + x;
            unsigned count = 0;
            uint64_t miss = 0;
            for (unsigned j = 0; j < L; j++) {
                double sx, sy, o[3], d[3];
                wl_pixel_sample(x, y, W, v->S, j, &sx, &sy);
                wl_camera_ray(&v->cam, sx, sy, o, d);
                uint32_t t;
                float u, w;
                if (!wl_rays_first_hit(cj->rays, &v->cam, o, d, &t, &u, &w)) {
                    miss |= 1ull << j;
                    continue;
                }
                const uint32_t *ix = cj->mesh->indices + 3 * (size_t)t;
                const double b[3] = {1.0 - (double)u - (double)w, u, w};
                for (int c = 0; c < 3; c++) {
                    unsigned e = 0;
                    while (e < count && px[e].vertex != ix[c]) e++;
                    if (e == count) {
                        px[count].vertex = ix[c];
                        px[count++].weight = 0;
                    }
                    px[e].weight += b[c];
                }
            }
            v->miss[p] = miss;
            v->first[p + 1] = count; /* counts for now; prefix sums after the cast */
            if (used + count > cap) {
                size_t nc = (used + count) * 2 + 256;
                vertex_weight *nr = realloc(row, nc * sizeof *nr);
                if (!nr) {
                    cj->failed = 1;
                    free(row);
                    return;
                }
                row = nr;
                cap = nc;
            }
            for (unsigned e = 0; e < count; e++) {
                row[used + e].vertex = px[e].vertex;
                row[used + e].weight = (float)(px[e].weight / L);
            }
            used += count;
        }
        cj->row_weights[y] = row;
        row = NULL;
        cap = 0;
    }
    free(row);
}

void wl_vertex_view_release(wl_vertex_view v)
{
    if (!v) return;
    free(v->first);
    free(v->weights);
    free(v->miss);
    wl_context_release(v->ctx);
    free(v);
}

wl_result wl_vertex_view_create(wl_transport t, const char *mesh_ply, unsigned width,
                                unsigned height, unsigned samples, wl_vertex_view *out)
{
    static const char fn[] = "wl_vertex_view_create";
    wl_context ctx = wl_transport_context(t);
    if (!out) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: out is NULL", fn);
    *out = NULL;
    if (!t || !mesh_ply) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: NULL argument", fn);
    const wl_wlt_meta *meta = wl_transport_meta(t);
    WL_CHECK(check_transport(ctx, fn, meta));
    if ((width == 0) != (height == 0))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: film %u x %u is half empty", fn,
                       width, height);
    if (width == 0) {
        if (meta->film_width == 0)
            return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                           "%s: the transport records no film size (written by an earlier "
                           "build); give width and height", fn);
        width = meta->film_width;
        height = meta->film_height;
    }
    if ((uint64_t)width * height > UINT32_MAX)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: film %u x %u has over 2^32 pixels", fn,
                       width, height);
    if (samples < 1 || samples > WL_MAX_SAMPLES)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: samples %u is outside [1, %d]", fn,
                       samples, WL_MAX_SAMPLES);
    vmesh mesh;
    WL_CHECK(vmesh_load(ctx, meta, mesh_ply, &mesh));
    wl_vertex_view v = calloc(1, sizeof *v);
    size_t pixels = (size_t)width * height;
    wl_result r = WL_OK;
    if (v) {
        wl_context_retain(ctx);
        v->ctx = ctx;
        v->first = calloc(pixels + 1, sizeof *v->first);
        v->miss = calloc(pixels, sizeof *v->miss);
    }
    if (!v || !v->first || !v->miss) r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    if (r == WL_OK) {
        v->vertices = meta->width;
        v->width = width;
        v->height = height;
        v->S = samples;
        v->L = samples * samples;
        /* The camera exactly as the precompute stored it (fov_x in radians). */
        memcpy(v->cam.to_world, meta->camera_to_world, sizeof v->cam.to_world);
        v->cam.fov_x = meta->fov_x;
        v->cam.width = width;
        v->cam.height = height;
        v->cam.near_clip = meta->near_clip;
        v->cam.far_clip = meta->far_clip;
        v->cam.principal_offset[0] = meta->principal_offset[0];
        v->cam.principal_offset[1] = meta->principal_offset[1];
    }
    wl_rays rays;
    memset(&rays, 0, sizeof rays);
    if (r == WL_OK)
        r = wl_rays_create_mesh(ctx, mesh.vertices, mesh.positions, mesh.triangles, mesh.indices,
                                &rays);
    cast_job cj;
    memset(&cj, 0, sizeof cj);
    if (r == WL_OK) {
        cj.v = v;
        cj.rays = &rays;
        cj.mesh = &mesh;
        cj.row_weights = calloc(height, sizeof *cj.row_weights);
        if (!cj.row_weights) r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    if (r == WL_OK) {
        atomic_store(&cj.next, 0);
        wl_parallel_run(wl_default_threads(), cast_worker, &cj);
        if (cj.failed) r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    }
    if (r == WL_OK) {
        for (size_t p = 0; p < pixels; p++) v->first[p + 1] += v->first[p];
        v->weights = malloc((v->first[pixels] ? v->first[pixels] : 1) * sizeof *v->weights);
        if (!v->weights) r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
        for (unsigned y = 0; r == WL_OK && y < height; y++) {
            size_t a = v->first[(size_t)y * width], b = v->first[(size_t)(y + 1) * width];
            if (b > a) memcpy(v->weights + a, cj.row_weights[y], (b - a) * sizeof *v->weights);
        }
    }
    if (cj.row_weights)
        for (unsigned y = 0; y < height; y++) free(cj.row_weights[y]);
    free(cj.row_weights);
    wl_rays_destroy(&rays);
    vmesh_free(&mesh);
    if (r != WL_OK) {
        wl_vertex_view_release(v);
        return r;
    }
    *out = v;
    return WL_OK;
}

void wl_vertex_view_size(wl_vertex_view v, unsigned *width, unsigned *height)
{
    if (width) *width = v ? v->width : 0;
    if (height) *height = v ? v->height : 0;
}

/* ---- Frames ---------------------------------------------------------------------------------- */

typedef struct frame_job {
    wl_vertex_view v;
    const float *rgb;
    wl_environment env;
    float *out;
    atomic_uint next;
} frame_job;

static void frame_worker(void *shared, unsigned k)
{
    (void)k;
    frame_job *fj = shared;
    wl_vertex_view v = fj->v;
    for (;;) {
        unsigned y = atomic_fetch_add(&fj->next, 1);
        if (y >= v->height) break;
        for (unsigned x = 0; x < v->width; x++) {
            size_t p = (size_t)y * v->width + x;
            double acc[3] = {0, 0, 0}, bg[3] = {0, 0, 0};
            for (uint64_t e = v->first[p]; e < v->first[p + 1]; e++) {
                const float *c = fj->rgb + 3 * (size_t)v->weights[e].vertex;
                double w = v->weights[e].weight;
                for (int ch = 0; ch < 3; ch++) acc[ch] += w * c[ch];
            }
            /* The environment along each missed sample's camera ray, as image mode's background
             * (wl_background_from_misses) sees it. */
            for (unsigned j = 0; fj->env && j < v->L; j++) {
                if (!(v->miss[p] >> j & 1)) continue;
                double sx, sy, o[3], d[3], val[3];
                wl_pixel_sample(x, y, v->width, v->S, j, &sx, &sy);
                wl_camera_ray(&v->cam, sx, sy, o, d);
                wl_environment_eval(fj->env, d, val);
                for (int ch = 0; ch < 3; ch++) bg[ch] += val[ch];
            }
            for (int ch = 0; ch < 3; ch++) fj->out[3 * p + ch] = (float)(acc[ch] + bg[ch] / v->L);
        }
    }
}

wl_result wl_vertex_view_render(wl_vertex_view v, const float *vertex_rgb, wl_environment env,
                                float *out_rgb)
{
    if (!v || !vertex_rgb || !out_rgb)
        return wl_fail(v ? v->ctx : NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_vertex_view_render: NULL argument");
    frame_job fj;
    fj.v = v;
    fj.rgb = vertex_rgb;
    fj.env = env;
    fj.out = out_rgb;
    atomic_store(&fj.next, 0);
    wl_parallel_run(wl_default_threads(), frame_worker, &fj);
    return WL_OK;
}

/* ---- The relit mesh -------------------------------------------------------------------------- */

wl_result wl_vertex_mesh_write(wl_transport t, const char *mesh_ply, const float *vertex_rgb,
                               int32_t format, float exposure, const char *out_path)
{
    static const char fn[] = "wl_vertex_mesh_write";
    wl_context ctx = wl_transport_context(t);
    if (!t || !mesh_ply || !vertex_rgb || !out_path)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: NULL argument", fn);
    WL_CHECK(check_transport(ctx, fn, wl_transport_meta(t)));
    vmesh mesh;
    WL_CHECK(vmesh_load(ctx, wl_transport_meta(t), mesh_ply, &mesh));
    wl_result r = wl_ply_write_colors(ctx, out_path, mesh.vertices, mesh.positions, mesh.normals,
                                      vertex_rgb, format, exposure, mesh.triangles, mesh.indices);
    vmesh_free(&mesh);
    return r;
}
