/* The perspective camera shared by the scene reader, the precompute, the reference and the side
 * files that store a camera (.wlt, .miss): its rays, and the one check every reader applies to a
 * camera before any ray is traced (wl_camera_problem). Needs neither a device nor a context. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "scene/scene.h"

void wl_camera_ray(const wl_camera *c, double px, double py, double origin[3], double dir[3])
{
    /* perspective.cpp sample_ray: position_sample in [0,1]^2 (+ principal point offset) through
     * sample_to_camera = inverse of sensor.h perspective_projection, i.e.
     * scale(-0.5, -0.5 aspect, 1) * translate(-1, -1/aspect, 0) * perspective(fov_x): camera
     * x = (1 - 2 sx) tan(fov_x / 2), y = (1 - 2 sy) tan(fov_x / 2) / aspect at z = 1. Hence
     * film left (sx = 0) is camera +X, film top (sy = 0) is camera +Y. */
    double aspect = (double)c->width / (double)c->height, t = tan(0.5 * c->fov_x);
    double sx = px / c->width + c->principal_offset[0];
    double sy = py / c->height + c->principal_offset[1];
    double d[3] = {(1.0 - 2.0 * sx) * t, (1.0 - 2.0 * sy) * t / aspect, 1.0};
    double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; k++) d[k] /= len;
    const double *m = c->to_world;
    for (int r = 0; r < 3; r++) dir[r] = m[4 * r] * d[0] + m[4 * r + 1] * d[1] + m[4 * r + 2] * d[2];
    /* The camera's rotation keeps dir unit; the ray starts on the near plane. */
    double near_t = c->near_clip / d[2];
    for (int r = 0; r < 3; r++) origin[r] = m[4 * r + 3] + dir[r] * near_t;
}

/* Checks in the order a reader would want them named: the values themselves, then the rays
 * they make. The corner rays bound every other ray (the direction's camera-space x and y are
 * affine in the film position), so checking them and the centre is enough. */
const char *wl_camera_problem(const wl_camera *c, char *buf, size_t cap)
{
    const double *m = c->to_world;
    for (int i = 0; i < 16; i++)
        if (!isfinite(m[i])) {
            snprintf(buf, cap, "camera-to-world entry %d is not finite", i);
            return buf;
        }
    for (int r = 0; r < 3; r++)
        if (fabs(m[4 * r + 3]) > WL_SCENE_COORD_MAX) {
            snprintf(buf, cap, "camera position %g, %g, %g is outside +-%g", m[3], m[7], m[11],
                     WL_SCENE_COORD_MAX);
            return buf;
        }
    /* Transform::has_scale: rows of the 3x3 part orthonormal within 1e-3, last row 0 0 0 1. */
    for (int i = 0; i < 3; i++)
        for (int j = i; j < 3; j++) {
            double d = m[4 * i] * m[4 * j] + m[4 * i + 1] * m[4 * j + 1] + m[4 * i + 2] * m[4 * j + 2];
            if (!(fabs(d - (i == j)) <= 1e-3)) {
                snprintf(buf, cap, "scale factors in the camera-to-world transformation are not "
                         "allowed (its 3x3 part must be a rotation)");
                return buf;
            }
        }
    if (m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1) {
        snprintf(buf, cap, "the camera-to-world transform is projective (last row not 0 0 0 1)");
        return buf;
    }
    if (!(c->fov_x > 0 && c->fov_x < 3.14159265358979323846)) {
        snprintf(buf, cap, "horizontal field of view %g rad is not in (0, pi)", c->fov_x);
        return buf;
    }
    if (c->width < 1 || c->height < 1 || c->width > WL_FILM_MAX || c->height > WL_FILM_MAX) {
        snprintf(buf, cap, "film %ux%u is not in [1, %d] per side", c->width, c->height, WL_FILM_MAX);
        return buf;
    }
    if (!(c->near_clip > 0 && c->near_clip <= WL_SCENE_COORD_MAX)) {
        snprintf(buf, cap, "near_clip %g is not in (0, %g]", c->near_clip, WL_SCENE_COORD_MAX);
        return buf;
    }
    if (!(c->far_clip > c->near_clip) || isnan(c->far_clip)) {
        snprintf(buf, cap, "far_clip %g is not greater than near_clip %g", c->far_clip, c->near_clip);
        return buf;
    }
    for (int k = 0; k < 2; k++)
        if (!(fabs(c->principal_offset[k]) <= WL_CAMERA_MAX_OFFSET)) {
            snprintf(buf, cap, "principal point offset %c = %g is not in [-%g, %g] (fractions of "
                     "the film)", "xy"[k], c->principal_offset[k], WL_CAMERA_MAX_OFFSET,
                     WL_CAMERA_MAX_OFFSET);
            return buf;
        }
    const double px[5] = {0, c->width, 0, c->width, 0.5 * c->width};
    const double py[5] = {0, 0, c->height, c->height, 0.5 * c->height};
    for (int k = 0; k < 5; k++) {
        double o[3], d[3];
        wl_camera_ray(c, px[k], py[k], o, d);
        for (int r = 0; r < 3; r++)
            if (!isfinite(d[r]) || !(fabs(o[r]) <= WL_SCENE_COORD_MAX)) {
                snprintf(buf, cap, "the camera's rays start outside +-%g or have no direction "
                         "(near_clip %g, field of view %g rad)", WL_SCENE_COORD_MAX, c->near_clip,
                         c->fov_x);
                return buf;
            }
    }
    return NULL;
}
