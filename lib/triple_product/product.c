/* The triple product B = sum_ijk C_ijk L_i V_j R_k in time linear in the retained terms: the
 * double-precision host walk (the scalar reference) and the launch of its float twin,
 * kernels/triple_product/triple.cl. Both merge the three key-sorted lists in quadtree preorder
 * and carry each function's parent sum (its mean over the current square from coarser terms) on
 * a stack of ancestors; docs/TRIPLE.md derives the node formula. */
#include <math.h>
#include <string.h>

#include "triple_product/triple.h"

/* Depths run 0 (the scaling function) to log2 n (band size n/2): at most log2 WL_CUBE_MAX + 1
 * ancestors on the stack. */
#define STACK_MAX WL_TRIPLE_STACK

typedef struct ref_node {
    unsigned face, depth;
    uint32_t morton;
    double p[3];    /* parent sums of L, V, R at this square */
    double pa[3];   /* the same of |coefficients|: the scale of p's rounding */
    double c[3][3]; /* coefficients of L, V, R by type (the scaling value in [f][0] at depth 0) */
} ref_node;

/* The walk's next node: the smallest key left in the `count` lists, with every list's terms at
 * that square gathered into q by type; 0 when all lists are done. */
static int next_node(const wl_triple_sparse *const *fn, size_t *at, int count, ref_node *q,
                     uint64_t *terms)
{
    uint32_t kmin = UINT32_MAX;
    for (int f = 0; f < count; f++)
        if (at[f] < fn[f]->count && fn[f]->key[at[f]] < kmin) kmin = fn[f]->key[at[f]];
    if (kmin == UINT32_MAX) return 0;
    uint32_t node = kmin >> WL_TRIPLE_KEY_NODE_SHIFT;
    memset(q, 0, sizeof *q);
    q->face = kmin >> WL_TRIPLE_KEY_FACE_SHIFT;
    q->morton = (kmin >> WL_TRIPLE_KEY_MORTON_SHIFT) & WL_TRIPLE_KEY_MORTON_MASK;
    q->depth = node & WL_TRIPLE_KEY_DEPTH_MASK;
    for (int f = 0; f < count; f++)
        while (at[f] < fn[f]->count && (fn[f]->key[at[f]] >> WL_TRIPLE_KEY_NODE_SHIFT) == node) {
            unsigned t = fn[f]->key[at[f]] & WL_TRIPLE_KEY_TYPE_MASK;
            if (t < 3) q->c[f][t] = fn[f]->value[at[f]];
            at[f]++;
            (*terms)++;
        }
    return 1;
}

/* The stack's depth once what does not contain q is popped (preorder: it contains nothing later
 * either), so that the top, if any, is q's nearest ancestor present. */
static unsigned pop_to_ancestor(const ref_node *stack, unsigned sp, const ref_node *q,
                                unsigned logn, uint64_t *pops)
{
    while (sp > 0) {
        const ref_node *a = &stack[sp - 1];
        if (a->face == q->face && a->depth < q->depth) {
            if (a->depth == 0) break;
            unsigned ls = logn - (a->depth - 1); /* log2 of a's side */
            if ((q->morton >> (2 * ls)) == (a->morton >> (2 * ls))) break;
        }
        sp--;
        (*pops)++;
    }
    return sp;
}

/* q's parent sums (p, and pa of |coefficients|) for the first `count` functions, from its
 * nearest ancestor a (NULL: none, and they stay 0). */
static void parent_sums(ref_node *q, const ref_node *a, int count, unsigned n, unsigned logn)
{
    if (!a) return;
    if (a->depth == 0) {
        for (int f = 0; f < count; f++) {
            q->p[f] = a->c[f][0] / n;
            q->pa[f] = fabs(q->p[f]);
        }
        return;
    }
    unsigned ls = logn - (a->depth - 1);
    unsigned qx = (q->morton >> (2 * (ls - 1))) & 1u;
    unsigned qy = (q->morton >> (2 * (ls - 1) + 1)) & 1u;
    double inv = 1.0 / (double)(1u << ls);
    for (int f = 0; f < count; f++) {
        double s = 0.0, sa = 0.0;
        for (unsigned t = 0; t < 3; t++) {
            s += wl_triple_quadrant_sign(t, qy, qx) * a->c[f][t];
            sa += fabs(a->c[f][t]);
        }
        q->p[f] = a->p[f] + s * inv;
        q->pa[f] = a->pa[f] + sa * inv;
    }
}

