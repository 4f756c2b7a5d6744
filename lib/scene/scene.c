/* Mitsuba 3 XML scenes (lib/scene/scene.h): wl_scene_load runs one load (the element tree of
 * xml.c, the plugins of plugins.c), the loader's errors and notes carry file:line, and the
 * queries read the flattened scene. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"
#include "core/wl_internal.h"

/* ---- The loader's messages ------------------------------------------------------------------- */

wl_result lfail(loader *L, wl_result code, unsigned line, const char *fmt, ...)
{
    if (L->err != WL_OK) return L->err;
    char msg[WL_MESSAGE_MAX];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (line)
        wl_fail(L->ctx, code, "%s:%u: %s", L->file, line, msg);
    else
        wl_fail(L->ctx, code, "%s: %s", L->file, msg);
    L->err = code;
    return code;
}

wl_result wl_scene_add_note(struct wl_scene_t *s, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    char **nn = realloc(s->notes, (s->note_count + 1) * sizeof *nn);
    if (!nn) return wl_fail(s->ctx, WL_ERROR_OUT_OF_MEMORY, "out of memory for a note");
    s->notes = nn;
    if (!(nn[s->note_count] = xstrdup(buf)))
        return wl_fail(s->ctx, WL_ERROR_OUT_OF_MEMORY, "out of memory for a note");
    s->note_count++;
    return WL_OK;
}

int lnote(loader *L, unsigned line, const char *fmt, ...)
{
    char text[768];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    if (wl_scene_add_note(L->s, "%s:%u: %s", L->file, line, text) != WL_OK) {
        L->err = WL_ERROR_OUT_OF_MEMORY;
        return 0;
    }
    return 1;
}

/* ---- Lifetime -------------------------------------------------------------------------------- */

void wl_scene_release(wl_scene s)
{
    if (!s) return;
    for (size_t i = 0; i < s->shape_count; i++) {
        free(s->shapes[i].id);
        free(s->shapes[i].type);
        free(s->shapes[i].filename);
    }
    for (size_t i = 0; i < s->material_count; i++) free(s->materials[i].id);
    for (size_t i = 0; i < s->note_count; i++) free(s->notes[i]);
    free(s->shapes);
    free(s->materials);
    free(s->notes);
    free(s->positions);
    free(s->normals);
    free(s->indices);
    free(s->triangle_shape);
    free(s->emitter.filename);
    free(s->path);
    wl_context_release(s->ctx);
    free(s);
}

wl_result wl_scene_load(wl_context ctx, const char *path, const wl_scene_options *opts,
                        wl_scene *out)
{
    if (out) *out = NULL;
    if (!ctx || !path || !out)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_scene_load: NULL argument");
    wl_scene_options o = WL_SCENE_OPTIONS_DEFAULT;
    WL_CHECK(wl_options_copy(ctx, "wl_scene_load: opts", "wl_scene_options", &o, sizeof o, sizeof o,
                             opts));
    if (o.sphere_max_error == 0.0) o.sphere_max_error = 1e-3;
    if (!(o.sphere_max_error >= 1e-6 && o.sphere_max_error <= 0.5))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "sphere_max_error %g is outside [1e-6, 0.5]", o.sphere_max_error);
    if (o.define_count && !o.defines)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "defines is NULL with define_count %zu",
                       o.define_count);

    struct wl_scene_t *s = calloc(1, sizeof *s);
    if (!s) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of memory for a scene");
    wl_context_retain(ctx);
    s->ctx = ctx;
    loader L;
    memset(&L, 0, sizeof L);
    L.ctx = ctx;
    L.s = s;
    L.file = path;
    L.sphere_error = o.sphere_max_error;
    s->path = absolute_path(path);
    if (s->path) {
        char *slash = strrchr(s->path, '/');
        L.dir = slash ? strndup(s->path, (size_t)(slash - s->path)) : xstrdup(".");
        if (L.dir && !*L.dir) {
            free(L.dir);
            L.dir = xstrdup("/");
        }
    }
    if (!s->path || !L.dir) lfail(&L, WL_ERROR_OUT_OF_MEMORY, 0, "out of memory");
    for (size_t i = 0; L.err == WL_OK && i < o.define_count; i++) {
        if (!o.defines[i].name || !o.defines[i].value || !*o.defines[i].name)
            lfail(&L, WL_ERROR_INVALID_ARGUMENT, 0, "define %zu has no name or value", i);
        else
            add_param(&L, o.defines[i].name, o.defines[i].value, 0);
    }
    if (L.err == WL_OK) parse_file(&L, path);
    if (L.err == WL_OK) read_scene(&L);

    xnode_free(L.root);
    for (size_t i = 0; i < L.nparams; i++) {
        free(L.params[i].name);
        free(L.params[i].value);
    }
    free(L.params);
    free(L.id_node);
    free(L.mat_node);
    free(L.dir);
    if (L.err != WL_OK) {
        wl_scene_release(s);
        return L.err;
    }
    *out = s;
    return WL_OK;
}

