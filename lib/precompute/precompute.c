/* The transport precompute: per pixel (image mode) or vertex (vertex mode) a dense row of
 * V x f x Omega over the cube's texels, traced with Embree, grouped by albedo, handed in
 * deterministic chunks to the .wlt writer; resume, the ".miss" side file and the ray benchmark. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stddef.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "trace/aa.h"
#include "trace/rays.h"
#include "trace/sampling.h"
#include "precompute/output.h"
#include "core/parallel.h"
#include "core/wl_internal.h"
#include "formats/wlt.h"

#define BLOCK 16            /* screen blocks of BLOCK x BLOCK pixels */
#define DEFAULT_CUBE 32
#define DEFAULT_CHUNK 256
#define PREPASS_BATCH 64

/* CPU time of the calling thread: rates that a loaded machine does not distort. */
static double thread_cpu_s(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0) return 0;
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

typedef struct job job;

/* Per-thread state. acc holds one double row per albedo group of the pixel being computed. */
typedef struct worker {
    double *acc;
    unsigned acc_groups;
    uint64_t occlusion_rays, camera_rays;
    uint64_t probe_pixels, refined_pixels, edge_pixels; /* the adaptive pattern's */
    double *probe_rows;         /* adaptive: WL_AA_PROBES rows of N */
    /* The benchmark's recorder: the occlusion rays as traced, in order. */
    RTCRay *rec;
    size_t rec_count, rec_cap;
    int record;
    int failed;
    double cpu_s; /* thread CPU time in chunk_worker */
} worker;

struct job {
    const struct wl_scene_t *s;
    wl_rays rays;
    int32_t mode;
    unsigned n, S, L, threads;  /* image mode: S = the pattern's grid (wl_aa) */
    size_t N;
    wl_aa aa;                   /* image mode: the pixel pattern (lib/trace/aa.c) */
    unsigned D;                 /* sub-cells per texel edge: S, or 1 (adaptive) */
    wl_subcell *cells;          /* [D^2][N] */
    uint8_t *probe;             /* adaptive: per pixel, 1 for a probe pixel */
    unsigned width, height;
    size_t units;               /* pixels or vertices */
    uint32_t *order;            /* image: sequence index -> pixel (block order) */
    uint8_t *row_count;         /* per sequence index */
    uint64_t *row_first;        /* units + 1 prefix sums */
    uint64_t *miss;             /* image: per pixel, bit j = sample j missed */
    uint64_t total_rows;
    unsigned max_groups;
    double vertex_eps;
    worker *workers;
    atomic_size_t next;         /* the prepass's next unit */
};

/* One chunk: rows [lo, hi), computed by the units [unit_lo, unit_hi) into texels and info. */
typedef struct chunk_task {
    job *jb;
    float *texels;
    wl_precompute_row *info;
    uint64_t lo, hi;
    size_t unit_lo, unit_hi;
    atomic_size_t next;
} chunk_task;

/* ---- Materials ------------------------------------------------------------------------------ */

static const char *material_name(const struct wl_scene_t *s, uint32_t m)
{
    const char *id = s->materials[m].id;
    return id && *id ? id : "(anonymous)";
}

static const char *shape_name(const struct wl_scene_t *s, size_t i)
{
    const char *id = s->shapes[i].id;
    return id && *id ? id : s->shapes[i].type;
}

/* Every material a shape uses must split into albedo x scalar (image mode) or be diffuse
 * (vertex mode, which evaluates max(0, n.w) / pi). */
static wl_result check_materials(const struct wl_scene_t *s, int32_t mode)
{
    for (size_t i = 0; i < s->shape_count; i++) {
        uint32_t m = s->shapes[i].material;
        const wl_material *mat = &s->materials[m].m;
        const char *why = NULL;
        if (mode == WL_TRANSPORT_IMAGE && !wl_bsdf_factorable(mat, &why))
            return wl_fail(s->ctx, WL_ERROR_UNSUPPORTED,
                           "material \"%s\" of shape \"%s\" does not factor into albedo x scalar "
                           "transport: %s", material_name(s, m), shape_name(s, i), why);
        if (mode == WL_TRANSPORT_VERTEX &&
            (mat->front.type != WL_LOBE_DIFFUSE || (mat->twosided && mat->back.type != WL_LOBE_DIFFUSE)))
            return wl_fail(s->ctx, WL_ERROR_UNSUPPORTED,
                           "material \"%s\" of shape \"%s\" is not diffuse: vertex mode is "
                           "view-independent and takes diffuse materials only",
                           material_name(s, m), shape_name(s, i));
    }
    return WL_OK;
}

/* ---- Pixel samples and their albedo groups ----------------------------------------------- */

typedef struct sample_hit {
    wl_surface h;
    const wl_material *mat;
    unsigned group;
} sample_hit;

typedef struct groups {
    unsigned count;
    double albedo[64][3];
    unsigned members[64];
} groups;

static unsigned group_of(groups *g, const double a[3])
{
    for (unsigned k = 0; k < g->count; k++)
        if (g->albedo[k][0] == a[0] && g->albedo[k][1] == a[1] && g->albedo[k][2] == a[2]) {
            g->members[k]++;
            return k;
        }
    unsigned k = g->count++;
    memcpy(g->albedo[k], a, sizeof g->albedo[k]);
    g->members[k] = 1;
    return k;
}