double wl_triple_product_ref(unsigned n, const wl_triple_sparse *l, const wl_triple_sparse *v,
                             const wl_triple_sparse *r, wl_triple_stats *stats)
{
    const wl_triple_sparse *const fn[3] = {l, v, r};
    size_t at[3] = {0, 0, 0};
    unsigned logn = wl_log2u(n);
    ref_node stack[STACK_MAX];
    unsigned sp = 0;
    double b = 0.0, abs_sum = 0.0;
    uint64_t nodes = 0, terms = 0, pops = 0;
    ref_node q;
    while (next_node(fn, at, 3, &q, &terms)) {
        nodes++;
        if (q.depth > logn) continue; /* not a coefficient of this cube size (as the kernel) */
        sp = pop_to_ancestor(stack, sp, &q, logn, &pops);
        parent_sums(&q, sp > 0 ? &stack[sp - 1] : NULL, 3, n, logn);
        const double(*c)[3] = q.c;
        if (q.depth == 0) { /* (a) */
            double term = c[0][0] * c[1][0] * c[2][0] / n;
            b += term;
            abs_sum += fabs(term);
        } else {
            double inv = 1.0 / (double)(n >> (q.depth - 1));
            /* (b): the six orders of H, V, D over L, V, R */
            double tb = (c[0][0] * (c[1][1] * c[2][2] + c[1][2] * c[2][1]) +
                         c[0][1] * (c[1][0] * c[2][2] + c[1][2] * c[2][0]) +
                         c[0][2] * (c[1][0] * c[2][1] + c[1][1] * c[2][0])) * inv;
            double ab = (fabs(c[0][0]) * (fabs(c[1][1] * c[2][2]) + fabs(c[1][2] * c[2][1])) +
                         fabs(c[0][1]) * (fabs(c[1][0] * c[2][2]) + fabs(c[1][2] * c[2][0])) +
                         fabs(c[0][2]) * (fabs(c[1][0] * c[2][1]) + fabs(c[1][1] * c[2][0]))) * inv;
            /* (c): two identical functions here, the third's parent sum */
            double tc = 0.0, ac = 0.0;
            for (int t = 0; t < 3; t++) {
                double x = c[0][t] * c[1][t] * q.p[2], y = c[0][t] * c[2][t] * q.p[1],
                       z = c[1][t] * c[2][t] * q.p[0];
                tc += x + y + z;
                ac += fabs(c[0][t] * c[1][t]) * q.pa[2] + fabs(c[0][t] * c[2][t]) * q.pa[1] +
                      fabs(c[1][t] * c[2][t]) * q.pa[0];
            }
            b += tb + tc;
            abs_sum += ab + ac;
        }
        if (sp < STACK_MAX) stack[sp++] = q;
    }
    if (stats) {
        stats->nodes = nodes;
        stats->terms = terms;
        stats->pops = pops;
        stats->updates = 0;
        stats->abs_sum = abs_sum;
    }
    return b;
}

void wl_triple_weights_ref(unsigned n, const wl_triple_sparse *l, const wl_triple_sparse *r,
                           double *w, wl_triple_stats *stats)
{
    const wl_triple_sparse *const fn[2] = {l, r};
    size_t at[2] = {0, 0};
    unsigned logn = wl_log2u(n);
    size_t nn = (size_t)n * n;
    memset(w, 0, WL_FACES * nn * sizeof *w);
    ref_node stack[STACK_MAX];
    unsigned sp = 0;
    uint64_t nodes = 0, terms = 0, pops = 0, updates = 0;
    ref_node q;
    while (next_node(fn, at, 2, &q, &terms)) {
        nodes++;
        if (q.depth > logn || q.face >= WL_FACES) continue;
        sp = pop_to_ancestor(stack, sp, &q, logn, &pops);
        parent_sums(&q, sp > 0 ? &stack[sp - 1] : NULL, 2, n, logn); /* p[0] of L, p[1] of R */
        const double *L = q.c[0], *R = q.c[1];
        double *wf = w + q.face * nn;
        if (q.depth == 0) {
            wf[0] += L[0] * R[0] / n; /* (a) */
        } else {
            unsigned h = 1u << (q.depth - 1), side = n / h;
            unsigned row0, col0; /* the square's top-left texel, from the Morton code */
            wl_triple_morton_split(q.morton, logn, &row0, &col0);
            unsigned y = row0 / side, x = col0 / side;
            size_t ih = (size_t)y * n + x + h, iv = (size_t)(y + h) * n + x,
                   id = (size_t)(y + h) * n + x + h;
            double inv = 1.0 / side;
            /* (b): the other two types of this square */
            wf[ih] += (L[1] * R[2] + L[2] * R[1]) * inv;
            wf[iv] += (L[0] * R[2] + L[2] * R[0]) * inv;
            wf[id] += (L[0] * R[1] + L[1] * R[0]) * inv;
            /* (c), W's function one of the identical pair: the other's parent sum */
            wf[ih] += L[0] * q.p[1] + R[0] * q.p[0];
            wf[iv] += L[1] * q.p[1] + R[1] * q.p[0];
            wf[id] += L[2] * q.p[1] + R[2] * q.p[0];
            /* (c), W's function the coarser third: every ancestor, present or not */
            double d = L[0] * R[0] + L[1] * R[1] + L[2] * R[2];
            if (d != 0.0) {
                wf[0] += d / n;
                for (unsigned g = 1; g < h; g <<= 1) {
                    unsigned gs = n / g, gy = row0 / gs, gx = col0 / gs;
                    unsigned qy = (row0 % gs) >= gs / 2, qx = (col0 % gs) >= gs / 2;
                    double dv = d / gs;
                    size_t sq = (size_t)gy * n + gx;
                    wf[sq + g] += wl_triple_quadrant_sign(WL_TRIPLE_H, qy, qx) * dv;
                    wf[sq + (size_t)g * n] += wl_triple_quadrant_sign(WL_TRIPLE_V, qy, qx) * dv;
                    wf[sq + (size_t)g * n + g] += wl_triple_quadrant_sign(WL_TRIPLE_D, qy, qx) * dv;
                    updates += 3;
                }
                updates++;
            }
        }
        if (sp < STACK_MAX) stack[sp++] = q;
    }
    if (stats) {
        stats->nodes = nodes;
        stats->terms = terms;
        stats->pops = pops;
        stats->updates = updates;
        stats->abs_sum = 0.0;
    }
}

