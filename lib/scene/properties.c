/* The properties of a plugin element as Mitsuba types them (<float>, <rgb>, <transform>, nested
 * objects and <ref>s ...): parsed values, getters that leave defaults alone, the strictness that
 * refuses unknown or unused properties, and the document's ids. */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"
#include "core/wl_internal.h"

/* ---- Values ----------------------------------------------------------------------------------- */

/* Splits on spaces and commas like Mitsuba's string::tokenize; up to max numbers. Returns the
 * count, or -1 if a token is not a finite number. */
static int parse_numbers(const char *s, double *out, int max)
{
    int n = 0;
    const char *p = s;
    for (;;) {
        while (*p == ' ' || *p == ',' || *p == '\t' || *p == '\n' || *p == '\r') p++;
        if (!*p) break;
        if (n == max) return -1;
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        if (end == p || !isfinite(v) || errno == ERANGE) return -1;
        if (*end && !strchr(" ,\t\n\r", *end)) return -1;
        out[n++] = v;
        p = end;
    }
    return n;
}

int check_attrs(loader *L, const xnode *n, const char *const *allowed)
{
    for (size_t i = 0; i < n->nattr; i++) {
        int ok = 0;
        for (const char *const *a = allowed; *a; a++) ok |= strcmp(*a, n->attr[2 * i]) == 0;
        if (!ok) {
            lfail(L, WL_ERROR_BAD_DATA, n->line, "unexpected attribute \"%s\" in element <%s>",
                  n->attr[2 * i], n->tag);
            return 0;
        }
    }
    return 1;
}

static const char *need_attr(loader *L, const xnode *n, const char *name)
{
    const char *v = xattr(n, name);
    if (!v) lfail(L, WL_ERROR_BAD_DATA, n->line, "missing attribute \"%s\" in element <%s>", name,
                  n->tag);
    return v;
}

/* A 3-vector from value="a" / "a, b, c" or x/y/z attributes (missing ones = def). */
static int xyz_attrs(loader *L, const xnode *n, double def, double v[3])
{
    const char *val = xattr(n, "value");
    v[0] = v[1] = v[2] = def;
    if (val) {
        if (xattr(n, "x") || xattr(n, "y") || xattr(n, "z")) {
            lfail(L, WL_ERROR_BAD_DATA, n->line,
                  "<%s>: can't mix and match \"value\" and \"x\"/\"y\"/\"z\"", n->tag);
            return 0;
        }
        int k = parse_numbers(val, v, 3);
        if (k == 1) v[1] = v[2] = v[0];
        if (k != 1 && k != 3) {
            lfail(L, WL_ERROR_BAD_DATA, n->line,
                  "<%s>: \"value\" must hold 1 or 3 numbers, not \"%s\"", n->tag, val);
            return 0;
        }
        return 1;
    }
    static const char *const names[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; i++) {
        const char *a = xattr(n, names[i]);
        if (a && parse_numbers(a, &v[i], 1) != 1) {
            lfail(L, WL_ERROR_BAD_DATA, n->line, "<%s>: cannot parse %s=\"%s\"", n->tag,
                  names[i], a);
            return 0;
        }
    }
    return 1;
}

static int vec3_attr(loader *L, const xnode *n, const char *name, double v[3])
{
    const char *a = need_attr(L, n, name);
    if (!a) return 0;
    if (parse_numbers(a, v, 3) != 3) {
        lfail(L, WL_ERROR_BAD_DATA, n->line, "<%s>: \"%s\" must hold exactly 3 numbers", n->tag,
              name);
        return 0;
    }
    return 1;
}

/* ---- <transform> ----------------------------------------------------------------------------- */

/* <transform>: each operation is left-multiplied onto what came before (xml.cpp:
 * ctx.transform = op * ctx.transform), so the first listed is applied first. */
