/* Private to the library: a loaded scene, flattened for ray tracing. Everything is in world space
 * and final: transforms applied, flip_normals applied, materials resolved, files resolved to
 * absolute paths, so the precompute never needs the XML again. Never installed. */
#ifndef WL_SCENE_H
#define WL_SCENE_H

#include <stddef.h>
#include <stdint.h>

#include "scene/bsdf.h"
#include "wavelight.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Limits on what a scene file may ask for (docs/RELIABILITY.md): each refused with a clear error
 * before the work or memory it would cost. World-space coordinates and camera distances stay well
 * inside Embree's valid range (|x| < 1.8e18 in float). */
#define WL_SCENE_COORD_MAX 1e15
#define WL_CAMERA_MAX_OFFSET 100.0           /* principal point offset, in films */
#define WL_FILM_MAX 65536                    /* pixels per film side */
#define WL_SCENE_MAX_DEPTH 64                /* element nesting */
#define WL_SCENE_MAX_PARAMS 4096             /* <default>s and defines */
#define WL_SCENE_MAX_VALUE_BYTES (1u << 20)  /* one attribute after $name substitution */
#define WL_SCENE_MAX_EXPANDED_BYTES (64u << 20) /* all attributes of a file after substitution */
#define WL_SCENE_MAX_SUBST_COMPARES (1u << 27) /* parameter names compared by substitution */

/* Matrices are 4x4, row-major, acting on column vectors: p' = M p (Mitsuba's convention). */

/* Mitsuba's "perspective" sensor. Camera space looks along +Z with +Y up and +X to the LEFT of
 * the image (Mitsuba's look_at puts "left" = up x dir in the first column). */
typedef struct wl_camera {
    double to_world[16];   /* camera to world; rigid (Mitsuba refuses scale) */
    double fov_x;          /* horizontal field of view in radians, after fov_axis */
    unsigned width, height;
    double near_clip, far_clip;
    double principal_offset[2]; /* principal_point_offset_x/y, fractions of the film */
} wl_camera;

/* One XML shape. Its triangles are a contiguous range of the scene's arrays. */
typedef struct wl_shape {
    char *id;                 /* the XML id, or "" */
    char *type;               /* "obj", "ply", "rectangle", "cube", "sphere" */
    char *filename;           /* absolute path for obj/ply, else NULL */
    uint32_t material;        /* index into wl_scene_t.materials */
    int face_normals;         /* vertex normals are the face normals (vertices not shared) */
    int flip_normals;         /* already applied: winding reversed and normals negated */
    uint32_t first_vertex, vertex_count;
    uint32_t first_triangle, triangle_count;
    double to_world[16];      /* for a sphere: to_world * translate(center) * scale(radius) */
    double chord_error;       /* sphere: max distance from the tessellation to the true sphere,
                                 relative to the radius; 0 otherwise */
    unsigned line;            /* of the <shape> element */
} wl_shape;

typedef struct wl_scene_material {
    char *id;                 /* the XML id of the outermost bsdf, or "" (also for the default) */
    wl_material m;
} wl_scene_material;

typedef enum wl_emitter_type {
    WL_EMITTER_TYPE_NONE = 0,
    WL_EMITTER_TYPE_ENVMAP = 1,
    WL_EMITTER_TYPE_CONSTANT = 2
} wl_emitter_type;

/* The environment. Radiance arriving from world direction d is
 * scale * image(lookup(to_world^-1 d)) for envmap (lat-long as lib/sphere/envmap.c documents, in the
 * emitter's local frame), or radiance[] for constant. */
typedef struct wl_emitter {
    wl_emitter_type type;
    char *filename;           /* envmap: absolute path */
    double scale;             /* envmap "scale" (1 by default) */
    double radiance[3];       /* constant "radiance" (1 by default) */
    double to_world[16];      /* envmap to world */
    double to_local[16];      /* its inverse: world directions to the envmap's frame */
} wl_emitter;

/* Triangles of all shapes, world space. Geometric normal of triangle t, with flip_normals
 * honoured: normalize(cross(p1 - p0, p2 - p0)), as Mitsuba's si.n. Shading normal at barycentric
 * (u, v): normalize((1-u-v) n0 + u n1 + v n2), as Mitsuba's si.sh_frame.n; BSDF sides are taken
 * against the shading normal. */