/* Traces sample j of pixel p; on a hit fills *sh and assigns its group (in first-seen order). */
static int pixel_sample(const job *jb, uint32_t p, unsigned j, sample_hit *sh, groups *g)
{
    double px, py;
    wl_pixel_sample(p % jb->width, p / jb->width, jb->width, jb->S, j, &px, &py);
    if (!wl_rays_camera(&jb->rays, px, py, &sh->h, NULL)) return 0;
    sh->mat = &jb->s->materials[sh->h.material].m;
    double cw = sh->h.wi[0] * sh->h.ns[0] + sh->h.wi[1] * sh->h.ns[1] + sh->h.wi[2] * sh->h.ns[2];
    double a[3];
    wl_bsdf_albedo(sh->mat, cw < 0.0, a);
    sh->group = group_of(g, a);
    return 1;
}

/* ---- Rows ----------------------------------------------------------------------------------- */

/* The benchmark's recorder: the packet's rays, as traced. */
static void record_packet(void *user, const wl_packet *pk)
{
    worker *w = user;
    for (unsigned k = 0; k < pk->count; k++) {
        if (w->rec_count == w->rec_cap) break;
        RTCRay *r = &w->rec[w->rec_count++];
        r->org_x = pk->ray.org_x[k];
        r->org_y = pk->ray.org_y[k];
        r->org_z = pk->ray.org_z[k];
        r->dir_x = pk->ray.dir_x[k];
        r->dir_y = pk->ray.dir_y[k];
        r->dir_z = pk->ray.dir_z[k];
        r->tnear = 0.0f;
        r->tfar = INFINITY;
        r->time = 0.0f;
        r->mask = 0xffffffffu;
        r->id = k;
        r->flags = 0;
    }
}

static void flush_packet(const job *jb, worker *w, wl_packet *pk, double *acc)
{
    if (!pk->count) return;
    if (w->record) record_packet(w, pk);
    wl_packet_trace(&jb->rays, pk);
    for (unsigned k = 0; k < pk->count; k++)
        if (pk->ray.tfar[k] >= 0.0f) acc[pk->texel[k]] += pk->weight[k];
    w->occlusion_rays += pk->count;
    pk->count = 0;
}

static void add_lane(wl_packet *pk, const float o[3], const float d[3], uint32_t t, float wgt)
{
    unsigned k = pk->count++;
    pk->ray.org_x[k] = o[0];
    pk->ray.org_y[k] = o[1];
    pk->ray.org_z[k] = o[2];
    pk->ray.dir_x[k] = d[0];
    pk->ray.dir_y[k] = d[1];
    pk->ray.dir_z[k] = d[2];
    pk->texel[k] = t;
    pk->weight[k] = wgt;
}

/* acc += sum over texels of scale V f Omega for the sub-cells of the tables [j0, j0 + tables):
 * table j holds, per texel, the sub-cell that pixel sample j uses, so (j, 1, 1) is sample j's own
 * sub-cell of every texel and (0, S^2, 1 / S^2) every sub-cell of every texel. */
static void accumulate_sample(const job *jb, worker *w, const sample_hit *sh, unsigned j0,
                              unsigned tables, double scale, double *acc)
{
    float above[3], below[3];
    wl_rays_origins(&jb->rays, &sh->h, above, below);
    const double *ng = sh->h.ng;
    wl_packet pk;
    pk.count = 0;
    for (unsigned j = j0; j < j0 + tables; j++) {
        const wl_subcell *cells = jb->cells + (size_t)j * jb->N;
        for (size_t t = 0; t < jb->N; t++) {
            const wl_subcell *c = &cells[t];
            double d[3] = {c->d[0], c->d[1], c->d[2]};
            double f = wl_bsdf_eval_scalar(sh->mat, sh->h.ns, sh->h.wi, d);
            if (!(f > 0.0)) continue;
            /* Leave on the side of the geometric surface the direction points to. */
            const float *o = d[0] * ng[0] + d[1] * ng[1] + d[2] * ng[2] >= 0.0 ? above : below;
            add_lane(&pk, o, c->d, (uint32_t)t, (float)(f * c->omega * scale));
            if (pk.count == 16) flush_packet(jb, w, &pk, acc);
        }
    }
    flush_packet(jb, w, &pk, acc);
}

/* Vertex v: V max(0, n.w) / pi Omega over every sub-cell, from p + eps n. */
static void accumulate_vertex(const job *jb, worker *w, uint32_t v, double *acc)
{
    const struct wl_scene_t *s = jb->s;
    const float *p = s->positions + 3 * (size_t)v, *nv = s->normals + 3 * (size_t)v;
    float o[3];
    for (int k = 0; k < 3; k++) o[k] = (float)(p[k] + jb->vertex_eps * nv[k]);
    wl_packet pk;
    pk.count = 0;
    for (unsigned j = 0; j < jb->L; j++) {
        const wl_subcell *cells = jb->cells + (size_t)j * jb->N;
        for (size_t t = 0; t < jb->N; t++) {
            const wl_subcell *c = &cells[t];
            double cosv = (double)nv[0] * c->d[0] + (double)nv[1] * c->d[1] + (double)nv[2] * c->d[2];
            if (!(cosv > 0.0)) continue;
            add_lane(&pk, o, c->d, (uint32_t)t, (float)(cosv / WL_PI * c->omega));
            if (pk.count == 16) flush_packet(jb, w, &pk, acc);
        }
    }
    flush_packet(jb, w, &pk, acc);
}

static uint32_t vertex_material(const struct wl_scene_t *s, uint32_t v)
{
    for (size_t i = 0; i < s->shape_count; i++)
        if (v >= s->shapes[i].first_vertex && v - s->shapes[i].first_vertex < s->shapes[i].vertex_count)
            return s->shapes[i].material;
    return 0;
}