void wl_triple_fold_solid_angle(unsigned n, double *texels)
{
    size_t t = 0;
    for (unsigned f = 0; f < WL_FACES; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++, t++) texels[t] *= wl_cube_texel_solid_angle(n, i, j);
}

static wl_result check_mem(wl_context ctx, const char *fn, const char *what, cl_mem m,
                           size_t count, size_t elem)
{
    if (count == 0) return WL_OK;
    if (!m) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: %s buffer is NULL", fn, what);
    size_t have = wl_mem_size(m);
    if (count > SIZE_MAX / elem || have < count * elem)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "%s: %s buffer holds %zu bytes, %zu entries need %zu", fn, what, have,
                       count, count * elem);
    return WL_OK;
}

/* The checks both launches begin with; *none: no vertices, nothing to launch. */
static wl_result check_args(wl_context ctx, const char *fn, const wl_triple_device_args *a,
                            int *none)
{
    *none = 0;
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "%s: ctx is NULL", fn);
    if (!a) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: args is NULL", fn);
    WL_CHECK(wl_check_cube_size(ctx, a->n));
    if (a->vertices == 0) {
        *none = 1;
        return WL_OK;
    }
    if (a->slices == 0)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "%s: %zu vertices but no BRDF slice", fn,
                       a->vertices);
    return WL_OK;
}

/* The per-vertex buffers both launches read or write. */
static wl_result check_vertex_buffers(wl_context ctx, const char *fn,
                                      const wl_triple_device_args *a)
{
    WL_CHECK(check_mem(ctx, fn, "vis_offset", a->vis_offset, a->vertices + 1, sizeof(cl_uint)));
    WL_CHECK(check_mem(ctx, fn, "vertex_slice", a->vertex_slice, a->vertices, sizeof(cl_uint)));
    return check_mem(ctx, fn, "out", a->out, a->vertices, sizeof(cl_float));
}

