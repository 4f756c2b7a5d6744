/* Private to lib/scene: what the pieces of the XML reader share (xml.c builds the element tree,
 * properties.c types a plugin's children, plugins.c reads the plugins, scene.c runs a load and
 * reports). Never installed; nothing outside lib/scene includes it. */
#ifndef WL_SCENE_INTERNAL_H
#define WL_SCENE_INTERNAL_H

#include <expat.h>
#include <stddef.h>
#include <stdint.h>

#include "scene/scene.h"

/* ---- lib/scene/xml.c: the element tree ------------------------------------------------------- */

typedef struct xnode {
    char *tag;
    char **attr; /* name, value, name, value, ... */
    size_t nattr;
    unsigned line;
    struct xnode *parent;
    struct xnode **kid;
    size_t nkid, capkid;
} xnode;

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

void xnode_free(xnode *n);
/* The value of attribute name of n, or NULL. */
const char *xattr(const xnode *n, const char *name);
char *xstrdup(const char *s);
/* Defines $name (the first definition wins); 0 with the error recorded on failure. */
int add_param(loader *L, const char *name, const char *value, unsigned line);
/* Reads the file at path into L->root. */
wl_result parse_file(loader *L, const char *path);

/* ---- lib/scene/scene.c: the loader's messages ------------------------------------------------ */

/* Records the load's first failure on the context as "file:line: message" (line 0: none) and
 * returns that first failure's code. */
wl_result lfail(loader *L, wl_result code, unsigned line, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;
/* Records "file:line: text" on the scene; 0 (with the error recorded) if out of memory. */
int lnote(loader *L, unsigned line, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* ---- lib/scene/properties.c: plugin properties ----------------------------------------------- */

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

/* 0 with an error if n has an attribute not in the NULL-terminated list allowed. */
int check_attrs(loader *L, const xnode *n, const char *const *allowed);
/* An element that is a plugin object (<shape>, <bsdf>, ...), as opposed to a property. */
int is_object_tag(const char *t);
void plugin_free(plugin *pl);
/* Gathers the direct children of an object element as typed properties. */
int plugin_read(loader *L, const xnode *n, plugin *pl);
prop *find_prop(plugin *pl, const char *name);
/* Each getter marks the property used, leaves *out at its default when it is absent, and
 * returns 0 on error. Reflectances (bounded) must lie in [0, 1]. */
int get_float(loader *L, plugin *pl, const char *name, double *out);
int get_int(loader *L, plugin *pl, const char *name, long *out);
int get_bool(loader *L, plugin *pl, const char *name, int *out);
int get_string(loader *L, plugin *pl, const char *name, const char **out);
int get_color(loader *L, plugin *pl, const char *name, int bounded, double rgb[3]);
int get_vec(loader *L, plugin *pl, const char *name, double v[3]);
int get_transform(loader *L, plugin *pl, const char *name, double m[16]);
/* Mitsuba refuses properties a plugin never reads: 0 with an error naming the first. */
int check_unused(loader *L, plugin *pl);
/* Every object id of the document into L->id_node, sorted; 0 on a duplicate. */
int collect_ids(loader *L, const xnode *root);
/* The object a property names (nested, or through <ref>), which must be a <want_tag>. */
const xnode *prop_object(loader *L, const prop *p, const char *want_tag);

/* ---- lib/scene/plugins.c: the plugins -------------------------------------------------------- */

/* p made absolute against the current folder. */
char *absolute_path(const char *p);
/* The document L->root read into L->s. */
wl_result read_scene(loader *L);

#endif
