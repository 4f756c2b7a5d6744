/* Reading a Mitsuba 3 XML file through expat into the element tree: $name substitution and
 * <default> applied in document order, as Mitsuba's parser does, with the limits of scene.h on
 * nesting, parameters and expansion checked while the tree is built. */
#define _POSIX_C_SOURCE 200809L
#include <ctype.h>
#include <errno.h>
#include <expat.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"
#include "core/wl_internal.h"

/* ---- The element tree ------------------------------------------------------------------------ */

void xnode_free(xnode *n)
{
    if (!n) return;
    for (size_t i = 0; i < n->nkid; i++) xnode_free(n->kid[i]);
    for (size_t i = 0; i < 2 * n->nattr; i++) free(n->attr[i]);
    free(n->attr);
    free(n->kid);
    free(n->tag);
    free(n);
}

const char *xattr(const xnode *n, const char *name)
{
    for (size_t i = 0; i < n->nattr; i++)
        if (strcmp(n->attr[2 * i], name) == 0) return n->attr[2 * i + 1];
    return NULL;
}

char *xstrdup(const char *s)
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
int add_param(loader *L, const char *name, const char *value, unsigned line)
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

wl_result parse_file(loader *L, const char *path)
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
