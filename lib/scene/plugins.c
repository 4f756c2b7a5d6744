/* Mitsuba's plugins read with its defaults into the flat world-space scene: bsdfs (materials),
 * the perspective sensor and its film, the environment emitter, shapes (meshes, built-ins and
 * the tessellated sphere), and the <scene> element that holds them; file names resolved as
 * Mitsuba resolves them. */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "scene/scene_internal.h"
#include "core/wl_internal.h"

/* ---- Path resolution ------------------------------------------------------------------------ */

static int file_exists(const char *p)
{
    FILE *f = fopen(p, "rb");
    if (f) fclose(f);
    return f != NULL;
}

static char *join_path(const char *dir, const char *name)
{
    size_t a = strlen(dir), b = strlen(name);
    char *o = malloc(a + b + 2);
    if (!o) return NULL;
    memcpy(o, dir, a);
    o[a] = '/';
    memcpy(o + a + 1, name, b + 1);
    return o;
}

char *absolute_path(const char *p)
{
    if (p[0] == '/') return xstrdup(p);
    char cwd[4096];
    if (!getcwd(cwd, sizeof cwd)) return xstrdup(p);
    return join_path(cwd, p);
}

/* Mitsuba's file resolver: the scene's folder first, then the current folder. */
static char *resolve_file(loader *L, const char *name, unsigned line, const char *what)
{
    char *cand = name[0] == '/' ? xstrdup(name) : join_path(L->dir, name);
    if (!cand) return lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory"), NULL;
    if (file_exists(cand)) return cand;
    if (name[0] != '/' && file_exists(name)) {
        free(cand);
        return absolute_path(name);
    }
    lfail(L, WL_ERROR_IO, line, "%s file \"%s\" not found (looked for \"%s\")", what, name, cand);
    free(cand);
    return NULL;
}

/* ---- Materials -------------------------------------------------------------------------------- */

static int read_lobe(loader *L, const xnode *n, wl_lobe *lobe)
{
    plugin pl;
    if (!plugin_read(L, n, &pl)) return plugin_free(&pl), 0;
    int ok = 1;
    memset(lobe, 0, sizeof *lobe);
    if (strcmp(pl.type, "diffuse") == 0) {
        lobe->type = WL_LOBE_DIFFUSE;
        lobe->reflectance[0] = lobe->reflectance[1] = lobe->reflectance[2] = 0.5;
        ok = get_color(L, &pl, "reflectance", 1, lobe->reflectance);
    } else if (strcmp(pl.type, "roughconductor") == 0) {
        /* roughconductor.cpp: Beckmann and alpha 0.1 by default; material "none" unless eta is
         * given, with eta 0 and k 1 (a perfect mirror: F = 1); sample_visible only changes
         * sampling. */
        const char *distr = "beckmann", *material = NULL;
        double alpha = 0.1, au = -1, av = -1;
        int sv = 1;
        lobe->type = WL_LOBE_ROUGHCONDUCTOR;
        for (int c = 0; c < 3; c++) {
            lobe->eta[c] = 0.0;
            lobe->k[c] = 1.0;
            lobe->specular_reflectance[c] = 1.0;
        }
        ok = get_string(L, &pl, "distribution", &distr) && get_string(L, &pl, "material", &material) &&
             get_float(L, &pl, "alpha", &alpha) && get_float(L, &pl, "alpha_u", &au) &&
             get_float(L, &pl, "alpha_v", &av) && get_bool(L, &pl, "sample_visible", &sv) &&
             get_color(L, &pl, "eta", 0, lobe->eta) && get_color(L, &pl, "k", 0, lobe->k) &&
             get_color(L, &pl, "specular_reflectance", 1, lobe->specular_reflectance);
        if (ok) {
            char d[16] = {0};
            for (size_t c = 0; c < sizeof d - 1 && distr[c]; c++)
                d[c] = (char)tolower((unsigned char)distr[c]);
            if (strcmp(d, "ggx") == 0)
                lobe->distribution = WL_MICROFACET_GGX;
            else if (strcmp(d, "beckmann") == 0)
                lobe->distribution = WL_MICROFACET_BECKMANN;
            else
                ok = !lfail(L, WL_ERROR_BAD_DATA, n->line, "invalid distribution \"%s\": must "
                            "be \"beckmann\" or \"ggx\"", distr);
        }
        if (ok && material && find_prop(&pl, "eta"))
            ok = !lfail(L, WL_ERROR_BAD_DATA, n->line,
                        "roughconductor: specify either (eta, k) or material, not both");
        if (ok && material && strcmp(material, "none") != 0)
            ok = !lfail(L, WL_ERROR_UNSUPPORTED, n->line,
                        "roughconductor material \"%s\" is not supported (its IOR comes from "
                        "Mitsuba's spectral tables): give eta and k, or material=\"none\"",
                        material);
        if (ok && (find_prop(&pl, "alpha_u") || find_prop(&pl, "alpha_v"))) {
            if (find_prop(&pl, "alpha"))
                ok = !lfail(L, WL_ERROR_BAD_DATA, n->line,
                            "specify either 'alpha' or 'alpha_u'/'alpha_v'");
            else if (au != av)
                ok = !lfail(L, WL_ERROR_UNSUPPORTED, n->line,
                            "anisotropic roughness (alpha_u %g != alpha_v %g) is not supported",
                            au, av);
            else
                alpha = au;
        }
        /* MicrofacetDistribution::configure clamps alpha to 1e-4. */
        lobe->alpha = alpha < 1e-4 ? 1e-4 : alpha;
    } else if (strcmp(pl.type, "twosided") == 0) {
        ok = !lfail(L, WL_ERROR_BAD_DATA, n->line,
                    "a nested one-sided material is required inside twosided");
    } else {
        ok = !lfail(L, WL_ERROR_UNSUPPORTED, n->line,
                    "bsdf type \"%s\" is not supported (diffuse, roughconductor, twosided)",
                    pl.type);
    }
    ok = ok && check_unused(L, &pl);
    plugin_free(&pl);
    return ok;
}