/* ---- Queries --------------------------------------------------------------------------------- */

wl_result wl_scene_get_info(wl_scene s, wl_scene_info *out)
{
    if (!s) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_scene_get_info: scene is NULL");
    WL_CHECK(wl_options_check(s->ctx, "wl_scene_get_info: out", "wl_scene_info", out, sizeof *out,
                              sizeof *out));
    wl_scene_info i;
    memset(&i, 0, sizeof i);
    i.size = sizeof i;
    i.width = s->camera.width;
    i.height = s->camera.height;
    i.fov_x_degrees = s->camera.fov_x * 180.0 / WL_PI;
    i.shape_count = s->shape_count;
    i.material_count = s->material_count;
    i.vertex_count = s->vertex_count;
    i.triangle_count = s->triangle_count;
    i.emitter = (int32_t)s->emitter.type;
    i.envmap_path = s->emitter.type == WL_EMITTER_TYPE_ENVMAP ? s->emitter.filename : NULL;
    i.envmap_scale = s->emitter.type == WL_EMITTER_TYPE_ENVMAP ? s->emitter.scale : 0.0;
    if (s->emitter.type == WL_EMITTER_TYPE_ENVMAP)
        memcpy(i.envmap_to_world, s->emitter.to_world, sizeof i.envmap_to_world);
    else
        wl_mat4_identity(i.envmap_to_world);
    if (s->emitter.type == WL_EMITTER_TYPE_CONSTANT)
        memcpy(i.constant_radiance, s->emitter.radiance, sizeof i.constant_radiance);
    wl_options_store(out, &i);
    return WL_OK;
}

size_t wl_scene_note_count(wl_scene s) { return s ? s->note_count : 0; }

const char *wl_scene_note(wl_scene s, size_t i)
{
    return s && i < s->note_count ? s->notes[i] : NULL;
}

wl_result wl_scene_get_geometry(wl_scene s, wl_scene_geometry *out)
{
    if (!s || !out)
        return wl_fail(s ? s->ctx : NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_scene_get_geometry: NULL argument");
    out->vertex_count = s->vertex_count;
    out->triangle_count = s->triangle_count;
    out->positions = s->positions;
    out->normals = s->normals;
    out->indices = s->indices;
    out->triangle_shape = s->triangle_shape;
    return WL_OK;
}

wl_result wl_scene_get_shape(wl_scene s, size_t index, wl_scene_shape *out)
{
    if (!s || !out || index >= s->shape_count)
        return wl_fail(s ? s->ctx : NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_scene_get_shape: shape %zu out of range", index);
    const wl_shape *sh = &s->shapes[index];
    out->id = sh->id;
    out->type = sh->type;
    out->material = sh->material;
    out->first_triangle = sh->first_triangle;
    out->triangle_count = sh->triangle_count;
    out->first_vertex = sh->first_vertex;
    out->vertex_count = sh->vertex_count;
    out->chord_error = sh->chord_error;
    return WL_OK;
}

wl_result wl_scene_eval_bsdf(wl_scene s, size_t material, const double n[3], const double wi[3],
                             const double wo[3], double rgb[3])
{
    if (!s || material >= s->material_count || !n || !wi || !wo || !rgb)
        return wl_fail(s ? s->ctx : NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_scene_eval_bsdf: material %zu out of range or NULL vector", material);
    wl_bsdf_eval(&s->materials[material].m, n, wi, wo, rgb);
    return WL_OK;
}

wl_result wl_scene_camera_ray(wl_scene s, double px, double py, double origin[3], double dir[3])
{
    if (!s || !origin || !dir || !isfinite(px) || !isfinite(py))
        return wl_fail(s ? s->ctx : NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_scene_camera_ray: NULL argument or non-finite position");
    wl_camera_ray(&s->camera, px, py, origin, dir);
    return WL_OK;
}