/* A probe pixel of the adaptive pattern (lib/trace/aa.c): the rows of its two corner samples
 * (wl_aa_sample_row, the computation the reference's decision reads too) and, where they
 * disagree, every other sample of the grid; each sample at weight 1 / (samples taken). */
static int probe_rows(job *jb, worker *w, uint32_t p, groups *g, double *acc)
{
    const size_t N = jb->N;
    sample_hit sh[WL_AA_PROBES];
    for (unsigned k = 0; k < WL_AA_PROBES; k++) {
        w->camera_rays++;
        if (!pixel_sample(jb, p, wl_aa_probe(&jb->aa, k), &sh[k], g)) return 0;
        wl_aa_sample_row(&jb->rays, &sh[k].h, jb->cells, N, w->probe_rows + k * N,
                         &w->occlusion_rays, w->record ? record_packet : NULL, w);
    }
    if (g->count != 1) return 0; /* cannot happen: the prepass saw one albedo */
    const double *a = w->probe_rows, *b = w->probe_rows + N;
    w->probe_pixels++;
    if (!wl_aa_refine(&jb->aa, a, b, N)) {
        for (size_t t = 0; t < N; t++) acc[t] = 0.5 * (a[t] + b[t]);
        g->members[0] = jb->L;
        return 1;
    }
    w->refined_pixels++;
    const double wgt = 1.0 / jb->L;
    for (size_t t = 0; t < N; t++) acc[t] = wgt * (a[t] + b[t]);
    for (unsigned j = 1; j + 1 < jb->L; j++) {
        sample_hit s1;
        w->camera_rays++;
        if (!pixel_sample(jb, p, j, &s1, g) || g->count != 1) return 0;
        accumulate_sample(jb, w, &s1, 0, 1, wgt, acc);
    }
    g->members[0] = jb->L;
    return 1;
}

static int ensure_acc(const job *jb, worker *w, unsigned groups_needed)
{
    if (groups_needed <= w->acc_groups) return 1;
    double *a = realloc(w->acc, (size_t)groups_needed * jb->N * sizeof *a);
    if (!a) return 0;
    w->acc = a;
    w->acc_groups = groups_needed;
    return 1;
}

/* Computes unit k's rows and stores those inside the current chunk. */
static void unit_rows(job *jb, worker *w, chunk_task *ct, size_t k)
{
    const size_t N = jb->N;
    uint64_t first = jb->row_first[k];
    unsigned count = jb->row_count[k];
    if (!count) return;
    groups g;
    g.count = 0;
    if (!ensure_acc(jb, w, count)) {
        w->failed = 1;
        return;
    }
    memset(w->acc, 0, (size_t)count * N * sizeof *w->acc);
    uint32_t unit;
    if (jb->mode == WL_TRANSPORT_VERTEX) {
        unit = (uint32_t)k;
        double a[3];
        wl_bsdf_albedo(&jb->s->materials[vertex_material(jb->s, unit)].m, 0, a);
        group_of(&g, a);
        g.members[0] = jb->L;
        accumulate_vertex(jb, w, unit, w->acc);
    } else {
        unit = jb->order[k];
        if (jb->probe && jb->probe[unit]) {
            if (!probe_rows(jb, w, unit, &g, w->acc)) {
                w->failed = 1;
                return;
            }
            goto store;
        }
        if (jb->aa.adaptive) w->edge_pixels++;
        /* The camera rays first: a sample's rule depends on its group's final size. */
        sample_hit sh[64];
        uint64_t hit = 0;
        for (unsigned j = 0; j < jb->L; j++) {
            w->camera_rays++;
            if (!pixel_sample(jb, unit, j, &sh[j], &g)) continue;
            if (sh[j].group >= count) { /* cannot happen: the prepass traced the same rays */
                w->failed = 1;
                return;
            }
            hit |= 1ull << j;
        }
        /* A group of all S^2 samples (a fully covered pixel of one material): sample j takes one
         * sub-cell per texel, the S^2 samples every sub-cell once. A smaller group (silhouettes,
         * material edges): each of its samples takes every sub-cell at weight 1 / S^2, so the row
         * is the reference's integral over exactly those samples (docs/PRECOMPUTE.md). With one
         * sub-cell per texel (the adaptive pattern's texel centres) both rules are weight 1 / S^2. */
        const unsigned LD = jb->D * jb->D;
        for (unsigned j = 0; j < jb->L; j++) {
            if (!(hit >> j & 1)) continue;
            double *acc = w->acc + (size_t)sh[j].group * N;
            if (g.members[sh[j].group] == jb->L)
                accumulate_sample(jb, w, &sh[j], j % LD, 1, (double)LD / jb->L, acc);
            else
                accumulate_sample(jb, w, &sh[j], 0, LD, 1.0 / jb->L, acc);
        }
    }
store:
    for (unsigned r = 0; r < count; r++) {
        uint64_t row = first + r;
        if (row < ct->lo || row >= ct->hi) continue;
        size_t at = (size_t)(row - ct->lo);
        float *dst = ct->texels + at * N;
        const double *src = w->acc + (size_t)r * N;
        for (size_t t = 0; t < N; t++) dst[t] = (float)src[t];
        wl_precompute_row *in = &ct->info[at];
        in->pixel = unit;
        for (int c = 0; c < 3; c++) in->albedo[c] = (float)g.albedo[r][c];
        in->coverage = (float)((double)g.members[r] / jb->L);
    }
}

