/* Embree 3 for a wavelight scene: one device and one robust BVH over all triangles, camera rays
 * with rtcIntersect1, occlusion in packets of 16 with rtcOccluded16, and the origin offset that
 * keeps rays off the surface they leave (docs/PRECOMPUTE.md). */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "trace/rays.h"
#include "core/wl_internal.h"

static void on_error(void *user, enum RTCError code, const char *str)
{
    wl_rays *r = user;
    if (!r->error[0]) snprintf(r->error, sizeof r->error, "Embree error %d: %s", (int)code, str ? str : "");
}

wl_result wl_rays_create(const struct wl_scene_t *s, wl_rays *out)
{
    if (s->triangle_count == 0) {
        memset(out, 0, sizeof *out);
        return wl_fail(s->ctx, WL_ERROR_BAD_DATA, "%s: the scene has no triangles to trace",
                       s->path ? s->path : "scene");
    }
    WL_CHECK(wl_rays_create_mesh(s->ctx, s->vertex_count, s->positions, s->triangle_count,
                                 s->indices, out));
    out->s = s;
    return WL_OK;
}

wl_result wl_rays_create_mesh(wl_context ctx, size_t vertex_count, const float *positions,
                              size_t triangle_count, const uint32_t *indices, wl_rays *out)
{
    memset(out, 0, sizeof *out);
    if (triangle_count == 0)
        return wl_fail(ctx, WL_ERROR_BAD_DATA, "no triangles to trace");
    if (triangle_count > UINT32_MAX || vertex_count > UINT32_MAX)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED, "more than 2^32 triangles or vertices");
    out->device = rtcNewDevice("verbose=0");
    if (!out->device)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED, "cannot create an Embree device (error %d)",
                       (int)rtcGetDeviceError(NULL));
    rtcSetDeviceErrorFunction(out->device, on_error, out);
    out->scene = rtcNewScene(out->device);
    RTCGeometry g = rtcNewGeometry(out->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    float *v = g ? rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                           3 * sizeof(float), vertex_count) : NULL;
    unsigned *ix = g ? rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                               3 * sizeof(unsigned), triangle_count) : NULL;
    if (!out->scene || !v || !ix) {
        if (g) rtcReleaseGeometry(g);
        wl_result e = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "cannot build the Embree scene: %s",
                              out->error[0] ? out->error : "out of memory");
        wl_rays_destroy(out);
        return e;
    }
    memcpy(v, positions, vertex_count * 3 * sizeof(float));
    memcpy(ix, indices, triangle_count * 3 * sizeof(unsigned));
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < vertex_count; i++)
        for (int k = 0; k < 3; k++) {
            double x = positions[3 * i + k];
            if (x < lo[k]) lo[k] = x;
            if (x > hi[k]) hi[k] = x;
        }
    out->extent = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                       (hi[2] - lo[2]) * (hi[2] - lo[2]));
    rtcCommitGeometry(g);
    rtcAttachGeometry(out->scene, g);
    rtcReleaseGeometry(g);
    /* Robust: watertight edges, so closed meshes stay closed to rays that start on them. */
    rtcSetSceneFlags(out->scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(out->scene, RTC_BUILD_QUALITY_HIGH);
    rtcCommitScene(out->scene);
    if (rtcGetDeviceError(out->device) != RTC_ERROR_NONE || out->error[0]) {
        wl_result e = wl_fail(ctx, WL_ERROR_UNSUPPORTED, "cannot build the Embree scene: %s",
                              out->error[0] ? out->error : "unknown error");
        wl_rays_destroy(out);
        return e;
    }
    return WL_OK;
}

void wl_rays_destroy(wl_rays *r)
{
    if (!r) return;
    if (r->scene) rtcReleaseScene(r->scene);
    if (r->device) rtcReleaseDevice(r->device);
    r->scene = NULL;
    r->device = NULL;
}

static void normalize(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (l > 0)
        for (int k = 0; k < 3; k++) v[k] /= l;
}