/* The material index for a bsdf element (NULL: Mitsuba's default, one-sided diffuse 0.5). */
static int material_for(loader *L, const xnode *n, uint32_t *out)
{
    struct wl_scene_t *s = L->s;
    if (!n && L->have_default) return *out = L->default_mat, 1;
    for (size_t i = 0; n && i < s->material_count; i++)
        if (L->mat_node[i] == n) return *out = (uint32_t)i, 1;
    wl_scene_material m;
    memset(&m, 0, sizeof m);
    if (!n) {
        m.m.front.type = WL_LOBE_DIFFUSE;
        m.m.front.reflectance[0] = m.m.front.reflectance[1] = m.m.front.reflectance[2] = 0.5;
        m.m.back = m.m.front;
    } else if (strcmp(xattr(n, "type") ? xattr(n, "type") : "", "twosided") == 0) {
        plugin pl;
        if (!plugin_read(L, n, &pl)) return plugin_free(&pl), 0;
        const xnode *inner[2] = {NULL, NULL};
        size_t ninner = 0;
        for (size_t i = 0; i < pl.n; i++) {
            prop *p = &pl.p[i];
            if (p->kind != P_OBJECT && p->kind != P_REF) continue;
            if (strcmp(p->node->tag, "bsdf") != 0 && p->kind == P_OBJECT) continue;
            const xnode *o = prop_object(L, p, "bsdf");
            if (!o) return plugin_free(&pl), 0;
            if (ninner == 2)
                return plugin_free(&pl), !lfail(L, WL_ERROR_BAD_DATA, p->node->line,
                                                "twosided takes one or two nested bsdfs");
            p->used = 1;
            inner[ninner++] = o;
        }
        if (!check_unused(L, &pl)) return plugin_free(&pl), 0;
        plugin_free(&pl);
        if (ninner == 0)
            return !lfail(L, WL_ERROR_BAD_DATA, n->line,
                          "a nested one-sided material is required inside twosided");
        m.m.twosided = 1;
        if (!read_lobe(L, inner[0], &m.m.front)) return 0;
        if (ninner == 2) {
            if (!read_lobe(L, inner[1], &m.m.back)) return 0;
        } else {
            m.m.back = m.m.front;
        }
    } else {
        if (!read_lobe(L, n, &m.m.front)) return 0;
        m.m.back = m.m.front;
    }
    m.id = xstrdup(n && xattr(n, "id") ? xattr(n, "id") : "");
    wl_scene_material *nm = realloc(s->materials, (s->material_count + 1) * sizeof *nm);
    const xnode **nn = realloc(L->mat_node, (s->material_count + 1) * sizeof *nn);
    if (nm) s->materials = nm;
    if (nn) L->mat_node = nn;
    if (!m.id || !nm || !nn) {
        free(m.id);
        return !lfail(L, WL_ERROR_OUT_OF_MEMORY, n ? n->line : 0, "out of memory");
    }
    nm[s->material_count] = m;
    nn[s->material_count] = n;
    *out = (uint32_t)s->material_count++;
    if (!n) {
        L->have_default = 1;
        L->default_mat = *out;
    }
    return 1;
}