static int parse_transform(loader *L, const xnode *n, double m[16])
{
    static const char *const a_tr[] = {"name", NULL}, *const a_xyz[] = {"x", "y", "z", "value", NULL},
                             *const a_rot[] = {"x", "y", "z", "value", "angle", NULL},
                             *const a_mat[] = {"value", NULL},
                             *const a_look[] = {"origin", "target", "up", NULL};
    if (!check_attrs(L, n, a_tr)) return 0;
    wl_mat4_identity(m);
    for (size_t i = 0; i < n->nkid; i++) {
        const xnode *op = n->kid[i];
        double v[3], t[16];
        if (strcmp(op->tag, "translate") == 0) {
            if (!check_attrs(L, op, a_xyz) || !xyz_attrs(L, op, 0.0, v)) return 0;
            wl_mat4_translate(v, t);
        } else if (strcmp(op->tag, "scale") == 0) {
            if (!check_attrs(L, op, a_xyz) || !xyz_attrs(L, op, 1.0, v)) return 0;
            wl_mat4_scale(v, t);
        } else if (strcmp(op->tag, "rotate") == 0) {
            double angle;
            if (!check_attrs(L, op, a_rot) || !xyz_attrs(L, op, 0.0, v)) return 0;
            const char *a = need_attr(L, op, "angle");
            if (!a) return 0;
            if (parse_numbers(a, &angle, 1) != 1)
                return lfail(L, WL_ERROR_BAD_DATA, op->line, "<rotate>: bad angle \"%s\"", a), 0;
            double len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
            if (fabs(len2 - 1.0) > 1e-6 &&
                !lnote(L, op->line, "<rotate> axis (%g, %g, %g) is not unit length: used as "
                       "given, as Mitsuba does, so the matrix is not a rotation", v[0], v[1], v[2]))
                return 0;
            wl_mat4_rotate(v, angle, t);
        } else if (strcmp(op->tag, "matrix") == 0) {
            double vals[16];
            if (!check_attrs(L, op, a_mat)) return 0;
            const char *a = need_attr(L, op, "value");
            if (!a) return 0;
            int k = parse_numbers(a, vals, 16);
            if (k == 16) {
                memcpy(t, vals, sizeof t);
            } else if (k == 9) {
                wl_mat4_identity(t);
                for (int r = 0; r < 3; r++)
                    for (int c = 0; c < 3; c++) t[4 * r + c] = vals[3 * r + c];
            } else {
                return lfail(L, WL_ERROR_BAD_DATA, op->line,
                             "<matrix>: expected 16 or 9 numbers (row-major)"), 0;
            }
        } else if (strcmp(op->tag, "lookat") == 0) {
            double o[3], tg[3], up[3] = {0, 0, 0};
            if (!check_attrs(L, op, a_look) || !vec3_attr(L, op, "origin", o) ||
                !vec3_attr(L, op, "target", tg))
                return 0;
            if (xattr(op, "up") && !vec3_attr(L, op, "up", up)) return 0;
            if (!wl_mat4_lookat(o, tg, up, t))
                return lfail(L, WL_ERROR_BAD_DATA, op->line,
                             "invalid <lookat>: origin equals target, or up is parallel to the "
                             "view direction"), 0;
        } else {
            return lfail(L, WL_ERROR_BAD_DATA, op->line,
                         "<%s> cannot occur in a <transform> (only translate, rotate, scale, "
                         "matrix, lookat)", op->tag), 0;
        }
        if (op->nkid)
            return lfail(L, WL_ERROR_BAD_DATA, op->kid[0]->line, "<%s> cannot have children",
                         op->tag), 0;
        wl_mat4_mul(t, m, m);
    }
    return 1;
}

/* ---- Plugin properties ----------------------------------------------------------------------- */

int is_object_tag(const char *t)
{
    static const char *const tags[] = {"sensor", "film", "sampler", "rfilter", "shape", "bsdf",
                                       "emitter", "integrator", "texture", "medium", "phase",
                                       "volume", NULL};
    for (const char *const *p = tags; *p; p++)
        if (strcmp(*p, t) == 0) return 1;
    return 0;
}

void plugin_free(plugin *pl) { free(pl->p); }

