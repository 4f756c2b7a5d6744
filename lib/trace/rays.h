/* Private to the library: Embree 3 for a loaded scene (device, BVH, the error callback), camera
 * rays, the self-intersection offset and occlusion packets; used by the precompute, the
 * reference and the ray benchmark. The offset rules are in docs/PRECOMPUTE.md. Threads are in
 * core/parallel.h. */
#ifndef WL_RAYS_H
#define WL_RAYS_H

#include <embree3/rtcore.h>
#include <stdint.h>

#include "scene/scene.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Embree's C header declares struct tags only. */
typedef struct RTCRay RTCRay;
typedef struct RTCRayHit RTCRayHit;
typedef struct RTCRay16 RTCRay16;
typedef struct RTCIntersectContext RTCIntersectContext;

typedef struct wl_rays {
    RTCDevice device;
    RTCScene scene;
    const struct wl_scene_t *s;
    double extent;        /* diagonal of the scene's bounding box */
    char error[256];      /* Embree's first error message */
} wl_rays;

/* Builds the BVH (robust, high quality) of every triangle of s. Fails on s's context. */
wl_result wl_rays_create(const struct wl_scene_t *s, wl_rays *out);
/* The same BVH over a bare triangle mesh (a vertex-mode .wlt.ply); out->s is NULL, so only
 * wl_rays_first_hit and the occlusion calls apply. Fails on ctx. */
wl_result wl_rays_create_mesh(wl_context ctx, size_t vertex_count, const float *positions,
                              size_t triangle_count, const uint32_t *indices, wl_rays *out);
void wl_rays_destroy(wl_rays *r);

/* What a camera ray hit: world position recomputed from the barycentrics in double, unit
 * geometric normal (the scene's winding), unit shading normal, unit wi towards the viewer. */
typedef struct wl_surface {
    uint32_t tri, material;
    double p[3], ng[3], ns[3], wi[3];
} wl_surface;

/* Traces the camera ray through film position (px, py) with rtcIntersect1. Returns 1 on a hit;
 * dir (may be NULL) gets the ray direction either way. */
int wl_rays_camera(const wl_rays *r, double px, double py, wl_surface *hit, double dir[3]);
/* The first triangle along camera cam's ray (o, d) (wl_camera_ray's), from the near plane to the
 * far plane (rtcIntersect1 from t = 0 to (far - near) / cos): 1 and the triangle with Embree's
 * barycentrics (hit point (1 - u - v) p0 + u p1 + v p2), or 0. */
int wl_rays_first_hit(const wl_rays *r, const wl_camera *cam, const double o[3], const double d[3],
                      uint32_t *tri, float *u, float *v);

/* The offset of a ray origin off a surface at p: 2^-14 max(max_k |p_k|, extent / 100). */
double wl_rays_epsilon(const wl_rays *r, const double p[3]);
/* Origins for rays leaving the surface to the side of +ng (above) and of -ng (below). */
void wl_rays_origins(const wl_rays *r, const wl_surface *h, float above[3], float below[3]);

/* Up to 16 occlusion rays; after wl_packet_trace, lane k is blocked iff ray.tfar[k] < 0. */
typedef struct wl_packet {
    RTCRay16 ray;
    _Alignas(64) int valid[16];
    uint32_t texel[16];
    float weight[16];
    unsigned count;
} wl_packet;

/* Occludes the packet's first count lanes (rtcOccluded16, coherent), tnear 0, tfar infinite. */
void wl_packet_trace(const wl_rays *r, wl_packet *p);

/* A single occlusion ray (rtcOccluded1): 1 if blocked. */
int wl_rays_occluded1(const wl_rays *r, const float org[3], const float dir[3]);

#ifdef __cplusplus
}
#endif

#endif