/* ---- Sensor -------------------------------------------------------------------------------- */

static wl_result read_film(loader *L, const xnode *n)
{
    plugin pl;
    wl_camera *cam = &L->s->camera;
    if (!plugin_read(L, n, &pl)) return plugin_free(&pl), L->err;
    if (strcmp(pl.type, "hdrfilm") != 0) {
        lfail(L, WL_ERROR_UNSUPPORTED, n->line, "film type \"%s\" is not supported (hdrfilm)",
              pl.type);
        return plugin_free(&pl), L->err;
    }
    long w = 768, h = 576, cx = 0, cy = 0, cw = -1, ch = -1;
    const char *dummy;
    int b;
    int ok = get_int(L, &pl, "width", &w) && get_int(L, &pl, "height", &h) &&
             get_int(L, &pl, "crop_offset_x", &cx) && get_int(L, &pl, "crop_offset_y", &cy) &&
             get_int(L, &pl, "crop_width", &cw) && get_int(L, &pl, "crop_height", &ch) &&
             /* Storage formats and border handling do not change radiance values. */
             get_string(L, &pl, "file_format", &dummy) &&
             get_string(L, &pl, "pixel_format", &dummy) &&
             get_string(L, &pl, "component_format", &dummy) &&
             get_bool(L, &pl, "sample_border", &b);
    if (ok && (w < 1 || h < 1 || w > 1 << 16 || h > 1 << 16))
        ok = !lfail(L, WL_ERROR_BAD_DATA, n->line, "film size %ldx%ld is out of range", w, h);
    if (ok && (cx != 0 || cy != 0 || (cw >= 0 && cw != w) || (ch >= 0 && ch != h)))
        ok = !lfail(L, WL_ERROR_UNSUPPORTED, n->line, "film crop windows are not supported");
    for (size_t i = 0; ok && i < pl.n; i++)
        if (pl.p[i].kind == P_OBJECT && strcmp(pl.p[i].node->tag, "rfilter") == 0) {
            pl.p[i].used = 1;
            const char *t = xattr(pl.p[i].node, "type");
            ok = lnote(L, pl.p[i].node->line, "<rfilter type=\"%s\"> ignored: "
                       "wl_scene_camera_ray is a point sample; how samples are weighted into "
                       "pixels is the renderer's choice", t ? t : "?");
        }
    ok = ok && check_unused(L, &pl);
    cam->width = (unsigned)w;
    cam->height = (unsigned)h;
    plugin_free(&pl);
    return ok ? WL_OK : L->err;
}

