/* Mitsuba 3 XML scenes: expat builds an element tree (with $name substitution and <default> applied
 * in document order, as Mitsuba's parser does), then each plugin is read with Mitsuba's defaults
 * and strictness (unknown properties are errors), into the flat world-space form of scene.h. */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <errno.h>
#include <expat.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "scene/scene.h"
#include "core/wl_internal.h"

/* ---- 4x4 matrices ---------------------------------------------------------------------------- */

void wl_mat4_identity(double m[16])
{
    for (int i = 0; i < 16; i++) m[i] = (i % 5 == 0) ? 1.0 : 0.0;
}

void wl_mat4_mul(const double a[16], const double b[16], double out[16])
{
    double t[16];
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++) {
            double s = 0;
            for (int k = 0; k < 4; k++) s += a[4 * r + k] * b[4 * k + c];
            t[4 * r + c] = s;
        }
    memcpy(out, t, sizeof t);
}

int wl_mat4_invert(const double m[16], double out[16])
{
    /* Gauss-Jordan with partial pivoting. */
    double a[4][8];
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 8; c++) a[r][c] = c < 4 ? m[4 * r + c] : (c - 4 == r);
    for (int c = 0; c < 4; c++) {
        int p = c;
        for (int r = c + 1; r < 4; r++)
            if (fabs(a[r][c]) > fabs(a[p][c])) p = r;
        if (a[p][c] == 0.0) return 0;
        for (int k = 0; k < 8; k++) {
            double t = a[c][k];
            a[c][k] = a[p][k];
            a[p][k] = t;
        }
        double inv = 1.0 / a[c][c];
        for (int k = 0; k < 8; k++) a[c][k] *= inv;
        for (int r = 0; r < 4; r++) {
            if (r == c || a[r][c] == 0.0) continue;
            double f = a[r][c];
            for (int k = 0; k < 8; k++) a[r][k] -= f * a[c][k];
        }
    }
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++) out[4 * r + c] = a[r][c + 4];
    return 1;
}

/* ---- The element tree ------------------------------------------------------------------------ */

typedef struct xnode {
    char *tag;
    char **attr; /* name, value, name, value, ... */
    size_t nattr;
    unsigned line;
    struct xnode *parent;
    struct xnode **kid;
    size_t nkid, capkid;
} xnode;

static void xnode_free(xnode *n)
{
    if (!n) return;
    for (size_t i = 0; i < n->nkid; i++) xnode_free(n->kid[i]);
    for (size_t i = 0; i < 2 * n->nattr; i++) free(n->attr[i]);
    free(n->attr);
    free(n->kid);
    free(n->tag);
    free(n);
}

static const char *xattr(const xnode *n, const char *name)
{
    for (size_t i = 0; i < n->nattr; i++)
        if (strcmp(n->attr[2 * i], name) == 0) return n->attr[2 * i + 1];
    return NULL;
}

typedef struct param {
    char *name, *value;
    size_t name_len, value_len;
} param;

/* Everything one load needs; errors are recorded on the context and stop the work. */
typedef struct loader {
    wl_context ctx;
    struct wl_scene_t *s;
    const char *file;     /* the scene path as given, for messages */
    char *dir;            /* its folder, absolute */
    XML_Parser xp;
    xnode *root, *cur;
    param *params;
    size_t nparams;       /* sorted by decreasing name length */
    size_t expanded;      /* bytes of attribute values after substitution so far */
    size_t compares;      /* parameter names compared by substitution so far */
    unsigned depth;       /* of the element being read */
    wl_result err;        /* first failure */
    double sphere_error;
    /* ids of every object element, for <ref> */
    const xnode **id_node;
    size_t nid, capid;
    /* materials already built, by the bsdf node they came from (NULL: the default) */
    const xnode **mat_node;
    int have_default;
    uint32_t default_mat;
} loader;

