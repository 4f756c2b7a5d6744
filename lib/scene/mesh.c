/* Shape geometry: OBJ/PLY files through Assimp's C API, Mitsuba's built-in rectangle and cube, a
 * geodesic sphere of bounded chord error, and the step that validates a mesh, moves it to world
 * space with Mitsuba's normal rules and appends it to a scene. */
#define _POSIX_C_SOURCE 200809L
#include <assimp/cimport.h>
#include <assimp/mesh.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "scene/scene.h"
#include "core/wl_internal.h"

void wl_mesh_free(wl_mesh *m)
{
    if (!m) return;
    free(m->positions);
    free(m->normals);
    free(m->indices);
    memset(m, 0, sizeof *m);
}

static wl_result mesh_alloc(wl_context ctx, wl_mesh *m, size_t nv, size_t nt, int with_normals)
{
    memset(m, 0, sizeof *m);
    m->positions = malloc((nv ? nv : 1) * 3 * sizeof(double));
    m->normals = with_normals ? malloc((nv ? nv : 1) * 3 * sizeof(double)) : NULL;
    m->indices = malloc((nt ? nt : 1) * 3 * sizeof(uint32_t));
    if (!m->positions || (with_normals && !m->normals) || !m->indices) {
        wl_mesh_free(m);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of memory for a mesh of %zu vertices", nv);
    }
    m->vertex_count = nv;
    m->triangle_count = nt;
    return WL_OK;
}

/* ---- Files ----------------------------------------------------------------------------------- */

static wl_result load_file(wl_context ctx, const char *path, int ordered, wl_mesh *out);

wl_result wl_mesh_load_file(wl_context ctx, const char *path, wl_mesh *out)
{
    return load_file(ctx, path, 0, out);
}

wl_result wl_mesh_load_file_ordered(wl_context ctx, const char *path, wl_mesh *out)
{
    return load_file(ctx, path, 1, out);
}