int wl_rays_camera(const wl_rays *r, double px, double py, wl_surface *hit, double dir[3])
{
    const struct wl_scene_t *s = r->s;
    double o[3], d[3];
    if (wl_scene_camera_ray((wl_scene)s, px, py, o, d) != WL_OK) return 0;
    if (dir) memcpy(dir, d, sizeof d);
    float u, v;
    uint32_t t;
    if (!wl_rays_first_hit(r, &s->camera, o, d, &t, &u, &v)) return 0;
    const uint32_t *ix = s->indices + 3 * (size_t)t;
    const float *p0 = s->positions + 3 * (size_t)ix[0], *p1 = s->positions + 3 * (size_t)ix[1],
                *p2 = s->positions + 3 * (size_t)ix[2];
    const float *n0 = s->normals + 3 * (size_t)ix[0], *n1 = s->normals + 3 * (size_t)ix[1],
                *n2 = s->normals + 3 * (size_t)ix[2];
    double bu = u, bv = v, w = 1.0 - bu - bv;
    double e1[3], e2[3];
    for (int k = 0; k < 3; k++) {
        hit->p[k] = w * p0[k] + bu * p1[k] + bv * p2[k];
        hit->ns[k] = w * n0[k] + bu * n1[k] + bv * n2[k];
        e1[k] = (double)p1[k] - p0[k];
        e2[k] = (double)p2[k] - p0[k];
        hit->wi[k] = -d[k];
    }
    hit->ng[0] = e1[1] * e2[2] - e1[2] * e2[1];
    hit->ng[1] = e1[2] * e2[0] - e1[0] * e2[2];
    hit->ng[2] = e1[0] * e2[1] - e1[1] * e2[0];
    normalize(hit->ng);
    normalize(hit->ns);
    hit->tri = t;
    hit->material = s->shapes[s->triangle_shape[t]].material;
    return 1;
}

int wl_rays_first_hit(const wl_rays *r, const wl_camera *cam, const double o[3], const double d[3],
                      uint32_t *tri, float *u, float *v)
{
    /* The camera's viewing axis: the third column of to_world. */
    const double *m = cam->to_world;
    double cosv = d[0] * m[2] + d[1] * m[6] + d[2] * m[10];
    RTCIntersectContext ic;
    rtcInitIntersectContext(&ic);
    RTCRayHit rh;
    rh.ray.org_x = (float)o[0];
    rh.ray.org_y = (float)o[1];
    rh.ray.org_z = (float)o[2];
    rh.ray.dir_x = (float)d[0];
    rh.ray.dir_y = (float)d[1];
    rh.ray.dir_z = (float)d[2];
    rh.ray.tnear = 0.0f;
    /* Mitsuba's maxt: from the near plane to the far plane along the ray. */
    rh.ray.tfar = cosv > 0 ? (float)((cam->far_clip - cam->near_clip) / cosv) : INFINITY;
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(r->scene, &ic, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return 0;
    *tri = rh.hit.primID;
    *u = rh.hit.u;
    *v = rh.hit.v;
    return 1;
}

double wl_rays_epsilon(const wl_rays *r, const double p[3])
{
    double m = fmax(fabs(p[0]), fmax(fabs(p[1]), fabs(p[2])));
    return 0x1p-14 * fmax(m, 0.01 * r->extent);
}

void wl_rays_origins(const wl_rays *r, const wl_surface *h, float above[3], float below[3])
{
    double e = wl_rays_epsilon(r, h->p);
    for (int k = 0; k < 3; k++) {
        above[k] = (float)(h->p[k] + e * h->ng[k]);
        below[k] = (float)(h->p[k] - e * h->ng[k]);
    }
}

void wl_packet_trace(const wl_rays *r, wl_packet *p)
{
    for (unsigned k = 0; k < 16; k++) {
        p->valid[k] = k < p->count ? -1 : 0;
        p->ray.tnear[k] = 0.0f;
        p->ray.tfar[k] = INFINITY;
        p->ray.time[k] = 0.0f;
        p->ray.mask[k] = 0xffffffffu;
        p->ray.id[k] = k;
        p->ray.flags[k] = 0;
    }
    RTCIntersectContext ic;
    rtcInitIntersectContext(&ic);
    ic.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    rtcOccluded16(p->valid, r->scene, &ic, &p->ray);
}

int wl_rays_occluded1(const wl_rays *r, const float org[3], const float dir[3])
{
    RTCIntersectContext ic;
    rtcInitIntersectContext(&ic);
    RTCRay ray;
    ray.org_x = org[0];
    ray.org_y = org[1];
    ray.org_z = org[2];
    ray.dir_x = dir[0];
    ray.dir_y = dir[1];
    ray.dir_z = dir[2];
    ray.tnear = 0.0f;
    ray.tfar = INFINITY;
    ray.time = 0.0f;
    ray.mask = 0xffffffffu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(r->scene, &ic, &ray);
    return ray.tfar < 0.0f;
}