/* sensor.cpp parse_fov: the fov along fov_axis, converted to the horizontal one. */
static int horizontal_fov(loader *L, const xnode *n, double fov, const char *axis_in,
                          double aspect, double *out_deg)
{
    char axis[16] = {0};
    for (size_t c = 0; c < sizeof axis - 1 && axis_in[c]; c++)
        axis[c] = (char)tolower((unsigned char)axis_in[c]);
    if (strcmp(axis, "smaller") == 0) strcpy(axis, aspect > 1 ? "y" : "x");
    if (strcmp(axis, "larger") == 0) strcpy(axis, aspect > 1 ? "x" : "y");
    double r;
    if (strcmp(axis, "x") == 0) {
        r = fov;
    } else if (strcmp(axis, "y") == 0) {
        r = 2.0 * atan(tan(0.5 * fov * WL_PI / 180.0) * aspect) * 180.0 / WL_PI;
    } else if (strcmp(axis, "diagonal") == 0) {
        double diagonal = 2.0 * tan(0.5 * fov * WL_PI / 180.0);
        double width = diagonal / sqrt(1.0 + 1.0 / (aspect * aspect));
        r = 2.0 * atan(width * 0.5) * 180.0 / WL_PI;
    } else {
        return !lfail(L, WL_ERROR_BAD_DATA, n->line, "fov_axis \"%s\" must be one of smaller, "
                      "larger, diagonal, x, y", axis_in);
    }
    if (!(r > 0.0 && r < 180.0))
        return !lfail(L, WL_ERROR_BAD_DATA, n->line,
                      "the horizontal field of view (%g degrees) must be in (0, 180)", r);
    *out_deg = r;
    return 1;
}

static wl_result read_sensor(loader *L, const xnode *n)
{
    plugin pl;
    wl_camera *cam = &L->s->camera;
    if (!plugin_read(L, n, &pl)) return plugin_free(&pl), L->err;
    if (strcmp(pl.type, "perspective") != 0) {
        lfail(L, WL_ERROR_UNSUPPORTED, n->line,
              "sensor type \"%s\" is not supported (perspective)", pl.type);
        return plugin_free(&pl), L->err;
    }
    cam->width = 768;
    cam->height = 576;
    for (size_t i = 0; i < pl.n; i++) {
        prop *p = &pl.p[i];
        if (p->kind != P_OBJECT) continue;
        if (strcmp(p->node->tag, "film") == 0) {
            p->used = 1;
            if (read_film(L, p->node) != WL_OK) return plugin_free(&pl), L->err;
        } else if (strcmp(p->node->tag, "sampler") == 0) {
            p->used = 1;
            if (!lnote(L, p->node->line, "<sampler type=\"%s\"> ignored: sample counts and "
                       "patterns do not change a noise-free render",
                       xattr(p->node, "type") ? xattr(p->node, "type") : "?"))
                return plugin_free(&pl), L->err;
        }
    }
    double fov = 0, nearc = 1e-2, farc = 1e4, ppx = 0, ppy = 0, t0 = 0, t1 = 0, fd = 0;
    const char *axis = "x", *focal = NULL;
    wl_mat4_identity(cam->to_world);
    int ok = get_float(L, &pl, "fov", &fov) && get_string(L, &pl, "fov_axis", &axis) &&
             get_string(L, &pl, "focal_length", &focal) &&
             get_float(L, &pl, "near_clip", &nearc) && get_float(L, &pl, "far_clip", &farc) &&
             get_float(L, &pl, "principal_point_offset_x", &ppx) &&
             get_float(L, &pl, "principal_point_offset_y", &ppy) &&
             get_float(L, &pl, "shutter_open", &t0) &&
             get_float(L, &pl, "shutter_close", &t1) &&
             get_float(L, &pl, "focus_distance", &fd) &&
             get_transform(L, &pl, "to_world", cam->to_world);
    if (!ok) return plugin_free(&pl), L->err;
    double aspect = (double)cam->width / (double)cam->height, deg = 0;
    if (find_prop(&pl, "fov") && focal) {
        lfail(L, WL_ERROR_BAD_DATA, n->line,
              "specify either a focal length ('focal_length') or a field of view ('fov')");
        return plugin_free(&pl), L->err;
    }
    if (find_prop(&pl, "fov")) {
        ok = horizontal_fov(L, n, fov, axis, aspect, &deg);
    } else {
        /* 35 mm equivalent focal length, "50mm" by default, mapped to the diagonal. */
        const char *f = focal ? focal : "50mm";
        char *end;
        double v = strtod(f, &end);
        if (end == f || (*end && strcmp(end, "mm") != 0) || !(v > 0)) {
            lfail(L, WL_ERROR_BAD_DATA, n->line, "could not parse the focal length \"%s\" "
                  "(must be of the form <x>mm)", f);
            return plugin_free(&pl), L->err;
        }
        double dfov = 2.0 * atan(sqrt(36.0 * 36.0 + 24.0 * 24.0) / (2.0 * v)) * 180.0 / WL_PI;
        ok = horizontal_fov(L, n, dfov, "diagonal", aspect, &deg);
    }
    if (ok && !(nearc > 0))
        ok = !lfail(L, WL_ERROR_BAD_DATA, n->line, "near_clip must be greater than zero");
    if (ok && !(nearc < farc))
        ok = !lfail(L, WL_ERROR_BAD_DATA, n->line, "near_clip must be smaller than far_clip");
    ok = ok && check_unused(L, &pl);
    cam->fov_x = deg * WL_PI / 180.0;
    cam->near_clip = nearc;
    cam->far_clip = farc;
    cam->principal_offset[0] = ppx;
    cam->principal_offset[1] = ppy;
    char why[256];
    const char *bad = ok ? wl_camera_problem(cam, why, sizeof why) : NULL;
    if (bad) ok = !lfail(L, WL_ERROR_BAD_DATA, n->line, "<sensor>: %s", bad);
    plugin_free(&pl);
    return ok ? WL_OK : L->err;
}