static unsigned ply_type_bytes(const char *t)
{
    static const struct { const char *name; unsigned bytes; } types[] = {
        {"char", 1},  {"uchar", 1},  {"int8", 1},  {"uint8", 1},   {"short", 2},   {"ushort", 2},
        {"int16", 2}, {"uint16", 2}, {"int", 4},   {"uint", 4},    {"int32", 4},   {"uint32", 4},
        {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
        if (strcmp(t, types[i].name) == 0) return types[i].bytes;
    return 0;
}

/* Assimp 5.2's PLY reader trusts the header: one that declares far more elements than the file
 * holds makes it allocate for them, and one with a line it does not know can make it read
 * forever. So before Assimp sees a PLY, its header (which must end within its first 4 KiB) is
 * read here: every line must be one of the grammar's, properties follow an element, and every
 * element is charged the fewest bytes it can take (binary: its fixed properties and list counts;
 * ASCII: two characters per value); the total must fit in the bytes after the header. NULL if it
 * does, else what is wrong, in why. */
/* A PLY header as far as the byte layout goes: per element its count and properties (list:
 * count type and item sizes; else one fixed size). */
#define PLY_MAX_ELEMENTS 16
#define PLY_MAX_PROPS 64
typedef struct ply_layout {
    int ascii, big_endian;
    uint64_t body_at; /* the first byte after the header's line end */
    unsigned elements;
    struct {
        uint64_t count;
        unsigned props;
        unsigned char list_count[PLY_MAX_PROPS], size[PLY_MAX_PROPS]; /* list_count 0: fixed */
    } e[PLY_MAX_ELEMENTS];
} ply_layout;

static const char *ply_header_problem(const char *head, uint64_t file_bytes, ply_layout *lay,
                                      char *why, size_t cap)
{
    memset(lay, 0, sizeof *lay);
    const char *end = strstr(head, "end_header");
    if (!end) return "PLY header without end_header in its first 4 KiB";
    const char *format = strstr(head, "\nformat ascii");
    int ascii = format && format < end; /* else binary, charged its larger sizes */
    const char *big = strstr(head, "\nformat binary_big_endian");
    lay->ascii = ascii;
    lay->big_endian = big && big < end;
    uint64_t need = 0, count = 0, per = 0;
    int in_element = 0;
    const char *line = head;
    while (line < end) {
        const char *nl = strchr(line, '\n');
        size_t len = nl ? (size_t)(nl - line) : strlen(line);
        char buf[256] = {0}, a[64] = {0}, b[64] = {0}, c[64] = {0}, d[64] = {0};
        memcpy(buf, line, len < sizeof buf - 1 ? len : sizeof buf - 1);
        int k = sscanf(buf, "%63s %63s %63s %63s", a, b, c, d);
        /* Assimp skips what it does not know and can then read forever (a mangled "element"
         * line was enough): every line must be one the PLY grammar has. */
        if (k >= 1 && strcmp(a, "ply") && strcmp(a, "format") && strcmp(a, "comment") &&
            strcmp(a, "obj_info") && strcmp(a, "element") && strcmp(a, "property")) {
            snprintf(why, cap, "PLY header: unknown line \"%.60s\"", buf);
            return why;
        }
        if (k >= 1 && strcmp(a, "property") == 0 && !in_element) {
            snprintf(why, cap, "PLY header: a property before any element");
            return why;
        }
        if (k >= 1 && strcmp(a, "element") == 0) {
            if (in_element) need += count * per;
            char *e;
            errno = 0;
            count = k >= 3 ? strtoull(c, &e, 10) : 0;
            if (k < 3 || *e || errno || count > UINT32_MAX) {
                snprintf(why, cap, "PLY header: bad element line \"%.60s\"", buf);
                return why;
            }
            per = 0;
            in_element = 1;
            if (lay->elements == PLY_MAX_ELEMENTS) {
                snprintf(why, cap, "PLY header: more than %d elements", PLY_MAX_ELEMENTS);
                return why;
            }
            lay->e[lay->elements++].count = count;
        } else if (k >= 1 && strcmp(a, "property") == 0 && in_element) {
            int list = strcmp(b, "list") == 0;
            unsigned bytes = list ? ply_type_bytes(c) : ply_type_bytes(b);
            unsigned item = list ? ply_type_bytes(d) : bytes;
            if (!bytes || !item) {
                snprintf(why, cap, "PLY header: unknown property type in \"%.60s\"", buf);
                return why;
            }
            per += ascii ? 2 : bytes;
            unsigned el = lay->elements - 1, pr = lay->e[el].props;
            if (pr == PLY_MAX_PROPS) {
                snprintf(why, cap, "PLY header: more than %d properties in an element", PLY_MAX_PROPS);
                return why;
            }
            lay->e[el].list_count[pr] = (unsigned char)(list ? bytes : 0);
            lay->e[el].size[pr] = (unsigned char)item;
            lay->e[el].props++;
        }
        if (!nl) break;
        line = nl + 1;
    }
    if (in_element) need += count * per;
    const char *data = end + strlen("end_header");
    data += *data == '\r';
    if (*data != '\n' || (end > head && end[-1] != '\n')) {
        snprintf(why, cap, "PLY header: end_header is not a line of its own");
        return why;
    }
    data++;
    lay->body_at = (uint64_t)(data - head);
    uint64_t body = file_bytes - (uint64_t)(data - head);
    if (need > body) {
        snprintf(why, cap,
                 "its PLY header declares elements needing at least %llu bytes, but only "
                 "%llu follow the header (truncated, or counts too large)",
                 (unsigned long long)need, (unsigned long long)body);
        return why;
    }
    return NULL;
}

/* Assimp's binary PLY reader trusts the list counts it reads: a count that runs past the end of
 * the file makes it read there. So a binary file's every element is walked here first, each list
 * count read and its items charged, and the walk must end inside the file. */
static const char *ply_binary_problem(const uint8_t *d, uint64_t size, const ply_layout *lay,
                                      char *why, size_t cap)
{
    uint64_t at = lay->body_at;
    for (unsigned el = 0; el < lay->elements; el++) {
        unsigned fixed = 0, lists = 0;
        for (unsigned p = 0; p < lay->e[el].props; p++) {
            if (lay->e[el].list_count[p]) lists++;
            else fixed += lay->e[el].size[p];
        }
        if (!lists) { /* no counts to read: the whole element at once */
            if (lay->e[el].count * fixed > size - at) goto past;
            at += lay->e[el].count * fixed;
            continue;
        }
        for (uint64_t i = 0; i < lay->e[el].count; i++)
            for (unsigned p = 0; p < lay->e[el].props; p++) {
                unsigned cb = lay->e[el].list_count[p], sz = lay->e[el].size[p];
                if (!cb) {
                    if (sz > size - at) goto past;
                    at += sz;
                    continue;
                }
                if (cb > size - at) goto past;
                uint64_t n = 0;
                for (unsigned b = 0; b < cb; b++) /* counts are unsigned in practice; read so */
                    n |= (uint64_t)d[at + (lay->big_endian ? cb - 1 - b : b)] << (8 * b);
                at += cb;
                if (n > (size - at) / sz) goto past;
                at += n * sz;
            }
    }
    return NULL;
past:
    snprintf(why, cap, "its binary PLY data ends before the elements its header declares "
             "(truncated, or a list count past the end)");
    return why;
}

static wl_result load_file(wl_context ctx, const char *path, int ordered, wl_mesh *out)
{
    memset(out, 0, sizeof *out);
    FILE *f = fopen(path, "rb");
    if (!f)
        return wl_fail(ctx, WL_ERROR_IO, "cannot open mesh file \"%s\": %s", path, strerror(errno));
    /* Assimp 5.2's PLY reader never returns on a header without "end_header"; look for it first
     * (a guard on the header's framing, not a parse of the mesh). */
    char head[4097];
    size_t got = fread(head, 1, sizeof head - 1, f);
    long file_bytes = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    fclose(f);
    head[got] = 0;
    /* Assimp reads a file as PLY by its extension or by a "ply" in any case at its start: both
     * get the header guard, which wants the exact first line the format has. */
    size_t plen = strlen(path);
    int ply = (plen >= 4 && strcasecmp(path + plen - 4, ".ply") == 0) ||
              (got >= 3 && strncasecmp(head, "ply", 3) == 0);
    char why[256];
    const char *bad = NULL;
    if (ply && strncmp(head, "ply\n", 4) != 0 && strncmp(head, "ply\r\n", 5) != 0)
        bad = "a PLY file must start with the line \"ply\"";
    ply_layout lay;
    if (!bad && ply)
        bad = ply_header_problem(head, file_bytes < 0 ? got : (uint64_t)file_bytes, &lay, why,
                                 sizeof why);
    if (!bad && ply && !lay.ascii) {
        const uint8_t *d;
        size_t size;
        WL_CHECK(wl_file_map(ctx, path, &d, &size));
        bad = ply_binary_problem(d, size, &lay, why, sizeof why);
        wl_file_unmap(d, size);
    }
    if (bad) return wl_fail(ctx, WL_ERROR_BAD_DATA, "cannot read mesh file \"%s\": %s", path, bad);

    /* Triangulate like Mitsuba's loaders; join identical vertices because Mitsuba's OBJ loader
     * shares a vertex between faces that use the same (position, uv, normal) triple, which is what
     * its computed smooth normals average over. Degenerate triangles are left for us to count. */
    /* Ordered: no post-processing but validation, so Assimp keeps the file's vertices,
     * unreferenced and repeated ones included, in the file's order (tested by test_vertex). */
    /* Assimp's post-processing trusts what its importers made: a face naming a vertex past the
     * end crashes it, and a face of no vertices (which a PLY list count of 0 makes) or primitive-type
     * flags that disagree with the faces fail an assertion that aborts. So the import is validated
     * first (ValidateDataStructure refuses the first), empty faces are refused here, the flags are
     * recomputed from the faces, and only then do the other steps run. */
    const struct aiScene *sc = aiImportFile(path, aiProcess_ValidateDataStructure);
    if (!sc)
        return wl_fail(ctx, WL_ERROR_BAD_DATA, "cannot read mesh file \"%s\": %s", path,
                       aiGetErrorString());
    for (unsigned i = 0; i < sc->mNumMeshes; i++) {
        struct aiMesh *am = sc->mMeshes[i]; /* Assimp's own scene, ours until released */
        unsigned types = 0;
        for (unsigned j = 0; j < am->mNumFaces; j++) {
            unsigned k = am->mFaces[j].mNumIndices;
            if (k == 0) { /* validation lets it through; triangulation then aborts */
                aiReleaseImport(sc);
                return wl_fail(ctx, WL_ERROR_BAD_DATA, "cannot read mesh file \"%s\": face %u of "
                               "mesh %u has no vertices", path, j, i);
            }
            types |= k == 1 ? aiPrimitiveType_POINT : k == 2 ? aiPrimitiveType_LINE
                     : k == 3 ? aiPrimitiveType_TRIANGLE : aiPrimitiveType_POLYGON;
        }
        am->mPrimitiveTypes = types;
    }
    if (!ordered &&
        !(sc = aiApplyPostProcessing(sc, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                             aiProcess_SortByPType)))
        return wl_fail(ctx, WL_ERROR_BAD_DATA, "cannot read mesh file \"%s\": %s", path,
                       aiGetErrorString());
    if (ordered) {
        unsigned other = 0;
        for (unsigned i = 0; i < sc->mNumMeshes; i++)
            for (unsigned j = 0; j < sc->mMeshes[i]->mNumFaces; j++)
                other += sc->mMeshes[i]->mFaces[j].mNumIndices != 3;
        unsigned meshes = sc->mNumMeshes;
        if (meshes != 1 || other) {
            aiReleaseImport(sc);
            return wl_fail(ctx, WL_ERROR_BAD_DATA,
                           "mesh file \"%s\" is not one mesh of triangles (%u meshes, %u faces "
                           "that are not triangles)", path, meshes, other);
        }
    }

    size_t nv = 0, nt = 0;
    int all_normals = 1;
    for (unsigned i = 0; i < sc->mNumMeshes; i++) {
        const struct aiMesh *am = sc->mMeshes[i];
        size_t tris = 0;
        for (unsigned j = 0; j < am->mNumFaces; j++) tris += am->mFaces[j].mNumIndices == 3;
        if (!tris) continue; /* point and line primitives: not surfaces */
        nv += am->mNumVertices;
        nt += tris;
        if (!am->mNormals) all_normals = 0;
    }
    if (nt == 0) {
        aiReleaseImport(sc);
        return wl_fail(ctx, WL_ERROR_BAD_DATA, "mesh file \"%s\" holds no triangles", path);
    }
    if (nv > UINT32_MAX || nt > UINT32_MAX / 3) {
        aiReleaseImport(sc);
        return wl_fail(ctx, WL_ERROR_BAD_DATA, "mesh file \"%s\" is too large", path);
    }
    wl_result r = mesh_alloc(ctx, out, nv, nt, all_normals);
    if (r != WL_OK) {
        aiReleaseImport(sc);
        return r;
    }

    size_t v0 = 0, t = 0;
    for (unsigned i = 0; i < sc->mNumMeshes; i++) {
        const struct aiMesh *am = sc->mMeshes[i];
        size_t tris = 0;
        for (unsigned j = 0; j < am->mNumFaces; j++) tris += am->mFaces[j].mNumIndices == 3;
        if (!tris) continue;
        for (unsigned v = 0; v < am->mNumVertices; v++) {
            const struct aiVector3D *p = &am->mVertices[v];
            double *dst = out->positions + 3 * (v0 + v);
            dst[0] = p->x;
            dst[1] = p->y;
            dst[2] = p->z;
            if (!isfinite(dst[0]) || !isfinite(dst[1]) || !isfinite(dst[2])) {
                aiReleaseImport(sc);
                wl_mesh_free(out);
                return wl_fail(ctx, WL_ERROR_BAD_DATA,
                               "mesh file \"%s\": vertex %zu has a NaN or infinite coordinate",
                               path, v0 + v);
            }
            if (all_normals) {
                const struct aiVector3D *n = &am->mNormals[v];
                double *dn = out->normals + 3 * (v0 + v);
                dn[0] = n->x;
                dn[1] = n->y;
                dn[2] = n->z;
                if (!isfinite(dn[0]) || !isfinite(dn[1]) || !isfinite(dn[2])) {
                    aiReleaseImport(sc);
                    wl_mesh_free(out);
                    return wl_fail(ctx, WL_ERROR_BAD_DATA,
                                   "mesh file \"%s\": vertex %zu has a NaN or infinite normal",
                                   path, v0 + v);
                }
            }
        }
        for (unsigned j = 0; j < am->mNumFaces; j++) {
            const struct aiFace *fc = &am->mFaces[j];
            if (fc->mNumIndices != 3) continue;
            for (int k = 0; k < 3; k++) out->indices[3 * t + k] = (uint32_t)(v0 + fc->mIndices[k]);
            t++;
        }
        v0 += am->mNumVertices;
    }
    aiReleaseImport(sc);
    return WL_OK;
}

/* ---- Built-in shapes --------------------------------------------------------------------- */

wl_result wl_mesh_rectangle(wl_context ctx, wl_mesh *out)
{
    /* src/shapes/rectangle.cpp: vertex i at ((i & 1) * 2 - 1, (i >> 1) * 2 - 1, 0), faces
     * (1, 2, 0) and (1, 3, 2), normal +Z. */
    WL_CHECK(mesh_alloc(ctx, out, 4, 2, 1));
    for (int i = 0; i < 4; i++) {
        out->positions[3 * i + 0] = (i & 1) * 2.0 - 1.0;
        out->positions[3 * i + 1] = ((i & 2) >> 1) * 2.0 - 1.0;
        out->positions[3 * i + 2] = 0.0;
        out->normals[3 * i + 0] = 0.0;
        out->normals[3 * i + 1] = 0.0;
        out->normals[3 * i + 2] = 1.0;
    }
    static const uint32_t faces[6] = {1, 2, 0, 1, 3, 2};
    memcpy(out->indices, faces, sizeof faces);
    return WL_OK;
}

wl_result wl_mesh_cube(wl_context ctx, wl_mesh *out)
{
    /* src/shapes/cube.cpp: 24 vertices (4 per side, each with its side's normal), 12 faces. */
    static const signed char p[24][3] = {
        {1, -1, -1}, {1, -1, 1},  {-1, -1, 1}, {-1, -1, -1}, {1, 1, -1},  {-1, 1, -1},
        {-1, 1, 1},  {1, 1, 1},   {1, -1, -1}, {1, 1, -1},   {1, 1, 1},   {1, -1, 1},
        {1, -1, 1},  {1, 1, 1},   {-1, 1, 1},  {-1, -1, 1},  {-1, -1, 1}, {-1, 1, 1},
        {-1, 1, -1}, {-1, -1, -1}, {1, 1, -1}, {1, -1, -1},  {-1, -1, -1}, {-1, 1, -1}};
    static const signed char n[6][3] = {{0, -1, 0}, {0, 1, 0}, {1, 0, 0},
                                        {0, 0, 1},  {-1, 0, 0}, {0, 0, -1}};
    static const uint32_t faces[36] = {0,  1,  2,  3,  0,  2,  4,  5,  6,  7,  4,  6,
                                       8,  9,  10, 11, 8,  10, 12, 13, 14, 15, 12, 14,
                                       16, 17, 18, 19, 16, 18, 20, 21, 22, 23, 20, 22};
    WL_CHECK(mesh_alloc(ctx, out, 24, 12, 1));
    for (int i = 0; i < 24; i++)
        for (int k = 0; k < 3; k++) {
            out->positions[3 * i + k] = p[i][k];
            out->normals[3 * i + k] = n[i / 4][k];
        }
    memcpy(out->indices, faces, sizeof faces);
    return WL_OK;
}

/* ---- Sphere ---------------------------------------------------------------------------------- */

static void sub3(const double a[3], const double b[3], double o[3])
{
    o[0] = a[0] - b[0];
    o[1] = a[1] - b[1];
    o[2] = a[2] - b[2];
}
static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static void cross3(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

/* Closest point of triangle abc to the origin (Ericson, Real-Time Collision Detection, 5.1.5),
 * returned as its distance. */
static double origin_triangle_distance(const double a[3], const double b[3], const double c[3])
{
    double ab[3], ac[3], ap[3], bp[3], cp[3], q[3];
    sub3(b, a, ab);
    sub3(c, a, ac);
    for (int k = 0; k < 3; k++) {
        ap[k] = -a[k];
        bp[k] = -b[k];
        cp[k] = -c[k];
    }
    double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
    if (d1 <= 0 && d2 <= 0) return sqrt(dot3(a, a));
    double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
    if (d3 >= 0 && d4 <= d3) return sqrt(dot3(b, b));
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        double v = d1 / (d1 - d3);
        for (int k = 0; k < 3; k++) q[k] = a[k] + v * ab[k];
        return sqrt(dot3(q, q));
    }
    double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
    if (d6 >= 0 && d5 <= d6) return sqrt(dot3(c, c));
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        double w = d2 / (d2 - d6);
        for (int k = 0; k < 3; k++) q[k] = a[k] + w * ac[k];
        return sqrt(dot3(q, q));
    }
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        for (int k = 0; k < 3; k++) q[k] = b[k] + w * (c[k] - b[k]);
        return sqrt(dot3(q, q));
    }
    double denom = 1.0 / (va + vb + vc), v = vb * denom, w = vc * denom;
    for (int k = 0; k < 3; k++) q[k] = a[k] + ab[k] * v + ac[k] * w;
    return sqrt(dot3(q, q));
}

