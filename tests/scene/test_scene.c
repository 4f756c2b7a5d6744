/* Scene loading (lib/scene/: scene.c, xml.c, properties.c, plugins.c, xform.c, mesh.c):
 * tests/scenes/full.xml parsed end to end, transforms, $name substitution and defines, camera rays against Mitsuba's perspective model, sphere
 * tessellation bounds, mesh normal rules, and each error case naming its file, element and line. */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "wl_test.h"

#define PI 3.14159265358979323846

static char scenes_dir[1024], tmp_dir[1024];

static void path_in(char *out, size_t cap, const char *dir, const char *name)
{
    snprintf(out, cap, "%s/%s", dir, name);
}

static void write_file(const char *name, const char *text)
{
    char p[1200];
    path_in(p, sizeof p, tmp_dir, name);
    FILE *f = fopen(p, "wb");
    if (!f) {
        fprintf(stderr, "cannot write %s\n", p);
        exit(1);
    }
    fputs(text, f);
    fclose(f);
}

static double dot(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static void sub(const double *a, const double *b, double *o)
{
    for (int k = 0; k < 3; k++) o[k] = a[k] - b[k];
}
static void cross(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
static void vert(const wl_scene_geometry *g, uint32_t v, double p[3], double n[3])
{
    for (int k = 0; k < 3; k++) {
        if (p) p[k] = g->positions[3 * v + k];
        if (n) n[k] = g->normals[3 * v + k];
    }
}
static void geo_normal(const wl_scene_geometry *g, size_t t, double n[3])
{
    double p0[3], p1[3], p2[3], e1[3], e2[3];
    vert(g, g->indices[3 * t], p0, NULL);
    vert(g, g->indices[3 * t + 1], p1, NULL);
    vert(g, g->indices[3 * t + 2], p2, NULL);
    sub(p1, p0, e1);
    sub(p2, p0, e2);
    cross(e1, e2, n);
    double l = sqrt(dot(n, n));
    for (int k = 0; k < 3; k++) n[k] /= l;
}

static wl_result info_of(wl_scene s, wl_scene_info *info)
{
    memset(info, 0, sizeof *info);
    info->size = sizeof *info;
    return wl_scene_get_info(s, info);
}

static int find_shape(wl_scene s, const char *id, wl_scene_shape *out)
{
    wl_scene_info info;
    info_of(s, &info);
    for (size_t i = 0; i < info.shape_count; i++) {
        wl_scene_get_shape(s, i, out);
        if (strcmp(out->id, id) == 0) return (int)i;
    }
    return -1;
}

static int has_note(wl_scene s, const char *a, const char *b)
{
    for (size_t i = 0; i < wl_scene_note_count(s); i++)
        if (strstr(wl_scene_note(s, i), a) && (!b || strstr(wl_scene_note(s, i), b))) return 1;
    return 0;
}

/* Whether the shape has a vertex at p (float tolerance). */
static int shape_has_vertex(const wl_scene_geometry *g, const wl_scene_shape *sh, const double p[3])
{
    for (uint32_t v = sh->first_vertex; v < sh->first_vertex + sh->vertex_count; v++) {
        double q[3], d[3];
        vert(g, v, q, NULL);
        sub(q, p, d);
        if (dot(d, d) < 1e-10) return 1;
    }
    return 0;
}

static wl_scene load_full(wl_context ctx, const wl_define *defs, size_t ndefs)
{
    char p[1200];
    path_in(p, sizeof p, scenes_dir, "full.xml");
    wl_scene_options o = WL_SCENE_OPTIONS_DEFAULT;
    o.defines = defs;
    o.define_count = ndefs;
    wl_scene s = NULL;
    CHECK_OK(ctx, wl_scene_load(ctx, p, &o, &s));
    return s;
}

static void test_full_scene(wl_context ctx)
{
    wl_scene s = load_full(ctx, NULL, 0);
    wl_scene_info info;
    CHECK(info_of(s, &info) == WL_OK);
    CHECK(info.shape_count == 5);
    /* white, metal (declared), the default diffuse (floor and ball), the box's conductor */
    CHECK(info.material_count == 4);
    CHECK(info.width == 64 && info.height == 48);
    CHECK_NEAR(info.fov_x_degrees, 45.0, 1e-12);
    CHECK(info.emitter == WL_SCENE_EMITTER_ENVMAP);
    CHECK(info.envmap_path && info.envmap_path[0] == '/' && strstr(info.envmap_path, "scenes/sky.hdr"));
    CHECK_NEAR(info.envmap_scale, 2.0, 0);
    /* rotate y 90: +X goes to -Z */
    CHECK_NEAR(info.envmap_to_world[2], 1.0, 1e-12);  /* row 0, col 2 = sin */
    CHECK_NEAR(info.envmap_to_world[8], -1.0, 1e-12); /* row 2, col 0 = -sin */

    wl_scene_geometry g;
    CHECK_OK(ctx, wl_scene_get_geometry(s, &g));
    CHECK(g.vertex_count == info.vertex_count && g.triangle_count == info.triangle_count);
    wl_scene_shape sh;

    /* quad.obj: 3 faces, the collinear one dropped with a note; 4 referenced vertices. */
    CHECK(find_shape(s, "quad", &sh) == 0);
    CHECK(strcmp(sh.type, "obj") == 0);
    CHECK(sh.triangle_count == 2 && sh.vertex_count == 4);
    CHECK(sh.material == 0);
    /* scale 2, then rotate 90 about y, then translate: each op left-multiplies. Local (1,0,0) ->
     * (2,0,0) -> (0,0,-2) -> (1,2,1); local (0,1,0) -> (0,2,0) -> (0,2,0) -> (1,4,3). */
    CHECK(shape_has_vertex(&g, &sh, (double[3]){1, 2, 1}));
    CHECK(shape_has_vertex(&g, &sh, (double[3]){1, 4, 3}));
    CHECK(shape_has_vertex(&g, &sh, (double[3]){1, 4, 1}));
    CHECK(shape_has_vertex(&g, &sh, (double[3]){1, 2, 3}));
    /* The local +Z normal ends up along +X. */
    for (uint32_t v = sh.first_vertex; v < sh.first_vertex + sh.vertex_count; v++) {
        double n[3];
        vert(&g, v, NULL, n);
        CHECK_NEAR(n[0], 1.0, 1e-6);
    }
    CHECK(has_note(s, "full.xml:36:", "dropped 1 zero-area"));

    /* pyramid.ply: file normals move by the inverse transpose of scale(1, 2, 1). */
    CHECK(find_shape(s, "pyramid", &sh) == 1);
    CHECK(sh.triangle_count == 4 && sh.vertex_count == 4 && sh.material == 1);
    for (uint32_t v = sh.first_vertex; v < sh.first_vertex + sh.vertex_count; v++) {
        double p[3], n[3];
        vert(&g, v, p, n);
        double local[3] = {p[0], p[1] / 2, p[2]};           /* the file's corner */
        double want[3] = {local[0], local[1] / 2, local[2]}; /* (n / sqrt3) * diag(1, 1/2, 1) */
        double l = sqrt(dot(want, want));
        for (int k = 0; k < 3; k++) CHECK_NEAR(n[k], want[k] / l, 1e-6);
        CHECK_NEAR(fabs(local[0]), 1.0, 1e-6);
    }

    /* rectangle: scale 10, rotate x -90 (normal +Z -> +Y), translate y -1. */
    CHECK(find_shape(s, "floor", &sh) == 2);
    CHECK(sh.triangle_count == 2 && sh.vertex_count == 4 && sh.material == 2);
    for (uint32_t t = sh.first_triangle; t < sh.first_triangle + sh.triangle_count; t++) {
        double n[3];
        geo_normal(&g, t, n);
        CHECK_NEAR(n[1], 1.0, 1e-6);
    }
    CHECK(shape_has_vertex(&g, &sh, (double[3]){10, -1, -10}));
    CHECK(shape_has_vertex(&g, &sh, (double[3]){-10, -1, 10}));

    /* cube with face_normals: 12 triangles with private vertices; the matrix is row-major. */
    CHECK(find_shape(s, "box", &sh) == 3);
    CHECK(sh.triangle_count == 12 && sh.vertex_count == 36 && sh.material == 3);
    CHECK(shape_has_vertex(&g, &sh, (double[3]){-2.5, 0.5, 0.5}));
    CHECK(shape_has_vertex(&g, &sh, (double[3]){-3.5, -0.5, -0.5}));
    for (uint32_t t = sh.first_triangle; t < sh.first_triangle + sh.triangle_count; t++) {
        double n[3], c[3] = {0, 0, 0};
        geo_normal(&g, t, n);
        for (int j = 0; j < 3; j++) {
            double p[3], vn[3];
            vert(&g, g.indices[3 * t + j], p, vn);
            for (int k = 0; k < 3; k++) {
                c[k] += p[k] / 3;
                CHECK_NEAR(vn[k], n[k], 1e-6);
            }
        }
        c[0] += 3; /* outward: the face centre, seen from the cube's centre */
        CHECK(dot(n, c) > 0);
        CHECK(g.triangle_shape[t] == 3);
    }

    /* sphere: the default material is shared with the floor. */
    CHECK(find_shape(s, "ball", &sh) == 4);
    CHECK(sh.material == 2);
    CHECK(sh.chord_error > 0 && sh.chord_error <= 1e-3);

    /* Materials reached the scene: white is twosided diffuse 0.25, metal GGX with F = 1. */
    double n[3] = {0, 0, 1}, wi[3] = {0, 0, 1}, wo[3] = {0.6, 0, 0.8}, rgb[3];
    CHECK_OK(ctx, wl_scene_eval_bsdf(s, 0, n, wi, wo, rgb));
    CHECK_NEAR(rgb[1], 0.25 * 0.8 / PI, 1e-12);
    double wi_b[3] = {0, 0, -1}, wo_b[3] = {0.6, 0, -0.8};
    CHECK_OK(ctx, wl_scene_eval_bsdf(s, 0, n, wi_b, wo_b, rgb));
    CHECK_NEAR(rgb[1], 0.25 * 0.8 / PI, 1e-12); /* twosided: the back side is lit too */
    CHECK_OK(ctx, wl_scene_eval_bsdf(s, 2, n, wi_b, wo_b, rgb));
    CHECK(rgb[0] == 0 && rgb[1] == 0 && rgb[2] == 0); /* default diffuse is one-sided */
    CHECK_OK(ctx, wl_scene_eval_bsdf(s, 2, n, wi, wo, rgb));
    CHECK_NEAR(rgb[2], 0.5 * 0.8 / PI, 1e-12);
    CHECK_OK(ctx, wl_scene_eval_bsdf(s, 1, n, wi, wi, rgb));
    {
        /* GGX at normal incidence, H = n: D = 1 / (pi a^2), G1 = 1, F = 1, value D / 4. */
        double a = 0.3, want = 1.0 / (PI * a * a) / 4.0;
        CHECK_NEAR(rgb[0], 0.9 * want, 1e-9 * want);
        CHECK_NEAR(rgb[2], 0.7 * want, 1e-9 * want);
    }
    CHECK_ERR(ctx, wl_scene_eval_bsdf(s, 4, n, wi, wo, rgb), WL_ERROR_INVALID_ARGUMENT);

    /* Ignored elements leave notes with their lines. */
    CHECK(has_note(s, "full.xml:7:", "integrator"));
    CHECK(has_note(s, "full.xml:16:", "sampler"));
    CHECK(has_note(s, "full.xml:22:", "rfilter"));
    CHECK(wl_scene_note(s, wl_scene_note_count(s)) == NULL);

    /* Camera: lookat (0,2,8) -> origin, fov_x 45 over 64 x 48. */
    double o[3], d[3], fwd[3] = {0, -2, -8}, cam[3] = {0, 2, 8};
    double fl = sqrt(dot(fwd, fwd));
    for (int k = 0; k < 3; k++) fwd[k] /= fl;
    CHECK_OK(ctx, wl_scene_camera_ray(s, 32, 24, o, d));
    for (int k = 0; k < 3; k++) CHECK_NEAR(d[k], fwd[k], 1e-12);
    for (int k = 0; k < 3; k++) CHECK_NEAR(o[k], cam[k] + 0.01 * fwd[k], 1e-12); /* near_clip */
    /* Left edge of the film, mid height: 22.5 degrees off axis, towards world -X (Mitsuba's
     * camera +X is the film's left, and look_at puts +X at up x dir = -X here). */
    CHECK_OK(ctx, wl_scene_camera_ray(s, 0, 24, o, d));
    CHECK_NEAR(acos(dot(d, fwd)) * 180 / PI, 22.5, 1e-9);
    CHECK(d[0] < 0);
    CHECK_NEAR(dot(d, d), 1.0, 1e-12);
    /* Top edge: vertical half-angle atan(tan(22.5 deg) * 48 / 64), towards the up side. */
    CHECK_OK(ctx, wl_scene_camera_ray(s, 32, 0, o, d));
    CHECK_NEAR(acos(dot(d, fwd)), atan(tan(22.5 * PI / 180) * 48.0 / 64.0), 1e-9);
    CHECK(d[1] > fwd[1]);
    /* Corner (0, 0): local direction (t, t / aspect, 1). */
    CHECK_OK(ctx, wl_scene_camera_ray(s, 0, 0, o, d));
    {
        double t = tan(22.5 * PI / 180), c = 1 / sqrt(t * t + t * t * 0.75 * 0.75 + 1);
        CHECK_NEAR(dot(d, fwd), c, 1e-12);
        CHECK(d[0] < 0 && d[1] > fwd[1]);
    }
    wl_scene_release(s);

    /* Defines beat <default>: res 32 instead of 64 and a brighter albedo. */
    wl_define defs[2] = {{"res", "32"}, {"albedo", "0.75"}};
    s = load_full(ctx, defs, 2);
    CHECK(info_of(s, &info) == WL_OK);
    CHECK(info.width == 32 && info.height == 48);
    CHECK_OK(ctx, wl_scene_eval_bsdf(s, 0, n, wi, wo, rgb));
    CHECK_NEAR(rgb[0], 0.75 * 0.8 / PI, 1e-12);
    wl_scene_release(s);
}

static wl_scene load_tmp(wl_context ctx, const char *name, const char *xml, double sphere_error,
                         wl_result want, const char *msg1, const char *msg2)
{
    char p[1200];
    write_file(name, xml);
    path_in(p, sizeof p, tmp_dir, name);
    wl_scene_options o = WL_SCENE_OPTIONS_DEFAULT;
    o.sphere_max_error = sphere_error;
    wl_scene s = NULL;
    wl_result r = wl_scene_load(ctx, p, &o, &s);
    if (r != want) {
        fprintf(stderr, "%s: got %s (%s), expected %s\n", name, wl_result_name(r),
                wl_last_error_message(ctx), wl_result_name(want));
        wl_test_failures++;
    } else if (r != WL_OK) {
        const char *m = wl_last_error_message(ctx);
        if ((msg1 && !strstr(m, msg1)) || (msg2 && !strstr(m, msg2))) {
            fprintf(stderr, "%s: message \"%s\" lacks \"%s\" / \"%s\"\n", name, m, msg1,
                    msg2 ? msg2 : "");
            wl_test_failures++;
        }
        CHECK(s == NULL);
    }
    return s;
}

#define HEAD "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n" /* lines 1-2 */

static void test_sphere(wl_context ctx)
{
    static const double errs[3] = {1e-2, 1e-3, 1e-4};
    size_t prev_tris = 0;
    for (int e = 0; e < 3; e++) {
        wl_scene s = load_tmp(ctx, "sphere.xml",
                              HEAD "<shape type=\"sphere\">\n"
                                   "  <point name=\"center\" value=\"1, 2, 3\"/>\n"
                                   "  <float name=\"radius\" value=\"2\"/>\n"
                                   "</shape>\n</scene>\n",
                              errs[e], WL_OK, NULL, NULL);
        if (!s) continue;
        wl_scene_geometry g;
        wl_scene_shape sh;
        CHECK_OK(ctx, wl_scene_get_geometry(s, &g));
        CHECK_OK(ctx, wl_scene_get_shape(s, 0, &sh));
        double eps = sh.chord_error, c[3] = {1, 2, 3}, r = 2;
        CHECK(eps > 0 && eps <= errs[e]);
        CHECK(sh.triangle_count > prev_tris);
        prev_tris = sh.triangle_count;
        /* Closed and without cracks: Euler's V - E + F = 2 with E = 3F / 2. */
        CHECK(sh.vertex_count == sh.triangle_count / 2 + 2);
        double area = 0, vol = 0, worst = 0;
        for (size_t t = 0; t < sh.triangle_count; t++) {
            double p[3][3], e1[3], e2[3], x[3];
            for (int j = 0; j < 3; j++) {
                double nn[3];
                vert(&g, g.indices[3 * t + j], p[j], nn);
                sub(p[j], c, x);
                CHECK_NEAR(sqrt(dot(x, x)), r, 1e-5);  /* vertices on the sphere */
                CHECK_NEAR(dot(nn, x) / r, 1.0, 1e-5); /* exact normals */
                for (int k = 0; k < 3; k++) p[j][k] -= c[k];
            }
            sub(p[1], p[0], e1);
            sub(p[2], p[0], e2);
            cross(e1, e2, x);
            area += 0.5 * sqrt(dot(x, x));
            vol += dot(p[0], x) / 6.0; /* signed: positive for outward winding */
            CHECK(dot(x, p[0]) > 0);
            /* Sample the triangle: no point deeper inside than the stated error. */
            for (int a = 0; a <= 8; a++)
                for (int b = 0; a + b <= 8; b++) {
                    double q[3];
                    for (int k = 0; k < 3; k++)
                        q[k] = p[0][k] + (a / 8.0) * e1[k] + (b / 8.0) * e2[k];
                    double depth = 1 - sqrt(dot(q, q)) / r;
                    if (depth > worst) worst = depth;
                }
        }
        CHECK(worst <= eps + 1e-6);
        CHECK(worst >= 0.5 * eps); /* the stated error is not a loose bound */
        /* The tessellation lies between the spheres of radius r (1 - eps) and r, and is convex:
         * its area and volume are bounded by theirs. */
        double A = 4 * PI * r * r, V = 4.0 / 3.0 * PI * r * r * r, slack = 1e-5;
        CHECK(area <= A * (1 + slack) && area >= A * (1 - eps) * (1 - eps) * (1 - slack));
        CHECK(vol <= V * (1 + slack) && vol >= V * pow(1 - eps, 3) * (1 - slack));
        wl_scene_release(s);
    }
}

static void test_normals(wl_context ctx)
{
    char mesh[1200], dst[1200];
    path_in(mesh, sizeof mesh, scenes_dir, "meshes/tent.obj");
    /* The mesh lives beside the scene in tmp_dir/sub, and is named relative to it. */
    path_in(dst, sizeof dst, tmp_dir, "sub");
    mkdir(dst, 0755);
    FILE *in = fopen(mesh, "rb");
    path_in(dst, sizeof dst, tmp_dir, "sub/tent.obj");
    FILE *out = fopen(dst, "wb");
    CHECK(in && out);
    if (!in || !out) return;
    int ch;
    while ((ch = fgetc(in)) != EOF) fputc(ch, out);
    fclose(in);
    fclose(out);

    wl_scene s = load_tmp(ctx, "tent.xml",
                          HEAD "<shape type=\"obj\">\n"
                               "  <string name=\"filename\" value=\"sub/tent.obj\"/>\n"
                               "</shape>\n"
                               "<shape type=\"obj\">\n"
                               "  <string name=\"filename\" value=\"sub/tent.obj\"/>\n"
                               "  <boolean name=\"face_normals\" value=\"true\"/>\n"
                               "</shape>\n"
                               "<shape type=\"rectangle\">\n"
                               "  <boolean name=\"flip_normals\" value=\"true\"/>\n"
                               "</shape>\n</scene>\n",
                          0, WL_OK, NULL, NULL);
    if (!s) return;
    wl_scene_geometry g;
    wl_scene_shape sh;
    CHECK_OK(ctx, wl_scene_get_geometry(s, &g));
    /* Smooth: angle-weighted. A and B see both faces under 90 and 45 degree corners, so their
     * normal is the plain bisector of +Z and +Y; C and D see one face. */
    CHECK_OK(ctx, wl_scene_get_shape(s, 0, &sh));
    CHECK(sh.vertex_count == 4 && sh.triangle_count == 2);
    for (uint32_t v = sh.first_vertex; v < sh.first_vertex + sh.vertex_count; v++) {
        double p[3], n[3], h = sqrt(0.5);
        vert(&g, v, p, n);
        if (p[1] == 0 && p[2] == 0) {
            CHECK_NEAR(n[0], 0, 1e-6);
            CHECK_NEAR(n[1], h, 1e-6);
            CHECK_NEAR(n[2], h, 1e-6);
        } else if (p[1] == 1) {
            CHECK_NEAR(n[2], 1, 1e-6);
        } else {
            CHECK_NEAR(n[1], 1, 1e-6);
        }
    }
    /* face_normals: every vertex carries its triangle's normal. */
    CHECK_OK(ctx, wl_scene_get_shape(s, 1, &sh));
    CHECK(sh.vertex_count == 6 && sh.triangle_count == 2);
    for (uint32_t t = sh.first_triangle; t < sh.first_triangle + 2; t++) {
        double gn[3], n[3];
        geo_normal(&g, t, gn);
        for (int j = 0; j < 3; j++) {
            vert(&g, g.indices[3 * t + j], NULL, n);
            CHECK_NEAR(dot(n, gn), 1.0, 1e-6);
        }
    }
    /* flip_normals turns both the geometric and the shading normal to -Z. */
    CHECK_OK(ctx, wl_scene_get_shape(s, 2, &sh));
    for (uint32_t t = sh.first_triangle; t < sh.first_triangle + 2; t++) {
        double gn[3], n[3];
        geo_normal(&g, t, gn);
        CHECK_NEAR(gn[2], -1.0, 1e-6);
        vert(&g, g.indices[3 * t], NULL, n);
        CHECK_NEAR(n[2], -1.0, 1e-6);
    }
    wl_scene_release(s);

    /* A constant environment. */
    s = load_tmp(ctx, "const.xml",
                 HEAD "<shape type=\"rectangle\"/>\n"
                      "<emitter type=\"constant\"><rgb name=\"radiance\" value=\"0.5\"/></emitter>\n"
                      "</scene>\n",
                 0, WL_OK, NULL, NULL);
    if (s) {
        wl_scene_info info;
        CHECK(info_of(s, &info) == WL_OK);
        CHECK(info.emitter == WL_SCENE_EMITTER_CONSTANT && info.envmap_path == NULL);
        CHECK(info.constant_radiance[0] == 0.5 && info.constant_radiance[2] == 0.5);
        CHECK(info.width == 768 && info.height == 576); /* Mitsuba's film defaults */
        wl_scene_release(s);
    }
}

static void test_errors(wl_context ctx)
{
    wl_scene s = NULL;
    char p[1200];
    path_in(p, sizeof p, tmp_dir, "does-not-exist.xml");
    CHECK_ERR(ctx, wl_scene_load(ctx, p, NULL, &s), WL_ERROR_IO);
    CHECK(strstr(wl_last_error_message(ctx), "does-not-exist.xml") != NULL);
    CHECK(s == NULL);

    load_tmp(ctx, "malformed.xml", HEAD "<shape type=\"cube\">\n</scene>\n", 0, WL_ERROR_BAD_DATA,
             "malformed.xml:4:", "mismatched tag");
    load_tmp(ctx, "nomesh.xml",
             HEAD "<shape type=\"obj\">\n  <string name=\"filename\" value=\"nothere.obj\"/>\n"
                  "</shape>\n</scene>\n",
             0, WL_ERROR_IO, "nomesh.xml:4:", "nothere.obj");
    load_tmp(ctx, "dielectric.xml",
             HEAD "<shape type=\"cube\">\n  <bsdf type=\"dielectric\"/>\n</shape>\n</scene>\n", 0,
             WL_ERROR_UNSUPPORTED, "dielectric.xml:4:", "\"dielectric\"");
    load_tmp(ctx, "point.xml", HEAD "<shape type=\"cube\"/>\n<emitter type=\"point\"/>\n</scene>\n",
             0, WL_ERROR_UNSUPPORTED, "point.xml:4:", "\"point\"");
    load_tmp(ctx, "area.xml",
             HEAD "<shape type=\"cube\">\n  <emitter type=\"area\"/>\n</shape>\n</scene>\n", 0,
             WL_ERROR_UNSUPPORTED, "area.xml:4:", "area lights");
    load_tmp(ctx, "serialized.xml", HEAD "<shape type=\"serialized\"/>\n</scene>\n", 0,
             WL_ERROR_UNSUPPORTED, "serialized.xml:3:", "\"serialized\"");
    load_tmp(ctx, "texture.xml",
             HEAD "<shape type=\"cube\">\n<bsdf type=\"diffuse\">\n"
                  "  <texture type=\"bitmap\" name=\"reflectance\"/>\n</bsdf>\n</shape>\n</scene>\n",
             0, WL_ERROR_UNSUPPORTED, "texture.xml:5:", "textures");
    load_tmp(ctx, "ortho.xml",
             "<scene version=\"3.0.0\">\n<sensor type=\"orthographic\"/>\n"
             "<shape type=\"cube\"/>\n</scene>\n",
             0, WL_ERROR_UNSUPPORTED, "ortho.xml:2:", "\"orthographic\"");
    load_tmp(ctx, "undefined.xml",
             HEAD "<shape type=\"cube\">\n  <float name=\"x\" value=\"$nope\"/>\n</shape>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "undefined.xml:4:", "$nope");
    load_tmp(ctx, "typo.xml",
             HEAD "<shape type=\"cube\">\n<bsdf type=\"diffuse\">\n"
                  "  <rgb name=\"reflectence\" value=\"0.5\"/>\n</bsdf>\n</shape>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "typo.xml:5:", "\"reflectence\"");
    load_tmp(ctx, "range.xml",
             HEAD "<shape type=\"cube\">\n<bsdf type=\"diffuse\">\n"
                  "  <rgb name=\"reflectance\" value=\"1.5, 0.2, 0.2\"/>\n</bsdf>\n</shape>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "range.xml:5:", "[0, 1]");
    load_tmp(ctx, "badref.xml", HEAD "<shape type=\"cube\">\n  <ref id=\"ghost\"/>\n</shape>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "badref.xml:4:", "\"ghost\"");
    load_tmp(ctx, "dupid.xml",
             HEAD "<bsdf type=\"diffuse\" id=\"a\"/>\n<bsdf type=\"diffuse\" id=\"a\"/>\n"
                  "<shape type=\"cube\"/>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "dupid.xml:4:", "duplicate id");
    load_tmp(ctx, "noshape.xml", HEAD "</scene>\n", 0, WL_ERROR_BAD_DATA, "noshape.xml", "no <shape>");
    load_tmp(ctx, "nosensor.xml", "<scene version=\"3.0.0\">\n<shape type=\"cube\"/>\n</scene>\n", 0,
             WL_ERROR_BAD_DATA, "nosensor.xml", "no <sensor>");
    load_tmp(ctx, "noversion.xml", "<scene>\n<sensor type=\"perspective\"/>\n</scene>\n", 0,
             WL_ERROR_BAD_DATA, "noversion.xml:1:", "version");
    load_tmp(ctx, "scaledcam.xml",
             "<scene version=\"3.0.0\">\n<sensor type=\"perspective\">\n"
             "  <transform name=\"to_world\"><scale value=\"2\"/></transform>\n</sensor>\n"
             "<shape type=\"cube\"/>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "scaledcam.xml:2:", "scale");

    write_file("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    load_tmp(ctx, "nan.xml",
             HEAD "<shape type=\"obj\">\n  <string name=\"filename\" value=\"nan.obj\"/>\n"
                  "</shape>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "nan.obj", "NaN");
    write_file("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 1 2 4\n");
    load_tmp(ctx, "flat.xml",
             HEAD "<shape type=\"obj\">\n  <string name=\"filename\" value=\"flat.obj\"/>\n"
                  "</shape>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "flat.obj", "no triangle of nonzero area");
    write_file("garbage.ply", "ply\nformat ascii 1.0\nelement vertex 3\nthis is not ply\n");
    load_tmp(ctx, "garbage.xml",
             HEAD "<shape type=\"ply\">\n  <string name=\"filename\" value=\"garbage.ply\"/>\n"
                  "</shape>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "garbage.ply", NULL);

    /* Options are checked. */
    path_in(p, sizeof p, scenes_dir, "full.xml");
    wl_scene_options o = WL_SCENE_OPTIONS_DEFAULT;
    o.sphere_max_error = 0.9;
    CHECK_ERR(ctx, wl_scene_load(ctx, p, &o, &s), WL_ERROR_INVALID_ARGUMENT);
    CHECK(s == NULL);
    wl_scene_release(NULL);
}

/* Hostile scenes (docs/RELIABILITY.md): each answered with its error, in bounded time and memory. */
static char *repeat(const char *piece, size_t times, const char *head, const char *tail)
{
    size_t a = strlen(head), b = strlen(piece), c = strlen(tail);
    char *s = malloc(a + b * times + c + 1);
    if (!s) abort();
    memcpy(s, head, a);
    for (size_t i = 0; i < times; i++) memcpy(s + a + b * i, piece, b);
    memcpy(s + a + b * times, tail, c + 1);
    return s;
}

static void test_hostile(wl_context ctx)
{
    /* One pass, longest name first, inserted values not scanned again. */
    wl_scene s = load_tmp(ctx, "subst.xml",
                          "<scene version=\"3.0.0\">\n<default name=\"r\" value=\"3\"/>\n"
                          "<default name=\"res\" value=\"$r$r\"/>\n<sensor type=\"perspective\"><film "
                          "type=\"hdrfilm\"><integer name=\"width\" value=\"$res\"/></film></sensor>\n"
                          "<shape type=\"cube\"/>\n</scene>\n", 0, WL_OK, NULL, NULL);
    if (s) {
        wl_scene_info info = {.size = sizeof info};
        CHECK_OK(ctx, wl_scene_get_info(s, &info));
        CHECK(info.width == 33); /* "$res" is 33, not "3" followed by "es" */
        wl_scene_release(s);
    }
    /* Each <default> repeating the previous 8 times: 16 * 8^6 bytes at a6, past the value cap. */
    char xml[4096];
    int at = snprintf(xml, sizeof xml, HEAD "<default name=\"a0\" value=\"0123456789abcdef\"/>\n");
    for (int i = 1; i <= 6; i++)
        at += snprintf(xml + at, sizeof xml - (size_t)at, "<default name=\"a%d\" value=\"%s\"/>\n", i,
                       i == 0 ? "" : "$aX$aX$aX$aX$aX$aX$aX$aX");
    for (char *q = xml; (q = strstr(q, "$aX")); q += 3) {
        int line = 0;
        for (const char *r = xml; r < q; r++) line += *r == '\n';
        q[2] = (char)('0' + line - 3); /* a<i> repeats a<i-1>, i = its line - 2 */
    }
    snprintf(xml + at, sizeof xml - (size_t)at, "<shape type=\"$a6\"/>\n</scene>\n");
    load_tmp(ctx, "bomb.xml", xml, 0, WL_ERROR_BAD_DATA, "bomb.xml:9:", "longer than 1048576 bytes");
    /* Under the value cap each, over the file's: 130 attributes of 512 KiB. */
    char *many = repeat("<shape type=\"$a5\"/>\n", 130, "", "</scene>\n");
    char *head = strstr(xml, "<default name=\"a6\"");
    *head = 0;
    char *file = malloc(strlen(xml) + strlen(many) + 1);
    strcpy(file, xml);
    strcat(file, many);
    load_tmp(ctx, "bomb_total.xml", file, 0, WL_ERROR_BAD_DATA, "bomb_total.xml:", "the file's attributes");
    free(file);
    free(many);

    /* Empty values make no bytes, so only the comparison cap stops this one. */
    char *params = malloc(4000 * 40 + 64);
    at = sprintf(params, HEAD);
    for (int i = 0; i < 4000; i++) at += sprintf(params + at, "<default name=\"p%04d\" value=\"\"/>", i);
    sprintf(params + at, "<default name=\"e\" value=\"\"/>\n");
    char *empty = repeat("$e", 100000, params, "cube\"/>\n</scene>\n");
    char *shape = strstr(empty, "$e");
    char *with_shape = malloc(strlen(empty) + 32);
    memcpy(with_shape, empty, (size_t)(shape - empty));
    sprintf(with_shape + (shape - empty), "<shape type=\"%s", shape);
    load_tmp(ctx, "empty_bomb.xml", with_shape, 0, WL_ERROR_BAD_DATA, "empty_bomb.xml:4:",
             "needs more than 134217728 name comparisons");
    free(with_shape);
    free(empty);
    free(params);

    char *deep = repeat("<a>", 100000, "<scene version=\"3.0.0\">", "");
    load_tmp(ctx, "deep.xml", deep, 0, WL_ERROR_BAD_DATA, "deep.xml:1:", "nested more than 64 deep");
    free(deep);

    /* Many ids stay fast (sorted, not compared pairwise); the duplicate names both lines. */
    char *ids = malloc(40 * 20001 + 200);
    at = sprintf(ids, HEAD);
    for (int i = 0; i < 20000; i++) at += sprintf(ids + at, "<bsdf type=\"diffuse\" id=\"m%d\"/>", i);
    sprintf(ids + at, "\n<bsdf type=\"diffuse\" id=\"m777\"/>\n<shape type=\"cube\"/>\n</scene>\n");
    load_tmp(ctx, "ids.xml", ids, 0, WL_ERROR_BAD_DATA, "ids.xml:4: <bsdf> has duplicate id \"m777\"",
             "previous was at line 3");
    free(ids);

    load_tmp(ctx, "bigint.xml",
             "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"><film type=\"hdrfilm\">\n"
             "<integer name=\"width\" value=\"9223372036854775807\"/></film></sensor>\n"
             "<shape type=\"cube\"/>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "bigint.xml:3:", "integer \"width\" = 9.22337e+18");
    static const struct { const char *name, *sensor, *words; } cams[] = {
        {"ppo.xml", "<float name=\"principal_point_offset_y\" value=\"-1e100\"/>", "offset y = -1e+100"},
        {"far.xml", "<transform name=\"to_world\"><lookat origin=\"0,0,1e39\" target=\"0,0,0\"/></transform>",
         "camera position 0, 0, 1e+39"},
        {"near.xml", "<float name=\"near_clip\" value=\"1e300\"/><float name=\"far_clip\" value=\"1e301\"/>",
         "near_clip 1e+300"},
        {"wide.xml", "<float name=\"fov\" value=\"179.9999999\"/><float name=\"near_clip\" value=\"1e12\"/>"
         "<float name=\"far_clip\" value=\"1e13\"/>",
         "the camera's rays start outside"},
        {"flip.xml", "<transform name=\"to_world\"><matrix value=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 1 1\"/>"
         "</transform>", "projective"},
        {"nanview.xml", "<transform name=\"to_world\"><matrix value=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\"/>"
         "<scale value=\"1e300\"/><scale value=\"1e300\"/></transform>", "not finite"},
    };
    for (size_t i = 0; i < sizeof cams / sizeof cams[0]; i++) {
        snprintf(xml, sizeof xml, "<scene version=\"3.0.0\">\n<sensor type=\"perspective\">%s</sensor>\n"
                 "<shape type=\"cube\"/>\n</scene>\n", cams[i].sensor);
        char where[64];
        snprintf(where, sizeof where, "%s:2: <sensor>: ", cams[i].name);
        load_tmp(ctx, cams[i].name, xml, 0, WL_ERROR_BAD_DATA, where, cams[i].words);
    }
    load_tmp(ctx, "farshape.xml",
             HEAD "<shape type=\"cube\"><transform name=\"to_world\"><translate x=\"1e20\"/>"
                  "</transform></shape>\n</scene>\n",
             0, WL_ERROR_BAD_DATA, "farshape.xml", "outside +-1e+15");

    write_file("huge_count.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
               "property float x\nproperty float y\nproperty float z\nend_header\n0123456789");
    load_tmp(ctx, "huge_count.xml",
             HEAD "<shape type=\"ply\"><string name=\"filename\" value=\"huge_count.ply\"/></shape>\n"
                  "</scene>\n",
             0, WL_ERROR_BAD_DATA, "huge_count.ply", "needing at least 48000000000 bytes, but only 10 follow");
    /* Assimp reads these as PLY too (any case, or by the extension) and hung on some: the
     * header guard sees them all. */
    write_file("case.ply", "pLy\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n");
    load_tmp(ctx, "case.xml",
             HEAD "<shape type=\"ply\"><string name=\"filename\" value=\"case.ply\"/></shape>\n"
                  "</scene>\n",
             0, WL_ERROR_BAD_DATA, "case.ply", "must start with the line \"ply\"");
    write_file("grammar.ply", "ply\nformat ascii 1.0\nelemeXt vertex 3\nproperty float x\nend_header\n");
    load_tmp(ctx, "grammar.xml",
             HEAD "<shape type=\"ply\"><string name=\"filename\" value=\"grammar.ply\"/></shape>\n"
                  "</scene>\n",
             0, WL_ERROR_BAD_DATA, "grammar.ply", "unknown line \"elemeXt");
    /* A list count that runs past the end of a binary file: walked and refused before Assimp. */
    {
        char ply[512];
        int n = snprintf(ply, sizeof ply, "ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
                         "property float x\nproperty float y\nproperty float z\nelement face 1\n"
                         "property list uchar int vertex_indices\nend_header\n");
        memset(ply + n, 0, 36);
        ply[n + 36] = (char)255; /* 255 indices of 4 bytes, in a file that ends 12 bytes later */
        memset(ply + n + 37, 0, 12);
        char p[1200];
        path_in(p, sizeof p, tmp_dir, "past.ply");
        FILE *f = fopen(p, "wb");
        CHECK(f && fwrite(ply, 1, (size_t)n + 49, f) == (size_t)n + 49);
        if (f) fclose(f);
    }
    load_tmp(ctx, "past.xml",
             HEAD "<shape type=\"ply\"><string name=\"filename\" value=\"past.ply\"/></shape>\n"
                  "</scene>\n",
             0, WL_ERROR_BAD_DATA, "past.ply", "a list count past the end");
    write_file("bad_index.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
               "property float y\nproperty float z\nelement face 1\n"
               "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 1000000\n");
    load_tmp(ctx, "bad_index.xml",
             HEAD "<shape type=\"ply\"><string name=\"filename\" value=\"bad_index.ply\"/></shape>\n"
                  "</scene>\n",
             0, WL_ERROR_BAD_DATA, "bad_index.ply", "out of range");
}

int main(void)
{
    const char *src = getenv("WL_SOURCE_DIR"), *bin = getenv("WL_BINARY_DIR");
    if (!src || !bin) {
        fprintf(stderr, "WL_SOURCE_DIR and WL_BINARY_DIR must be set (ctest sets them)\n");
        return 1;
    }
    snprintf(scenes_dir, sizeof scenes_dir, "%s/tests/scenes", src);
    snprintf(tmp_dir, sizeof tmp_dir, "%s/scene-tests", bin);
    mkdir(tmp_dir, 0755);
    /* Relative names must resolve against the scene's folder, not the current one. */
    if (chdir(bin) != 0) return 1;

    wl_context ctx = wl_test_context();
    test_full_scene(ctx);
    test_sphere(ctx);
    test_normals(ctx);
    test_errors(ctx);
    test_hostile(ctx);
    wl_context_release(ctx);
    return wl_test_finish("test_scene");
}