static void chunk_worker(void *shared, unsigned k)
{
    chunk_task *ct = shared;
    worker *w = &ct->jb->workers[k];
    double c0 = thread_cpu_s();
    for (;;) {
        size_t u = atomic_fetch_add(&ct->next, 1) + ct->unit_lo;
        if (u >= ct->unit_hi || w->failed) break;
        unit_rows(ct->jb, w, ct, u);
    }
    w->cpu_s += thread_cpu_s() - c0;
}

/* ---- The prepass: camera rays fix how many rows each pixel has ------------------------------ */

static void prepass_worker(void *shared, unsigned k)
{
    job *jb = shared;
    worker *w = &jb->workers[k];
    for (;;) {
        size_t lo = atomic_fetch_add(&jb->next, PREPASS_BATCH);
        if (lo >= jb->units) break;
        size_t hi = lo + PREPASS_BATCH < jb->units ? lo + PREPASS_BATCH : jb->units;
        for (size_t u = lo; u < hi; u++) {
            uint32_t p = jb->order[u];
            /* The adaptive pattern's probe pixels (lib/trace/aa.c): one row, no miss. */
            if (jb->probe) {
                jb->probe[p] = (uint8_t)wl_aa_probe_pixel(&jb->aa, &jb->rays, p % jb->width,
                                                          p / jb->width, jb->width, &w->camera_rays);
                if (jb->probe[p]) {
                    jb->row_count[u] = 1;
                    jb->miss[p] = 0;
                    continue;
                }
            }
            groups g;
            g.count = 0;
            uint64_t miss = 0;
            for (unsigned j = 0; j < jb->L; j++) {
                sample_hit sh;
                w->camera_rays++;
                if (!pixel_sample(jb, p, j, &sh, &g)) miss |= 1ull << j;
            }
            jb->row_count[u] = (uint8_t)g.count;
            jb->miss[p] = miss;
        }
    }
}

static void block_order(unsigned W, unsigned H, uint32_t *order)
{
    size_t k = 0;
    for (unsigned by = 0; by < H; by += BLOCK)
        for (unsigned bx = 0; bx < W; bx += BLOCK)
            for (unsigned y = by; y < by + BLOCK && y < H; y++)
                for (unsigned x = bx; x < bx + BLOCK && x < W; x++) order[k++] = y * W + x;
}

/* ---- Setup ---------------------------------------------------------------------------------- */

static uint64_t fnv(uint64_t h, const void *data, size_t bytes)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < bytes; i++) h = (h ^ p[i]) * 0x100000001b3ULL;
    return h;
}

static uint64_t fnv_d(uint64_t h, double v) { return fnv(h, &v, sizeof v); }

static uint64_t lobe_hash(uint64_t h, const wl_lobe *l)
{
    int32_t t = (int32_t)l->type, d = (int32_t)l->distribution;
    h = fnv(h, &t, 4);
    h = fnv(h, &d, 4);
    h = fnv_d(h, l->alpha);
    for (int c = 0; c < 3; c++) {
        h = fnv_d(h, l->reflectance[c]);
        h = fnv_d(h, l->eta[c]);
        h = fnv_d(h, l->k[c]);
        h = fnv_d(h, l->specular_reflectance[c]);
    }
    return h;
}

/* Everything the rows depend on: geometry, materials, camera, sampling and encoding. */
static uint64_t job_hash(const job *jb, float threshold, unsigned chunk_rows)
{
    const struct wl_scene_t *s = jb->s;
    uint64_t h = 0xcbf29ce484222325ULL;
    h = fnv(h, "wavelight precompute 1", 22);
    uint32_t par[6] = {(uint32_t)jb->mode, jb->n, jb->S, chunk_rows, jb->width, jb->height};
    h = fnv(h, par, sizeof par);
    if (jb->aa.adaptive) { /* its tolerance decides which pixels take every sample */
        h = fnv(h, "adaptive", 8);
        h = fnv_d(h, jb->aa.tolerance);
    }
    h = fnv(h, &threshold, sizeof threshold);
    h = fnv(h, s->positions, s->vertex_count * 3 * sizeof(float));
    h = fnv(h, s->normals, s->vertex_count * 3 * sizeof(float));
    h = fnv(h, s->indices, s->triangle_count * 3 * sizeof(uint32_t));
    for (size_t i = 0; i < s->shape_count; i++) h = fnv(h, &s->shapes[i].material, 4);
    for (size_t i = 0; i < s->material_count; i++) {
        int32_t two = s->materials[i].m.twosided;
        h = fnv(h, &two, 4);
        h = lobe_hash(h, &s->materials[i].m.front);
        h = lobe_hash(h, &s->materials[i].m.back);
    }
    const wl_camera *c = &s->camera;
    for (int k = 0; k < 16; k++) h = fnv_d(h, c->to_world[k]);
    h = fnv_d(h, c->fov_x);
    h = fnv_d(h, c->near_clip);
    h = fnv_d(h, c->far_clip);
    h = fnv_d(h, c->principal_offset[0]);
    h = fnv_d(h, c->principal_offset[1]);
    return h;
}

static void job_free(job *jb)
{
    if (jb->workers)
        for (unsigned k = 0; k < jb->threads; k++) {
            free(jb->workers[k].acc);
            free(jb->workers[k].probe_rows);
            free(jb->workers[k].rec);
        }
    free(jb->workers);
    free(jb->cells);
    free(jb->probe);
    free(jb->order);
    free(jb->row_count);
    free(jb->row_first);
    free(jb->miss);
    wl_rays_destroy(&jb->rays);
}

