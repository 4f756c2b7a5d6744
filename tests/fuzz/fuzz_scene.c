/* libFuzzer entry point for the Mitsuba XML scene reader (wl_scene_load: expat, $parameters,
 * every plugin, meshes through Assimp): each input is a scene.xml in a folder that also holds
 * small stub meshes (mesh.ply, mesh.obj, tri.obj) and an environment (env.exr is not read at
 * load), so that seeds referring to them load. Any input either fails with a code and a message
 * naming the scene, or loads a scene whose geometry is finite and whose camera rays Embree
 * accepts. Replayed over tests/fuzz/corpus/scene in ctest; tests/fuzz/scene.dict guides it. */
#include "fuzz_common.h"

#include <math.h>


static const char stub_ply[] = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                               "property float y\nproperty float z\nelement face 2\n"
                               "property list uchar int vertex_indices\nend_header\n"
                               "-1 -1 0\n1 -1 0\n1 1 0\n-1 1 0\n3 0 1 2\n3 0 2 3\n";
static const char stub_obj[] = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 4//1\n";
static const char stub_tri[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static int stubs;
    char path[600];
    if (!stubs) {
        fuzz_write("mesh.ply", stub_ply, sizeof stub_ply - 1, path, sizeof path);
        fuzz_write("mesh.obj", stub_obj, sizeof stub_obj - 1, path, sizeof path);
        fuzz_write("tri.obj", stub_tri, sizeof stub_tri - 1, path, sizeof path);
        fuzz_write("env.exr", "not read at load", 16, path, sizeof path);
        stubs = 1;
    }
    wl_context ctx = fuzz_context();
    fuzz_write("scene.xml", data, size, path, sizeof path);
    wl_scene s = NULL;
    wl_result r = wl_scene_load(ctx, path, NULL, &s);
    if (r != WL_OK) {
        const char *msg = wl_last_error_message(ctx);
        fuzz_check_refusal(r, msg);
        if (!strchr(msg, '/')) __builtin_trap(); /* a refusal names the file it is about */
        wl_clear_error(ctx);
        return 0;
    }
    wl_scene_info info = {.size = sizeof info};
    wl_scene_geometry g;
    if (wl_scene_get_info(s, &info) != WL_OK || wl_scene_get_geometry(s, &g) != WL_OK) __builtin_trap();
    for (size_t i = 0; i < 3 * g.vertex_count; i++)
        if (!(fabsf(g.positions[i]) <= 1e15f) || !isfinite(g.normals[i])) __builtin_trap();
    for (size_t i = 0; i < 3 * g.triangle_count; i++)
        if (g.indices[i] >= g.vertex_count) __builtin_trap();
    const double px[4] = {0, info.width, 0, info.width}, py[4] = {0, 0, info.height, info.height};
    for (int k = 0; k < 4; k++) {
        double o[3], d[3];
        if (wl_scene_camera_ray(s, px[k], py[k], o, d) != WL_OK) __builtin_trap();
        for (int c = 0; c < 3; c++)
            if (!isfinite(d[c]) || !(fabs(o[c]) <= 1.8e18)) __builtin_trap();
    }
    wl_scene_release(s);
    return 0;
}