struct wl_scene_t {
    wl_context ctx;           /* retained: errors go here */
    char *path;               /* absolute path of the scene file */
    wl_camera camera;
    size_t vertex_count, triangle_count;
    float *positions;         /* 3 per vertex */
    float *normals;           /* 3 per vertex, unit */
    uint32_t *indices;        /* 3 per triangle, into the global vertex arrays */
    uint32_t *triangle_shape; /* per triangle: index into shapes */
    size_t shape_count;
    wl_shape *shapes;
    size_t material_count;
    wl_scene_material *materials;
    wl_emitter emitter;
    size_t note_count;
    char **notes;             /* each "file:line: text", in document order */
};

/* ---- lib/scene/mesh.c: geometry of one shape, appended to the scene's arrays ---- */

/* Local-space geometry before the shape's transform. */
typedef struct wl_mesh {
    size_t vertex_count, triangle_count;
    double *positions;        /* 3 per vertex */
    double *normals;          /* 3 per vertex, or NULL: none in the file */
    uint32_t *indices;        /* 3 per triangle */
} wl_mesh;

void wl_mesh_free(wl_mesh *m);
/* Reads an OBJ or PLY file through Assimp (triangulated, identical vertices joined as Mitsuba's
 * loaders do). Fails naming the file when it is missing, unreadable or holds NaN/Inf values. */
wl_result wl_mesh_load_file(wl_context ctx, const char *path, wl_mesh *out);
/* The same without joining or reordering: exactly the file's vertices in the file's order (a
 * vertex-mode mesh, whose vertex ids are transport rows); one mesh of triangles only. */
wl_result wl_mesh_load_file_ordered(wl_context ctx, const char *path, wl_mesh *out);
/* Mitsuba's built-in meshes, with their vertex normals. */
wl_result wl_mesh_rectangle(wl_context ctx, wl_mesh *out);
wl_result wl_mesh_cube(wl_context ctx, wl_mesh *out);
/* A unit sphere as a frequency-f geodesic icosahedron (20 f^2 triangles, 10 f^2 + 2 vertices),
 * f the smallest giving a chord error <= max_error; normals are the exact sphere normals. */
wl_result wl_mesh_sphere(wl_context ctx, double max_error, wl_mesh *out, double *chord_error);
/* The largest distance from the surface of the triangle to the unit sphere centred at the origin,
 * for a triangle with its vertices on that sphere. */
double wl_sphere_triangle_error(const double a[3], const double b[3], const double c[3]);

/* Transforms m by to_world (normals by the inverse transpose), drops zero-area triangles (their
 * count in *dropped), computes angle-weighted vertex normals when m has none and face_normals is
 * off, un-shares vertices when face_normals is on, applies flip_normals, and appends the result
 * to the scene. Fails if nothing is left. `what` names the shape in messages. */
wl_result wl_scene_append_mesh(struct wl_scene_t *s, const wl_mesh *m, const double to_world[16],
                               int face_normals, int flip_normals, const char *what,
                               size_t *dropped);

/* Adds a note to the scene (formatted like printf). */
wl_result wl_scene_add_note(struct wl_scene_t *s, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* The camera ray of wl_scene_camera_ray for camera c: unit dir, origin on the near plane. */
void wl_camera_ray(const wl_camera *c, double px, double py, double origin[3], double dir[3]);
/* NULL if c is a camera every ray of which Embree accepts, else what is wrong (written to buf):
 * finite values, a rigid camera-to-world, fov_x in (0, pi), a film of at most WL_FILM_MAX per
 * side, 0 < near_clip < far_clip, principal offsets within +-WL_CAMERA_MAX_OFFSET films, and
 * corner rays that start within +-WL_SCENE_COORD_MAX. Every reader of a camera calls it. */
const char *wl_camera_problem(const wl_camera *c, char *buf, size_t cap);

/* ---- lib/scene/xform.c: 4x4 helpers (the scene reader, meshes, environments) ---- */
void wl_mat4_identity(double m[16]);
void wl_mat4_mul(const double a[16], const double b[16], double out[16]); /* out = a b */
int wl_mat4_invert(const double m[16], double out[16]);                  /* 0 if singular */
/* The transforms of a scene file's <transform>. */
void wl_mat4_translate(const double v[3], double m[16]);
void wl_mat4_scale(const double v[3], double m[16]);
/* drjit's rotate(axis, angle): the axis used as given (not normalised). */
void wl_mat4_rotate(const double a[3], double degrees, double m[16]);
/* Transform4f::look_at; 0 if the result is not finite (origin = target, up parallel to it). */
int wl_mat4_lookat(const double o[3], const double t[3], const double up_in[3], double m[16]);

#ifdef __cplusplus
}
#endif

#endif