/* Gathers the direct children of an object element as typed properties. */
int plugin_read(loader *L, const xnode *n, plugin *pl)
{
    static const char *const a_obj[] = {"type", "id", "name", NULL},
                             *const a_nv[] = {"name", "value", NULL},
                             *const a_vec[] = {"name", "value", "x", "y", "z", NULL},
                             *const a_ref[] = {"name", "id", NULL};
    memset(pl, 0, sizeof *pl);
    pl->node = n;
    if (!check_attrs(L, n, a_obj)) return 0;
    pl->type = xattr(n, "type");
    if (!pl->type)
        return lfail(L, WL_ERROR_BAD_DATA, n->line, "<%s> needs a type attribute", n->tag), 0;
    pl->p = calloc(n->nkid ? n->nkid : 1, sizeof(prop));
    if (!pl->p) return lfail(L, WL_ERROR_OUT_OF_MEMORY, n->line, "out of memory"), 0;
    for (size_t i = 0; i < n->nkid; i++) {
        const xnode *k = n->kid[i];
        prop *p = &pl->p[pl->n];
        p->node = k;
        const char *t = k->tag;
        if (strcmp(t, "default") == 0) continue;
        if (is_object_tag(t)) {
            p->kind = P_OBJECT;
            p->name = xattr(k, "name") ? xattr(k, "name") : "";
        } else if (strcmp(t, "ref") == 0) {
            if (!check_attrs(L, k, a_ref)) return 0;
            p->kind = P_REF;
            p->name = xattr(k, "name") ? xattr(k, "name") : "";
            if (!(p->str = need_attr(L, k, "id"))) return 0;
        } else {
            const char *name = need_attr(L, k, "name");
            if (!name) return 0;
            p->name = name;
            if (k->nkid && strcmp(t, "transform") != 0)
                return lfail(L, WL_ERROR_BAD_DATA, k->kid[0]->line,
                             "node <%s> cannot occur as child of a property", k->kid[0]->tag), 0;
            if (strcmp(t, "transform") == 0) {
                p->kind = P_TRANSFORM;
                if (!parse_transform(L, k, p->v)) return 0;
            } else if (strcmp(t, "float") == 0 || strcmp(t, "integer") == 0) {
                if (!check_attrs(L, k, a_nv)) return 0;
                const char *v = need_attr(L, k, "value");
                if (!v) return 0;
                p->kind = t[0] == 'f' ? P_NUMBER : P_INTEGER;
                char *end;
                if (p->kind == P_INTEGER) {
                    errno = 0;
                    long long iv = strtoll(v, &end, 10);
                    while (isspace((unsigned char)*end)) end++;
                    if (end == v || *end || errno)
                        return lfail(L, WL_ERROR_BAD_DATA, k->line,
                                     "could not parse integer value \"%s\"", v), 0;
                    p->v[0] = (double)iv;
                } else if (parse_numbers(v, p->v, 1) != 1) {
                    return lfail(L, WL_ERROR_BAD_DATA, k->line,
                                 "could not parse floating point value \"%s\"", v), 0;
                }
            } else if (strcmp(t, "boolean") == 0) {
                if (!check_attrs(L, k, a_nv)) return 0;
                const char *v = need_attr(L, k, "value");
                if (!v) return 0;
                p->kind = P_BOOL;
                char low[8] = {0};
                for (size_t c = 0; c < sizeof low - 1 && v[c]; c++)
                    low[c] = (char)tolower((unsigned char)v[c]);
                if (strcmp(low, "true") == 0 && strlen(v) == 4)
                    p->b = 1;
                else if (strcmp(low, "false") == 0 && strlen(v) == 5)
                    p->b = 0;
                else
                    return lfail(L, WL_ERROR_BAD_DATA, k->line,
                                 "could not parse boolean value \"%s\": must be \"true\" or "
                                 "\"false\"", v), 0;
            } else if (strcmp(t, "string") == 0) {
                if (!check_attrs(L, k, a_nv)) return 0;
                p->kind = P_STRING;
                if (!(p->str = need_attr(L, k, "value"))) return 0;
            } else if (strcmp(t, "rgb") == 0) {
                if (!check_attrs(L, k, a_nv)) return 0;
                const char *v = need_attr(L, k, "value");
                if (!v) return 0;
                p->kind = P_RGB;
                int c = parse_numbers(v, p->v, 3);
                if (c == 1) p->v[1] = p->v[2] = p->v[0];
                if (c != 1 && c != 3)
                    return lfail(L, WL_ERROR_BAD_DATA, k->line,
                                 "'rgb' tag requires one or three values (got \"%s\")", v), 0;
            } else if (strcmp(t, "spectrum") == 0) {
                /* Only the constant form maps to RGB without a spectral model. */
                if (!check_attrs(L, k, a_nv)) return 0;
                const char *v = need_attr(L, k, "value");
                if (!v) return 0;
                if (parse_numbers(v, p->v, 1) != 1)
                    return lfail(L, WL_ERROR_UNSUPPORTED, k->line,
                                 "<spectrum> with wavelength samples is not supported (only a "
                                 "single constant value)"), 0;
                p->kind = P_NUMBER;
            } else if (strcmp(t, "point") == 0 || strcmp(t, "vector") == 0) {
                if (!check_attrs(L, k, a_vec) || !xyz_attrs(L, k, 0.0, p->v)) return 0;
                p->kind = P_VEC;
            } else {
                return lfail(L, WL_ERROR_BAD_DATA, k->line, "unexpected tag <%s> in <%s>", t,
                             n->tag), 0;
            }
        }
        for (size_t j = 0; j < pl->n; j++)
            if (*p->name && strcmp(pl->p[j].name, p->name) == 0)
                return lfail(L, WL_ERROR_BAD_DATA, k->line,
                             "property \"%s\" was specified multiple times in <%s type=\"%s\">",
                             p->name, n->tag, pl->type), 0;
        pl->n++;
    }
    return 1;
}