wl_result wl_triple_product_mem(wl_context ctx, const wl_triple_device_args *a)
{
    static const char fn[] = "wl_triple_product";
    int none;
    WL_CHECK(check_args(ctx, fn, a, &none));
    if (none) return WL_OK;
    if (a->vertices >= UINT32_MAX || a->slices >= UINT32_MAX || a->light_count >= UINT32_MAX)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED,
                       "%s: %zu vertices, %zu slices or %zu lighting terms exceed 32-bit indices",
                       fn, a->vertices, a->slices, a->light_count);
    WL_CHECK(check_mem(ctx, fn, "light_key", a->light_key, a->light_count, sizeof(cl_uint)));
    WL_CHECK(check_mem(ctx, fn, "light_value", a->light_value, a->light_count, sizeof(cl_float)));
    WL_CHECK(check_mem(ctx, fn, "slice_offset", a->slice_offset, a->slices + 1, sizeof(cl_uint)));
    WL_CHECK(check_vertex_buffers(ctx, fn, a));
    /* The term lists' lengths bound every offset the kernel follows (it clamps to them). */
    size_t slice_terms = a->slice_key ? wl_mem_size(a->slice_key) / sizeof(cl_uint) : 0;
    size_t vis_terms = a->vis_key ? wl_mem_size(a->vis_key) / sizeof(cl_uint) : 0;
    WL_CHECK(check_mem(ctx, fn, "slice_value", a->slice_value, slice_terms, sizeof(cl_float)));
    WL_CHECK(check_mem(ctx, fn, "vis_value", a->vis_value, vis_terms, sizeof(cl_float)));
    if (slice_terms >= UINT32_MAX || vis_terms >= UINT32_MAX)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED, "%s: term lists exceed 32-bit offsets", fn);

    cl_kernel k;
    static const char name[] = "wl_triple_product";
    WL_CHECK(wl_get_kernel(ctx, "triple", name, &k));
    cl_uint n = a->n, logn = wl_log2u(a->n), nv = (cl_uint)a->vertices, ns = (cl_uint)a->slices,
            nl = (cl_uint)a->light_count, st = (cl_uint)slice_terms, vt = (cl_uint)vis_terms;
    /* OpenCL refuses NULL for a __global argument's cl_mem only on some platforms; an empty list
     * is passed as the out buffer, which the kernel never reads for it (count 0). */
    cl_mem lk = a->light_count ? a->light_key : a->out, lv = a->light_count ? a->light_value : a->out;
    cl_mem sk = slice_terms ? a->slice_key : a->out, sv = slice_terms ? a->slice_value : a->out;
    cl_mem vk = vis_terms ? a->vis_key : a->out, vv = vis_terms ? a->vis_value : a->out;
    WL_CHECK(wl_set_args(ctx, k, name, 17, sizeof n, &n, sizeof logn, &logn, sizeof nv, &nv,
                         sizeof ns, &ns, sizeof nl, &nl, sizeof st, &st, sizeof vt, &vt,
                         sizeof(cl_mem), &lk, sizeof(cl_mem), &lv, sizeof(cl_mem), &a->slice_offset,
                         sizeof(cl_mem), &sk, sizeof(cl_mem), &sv, sizeof(cl_mem), &a->vis_offset,
                         sizeof(cl_mem), &vk, sizeof(cl_mem), &vv, sizeof(cl_mem), &a->vertex_slice,
                         sizeof(cl_mem), &a->out));
    return wl_launch_1d(ctx, k, a->vertices, 0);
}

wl_result wl_triple_dot_mem(wl_context ctx, const wl_triple_device_args *a, cl_mem weights)
{
    static const char fn[] = "wl_triple_dot";
    int none;
    WL_CHECK(check_args(ctx, fn, a, &none));
    if (none) return WL_OK;
    size_t per = (size_t)WL_FACES * a->n * a->n;
    if (a->vertices >= UINT32_MAX || a->slices > SIZE_MAX / per / sizeof(float))
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED, "%s: %zu vertices or %zu slices too many", fn,
                       a->vertices, a->slices);
    WL_CHECK(check_mem(ctx, fn, "weights", weights, a->slices * per, sizeof(cl_float)));
    WL_CHECK(check_vertex_buffers(ctx, fn, a));
    size_t vis_terms = a->vis_key ? wl_mem_size(a->vis_key) / sizeof(cl_uint) : 0;
    WL_CHECK(check_mem(ctx, fn, "vis_value", a->vis_value, vis_terms, sizeof(cl_float)));
    if (vis_terms >= UINT32_MAX)
        return wl_fail(ctx, WL_ERROR_UNSUPPORTED, "%s: term lists exceed 32-bit offsets", fn);
    cl_kernel k;
    WL_CHECK(wl_get_kernel(ctx, "triple", fn, &k));
    cl_uint n = a->n, logn = wl_log2u(a->n), nv = (cl_uint)a->vertices, ns = (cl_uint)a->slices,
            vt = (cl_uint)vis_terms, indexed = a->vis_indexed != 0;
    cl_mem vk = vis_terms ? a->vis_key : a->out, vv = vis_terms ? a->vis_value : a->out;
    WL_CHECK(wl_set_args(ctx, k, fn, 12, sizeof n, &n, sizeof logn, &logn, sizeof nv, &nv,
                         sizeof ns, &ns, sizeof vt, &vt, sizeof indexed, &indexed,
                         sizeof(cl_mem), &a->vis_offset,
                         sizeof(cl_mem), &vk, sizeof(cl_mem), &vv, sizeof(cl_mem), &a->vertex_slice,
                         sizeof(cl_mem), &weights, sizeof(cl_mem), &a->out));
    return wl_launch_1d(ctx, k, a->vertices, 0);
}