/* ---- Emitters -------------------------------------------------------------------------------- */

static wl_result read_emitter(loader *L, const xnode *n)
{
    plugin pl;
    wl_emitter *e = &L->s->emitter;
    if (!plugin_read(L, n, &pl)) return plugin_free(&pl), L->err;
    if (strcmp(pl.type, "envmap") != 0 && strcmp(pl.type, "constant") != 0) {
        lfail(L, WL_ERROR_UNSUPPORTED, n->line,
              "emitter type \"%s\" is not supported (envmap, constant)", pl.type);
        return plugin_free(&pl), L->err;
    }
    if (e->type != WL_EMITTER_TYPE_NONE) {
        lfail(L, WL_ERROR_UNSUPPORTED, n->line, "a second environment emitter is not supported");
        return plugin_free(&pl), L->err;
    }
    int ok = 1;
    if (strcmp(pl.type, "envmap") == 0) {
        const char *fn = NULL;
        double scale = 1.0, dummy = 0;
        int b;
        wl_mat4_identity(e->to_world);
        ok = get_string(L, &pl, "filename", &fn) && get_float(L, &pl, "scale", &scale) &&
             get_transform(L, &pl, "to_world", e->to_world) &&
             /* Sampling-only parameters: they do not change the image. */
             get_bool(L, &pl, "mis_compensation", &b) &&
             get_float(L, &pl, "mis_compensation_weight", &dummy);
        if (ok && !fn) ok = !lfail(L, WL_ERROR_BAD_DATA, n->line, "envmap needs a filename");
        if (ok && !(e->filename = resolve_file(L, fn, find_prop(&pl, "filename")->node->line,
                                                "envmap")))
            ok = 0;
        if (ok && !wl_mat4_invert(e->to_world, e->to_local))
            ok = !lfail(L, WL_ERROR_BAD_DATA, n->line, "envmap to_world is singular");
        e->scale = scale;
        e->type = WL_EMITTER_TYPE_ENVMAP;
    } else {
        e->radiance[0] = e->radiance[1] = e->radiance[2] = 1.0;
        ok = get_color(L, &pl, "radiance", 0, e->radiance);
        wl_mat4_identity(e->to_world);
        wl_mat4_identity(e->to_local);
        e->scale = 1.0;
        e->type = WL_EMITTER_TYPE_CONSTANT;
    }
    ok = ok && check_unused(L, &pl);
    plugin_free(&pl);
    return ok ? WL_OK : L->err;
}