static wl_result parse_options(wl_context ctx, const wl_precompute_options *in,
                               wl_precompute_options *o)
{
    wl_precompute_options def = WL_PRECOMPUTE_OPTIONS_DEFAULT;
    *o = def;
    WL_CHECK(wl_options_copy(ctx, "wl_precompute: options", "wl_precompute_options", o, sizeof *o,
                             offsetof(wl_precompute_options, sh_terms), in));
    if (o->mode != WL_TRANSPORT_IMAGE && o->mode != WL_TRANSPORT_VERTEX)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "precompute: unknown mode %d", (int)o->mode);
    if (o->cube == 0) o->cube = DEFAULT_CUBE;
    if (o->cube > WL_CUBE_MAX || (o->cube & (o->cube - 1)))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "cube size %u is not a power of two in [1, %d]", o->cube, WL_CUBE_MAX);
    /* Vertex mode has no pixels: its sub-cells come from a fixed S (0 means 1). */
    if (o->mode == WL_TRANSPORT_VERTEX && o->samples == 0) o->samples = 1;
    if (o->samples > WL_MAX_SAMPLES)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "samples %u is outside [1, %d]", o->samples,
                       WL_MAX_SAMPLES);
    if (o->samples == 0 && o->aa_max != 0 && (o->aa_max < 2 || o->aa_max > WL_MAX_SAMPLES))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "aa_max %u is outside [2, %d]", o->aa_max,
                       WL_MAX_SAMPLES);
    if (o->samples == 0 && !(o->aa_tolerance < 1e30))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "aa_tolerance %g is not a finite number",
                       o->aa_tolerance);
    if (o->threshold < 0) o->threshold = WL_WLT_DEFAULT_THRESHOLD;
    if (!(o->threshold <= 1.0))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "threshold %g is outside [0, 1]",
                       o->threshold);
    if (o->chunk_rows == 0) o->chunk_rows = DEFAULT_CHUNK;
    if (o->chunk_rows > WL_WLT_MAX_TILE_ROWS)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "chunk_rows %u exceeds %d", o->chunk_rows,
                       WL_WLT_MAX_TILE_ROWS);
    if (o->threads == 0) o->threads = wl_default_threads();
    if (o->threads > 64) o->threads = 64;
    /* Callers built before sh_terms (or bits) existed pass a smaller size and keep the default 0. */
    if (o->bits != 0 && o->bits != 8 && o->bits != 16)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "bits %u is neither 8 nor 16", o->bits);
    unsigned L = 0;
    while (L * L < o->sh_terms && L <= WL_SH_MAX_ORDER) L++;
    if (o->sh_terms && (L * L != o->sh_terms || L > WL_SH_MAX_ORDER))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "sh_terms %u is not a square L^2 with 1 <= L <= %d", o->sh_terms,
                       WL_SH_MAX_ORDER);
    return WL_OK;
}

/* Builds the BVH, the sub-cell table and the row layout (the prepass in image mode). */
static wl_result job_init(job *jb, const struct wl_scene_t *s, const wl_precompute_options *o,
                          double *prepass_s)
{
    memset(jb, 0, sizeof *jb);
    jb->s = s;
    wl_context ctx = s->ctx;
    jb->mode = o->mode;
    jb->n = o->cube;
    if (wl_aa_init(&jb->aa, o->samples, o->aa_max, o->aa_tolerance))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "precompute: bad pixel pattern options");
    jb->S = jb->aa.S;
    jb->D = wl_aa_subcells(&jb->aa);
    jb->L = jb->S * jb->S;
    jb->N = (size_t)6 * jb->n * jb->n;
    jb->threads = o->threads;
    WL_CHECK(check_materials(s, jb->mode));
    WL_CHECK(wl_rays_create(s, &jb->rays));
    if (jb->mode == WL_TRANSPORT_IMAGE) {
        jb->width = s->camera.width;
        jb->height = s->camera.height;
    } else {
        if (s->vertex_count > UINT32_MAX)
            return wl_fail(ctx, WL_ERROR_UNSUPPORTED, "more than 2^32 - 1 vertices");
        jb->width = (unsigned)s->vertex_count;
        jb->height = 1;
    }
    jb->units = (size_t)jb->width * jb->height;
    /* A fixed fraction of the scene: clears the flat triangles around a smooth vertex normal
     * well beyond float error, and stays far below any feature one would want to see. */
    jb->vertex_eps = 1e-4 * jb->rays.extent;
    jb->cells = wl_subcells_by_sample(jb->n, jb->D);
    jb->workers = calloc(jb->threads, sizeof *jb->workers);
    jb->row_count = calloc(jb->units ? jb->units : 1, 1);
    jb->row_first = calloc(jb->units + 1, sizeof *jb->row_first);
    if (!jb->cells || !jb->workers || !jb->row_count || !jb->row_first)
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for the precompute tables");
    if (jb->aa.adaptive) {
        jb->probe = calloc(jb->units ? jb->units : 1, 1);
        int ok = jb->probe != NULL;
        for (unsigned k = 0; ok && k < jb->threads; k++)
            ok = (jb->workers[k].probe_rows = malloc(WL_AA_PROBES * jb->N * sizeof(double))) != NULL;
        if (!ok)
            return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for the probe rows");
    }
    double t0 = wl_now();
    if (jb->mode == WL_TRANSPORT_IMAGE) {
        jb->order = malloc(jb->units * sizeof *jb->order);
        jb->miss = calloc(jb->units, sizeof *jb->miss);
        if (!jb->order || !jb->miss)
            return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for %zu pixels",
                           jb->units);
        block_order(jb->width, jb->height, jb->order);
        atomic_store(&jb->next, 0);
        wl_parallel_run(jb->threads, prepass_worker, jb);
    } else {
        memset(jb->row_count, 1, jb->units);
    }
    *prepass_s = wl_now() - t0;
    jb->max_groups = 0;
    for (size_t k = 0; k < jb->units; k++) {
        jb->row_first[k + 1] = jb->row_first[k] + jb->row_count[k];
        if (jb->row_count[k] > jb->max_groups) jb->max_groups = jb->row_count[k];
    }
    jb->total_rows = jb->row_first[jb->units];
    if (jb->total_rows > UINT32_MAX)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED, "%llu rows exceed the file format's 2^32 - 1",
                       (unsigned long long)jb->total_rows);
    return WL_OK;
}