prop *find_prop(plugin *pl, const char *name)
{
    for (size_t i = 0; i < pl->n; i++)
        if (strcmp(pl->p[i].name, name) == 0) return &pl->p[i];
    return NULL;
}

static int kind_error(loader *L, plugin *pl, prop *p, const char *want)
{
    lfail(L, WL_ERROR_BAD_DATA, p->node->line,
          "property \"%s\" of <%s type=\"%s\"> must be %s (got <%s>)", p->name, pl->node->tag,
          pl->type, want, p->node->tag);
    return 0;
}

/* Each getter leaves *out at its default when the property is absent, and returns 0 on error. */
int get_float(loader *L, plugin *pl, const char *name, double *out)
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_NUMBER && p->kind != P_INTEGER) return kind_error(L, pl, p, "a <float>");
    *out = p->v[0];
    return 1;
}

int get_int(loader *L, plugin *pl, const char *name, long *out)
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_INTEGER) return kind_error(L, pl, p, "an <integer>");
    /* (double)LONG_MAX rounds up to 2^63, so the upper bound is exclusive. */
    if (!(p->v[0] >= (double)LONG_MIN && p->v[0] < -(double)LONG_MIN))
        return lfail(L, WL_ERROR_BAD_DATA, p->node->line, "integer \"%s\" = %g of <%s type=\"%s\"> "
                     "is out of range", p->name, p->v[0], pl->node->tag, pl->type), 0;
    *out = (long)p->v[0];
    return 1;
}

int get_bool(loader *L, plugin *pl, const char *name, int *out)
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_BOOL) return kind_error(L, pl, p, "a <boolean>");
    *out = p->b;
    return 1;
}

int get_string(loader *L, plugin *pl, const char *name, const char **out)
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_STRING) return kind_error(L, pl, p, "a <string>");
    *out = p->str;
    return 1;
}

/* A colour: <rgb>, or a <float>/<spectrum> constant (Mitsuba's uniform texture). Reflectances
 * (bounded) must lie in [0, 1] as Mitsuba's srgb texture demands. */
int get_color(loader *L, plugin *pl, const char *name, int bounded, double rgb[3])
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind == P_OBJECT || p->kind == P_REF)
        return lfail(L, WL_ERROR_UNSUPPORTED, p->node->line,
                     "textures are not supported (\"%s\" of <%s type=\"%s\">): use <rgb> or "
                     "<float>", name, pl->node->tag, pl->type), 0;
    if (p->kind != P_RGB && p->kind != P_NUMBER)
        return kind_error(L, pl, p, "an <rgb> or a <float>");
    for (int c = 0; c < 3; c++) rgb[c] = p->kind == P_RGB ? p->v[c] : p->v[0];
    if (bounded && p->kind == P_RGB)
        for (int c = 0; c < 3; c++)
            if (rgb[c] < 0 || rgb[c] > 1)
                return lfail(L, WL_ERROR_BAD_DATA, p->node->line,
                             "invalid RGB reflectance \"%s\" = (%g, %g, %g): must be in [0, 1]",
                             name, rgb[0], rgb[1], rgb[2]), 0;
    return 1;
}

