/* The per-vertex triple product B = sum_ijk C_ijk L_i V_j R_k (Ng, Ramamoorthi, Hanrahan 2004) in
 * the cube's Haar basis, one work-item per vertex: a merge of the frame's lighting, the vertex's
 * BRDF slice and its visibility, each sorted by quadtree key (lib/triple_product/triple.h), with
 * the three parent sums carried on a stack of ancestors. The float twin of
 * wl_triple_product_ref (lib/triple_product/product.c); docs/TRIPLE.md derives it. */

#define WL_TRIPLE_STACK 10 /* depths 0 .. log2 512 */
#define WL_TRIPLE_END 0xffffffffu

static float wl_triple_sign(uint type, uint qy, uint qx)
{
    if (type == 0) return qx ? -1.0f : 1.0f;
    if (type == 1) return qy ? -1.0f : 1.0f;
    return qx == qy ? 1.0f : -1.0f;
}

/* Reads the terms of list [*at, end) that belong to node into c[0..2]; returns the terms read. */
static uint wl_triple_take(__global const uint *key, __global const float *value, uint *at,
                           uint end, uint node, float c[3])
{
    uint taken = 0;
    while (*at < end && (key[*at] >> 2) == node) {
        uint t = key[*at] & 3u;
        float x = value[*at];
        if (t == 0) c[0] = x;
        else if (t == 1) c[1] = x;
        else if (t == 2) c[2] = x;
        (*at)++;
        taken++;
    }
    return taken;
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

    uint st_face[WL_TRIPLE_STACK], st_depth[WL_TRIPLE_STACK], st_morton[WL_TRIPLE_STACK];
    float st_p[WL_TRIPLE_STACK][3], st_c[WL_TRIPLE_STACK][3][3];
    uint sp = 0;
    float b = 0.0f;
    float inv_n = 1.0f / (float)n;
    for (;;) {
        uint kl = at[0] < end[0] ? light_key[at[0]] : WL_TRIPLE_END;
        uint kv = at[1] < end[1] ? vis_key[at[1]] : WL_TRIPLE_END;
        uint kr = at[2] < end[2] ? slice_key[at[2]] : WL_TRIPLE_END;
        uint kmin = min(min(kl, kv), kr);
        if (kmin == WL_TRIPLE_END) break;
        uint node = kmin >> 2;
        float c[3][3] = {{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};
        wl_triple_take(light_key, light_value, &at[0], end[0], node, c[0]);
        wl_triple_take(vis_key, vis_value, &at[1], end[1], node, c[1]);
        wl_triple_take(slice_key, slice_value, &at[2], end[2], node, c[2]);
        uint face = kmin >> 24, morton = (kmin >> 6) & 0x3ffffu, depth = (kmin >> 2) & 15u;
        if (depth > logn) continue; /* not a coefficient of this cube size */
        while (sp > 0) {
            uint a = sp - 1;
            if (st_face[a] == face && st_depth[a] < depth) {
                if (st_depth[a] == 0) break;
                uint ls = logn - (st_depth[a] - 1);
                if ((morton >> (2 * ls)) == (st_morton[a] >> (2 * ls))) break;
            }
            sp--;
        }
        float p[3] = {0.0f, 0.0f, 0.0f};
        if (sp > 0) {
            uint a = sp - 1;
            if (st_depth[a] == 0) {
                for (int f = 0; f < 3; f++) p[f] = st_c[a][f][0] * inv_n;
            } else {
                uint ls = logn - (st_depth[a] - 1);
                uint qx = (morton >> (2 * (ls - 1))) & 1u, qy = (morton >> (2 * (ls - 1) + 1)) & 1u;
                float sh = wl_triple_sign(0, qy, qx), sv = wl_triple_sign(1, qy, qx),
                      sd = wl_triple_sign(2, qy, qx);
                float inv = 1.0f / (float)(1u << ls);
                for (int f = 0; f < 3; f++)
                    p[f] = st_p[a][f] +
                           (sh * st_c[a][f][0] + sv * st_c[a][f][1] + sd * st_c[a][f][2]) * inv;
            }
        }
        if (depth == 0) {
            b += c[0][0] * c[1][0] * c[2][0] * inv_n;
        } else {
            float inv = 1.0f / (float)(n >> (depth - 1));
            float tb = (c[0][0] * (c[1][1] * c[2][2] + c[1][2] * c[2][1]) +
                        c[0][1] * (c[1][0] * c[2][2] + c[1][2] * c[2][0]) +
                        c[0][2] * (c[1][0] * c[2][1] + c[1][1] * c[2][0])) * inv;
            float tc = 0.0f;
            for (int t = 0; t < 3; t++)
                tc += c[0][t] * c[1][t] * p[2] + c[0][t] * c[2][t] * p[1] +
                      c[1][t] * c[2][t] * p[0];
            b += tb + tc;
        }
        if (sp < WL_TRIPLE_STACK) {
            st_face[sp] = face;
            st_depth[sp] = depth;
            st_morton[sp] = morton;
            for (int f = 0; f < 3; f++) {
                st_p[sp][f] = p[f];
                for (int t = 0; t < 3; t++) st_c[sp][f][t] = c[f][t];
            }
            sp++;
        }
    }
    out[v] = b;
}