static wl_result lfail(loader *L, wl_result code, unsigned line, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

static wl_result lfail(loader *L, wl_result code, unsigned line, const char *fmt, ...)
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

static char *xstrdup(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

/* Replaces every "$name" by its value in one pass: at each '$' the longest parameter name that
 * follows it (Mitsuba sorts its parameter list by decreasing length so that $ab is not eaten by
 * $a); inserted values are not scanned again. Parameter values are substituted when they are
 * defined, so a document's expansion can grow geometrically (each <default> repeating the one
 * before): the result is capped per value and per file (WL_SCENE_MAX_*_BYTES), and so are the
 * name comparisons (WL_SCENE_MAX_SUBST_COMPARES). NULL with an error if a '$' names no parameter
 * or a cap is reached. */
static char *substitute(loader *L, const char *value, unsigned line)
{
    if (!strchr(value, '$')) {
        char *d = xstrdup(value);
        if (!d) lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory");
        return d;
    }
    size_t cap = strlen(value) + 1, len = 0;
    char *out = malloc(cap);
    if (!out) return lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory"), NULL;
    for (const char *q = value; *q;) {
        const char *piece = q;
        size_t plen = 1;
        if (*q == '$') {
            const param *hit = NULL;
            size_t i = 0;
            for (; i < L->nparams && !hit; i++) /* sorted by decreasing name length */
                if (strncmp(q + 1, L->params[i].name, L->params[i].name_len) == 0) hit = &L->params[i];
            /* Empty values expand to nothing, so the size caps alone do not bound this loop. */
            if ((L->compares += i + 1) > WL_SCENE_MAX_SUBST_COMPARES) {
                lfail(L, WL_ERROR_BAD_DATA, line, "$parameter substitution needs more than %u name "
                      "comparisons in this file (a parameter expansion bomb?)",
                      WL_SCENE_MAX_SUBST_COMPARES);
                free(out);
                return NULL;
            }
            if (!hit) {
                lfail(L, WL_ERROR_BAD_DATA, line, "undefined parameter in \"%.200s\" at \"%.40s\" (no "
                      "<default> and no define)", value, q);
                free(out);
                return NULL;
            }
            piece = hit->value;
            plen = hit->value_len;
            q += 1 + hit->name_len;
        } else {
            plen = strcspn(q, "$");
            q += plen;
        }
        if (len + plen >= WL_SCENE_MAX_VALUE_BYTES ||
            L->expanded + len + plen >= WL_SCENE_MAX_EXPANDED_BYTES) {
            lfail(L, WL_ERROR_BAD_DATA, line, "$parameter substitution makes %s longer than %u bytes "
                  "(a parameter expansion bomb?)", len + plen >= WL_SCENE_MAX_VALUE_BYTES ?
                  "an attribute value" : "the file's attributes", len + plen >=
                  WL_SCENE_MAX_VALUE_BYTES ? WL_SCENE_MAX_VALUE_BYTES : WL_SCENE_MAX_EXPANDED_BYTES);
            free(out);
            return NULL;
        }
        if (len + plen + 1 > cap) {
            while (len + plen + 1 > cap) cap *= 2;
            char *grown = realloc(out, cap);
            if (!grown) {
                free(out);
                return lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory"), NULL;
            }
            out = grown;
        }
        memcpy(out + len, piece, plen);
        len += plen;
    }
    out[len] = 0;
    L->expanded += len;
    return out;
}

/* Keeps L->params sorted by decreasing name length (stable), as substitute wants. */
static int add_param(loader *L, const char *name, const char *value, unsigned line)
{
    for (size_t i = 0; i < L->nparams; i++)
        if (strcmp(L->params[i].name, name) == 0) return 1; /* the first definition wins */
    if (L->nparams == WL_SCENE_MAX_PARAMS) {
        lfail(L, WL_ERROR_BAD_DATA, line, "more than %d parameters (<default> and defines)",
              WL_SCENE_MAX_PARAMS);
        return 0;
    }
    param *np = realloc(L->params, (L->nparams + 1) * sizeof *np);
    if (!np) return lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory"), 0;
    L->params = np;
    param p = {xstrdup(name), xstrdup(value), strlen(name), strlen(value)};
    if (!p.name || !p.value) {
        free(p.name);
        free(p.value);
        return lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory"), 0;
    }
    size_t at = L->nparams;
    while (at > 0 && np[at - 1].name_len < p.name_len) {
        np[at] = np[at - 1];
        at--;
    }
    np[at] = p;
    L->nparams++;
    return 1;
}

static void XMLCALL on_start(void *ud, const XML_Char *tag, const XML_Char **atts)
{
    loader *L = ud;
    if (L->err != WL_OK) return;
    unsigned line = (unsigned)XML_GetCurrentLineNumber(L->xp);
    /* Every walk of the tree recurses once per level: the depth is capped where it is built. */
    if (L->depth >= WL_SCENE_MAX_DEPTH) {
        lfail(L, WL_ERROR_BAD_DATA, line, "elements are nested more than %d deep", WL_SCENE_MAX_DEPTH);
        XML_StopParser(L->xp, XML_FALSE);
        return;
    }
    xnode *n = calloc(1, sizeof *n);
    size_t na = 0;
    while (atts[2 * na]) na++;
    if (n) {
        n->tag = xstrdup(tag);
        n->attr = calloc(2 * na + 1, sizeof(char *));
        n->line = line;
    }
    if (!n || !n->tag || !n->attr) {
        xnode_free(n);
        lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory");
        XML_StopParser(L->xp, XML_FALSE);
        return;
    }
    for (size_t i = 0; i < na; i++) {
        n->attr[2 * i] = xstrdup(atts[2 * i]);
        n->attr[2 * i + 1] = substitute(L, atts[2 * i + 1], line);
        n->nattr = i + 1;
        if (!n->attr[2 * i] || !n->attr[2 * i + 1]) {
            xnode_free(n);
            lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory");
            XML_StopParser(L->xp, XML_FALSE);
            return;
        }
    }
    if (strcmp(tag, "default") == 0) {
        const char *name = xattr(n, "name"), *value = xattr(n, "value");
        if (!name || !*name || !value) {
            xnode_free(n);
            lfail(L, WL_ERROR_BAD_DATA, line, "<default> needs a nonempty name and a value");
            XML_StopParser(L->xp, XML_FALSE);
            return;
        }
        if (!add_param(L, name, value, line)) {
            xnode_free(n);
            lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory");
            XML_StopParser(L->xp, XML_FALSE);
            return;
        }
    }
    n->parent = L->cur;
    if (!L->cur) {
        L->root = n;
    } else {
        xnode *p = L->cur;
        if (p->nkid == p->capkid) {
            size_t cap = p->capkid ? 2 * p->capkid : 4;
            xnode **k = realloc(p->kid, cap * sizeof *k);
            if (!k) {
                xnode_free(n);
                lfail(L, WL_ERROR_OUT_OF_MEMORY, line, "out of memory");
                XML_StopParser(L->xp, XML_FALSE);
                return;
            }
            p->kid = k;
            p->capkid = cap;
        }
        p->kid[p->nkid++] = n;
    }
    L->cur = n;
    L->depth++;
}

static void XMLCALL on_end(void *ud, const XML_Char *tag)
{
    loader *L = ud;
    (void)tag;
    if (L->err != WL_OK || !L->cur) return;
    L->cur = L->cur->parent;
    L->depth--;
}

static void XMLCALL on_text(void *ud, const XML_Char *s, int len)
{
    loader *L = ud;
    if (L->err != WL_OK) return;
    for (int i = 0; i < len; i++)
        if (!isspace((unsigned char)s[i])) {
            /* Mitsuba (pugixml) rejects text content too. */
            lfail(L, WL_ERROR_BAD_DATA, (unsigned)XML_GetCurrentLineNumber(L->xp),
                  "unexpected text content in <%s>", L->cur ? L->cur->tag : "document");
            XML_StopParser(L->xp, XML_FALSE);
            return;
        }
}

static wl_result parse_file(loader *L, const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return lfail(L, WL_ERROR_IO, 0, "cannot open scene file: %s", strerror(errno));
    L->xp = XML_ParserCreate(NULL);
    if (!L->xp) {
        fclose(f);
        return lfail(L, WL_ERROR_OUT_OF_MEMORY, 0, "cannot create an XML parser");
    }
    XML_SetUserData(L->xp, L);
    XML_SetElementHandler(L->xp, on_start, on_end);
    XML_SetCharacterDataHandler(L->xp, on_text);
    char buf[65536];
    for (;;) {
        size_t n = fread(buf, 1, sizeof buf, f);
        int last = n < sizeof buf;
        if (last && ferror(f)) {
            lfail(L, WL_ERROR_IO, 0, "read error: %s", strerror(errno));
            break;
        }
        if (XML_Parse(L->xp, buf, (int)n, last) == XML_STATUS_ERROR) {
            if (L->err == WL_OK)
                lfail(L, WL_ERROR_BAD_DATA, (unsigned)XML_GetCurrentLineNumber(L->xp),
                      "malformed XML: %s", XML_ErrorString(XML_GetErrorCode(L->xp)));
            break;
        }
        if (last) break;
    }
    fclose(f);
    XML_ParserFree(L->xp);
    L->xp = NULL;
    if (L->err == WL_OK && !L->root) lfail(L, WL_ERROR_BAD_DATA, 0, "the file has no elements");
    return L->err;
}

/* ---- Notes ------------------------------------------------------------------------------------ */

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

/* Records "file:line: text" on the scene; 0 (with the error recorded) if out of memory. */
static int lnote(loader *L, unsigned line, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

static int lnote(loader *L, unsigned line, const char *fmt, ...)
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

static int check_attrs(loader *L, const xnode *n, const char *const *allowed)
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

/* ---- Transforms ------------------------------------------------------------------------------- */

static void mat_translate(const double v[3], double m[16])
{
    wl_mat4_identity(m);
    m[3] = v[0];
    m[7] = v[1];
    m[11] = v[2];
}

static void mat_scale(const double v[3], double m[16])
{
    wl_mat4_identity(m);
    m[0] = v[0];
    m[5] = v[1];
    m[10] = v[2];
}

/* drjit's rotate(axis, angle): Rodrigues' formula with the axis used as given (not normalised). */
static void mat_rotate(const double a[3], double degrees, double m[16])
{
    double th = degrees * (WL_PI / 180.0), s = sin(th), c = cos(th), cm = 1.0 - c;
    double x = a[0], y = a[1], z = a[2];
    wl_mat4_identity(m);
    m[0] = x * x * cm + c;
    m[1] = x * y * cm - z * s;
    m[2] = x * z * cm + y * s;
    m[4] = y * x * cm + z * s;
    m[5] = y * y * cm + c;
    m[6] = y * z * cm - x * s;
    m[8] = z * x * cm - y * s;
    m[9] = z * y * cm + x * s;
    m[10] = z * z * cm + c;
}

static void normalize3(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= l;
    v[1] /= l;
    v[2] /= l;
}

static void cross3(const double a[3], const double b[3], double o[3])
{
    double t[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    memcpy(o, t, sizeof t);
}

/* Mitsuba's coordinate_system (Duff et al. 2017): the first tangent, used when lookat has no up. */
static void coordinate_s(const double n[3], double s[3])
{
    double sign = copysign(1.0, n[2]), a = -1.0 / (sign + n[2]), b = n[0] * n[1] * a;
    s[0] = copysign(1.0, n[2]) * n[0] * n[0] * a + 1.0;
    s[1] = copysign(1.0, n[2]) * b;
    s[2] = -copysign(1.0, n[2]) * n[0];
}

/* Transform4f::look_at: columns left = normalize(up x dir), new_up = dir x left, dir, origin. */
static int mat_lookat(const double o[3], const double t[3], const double up_in[3], double m[16])
{
    double dir[3] = {t[0] - o[0], t[1] - o[1], t[2] - o[2]}, up[3], left[3], nup[3];
    normalize3(dir);
    memcpy(up, up_in, sizeof up);
    if (up[0] == 0 && up[1] == 0 && up[2] == 0) coordinate_s(dir, up);
    cross3(up, dir, left);
    normalize3(left);
    cross3(dir, left, nup);
    wl_mat4_identity(m);
    for (int r = 0; r < 3; r++) {
        m[4 * r + 0] = left[r];
        m[4 * r + 1] = nup[r];
        m[4 * r + 2] = dir[r];
        m[4 * r + 3] = o[r];
    }
    for (int i = 0; i < 16; i++)
        if (!isfinite(m[i])) return 0;
    return 1;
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
            mat_translate(v, t);
        } else if (strcmp(op->tag, "scale") == 0) {
            if (!check_attrs(L, op, a_xyz) || !xyz_attrs(L, op, 1.0, v)) return 0;
            mat_scale(v, t);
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
            mat_rotate(v, angle, t);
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
            if (!mat_lookat(o, tg, up, t))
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

typedef enum pkind { P_NUMBER, P_INTEGER, P_BOOL, P_STRING, P_RGB, P_VEC, P_TRANSFORM, P_OBJECT,
                     P_REF } pkind;

typedef struct prop {
    const char *name;    /* "" for unnamed nested objects */
    pkind kind;
    double v[16];
    int b;
    const char *str;     /* string value, or ref id */
    const xnode *node;
    int used;
} prop;

typedef struct plugin {
    const xnode *node;
    const char *type;
    prop *p;
    size_t n;
} plugin;

static int is_object_tag(const char *t)
{
    static const char *const tags[] = {"sensor", "film", "sampler", "rfilter", "shape", "bsdf",
                                       "emitter", "integrator", "texture", "medium", "phase",
                                       "volume", NULL};
    for (const char *const *p = tags; *p; p++)
        if (strcmp(*p, t) == 0) return 1;
    return 0;
}

static void plugin_free(plugin *pl) { free(pl->p); }

/* Gathers the direct children of an object element as typed properties. */
static int plugin_read(loader *L, const xnode *n, plugin *pl)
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

static prop *find_prop(plugin *pl, const char *name)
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
static int get_float(loader *L, plugin *pl, const char *name, double *out)
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_NUMBER && p->kind != P_INTEGER) return kind_error(L, pl, p, "a <float>");
    *out = p->v[0];
    return 1;
}

static int get_int(loader *L, plugin *pl, const char *name, long *out)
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

static int get_bool(loader *L, plugin *pl, const char *name, int *out)
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_BOOL) return kind_error(L, pl, p, "a <boolean>");
    *out = p->b;
    return 1;
}

static int get_string(loader *L, plugin *pl, const char *name, const char **out)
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
static int get_color(loader *L, plugin *pl, const char *name, int bounded, double rgb[3])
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

static int get_vec(loader *L, plugin *pl, const char *name, double v[3])
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_VEC) return kind_error(L, pl, p, "a <point> or <vector>");
    memcpy(v, p->v, 3 * sizeof(double));
    return 1;
}

static int get_transform(loader *L, plugin *pl, const char *name, double m[16])
{
    prop *p = find_prop(pl, name);
    if (!p) return 1;
    p->used = 1;
    if (p->kind != P_TRANSFORM) return kind_error(L, pl, p, "a <transform>");
    memcpy(m, p->v, 16 * sizeof(double));
    return 1;
}

/* Mitsuba refuses properties a plugin never reads ("unreferenced property"): typos fail loudly. */
static int check_unused(loader *L, plugin *pl)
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
static int collect_ids(loader *L, const xnode *root)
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
static const xnode *prop_object(loader *L, const prop *p, const char *want_tag)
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

static char *absolute_path(const char *p)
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
        mat_translate(center, t);
        mat_scale(sv, sc);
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

static wl_result read_scene(loader *L)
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