int get_vec(loader *L, plugin *pl, const char *name, double v[3])
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_VEC) return kind_error(L, pl, p, "a <point> or <vector>");
    memcpy(v, p->v, 3 * sizeof(double));
    return 1;
}

int get_transform(loader *L, plugin *pl, const char *name, double m[16])
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_TRANSFORM) return kind_error(L, pl, p, "a <transform>");
    memcpy(m, p->v, 16 * sizeof(double));
    return 1;
}

/* Mitsuba refuses properties a plugin never reads ("unreferenced property"): typos fail loudly. */
int check_unused(loader *L, plugin *pl)
{
    for (size_t i = 0; i < pl->n; i++)
        if (!pl->p[i].used) {
            const prop *p = &pl->p[i];
            if (p->kind == P_OBJECT || p->kind == P_REF)
                lfail(L, WL_ERROR_UNSUPPORTED, p->node->line,
                      "<%s> is not supported inside <%s type=\"%s\">", p->node->tag,
                      pl->node->tag, pl->type);
            else
                lfail(L, WL_ERROR_BAD_DATA, p->node->line,
                      "unreferenced property \"%s\" in <%s type=\"%s\"> (not a parameter of "
                      "this plugin)", p->name, pl->node->tag, pl->type);
            return 0;
        }
    return 1;
}

static int cmp_id_node(const void *pa, const void *pb)
{
    const xnode *a = *(const xnode *const *)pa, *b = *(const xnode *const *)pb;
    int c = strcmp(xattr(a, "id"), xattr(b, "id"));
    return c ? c : (a->line > b->line) - (a->line < b->line);
}

/* L->id_node is sorted by id (collect_ids), so a look-up is a binary search. */
static const xnode *find_id(loader *L, const char *id)
{
    size_t lo = 0, hi = L->nid;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        int c = strcmp(xattr(L->id_node[mid], "id"), id);
        if (c == 0) return L->id_node[mid];
        if (c < 0) lo = mid + 1;
        else hi = mid;
    }
    return NULL;
}

static int gather_ids(loader *L, const xnode *n)
{
    if (is_object_tag(n->tag) && xattr(n, "id")) {
        if (L->nid == L->capid) {
            size_t cap = L->capid ? 2 * L->capid : 16;
            const xnode **ni = realloc(L->id_node, cap * sizeof *ni);
            if (!ni) return lfail(L, WL_ERROR_OUT_OF_MEMORY, n->line, "out of memory"), 0;
            L->id_node = ni;
            L->capid = cap;
        }
        L->id_node[L->nid++] = n;
    }
    for (size_t i = 0; i < n->nkid; i++)
        if (!gather_ids(L, n->kid[i])) return 0;
    return 1;
}

/* Every object id of the document, sorted, each once (sorting keeps a file of many ids linear
 * times a logarithm rather than quadratic). */
int collect_ids(loader *L, const xnode *root)
{
    if (!gather_ids(L, root)) return 0;
    if (L->nid > 1) qsort(L->id_node, L->nid, sizeof *L->id_node, cmp_id_node);
    for (size_t i = 1; i < L->nid; i++)
        if (strcmp(xattr(L->id_node[i], "id"), xattr(L->id_node[i - 1], "id")) == 0)
            return lfail(L, WL_ERROR_BAD_DATA, L->id_node[i]->line, "<%s> has duplicate id \"%s\" "
                         "(previous was at line %u)", L->id_node[i]->tag, xattr(L->id_node[i], "id"),
                         L->id_node[i - 1]->line), 0;
    return 1;
}

/* The object a property names: nested, or through <ref>. */
const xnode *prop_object(loader *L, const prop *p, const char *want_tag)
{
    const xnode *o = p->kind == P_OBJECT ? p->node : find_id(L, p->str);
    if (!o) {
        lfail(L, WL_ERROR_BAD_DATA, p->node->line, "reference to unknown id \"%s\"", p->str);
        return NULL;
    }
    if (strcmp(o->tag, want_tag) != 0) {
        lfail(L, WL_ERROR_BAD_DATA, p->node->line, "expected a <%s>, but \"%s\" is a <%s>",
              want_tag, xattr(o, "id") ? xattr(o, "id") : "", o->tag);
        return NULL;
    }
    return o;
}
