/* The per-vertex triple product B = sum_ijk C_ijk L_i V_j R_k (Ng, Ramamoorthi, Hanrahan 2004) in
 * the cube's Haar basis, one work-item per vertex: a merge of the frame's lighting, the vertex's
 * BRDF slice and its visibility, each sorted by quadtree key (lib/triple_product/triple.h), with
 * the three parent sums carried on a stack of ancestors. The float twin of
 * wl_triple_product_ref (lib/triple_product/product.c); docs/TRIPLE.md derives it. */

#define WL_TRIPLE_END 0xffffffffu
/* The fields of a node id (key >> WL_TRIPLE_KEY_NODE_SHIFT). */
#define WL_TRIPLE_NODE_FACE_SHIFT (WL_TRIPLE_KEY_FACE_SHIFT - WL_TRIPLE_KEY_NODE_SHIFT)
#define WL_TRIPLE_NODE_MORTON_SHIFT (WL_TRIPLE_KEY_MORTON_SHIFT - WL_TRIPLE_KEY_NODE_SHIFT)

/* Reads the terms of list [*at, end) that belong to node into x0..x2 (H, V, D or the scaling
 * value in x0); advances *at and *head (the next key, WL_TRIPLE_END past the end). */
#define WL_TRIPLE_TAKE(keys, values, at, end, head, node, x0, x1, x2)                     \
    while (at < end && (head >> WL_TRIPLE_KEY_NODE_SHIFT) == node) {                      \
        uint t_ = head & WL_TRIPLE_KEY_TYPE_MASK;                                         \
        float v_ = values[at];                                                            \
        x0 = t_ == 0 ? v_ : x0;                                                           \
        x1 = t_ == 1 ? v_ : x1;                                                           \
        x2 = t_ == 2 ? v_ : x2;                                                           \
        at++;                                                                             \
        head = at < end ? keys[at] : WL_TRIPLE_END;                                       \
    }

__kernel void wl_triple_product(uint n, uint logn, uint vertices, uint slices, uint light_count,
                                uint slice_terms, uint vis_terms,
                                __global const uint *light_key, __global const float *light_value,
                                __global const uint *slice_offset,
                                __global const uint *slice_key, __global const float *slice_value,
                                __global const uint *vis_offset,
                                __global const uint *vis_key, __global const float *vis_value,
                                __global const uint *vertex_slice, __global float *out)
{
    uint v = get_global_id(0);
    if (v >= vertices) return;
    uint s = vertex_slice[v];
    uint at[3], end[3];
    at[0] = 0;
    end[0] = light_count;
    /* Offsets are clamped to the lists, so a bad table reads less, never outside. */
    if (s < slices) {
        at[2] = min(slice_offset[s], slice_terms);
        end[2] = clamp(slice_offset[s + 1], at[2], slice_terms);
    } else {
        at[2] = end[2] = 0;
    }
    at[1] = min(vis_offset[v], vis_terms);
    end[1] = clamp(vis_offset[v + 1], at[1], vis_terms);

    /* The stack of ancestors present: node id (key >> WL_TRIPLE_KEY_NODE_SHIFT), parent sums and
     * coefficients of L, V and R (a root keeps its scaling value in the H slot and 0 elsewhere). */
    uint st_node[WL_TRIPLE_STACK];
    float4 st_p[WL_TRIPLE_STACK];  /* P_L, P_V, P_R */
    float4 st_h[WL_TRIPLE_STACK], st_v[WL_TRIPLE_STACK], st_d[WL_TRIPLE_STACK];
    uint sp = 0;
    float b = 0.0f;
    float inv_n = 1.0f / (float)n;
    uint al = at[0], el = end[0], av = at[1], ev = end[1], ar = at[2], er = end[2];
    uint kl = al < el ? light_key[al] : WL_TRIPLE_END;
    uint kv = av < ev ? vis_key[av] : WL_TRIPLE_END;
    uint kr = ar < er ? slice_key[ar] : WL_TRIPLE_END;
    for (;;) {
        uint kmin = min(min(kl, kv), kr);
        if (kmin == WL_TRIPLE_END) break;
        uint node = kmin >> WL_TRIPLE_KEY_NODE_SHIFT;
        float lh = 0.0f, lv = 0.0f, ld = 0.0f, vh = 0.0f, vv = 0.0f, vd = 0.0f, rh = 0.0f,
              rv = 0.0f, rd = 0.0f;
        WL_TRIPLE_TAKE(light_key, light_value, al, el, kl, node, lh, lv, ld);
        WL_TRIPLE_TAKE(vis_key, vis_value, av, ev, kv, node, vh, vv, vd);
        WL_TRIPLE_TAKE(slice_key, slice_value, ar, er, kr, node, rh, rv, rd);
        uint face = node >> WL_TRIPLE_NODE_FACE_SHIFT, depth = node & WL_TRIPLE_KEY_DEPTH_MASK;
        uint morton = (node >> WL_TRIPLE_NODE_MORTON_SHIFT) & WL_TRIPLE_KEY_MORTON_MASK;
        if (depth > logn) continue; /* not a coefficient of this cube size */
        float4 p = (float4)(0.0f);
        while (sp > 0) {
            uint a = st_node[sp - 1];
            uint adepth = a & WL_TRIPLE_KEY_DEPTH_MASK;
            if ((a >> WL_TRIPLE_NODE_FACE_SHIFT) == face && adepth < depth) {
                if (adepth == 0) {
                    p = st_h[sp - 1] * inv_n;
                    break;
                }
                uint ls = logn - (adepth - 1);
                uint am = (a >> WL_TRIPLE_NODE_MORTON_SHIFT) & WL_TRIPLE_KEY_MORTON_MASK;
                if ((morton >> (2 * ls)) == (am >> (2 * ls))) {
                    uint qx = (morton >> (2 * (ls - 1))) & 1u;
                    uint qy = (morton >> (2 * (ls - 1) + 1)) & 1u;
                    float inv = 1.0f / (float)(1u << ls);
                    float sh = qx ? -inv : inv, sv = qy ? -inv : inv, sd = qx == qy ? inv : -inv;
                    p = st_p[sp - 1] + sh * st_h[sp - 1] + sv * st_v[sp - 1] + sd * st_d[sp - 1];
                    break;
                }
            }
            sp--;
        }
        if (depth == 0) {
            b += lh * vh * rh * inv_n;
        } else {
            float inv = 1.0f / (float)(n >> (depth - 1));
            float tb = (lh * (vv * rd + vd * rv) + lv * (vh * rd + vd * rh) +
                        ld * (vh * rv + vv * rh)) * inv;
            float tc = (lh * vh + lv * vv + ld * vd) * p.z + (lh * rh + lv * rv + ld * rd) * p.y +
                       (vh * rh + vv * rv + vd * rd) * p.x;
            b += tb + tc;
        }
        if (sp < WL_TRIPLE_STACK) {
            st_node[sp] = node;
            st_p[sp] = p;
            st_h[sp] = (float4)(lh, vh, rh, 0.0f);
            st_v[sp] = (float4)(lv, vv, rv, 0.0f);
            st_d[sp] = (float4)(ld, vd, rd, 0.0f);
            sp++;
        }
    }
    out[v] = b;
}