double wl_sphere_triangle_error(const double a[3], const double b[3], const double c[3])
{
    /* The triangle lies inside the sphere (its vertices are on it), so the farthest any of its
     * points is from the sphere is 1 - its distance to the centre. */
    return 1.0 - origin_triangle_distance(a, b, c);
}

static const double ico_phi = 1.6180339887498948482;
static const signed char ico_v[12][3] = {{-1, 1, 0}, {1, 1, 0},  {-1, -1, 0}, {1, -1, 0},
                                         {0, -1, 1}, {0, 1, 1},  {0, -1, -1}, {0, 1, -1},
                                         {1, 0, -1}, {1, 0, 1},  {-1, 0, -1}, {-1, 0, 1}};
static const unsigned char ico_f[20][3] = {
    {0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
    {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
    {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};

/* Icosahedron vertex i on the unit sphere: (+-1, +-phi, 0) and its cyclic permutations, where
 * the table holds the sign pattern and which slot carries phi. */
static void ico_vertex(int i, double out[3])
{
    double x = ico_v[i][0], y = ico_v[i][1], z = ico_v[i][2];
    if (i < 4) {
        out[0] = x;
        out[1] = y * ico_phi;
        out[2] = 0;
    } else if (i < 8) {
        out[0] = 0;
        out[1] = y;
        out[2] = z * ico_phi;
    } else {
        out[0] = x * ico_phi;
        out[1] = 0;
        out[2] = z;
    }
    double len = sqrt(dot3(out, out));
    for (int k = 0; k < 3; k++) out[k] /= len;
}

/* Grid point (i, j) of a face of frequency f, projected to the sphere. With one weight zero (a
 * shared edge) the sum is the same in every face's order, so neighbouring faces produce
 * bit-identical vertices and the mesh has no cracks. */
static void grid_point(const double a[3], const double b[3], const double c[3], unsigned f,
                       unsigned i, unsigned j, double out[3])
{
    double wa = (double)(f - i - j), wb = (double)i, wc = (double)j;
    for (int k = 0; k < 3; k++) out[k] = wa * a[k] + wb * b[k] + wc * c[k];
    double len = sqrt(dot3(out, out));
    for (int k = 0; k < 3; k++) out[k] /= len;
}

/* By the icosahedron's symmetry every face carries the same error as face 0. */
static double geodesic_error(unsigned f)
{
    double a[3], b[3], c[3], p[3][3];
    ico_vertex(ico_f[0][0], a);
    ico_vertex(ico_f[0][1], b);
    ico_vertex(ico_f[0][2], c);
    double worst = 0;
    for (unsigned j = 0; j < f; j++)
        for (unsigned i = 0; i + j < f; i++) {
            grid_point(a, b, c, f, i, j, p[0]);
            grid_point(a, b, c, f, i + 1, j, p[1]);
            grid_point(a, b, c, f, i, j + 1, p[2]);
            double e = wl_sphere_triangle_error(p[0], p[1], p[2]);
            if (e > worst) worst = e;
            if (i + j + 2 <= f) {
                grid_point(a, b, c, f, i + 1, j + 1, p[0]);
                e = wl_sphere_triangle_error(p[1], p[0], p[2]);
                if (e > worst) worst = e;
            }
        }
    return worst;
}

static const double *sort_positions;
static int cmp_vertex(const void *pa, const void *pb)
{
    const double *a = sort_positions + 3 * *(const uint32_t *)pa;
    const double *b = sort_positions + 3 * *(const uint32_t *)pb;
    for (int k = 0; k < 3; k++) {
        if (a[k] < b[k]) return -1;
        if (a[k] > b[k]) return 1;
    }
    return 0;
}

#define WL_SPHERE_MAX_FREQUENCY 512

wl_result wl_mesh_sphere(wl_context ctx, double max_error, wl_mesh *out, double *chord_error)
{
    memset(out, 0, sizeof *out);
    /* The error falls like ~0.2 / f^2: start from that guess, then settle on the smallest f. */
    unsigned f = (unsigned)ceil(sqrt(0.2 / max_error));
    if (f < 1) f = 1;
    if (f > WL_SPHERE_MAX_FREQUENCY) f = WL_SPHERE_MAX_FREQUENCY;
    double err = geodesic_error(f);
    while (err > max_error && f < WL_SPHERE_MAX_FREQUENCY) err = geodesic_error(++f);
    while (f > 1) {
        double e = geodesic_error(f - 1);
        if (e > max_error) break;
        f--;
        err = e;
    }
    if (err > max_error)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "sphere chord error %g is below what %u subdivisions reach (%g)", max_error,
                       f, err);
    *chord_error = err;

    size_t per_face_v = (size_t)(f + 1) * (f + 2) / 2, nv_raw = 20 * per_face_v;
    size_t nt = 20 * (size_t)f * f;
    wl_mesh raw;
    WL_CHECK(mesh_alloc(ctx, &raw, nv_raw, nt, 0));
    size_t t = 0;
    for (int face = 0; face < 20; face++) {
        double a[3], b[3], c[3];
        ico_vertex(ico_f[face][0], a);
        ico_vertex(ico_f[face][1], b);
        ico_vertex(ico_f[face][2], c);
        /* The table's winding is not trusted: orient every face outwards. */
        double e1[3], e2[3], nrm[3];
        sub3(b, a, e1);
        sub3(c, a, e2);
        cross3(e1, e2, nrm);
        if (dot3(nrm, a) < 0) {
            double tmp[3] = {b[0], b[1], b[2]};
            memcpy(b, c, sizeof tmp);
            memcpy(c, tmp, sizeof tmp);
        }
        size_t base = (size_t)face * per_face_v;
        /* Row-major index of grid point (i, j), j rows of shrinking length f + 1 - j. */
#define GRID(i, j) (uint32_t)(base + (size_t)(j) * (f + 1) - (size_t)(j) * ((j) - 1) / 2 + (i))
        for (unsigned j = 0; j <= f; j++)
            for (unsigned i = 0; i + j <= f; i++)
                grid_point(a, b, c, f, i, j, raw.positions + 3 * GRID(i, j));
        for (unsigned j = 0; j < f; j++)
            for (unsigned i = 0; i + j < f; i++) {
                uint32_t *tri = raw.indices + 3 * t++;
                tri[0] = GRID(i, j);
                tri[1] = GRID(i + 1, j);
                tri[2] = GRID(i, j + 1);
                if (i + j + 2 <= f) {
                    tri = raw.indices + 3 * t++;
                    tri[0] = GRID(i + 1, j);
                    tri[1] = GRID(i + 1, j + 1);
                    tri[2] = GRID(i, j + 1);
                }
            }
#undef GRID
    }

    /* Merge the copies of edge and corner vertices (bit-identical by construction). */
    uint32_t *order = malloc(nv_raw * sizeof *order), *remap = malloc(nv_raw * sizeof *remap);
    if (!order || !remap) {
        free(order);
        free(remap);
        wl_mesh_free(&raw);
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of memory tessellating a sphere");
    }
    for (size_t i = 0; i < nv_raw; i++) order[i] = (uint32_t)i;
    sort_positions = raw.positions;
    qsort(order, nv_raw, sizeof *order, cmp_vertex);
    size_t nv = 0;
    for (size_t i = 0; i < nv_raw; i++) {
        if (i == 0 || cmp_vertex(&order[i - 1], &order[i]) != 0) nv++;
        remap[order[i]] = (uint32_t)(nv - 1);
    }
    wl_result r = mesh_alloc(ctx, out, nv, nt, 1);
    if (r == WL_OK) {
        for (size_t i = 0; i < nv_raw; i++) {
            memcpy(out->positions + 3 * remap[i], raw.positions + 3 * i, 3 * sizeof(double));
            memcpy(out->normals + 3 * remap[i], raw.positions + 3 * i, 3 * sizeof(double));
        }
        for (size_t i = 0; i < 3 * nt; i++) out->indices[i] = remap[raw.indices[i]];
    }
    free(order);
    free(remap);
    wl_mesh_free(&raw);
    return r;
}

/* ---- World space ------------------------------------------------------------------------- */

static void xform_point(const double m[16], const double p[3], double o[3])
{
    for (int r = 0; r < 3; r++)
        o[r] = m[4 * r] * p[0] + m[4 * r + 1] * p[1] + m[4 * r + 2] * p[2] + m[4 * r + 3];
    double w = m[12] * p[0] + m[13] * p[1] + m[14] * p[2] + m[15];
    if (w != 1.0)
        for (int r = 0; r < 3; r++) o[r] /= w;
}

static int normalize3(double v[3])
{
    double len = sqrt(dot3(v, v));
    if (!(len > 0) || !isfinite(len)) return 0;
    for (int k = 0; k < 3; k++) v[k] /= len;
    return 1;
}

/* Angle between unit directions, accurate at both ends like Mitsuba's unit_angle. */
static double unit_angle(const double a[3], const double b[3])
{
    double d = dot3(a, b), t[3];
    if (d >= 0) {
        sub3(a, b, t);
        return 2.0 * asin(fmin(1.0, 0.5 * sqrt(dot3(t, t))));
    }
    for (int k = 0; k < 3; k++) t[k] = a[k] + b[k];
    return WL_PI - 2.0 * asin(fmin(1.0, 0.5 * sqrt(dot3(t, t))));
}

wl_result wl_scene_append_mesh(struct wl_scene_t *s, const wl_mesh *m, const double to_world[16],
                               int face_normals, int flip_normals, const char *what,
                               size_t *dropped)
{
    wl_context ctx = s->ctx;
    size_t nv = m->vertex_count, nt = m->triangle_count;
    *dropped = 0;
    float *pos = malloc((nv ? nv : 1) * 3 * sizeof(float));
    double *wpos = malloc((nv ? nv : 1) * 3 * sizeof(double));
    double *nrm = calloc((nv ? nv : 1) * 3, sizeof(double));
    uint32_t *keep = malloc((nt ? nt : 1) * 3 * sizeof(uint32_t));
    uint32_t *remap = malloc((nv ? nv : 1) * sizeof(uint32_t));
    wl_result r = WL_OK;
    if (!pos || !wpos || !nrm || !keep || !remap) {
        r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of memory for %s", what);
        goto done;
    }

    /* Positions as the ray tracer will see them: transformed, then rounded to float. */
    for (size_t v = 0; v < nv; v++) {
        double p[3];
        xform_point(to_world, m->positions + 3 * v, p);
        for (int k = 0; k < 3; k++) {
            pos[3 * v + k] = (float)p[k];
            wpos[3 * v + k] = (double)pos[3 * v + k];
        }
        for (int k = 0; k < 3; k++)
            if (!(fabs(p[k]) <= WL_SCENE_COORD_MAX)) {
                r = wl_fail(ctx, WL_ERROR_BAD_DATA, "%s: vertex %zu is at %g, %g, %g in world "
                            "space, outside +-%g", what, v, p[0], p[1], p[2], WL_SCENE_COORD_MAX);
                goto done;
            }
    }

    /* Zero-area triangles hold no surface: Embree would never hit them, and they would only
     * poison normal averaging. */
    size_t kept = 0;
    for (size_t t = 0; t < nt; t++) {
        const uint32_t *tri = m->indices + 3 * t;
        double e1[3], e2[3], c[3];
        sub3(wpos + 3 * tri[1], wpos + 3 * tri[0], e1);
        sub3(wpos + 3 * tri[2], wpos + 3 * tri[0], e2);
        cross3(e1, e2, c);
        if (!(dot3(c, c) > 0)) {
            ++*dropped;
            continue;
        }
        memcpy(keep + 3 * kept++, tri, 3 * sizeof(uint32_t));
    }
    if (kept == 0) {
        r = wl_fail(ctx, WL_ERROR_BAD_DATA,
                    "%s has no triangle of nonzero area (%zu degenerate dropped)", what, *dropped);
        goto done;
    }

    if (!face_normals) {
        if (m->normals) {
            /* Normals move with the inverse transpose (Mitsuba's Transform * Normal3f). */
            double inv[16];
            if (!wl_mat4_invert(to_world, inv)) {
                r = wl_fail(ctx, WL_ERROR_BAD_DATA, "%s: to_world is singular", what);
                goto done;
            }
            for (size_t v = 0; v < nv; v++) {
                const double *n = m->normals + 3 * v;
                double *o = nrm + 3 * v;
                for (int k = 0; k < 3; k++)
                    o[k] = inv[k] * n[0] + inv[4 + k] * n[1] + inv[8 + k] * n[2];
            }
        } else {
            /* Mitsuba's Mesh::recompute_vertex_normals: face normals weighted by the corner
             * angle (Thuermer and Wuethrich 1998), summed per vertex, in world space. */
            for (size_t t = 0; t < kept; t++) {
                const uint32_t *tri = keep + 3 * t;
                const double *p[3] = {wpos + 3 * tri[0], wpos + 3 * tri[1], wpos + 3 * tri[2]};
                double e1[3], e2[3], fn[3];
                sub3(p[1], p[0], e1);
                sub3(p[2], p[0], e2);
                cross3(e1, e2, fn);
                normalize3(fn);
                for (int j = 0; j < 3; j++) {
                    double d0[3], d1[3];
                    sub3(p[(j + 1) % 3], p[j], d0);
                    sub3(p[(j + 2) % 3], p[j], d1);
                    normalize3(d0);
                    normalize3(d1);
                    double angle = unit_angle(d0, d1);
                    for (int k = 0; k < 3; k++) nrm[3 * tri[j] + k] += fn[k] * angle;
                }
            }
        }
    }

    /* Output vertices: shared and compacted to the referenced ones, or with face normals three
     * private copies per triangle carrying that triangle's normal. */
    size_t out_nv = 0;
    if (face_normals) {
        out_nv = 3 * kept;
    } else {
        for (size_t v = 0; v < nv; v++) remap[v] = UINT32_MAX;
        for (size_t i = 0; i < 3 * kept; i++)
            if (remap[keep[i]] == UINT32_MAX) remap[keep[i]] = (uint32_t)out_nv++;
    }
    if (s->vertex_count + out_nv > UINT32_MAX || s->triangle_count + kept > UINT32_MAX) {
        r = wl_fail(ctx, WL_ERROR_BAD_DATA, "%s: the scene exceeds 2^32 vertices", what);
        goto done;
    }
    size_t tv = s->vertex_count + out_nv, tt = s->triangle_count + kept;
    float *np = realloc(s->positions, tv * 3 * sizeof(float));
    if (np) s->positions = np;
    float *nn = realloc(s->normals, tv * 3 * sizeof(float));
    if (nn) s->normals = nn;
    uint32_t *ni = realloc(s->indices, tt * 3 * sizeof(uint32_t));
    if (ni) s->indices = ni;
    uint32_t *ns = realloc(s->triangle_shape, tt * sizeof(uint32_t));
    if (ns) s->triangle_shape = ns;
    if (!np || !nn || !ni || !ns) {
        r = wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of memory for %s", what);
        goto done;
    }

    uint32_t base = (uint32_t)s->vertex_count, shape = (uint32_t)s->shape_count;
    float sign = flip_normals ? -1.0f : 1.0f;
    for (size_t t = 0; t < kept; t++) {
        const uint32_t *tri = keep + 3 * t;
        uint32_t *dst = s->indices + 3 * (s->triangle_count + t);
        double fn[3] = {0, 0, 0};
        if (face_normals) {
            double e1[3], e2[3];
            sub3(wpos + 3 * tri[1], wpos + 3 * tri[0], e1);
            sub3(wpos + 3 * tri[2], wpos + 3 * tri[0], e2);
            cross3(e1, e2, fn);
            normalize3(fn);
        }
        for (int j = 0; j < 3; j++) {
            uint32_t v = face_normals ? (uint32_t)(3 * t + j) : remap[tri[j]];
            dst[j] = base + v;
            float *P = s->positions + 3 * (size_t)(base + v);
            float *N = s->normals + 3 * (size_t)(base + v);
            double n[3];
            memcpy(n, face_normals ? fn : nrm + 3 * tri[j], sizeof n);
            if (!normalize3(n)) {
                r = wl_fail(ctx, WL_ERROR_BAD_DATA, "%s: vertex %u has a zero-length normal", what,
                            tri[j]);
                goto done;
            }
            for (int k = 0; k < 3; k++) {
                P[k] = pos[3 * tri[j] + k];
                N[k] = sign * (float)n[k];
            }
        }
        /* flip_normals negates Mitsuba's si.n too: reversing the winding does that here. */
        if (flip_normals) {
            uint32_t tmp = dst[1];
            dst[1] = dst[2];
            dst[2] = tmp;
        }
        s->triangle_shape[s->triangle_count + t] = shape;
    }
    s->vertex_count = tv;
    s->triangle_count = tt;

done:
    free(pos);
    free(wpos);
    free(nrm);
    free(keep);
    free(remap);
    return r;
}