/* ---- Shapes ---------------------------------------------------------------------------------- */

static wl_result read_shape(loader *L, const xnode *n)
{
    plugin pl;
    struct wl_scene_t *s = L->s;
    if (!plugin_read(L, n, &pl)) return plugin_free(&pl), L->err;
    const char *type = pl.type;
    int is_file = strcmp(type, "obj") == 0 || strcmp(type, "ply") == 0;
    int is_sphere = strcmp(type, "sphere") == 0;
    if (!is_file && !is_sphere && strcmp(type, "rectangle") != 0 && strcmp(type, "cube") != 0) {
        lfail(L, WL_ERROR_UNSUPPORTED, n->line, "shape type \"%s\" is not supported (obj, ply, "
              "rectangle, cube, sphere)", type);
        return plugin_free(&pl), L->err;
    }
    const xnode *bsdf = NULL;
    for (size_t i = 0; i < pl.n; i++) {
        prop *p = &pl.p[i];
        if (p->kind == P_OBJECT && strcmp(p->node->tag, "emitter") == 0) {
            lfail(L, WL_ERROR_UNSUPPORTED, p->node->line,
                  "emitters attached to shapes (area lights) are not supported");
            return plugin_free(&pl), L->err;
        }
        if ((p->kind == P_OBJECT && strcmp(p->node->tag, "bsdf") == 0) || p->kind == P_REF) {
            if (bsdf) {
                lfail(L, WL_ERROR_BAD_DATA, p->node->line, "a shape takes at most one bsdf");
                return plugin_free(&pl), L->err;
            }
            if (!(bsdf = prop_object(L, p, "bsdf"))) return plugin_free(&pl), L->err;
            p->used = 1;
        }
    }
    wl_shape sh;
    memset(&sh, 0, sizeof sh);
    sh.line = n->line;
    wl_mat4_identity(sh.to_world);
    const char *fn = NULL;
    double center[3] = {0, 0, 0}, radius = 1.0;
    int ftc = 0;
    int ok = get_transform(L, &pl, "to_world", sh.to_world) &&
             get_bool(L, &pl, "flip_normals", &sh.flip_normals);
    if (ok && !is_sphere) ok = get_bool(L, &pl, "face_normals", &sh.face_normals);
    if (ok && is_file) ok = get_string(L, &pl, "filename", &fn);
    /* Texture coordinates are not used by any supported bsdf. */
    if (ok && strcmp(type, "obj") == 0) ok = get_bool(L, &pl, "flip_tex_coords", &ftc);
    if (ok && is_sphere) ok = get_vec(L, &pl, "center", center) && get_float(L, &pl, "radius", &radius);
    ok = ok && check_unused(L, &pl);
    if (ok && is_file && !fn) ok = !lfail(L, WL_ERROR_BAD_DATA, n->line, "%s needs a filename", type);
    if (ok) ok = material_for(L, bsdf, &sh.material);
    if (!ok) return plugin_free(&pl), L->err;

    sh.id = xstrdup(xattr(n, "id") ? xattr(n, "id") : "");
    sh.type = xstrdup(type);
    wl_mesh mesh;
    memset(&mesh, 0, sizeof mesh);
    double xf[16];
    memcpy(xf, sh.to_world, sizeof xf);
    wl_result r = (!sh.id || !sh.type) ? lfail(L, WL_ERROR_OUT_OF_MEMORY, n->line, "out of memory")
                                       : WL_OK;
    char what[600];
    if (r == WL_OK && is_file) {
        sh.filename = resolve_file(L, fn, find_prop(&pl, "filename")->node->line, "mesh");
        if (!sh.filename) {
            r = L->err;
        } else if ((r = wl_mesh_load_file(L->ctx, sh.filename, &mesh)) != WL_OK) {
            char inner[WL_MESSAGE_MAX];
            snprintf(inner, sizeof inner, "%s", wl_last_error_message(L->ctx));
            lfail(L, r, n->line, "%s", inner);
        }
        snprintf(what, sizeof what, "%s shape \"%s\"", type, sh.filename ? sh.filename : fn);
    } else if (r == WL_OK && is_sphere) {
        /* sphere.cpp: to_world * translate(center) * scale(radius); the shape is then the true
         * sphere of centre to_world(0) and radius |to_world (1, 0, 0)|, whatever else the matrix
         * does (Mitsuba only warns about shear and non-uniform scale). */
        double t[16], sc[16], sv[3] = {radius, radius, radius};
        wl_mat4_translate(center, t);
        wl_mat4_scale(sv, sc);
        wl_mat4_mul(sh.to_world, t, sh.to_world);
        wl_mat4_mul(sh.to_world, sc, sh.to_world);
        const double *m = sh.to_world;
        double c[3] = {m[3], m[7], m[11]};
        double rw = sqrt(m[0] * m[0] + m[4] * m[4] + m[8] * m[8]);
        double det = m[0] * (m[5] * m[10] - m[6] * m[9]) - m[1] * (m[4] * m[10] - m[6] * m[8]) +
                     m[2] * (m[4] * m[9] - m[5] * m[8]);
        if (det <= 0) {
            r = lfail(L, WL_ERROR_UNSUPPORTED, n->line,
                      "a sphere whose to_world mirrors or flattens it is not supported (Mitsuba "
                      "flips its normals by a rule tied to its matrix decomposition)");
        } else {
            double rel = fabs(cbrt(det) - rw) / rw;
            if (rel > 1e-6 &&
                !lnote(L, n->line, "sphere to_world has shear or non-uniform scale: like "
                       "Mitsuba, the shape is the sphere of centre (%g, %g, %g) and radius %g",
                       c[0], c[1], c[2], rw))
                r = L->err;
            else
            {
            wl_mat4_identity(xf);
            xf[0] = xf[5] = xf[10] = rw;
            xf[3] = c[0];
            xf[7] = c[1];
            xf[11] = c[2];
            r = wl_mesh_sphere(L->ctx, L->sphere_error, &mesh, &sh.chord_error);
            if (r != WL_OK) L->err = r;
            }
        }
        snprintf(what, sizeof what, "sphere (line %u)", n->line);
    } else if (r == WL_OK) {
        r = strcmp(type, "cube") == 0 ? wl_mesh_cube(L->ctx, &mesh)
                                      : wl_mesh_rectangle(L->ctx, &mesh);
        if (r != WL_OK) L->err = r;
        snprintf(what, sizeof what, "%s (line %u)", type, n->line);
    }
    if (r == WL_OK) {
        wl_shape *ns = realloc(s->shapes, (s->shape_count + 1) * sizeof *ns);
        if (!ns) {
            r = lfail(L, WL_ERROR_OUT_OF_MEMORY, n->line, "out of memory");
        } else {
            s->shapes = ns;
            size_t dropped = 0;
            sh.first_vertex = (uint32_t)s->vertex_count;
            sh.first_triangle = (uint32_t)s->triangle_count;
            /* Mitsuba's sphere is analytic: its normals are exact; face_normals is not one of
             * its parameters. */
            r = wl_scene_append_mesh(s, &mesh, xf, sh.face_normals, sh.flip_normals, what,
                                     &dropped);
            if (r != WL_OK) {
                char inner[WL_MESSAGE_MAX];
                snprintf(inner, sizeof inner, "%s", wl_last_error_message(L->ctx));
                lfail(L, r, n->line, "%s", inner);
            } else {
                sh.vertex_count = (uint32_t)(s->vertex_count - sh.first_vertex);
                sh.triangle_count = (uint32_t)(s->triangle_count - sh.first_triangle);
                ns[s->shape_count++] = sh;
                memset(&sh, 0, sizeof sh);
                if (dropped)
                    lnote(L, n->line, "%s: dropped %zu zero-area triangle(s)", what, dropped);
            }
        }
    }
    wl_mesh_free(&mesh);
    free(sh.id);
    free(sh.type);
    free(sh.filename);
    plugin_free(&pl);
    return L->err;
}