/* Morton decode: the even bits of m, compacted. */
static uint wl_triple_compact(uint m)
{
    m &= 0x55555555u;
    m = (m | (m >> 1)) & 0x33333333u;
    m = (m | (m >> 2)) & 0x0f0f0f0fu;
    m = (m | (m >> 4)) & 0x00ff00ffu;
    m = (m | (m >> 8)) & 0x0000ffffu;
    return m;
}

/* The dot form (docs/TRIPLE.md): B = sum_j V_j W_j with W = Haar(L R) of the vertex's slice,
 * weights[s 6 n^2 + index], built once per frame and slice (wl_triple_weights_ref). One
 * work-item per vertex streams its visibility and gathers W; keys are decoded into indices
 * (a key of a face, depth or type out of range is skipped), or with indexed != 0 vis_key holds
 * coefficient indices (one past the cube is skipped). */
__kernel void wl_triple_dot(uint n, uint logn, uint vertices, uint slices, uint vis_terms,
                            uint indexed,
                            __global const uint *vis_offset, __global const uint *vis_key,
                            __global const float *vis_value, __global const uint *vertex_slice,
                            __global const float *weights, __global float *out)
{
    uint v = get_global_id(0);
    if (v >= vertices) return;
    uint s = vertex_slice[v];
    if (s >= slices) {
        out[v] = 0.0f;
        return;
    }
    uint nn = n * n;
    __global const float *w = weights + (size_t)s * WL_FACES * nn;
    uint a = min(vis_offset[v], vis_terms), e = clamp(vis_offset[v + 1], a, vis_terms);
    float b = 0.0f;
    if (indexed) {
        uint len = WL_FACES * nn;
        for (; a < e; a++) {
            uint index = vis_key[a];
            if (index < len) b += vis_value[a] * w[index];
        }
        out[v] = b;
        return;
    }
    for (; a < e; a++) {
        uint key = vis_key[a];
        uint face = key >> WL_TRIPLE_KEY_FACE_SHIFT, type = key & WL_TRIPLE_KEY_TYPE_MASK;
        uint depth = (key >> WL_TRIPLE_KEY_NODE_SHIFT) & WL_TRIPLE_KEY_DEPTH_MASK;
        if (face >= WL_FACES || depth > logn || type == 3u) continue;
        uint index = face * nn;
        if (depth > 0) {
            uint m = (key >> WL_TRIPLE_KEY_MORTON_SHIFT) & WL_TRIPLE_KEY_MORTON_MASK;
            uint h = 1u << (depth - 1), ls = logn - (depth - 1);
            uint y = (wl_triple_compact(m >> 1) >> ls) & (h - 1);
            uint x = (wl_triple_compact(m) >> ls) & (h - 1);
            uint row = type == 0 ? y : y + h, col = type == 1 ? x : x + h;
            index += row * n + col;
        }
        b += vis_value[a] * w[index];
    }
    out[v] = b;
}