/* The first unit whose rows reach past row r (units without rows are skipped over). */
static size_t unit_at_row(const job *jb, uint64_t r)
{
    size_t lo = 0, hi = jb->units;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (jb->row_first[mid + 1] <= r)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

/* Points ct at rows [lo, hi). */
static void chunk_setup(chunk_task *ct, job *jb, uint64_t lo, uint64_t hi)
{
    ct->jb = jb;
    ct->lo = lo;
    ct->hi = hi;
    ct->unit_lo = unit_at_row(jb, lo);
    ct->unit_hi = hi > lo ? unit_at_row(jb, hi - 1) + 1 : ct->unit_lo;
    atomic_store(&ct->next, 0);
}

static wl_result chunk_status(const job *jb)
{
    for (unsigned k = 0; k < jb->threads; k++)
        if (jb->workers[k].failed)
            return wl_fail(jb->s->ctx, WL_ERROR_OUT_OF_MEMORY,
                           "out of host memory for a pixel's rows (%u groups of %zu texels)",
                           jb->max_groups, jb->N);
    return WL_OK;
}

/* ---- Side files ----------------------------------------------------------------------------- */

/* ---- The run -------------------------------------------------------------------------------- */

static void fill_meta(const job *jb, const wl_precompute_options *o, uint64_t hash,
                      wl_wlt_meta *m)
{
    const struct wl_scene_t *s = jb->s;
    memset(m, 0, sizeof *m);
    m->mode = (uint32_t)jb->mode;
    m->n = jb->n;
    m->width = jb->width;
    m->height = jb->height;
    m->tile_rows = 0;
    m->chunk_rows = o->chunk_rows;
    m->threshold = (float)o->threshold;
    m->quantization = o->bits == 8    ? WL_WLT_QUANT_BYTE
                      : o->bits == 16 ? WL_WLT_QUANT_HALF
                                      : WL_WLT_PRECOMPUTE_QUANT;
    if (m->quantization == WL_WLT_QUANT_BYTE)
        m->half_band = jb->n < WL_WLT_DEFAULT_HALF_BAND ? jb->n : WL_WLT_DEFAULT_HALF_BAND;
    m->job_hash = hash;
    memcpy(m->camera_to_world, s->camera.to_world, sizeof m->camera_to_world);
    m->fov_x = s->camera.fov_x;
    m->near_clip = s->camera.near_clip;
    m->far_clip = s->camera.far_clip;
    if (s->emitter.type == WL_EMITTER_TYPE_ENVMAP) {
        m->envmap_scale = s->emitter.scale;
        memcpy(m->envmap_to_world, s->emitter.to_world, sizeof m->envmap_to_world);
        if (s->emitter.filename) snprintf(m->envmap, sizeof m->envmap, "%s", s->emitter.filename);
    } else {
        m->envmap_scale = 1.0;
        wl_mat4_identity(m->envmap_to_world);
        /* A constant emitter, or none (black): the file remembers it, so a render needs no --env. */
        m->constant = 1;
        for (int c = 0; c < 3; c++)
            m->constant_rgb[c] =
                s->emitter.type == WL_EMITTER_TYPE_CONSTANT ? (float)s->emitter.radiance[c] : 0.0f;
    }
    /* Vertex mode's rows are vertices: the film is kept so the mesh can be ray-cast as seen. */
    if (jb->mode == WL_TRANSPORT_VERTEX) {
        m->film_width = s->camera.width;
        m->film_height = s->camera.height;
    }
    m->principal_offset[0] = s->camera.principal_offset[0];
    m->principal_offset[1] = s->camera.principal_offset[1];
}

wl_result wl_precompute(wl_scene scene, const char *out_path, const wl_precompute_options *opts,
                        wl_precompute_stats *stats)
{
    if (!scene)
        return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_precompute: scene is NULL");
    const struct wl_scene_t *s = scene;
    wl_context ctx = s->ctx;
    if (stats)
        WL_CHECK(wl_options_check(ctx, "wl_precompute: stats", "wl_precompute_stats", stats,
                                  sizeof *stats, offsetof(wl_precompute_stats, probe_pixels)));
    wl_precompute_options o;
    WL_CHECK(parse_options(ctx, opts, &o));
    wl_precompute_stats st;
    memset(&st, 0, sizeof st);
    double t_start = wl_now();

    job jb;
    wl_result r = job_init(&jb, s, &o, &st.prepass_s);
    if (r == WL_OK && out_path && strlen(out_path) + 16 > 4096)
        r = wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "output path too long");
    uint64_t hash = 0;
    /* Two chunks: the workers trace one while this thread hands the other to the outputs. */
    chunk_task tasks[2];
    memset(tasks, 0, sizeof tasks);
    if (r == WL_OK) {
        hash = job_hash(&jb, (float)o.threshold, o.chunk_rows);
        for (int k = 0; k < 2 && r == WL_OK; k++) {
            tasks[k].texels = malloc((size_t)o.chunk_rows * jb.N * sizeof *tasks[k].texels);
            tasks[k].info = calloc(o.chunk_rows, sizeof *tasks[k].info);
            if (!tasks[k].texels || !tasks[k].info)
                r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY,
                            "out of host memory for chunks of %u rows", o.chunk_rows);
        }
    }
    /* The outputs the job wants (lib/precompute/outputs.c), the primary (.wlt) first: the others
     * keep at most the rows it kept, and the first row traced is the fewest any of them holds. */
    wl_wlt_meta meta;
    fill_meta(&jb, &o, hash, &meta);
    const wl_output_job oj = {ctx, s, out_path, jb.mode, jb.n, jb.width, jb.height, jb.S,
                              o.chunk_rows, o.sh_terms, jb.aa.adaptive, jb.aa.tolerance,
                              jb.total_rows, hash, o.resume, &meta, jb.miss};
    wl_output *outs = calloc(wl_transport_output_count, sizeof *outs);
    unsigned nout = 0;
    if (r == WL_OK && !outs) r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory");
    uint64_t start = WL_OUTPUT_NO_ROWS;
    for (unsigned k = 0; r == WL_OK && k < wl_transport_output_count; k++) {
        const wl_output_ops *ops = wl_transport_outputs[k];
        if (!ops->wanted(&oj)) continue;
        wl_output *out = &outs[nout++];
        out->ops = ops;
        r = ops->open(out, &oj, nout > 1 ? outs[0].rows_done : jb.total_rows);
        if (r == WL_OK && out->rows_done != WL_OUTPUT_NO_ROWS && out->rows_done < start)
            start = out->rows_done;
    }
    if (start == WL_OUTPUT_NO_ROWS) start = 0; /* no output holds rows: trace them all */
    st.rows_resumed = nout && outs[0].rows_done != WL_OUTPUT_NO_ROWS ? outs[0].rows_done : 0;
    if (r == WL_OK && o.progress && o.progress(o.progress_user, start, jb.total_rows))
        r = wl_fail(ctx, WL_ERROR_CANCELLED, "precompute stopped by the progress callback");
    /* Rows [0, start) are in every output already; chunks are whole except the very last. */
    wl_parallel par = {0, NULL};
    int running = 0;
    double t_rows = wl_now();
    uint64_t lo = start;
    if (r == WL_OK && lo < jb.total_rows) {
        chunk_setup(&tasks[0], &jb, lo,
                    lo + o.chunk_rows < jb.total_rows ? lo + o.chunk_rows : jb.total_rows);
        r = wl_parallel_start(&par, jb.threads, chunk_worker, &tasks[0]);
        running = r == WL_OK;
        if (r != WL_OK) r = wl_fail(ctx, r, "out of host memory for threads");
    }
    for (int cur = 0; r == WL_OK && lo < jb.total_rows; cur ^= 1) {
        chunk_task *ct = &tasks[cur];
        wl_parallel_join(&par);
        running = 0;
        r = chunk_status(&jb);
        if (r != WL_OK) break;
        uint64_t next = ct->hi;
        if (next < jb.total_rows) {
            chunk_setup(&tasks[cur ^ 1], &jb, next,
                        next + o.chunk_rows < jb.total_rows ? next + o.chunk_rows : jb.total_rows);
            r = wl_parallel_start(&par, jb.threads, chunk_worker, &tasks[cur ^ 1]);
            if (r != WL_OK) {
                r = wl_fail(ctx, r, "out of host memory for threads");
                break;
            }
            running = 1;
        }
        size_t rows = (size_t)(ct->hi - ct->lo);
        double t1 = wl_now();
        if (o.rows && o.rows(o.rows_user, ct->lo, rows, ct->texels, ct->info)) {
            r = wl_fail(ctx, WL_ERROR_CANCELLED, "precompute stopped by the rows callback");
            break;
        }
        /* The others before the primary: killed in between, the primary is the one behind, and
         * on resume the others cut back to it. */
        for (unsigned k = nout; r == WL_OK && k-- > 0;)
            if (outs[k].ops->add && ct->lo >= outs[k].rows_done)
                r = outs[k].ops->add(&outs[k], &oj, ct->lo, rows, ct->texels, ct->info);
        st.encode_s += wl_now() - t1;
        if (r == WL_OK && o.progress && o.progress(o.progress_user, ct->hi, jb.total_rows))
            r = wl_fail(ctx, WL_ERROR_CANCELLED, "precompute stopped by the progress callback");
        lo = next;
    }
    if (running) wl_parallel_join(&par); /* stopped early: the chunk in flight is dropped */
    st.trace_s = wl_now() - t_rows;
    for (int k = 0; k < 2; k++) {
        free(tasks[k].texels);
        free(tasks[k].info);
    }
    /* Finished in order (the .wlt, its companions, then the side files); after a failure every
     * journal stays for --resume. */
    for (unsigned k = 0; k < nout; k++) {
        if (r == WL_OK) {
            double t0 = wl_now();
            r = outs[k].ops->finish(&outs[k], &oj);
            if (outs[k].ops->add) st.encode_s += wl_now() - t0;
        } else if (outs[k].ops->abort) {
            outs[k].ops->abort(&outs[k]);
        }
    }
    free(outs);
    for (unsigned k = 0; jb.workers && k < jb.threads; k++) {
        st.camera_rays += jb.workers[k].camera_rays;
        st.occlusion_rays += jb.workers[k].occlusion_rays;
        st.probe_pixels += jb.workers[k].probe_pixels;
        st.refined_pixels += jb.workers[k].refined_pixels;
        st.edge_pixels += jb.workers[k].edge_pixels;
    }
    st.rows = jb.total_rows;
    st.total_s = wl_now() - t_start;
    job_free(&jb);
    if (stats) {
        wl_options_store(stats, &st);
    }
    return r;
}