/* ---- The scene ------------------------------------------------------------------------------- */

wl_result read_scene(loader *L)
{
    const xnode *root = L->root;
    if (strcmp(root->tag, "scene") != 0)
        return lfail(L, WL_ERROR_BAD_DATA, root->line, "the root element must be <scene>, not <%s>",
                     root->tag);
    static const char *const a_scene[] = {"version", "type", NULL};
    if (!check_attrs(L, root, a_scene)) return L->err;
    const char *ver = xattr(root, "version");
    unsigned vmajor = 0, vminor = 0, vpatch = 0;
    int used = -1;
    if (!ver)
        return lfail(L, WL_ERROR_BAD_DATA, root->line, "missing version attribute in <scene>");
    int nv = sscanf(ver, "%u.%u.%u%n", &vmajor, &vminor, &vpatch, &used);
    if (nv == 3 && (used < 0 || ver[used] != 0)) nv = 0;
    if (nv != 3)
        return lfail(L, WL_ERROR_BAD_DATA, root->line, "could not parse version number \"%s\"",
                     ver);
    if (vmajor < 2 && !lnote(L, root->line, "scene version %s predates Mitsuba 2: parameter "
                             "names are read as written (Mitsuba would rename camelCase ones)",
                             ver))
        return L->err;
    if (!collect_ids(L, root)) return L->err;

    const xnode *sensor = NULL;
    for (size_t i = 0; i < root->nkid; i++) {
        const xnode *k = root->kid[i];
        const char *t = k->tag, *type = xattr(k, "type") ? xattr(k, "type") : "?";
        if (strcmp(t, "default") == 0) continue;
        if (strcmp(t, "sensor") == 0) {
            if (sensor) {
                if (!lnote(L, k->line, "second <sensor> ignored: the scene's camera is the first "
                           "one (line %u)", sensor->line))
                    return L->err;
                continue;
            }
            sensor = k;
            if (read_sensor(L, k) != WL_OK) return L->err;
        } else if (strcmp(t, "shape") == 0) {
            if (read_shape(L, k) != WL_OK) return L->err;
        } else if (strcmp(t, "emitter") == 0) {
            if (read_emitter(L, k) != WL_OK) return L->err;
        } else if (strcmp(t, "bsdf") == 0) {
            /* Declared for <ref>; validated now so that errors point here even if unused. */
            uint32_t idx;
            if (!material_for(L, k, &idx)) return L->err;
        } else if (strcmp(t, "integrator") == 0) {
            if (!lnote(L, k->line, "<integrator type=\"%s\"> ignored: wavelight computes "
                       "direct lighting from the environment itself", type))
                return L->err;
        } else if (strcmp(t, "sampler") == 0 || strcmp(t, "rfilter") == 0 ||
                   strcmp(t, "film") == 0) {
            if (!lnote(L, k->line, "<%s type=\"%s\"> outside a sensor ignored", t, type))
                return L->err;
        } else if (is_object_tag(t)) {
            return lfail(L, WL_ERROR_UNSUPPORTED, k->line, "<%s type=\"%s\"> is not supported", t,
                         type);
        } else if (strcmp(t, "include") == 0 || strcmp(t, "alias") == 0 ||
                   strcmp(t, "path") == 0 || strcmp(t, "ref") == 0) {
            return lfail(L, WL_ERROR_UNSUPPORTED, k->line, "<%s> is not supported", t);
        } else {
            return lfail(L, WL_ERROR_BAD_DATA, k->line, "unexpected <%s> in <scene>", t);
        }
    }
    if (!sensor) return lfail(L, WL_ERROR_BAD_DATA, 0, "the scene has no <sensor>");
    if (L->s->shape_count == 0) return lfail(L, WL_ERROR_BAD_DATA, 0, "the scene has no <shape>");
    return WL_OK;
}
