/* libFuzzer entry point for mesh files through the scene (Assimp with validation, our PLY header
 * guard, wl_scene_append_mesh) and through the vertex-mode reader (wl_mesh_load_file_ordered).
 * The first byte picks the format (bit 0: PLY or OBJ) and the reader (bit 1: the scene's or the
 * vertex-mode one; one Assimp import per input, which is the cost), the rest is the file. Any
 * input either fails with a code and a message naming the mesh, or gives finite geometry with
 * indices in range. Replayed over tests/fuzz/corpus/mesh in ctest. */
#include "fuzz_common.h"

#include <math.h>

#include "scene/scene.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1) return 0;
    const int obj = data[0] & 1;
    const char *name = obj ? "m.obj" : "m.ply";
    char mesh[600], scene[600];
    char xml[512];
    snprintf(xml, sizeof xml, "<scene version=\"3.0.0\"><sensor type=\"perspective\"/><shape "
             "type=\"%s\"><string name=\"filename\" value=\"%s\"/></shape></scene>",
             obj ? "obj" : "ply", name);
    fuzz_write(obj ? "m_obj.xml" : "m_ply.xml", xml, strlen(xml), scene, sizeof scene);
    fuzz_write(name, data + 1, size - 1, mesh, sizeof mesh);
    wl_context ctx = fuzz_context();

    if (data[0] & 2) {
        wl_mesh m;
        wl_result r = wl_mesh_load_file_ordered(ctx, mesh, &m);
        if (r != WL_OK) {
            fuzz_check_refusal(r, wl_last_error_message(ctx));
            if (!strstr(wl_last_error_message(ctx), name)) __builtin_trap();
            wl_clear_error(ctx);
            return 0;
        }
        for (size_t i = 0; i < 3 * m.vertex_count; i++)
            if (!isfinite(m.positions[i])) __builtin_trap();
        for (size_t i = 0; i < 3 * m.triangle_count; i++)
            if (m.indices[i] >= m.vertex_count) __builtin_trap();
        wl_mesh_free(&m);
        return 0;
    }
    wl_scene s = NULL;
    wl_result r = wl_scene_load(ctx, scene, NULL, &s);
    if (r != WL_OK) {
        fuzz_check_refusal(r, wl_last_error_message(ctx));
        if (!strstr(wl_last_error_message(ctx), name)) __builtin_trap();
        wl_clear_error(ctx);
    } else {
        wl_scene_geometry g;
        if (wl_scene_get_geometry(s, &g) != WL_OK) __builtin_trap();
        for (size_t i = 0; i < 3 * g.vertex_count; i++)
            if (!(fabsf(g.positions[i]) <= 1e15f) || !isfinite(g.normals[i])) __builtin_trap();
        for (size_t i = 0; i < 3 * g.triangle_count; i++)
            if (g.indices[i] >= g.vertex_count) __builtin_trap();
        wl_scene_release(s);
    }

    return 0;
}