/* ---- The ray benchmark ---------------------------------------------------------------------- */

typedef struct raw_job {
    const wl_rays *rays;
    const RTCRay *rec;
    size_t count;
    unsigned threads;
    uint64_t blocked[64];
    double cpu_s[64];
} raw_job;

/* The plain loop the precompute is measured against: one rtcOccluded1 per ray. */
static void raw_worker(void *shared, unsigned k)
{
    raw_job *rj = shared;
    size_t lo = rj->count * k / rj->threads, hi = rj->count * (k + 1) / rj->threads;
    RTCIntersectContext ic;
    rtcInitIntersectContext(&ic);
    uint64_t blocked = 0;
    double c0 = thread_cpu_s();
    for (size_t i = lo; i < hi; i++) {
        RTCRay ray = rj->rec[i];
        rtcOccluded1(rj->rays->scene, &ic, &ray);
        blocked += ray.tfar < 0.0f;
    }
    rj->blocked[k] = blocked;
    rj->cpu_s[k] = thread_cpu_s() - c0;
}

wl_result wl_bench_rays(wl_scene scene, const wl_precompute_options *opts, uint64_t max_rays,
                        wl_ray_bench *out)
{
    if (!scene) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_bench_rays: scene is NULL");
    const struct wl_scene_t *s = scene;
    wl_context ctx = s->ctx;
    WL_CHECK(wl_options_check(ctx, "wl_bench_rays: out", "wl_ray_bench", out, sizeof *out, sizeof *out));
    if (max_rays == 0) max_rays = 4u << 20;
    wl_precompute_options o;
    WL_CHECK(parse_options(ctx, opts, &o));
    o.chunk_rows = DEFAULT_CHUNK;
    wl_ray_bench b;
    memset(&b, 0, sizeof b);
    b.threads = o.threads;
    double prepass;
    job jb;
    wl_result r = job_init(&jb, s, &o, &prepass);
    /* One pass on a single worker records the rays of the first units, in order. */
    size_t units = 0;
    chunk_task none;
    memset(&none, 0, sizeof none);
    none.jb = &jb;
    worker *w0 = r == WL_OK ? &jb.workers[0] : NULL;
    if (r == WL_OK) {
        size_t per_unit = (size_t)jb.L * jb.D * jb.D * jb.N; /* an edge pixel's every sub-cell */
        w0->rec_cap = (size_t)max_rays + per_unit;
        w0->rec = malloc(w0->rec_cap * sizeof *w0->rec);
        if (!w0->rec)
            r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory for %llu recorded rays",
                        (unsigned long long)max_rays);
    }
    if (r == WL_OK) {
        w0->record = 1;
        while (units < jb.units && w0->rec_count < max_rays) {
            /* Rows are computed but not kept: the chunk window is empty. */
            unit_rows(&jb, w0, &none, units++);
            if (w0->failed) break;
        }
        w0->record = 0;
        if (w0->failed || w0->rec_count == w0->rec_cap)
            r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "ray recording overflowed");
    }
    if (r == WL_OK) {
        for (unsigned k = 0; k < jb.threads; k++) {
            jb.workers[k].occlusion_rays = 0;
            jb.workers[k].cpu_s = 0;
        }
        /* The precompute's own path over the same units, on all threads, rows discarded. */
        none.unit_lo = 0;
        none.unit_hi = units;
        atomic_store(&none.next, 0);
        double t0 = wl_now();
        wl_parallel_run(jb.threads, chunk_worker, &none);
        b.precompute_s = wl_now() - t0;
        uint64_t rays = 0;
        for (unsigned k = 0; k < jb.threads; k++) {
            rays += jb.workers[k].occlusion_rays;
            b.precompute_cpu_s += jb.workers[k].cpu_s;
        }
        raw_job rj;
        memset(&rj, 0, sizeof rj);
        rj.rays = &jb.rays;
        rj.rec = w0->rec;
        rj.count = w0->rec_count;
        rj.threads = jb.threads;
        t0 = wl_now();
        wl_parallel_run(jb.threads, raw_worker, &rj);
        b.raw_s = wl_now() - t0;
        for (unsigned k = 0; k < jb.threads; k++) b.raw_cpu_s += rj.cpu_s[k];
        if (rays != rj.count)
            r = wl_fail(ctx, WL_ERROR_BAD_DATA, "benchmark passes traced %llu and %zu rays",
                        (unsigned long long)rays, rj.count);
        b.pixels = units;
        b.rays = rj.count;
        b.precompute_rate = b.precompute_s > 0 ? (double)b.rays / b.precompute_s : 0;
        b.raw_rate = b.raw_s > 0 ? (double)b.rays / b.raw_s : 0;
    }
    job_free(&jb);
    if (r == WL_OK) {
        wl_options_store(out, &b);
    }
    return r;
}
