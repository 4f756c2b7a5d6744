/* Real spherical harmonics on the device (lib/sphere/sh.c, docs/CONVENTIONS.md): the basis table
 * Y_i(d_t) Omega_t of a cube size, the projection of RGB lighting onto it by a fixed reduction
 * tree, and the reconstruction of texels from coefficients. */

/* Each sum has one order and one rounding per operation on every device, so a group size (which
 * only decides which work-item runs which part of the tree) cannot change a result. */
#pragma OPENCL FP_CONTRACT OFF

/* WL_SH_BLOCK (coefficients per projection group), WL_SH_CHUNKS (leaves of the reduction tree)
 * and WL_SH_RUN (texels a leaf sums in order) come from kernels/wl_contract.h. */
#if WL_SHT_TERM_BLOCK != 16
#error "a block of SH terms is one float16: WL_SHT_TERM_BLOCK (kernels/wl_contract.h) must be 16"
#endif
#define WL_SH_LEVELS 12  /* cascade levels: 2^12 runs of 16 per leaf, 8.4 M texels in all */

/* Calls EMIT(index, value) for every Y_lm, l < L, at the unit direction whose SH-frame coordinates
 * are (x, y, z) (world (z, x, y)): sin^m(theta) cos/sin(m phi) by the angle-addition recurrence on
 * (x + i y)^m, and the normalized Legendre factor by Q_l^m = a (z Q_{l-1}^m - b Q_{l-2}^m), with
 * Q_m^m = a Q_{m-1}^{m-1}; rec[l (l + 1) / 2 + m] = (a, b), computed in double on the host. */
#define WL_SH_FOREACH(L, PX, PY, PZ, REC, EMIT)                                                 \
    do {                                                                                        \
        float wl_c_ = 1.0f, wl_s_ = 0.0f, wl_qmm_ = 1.0f;                                       \
        for (uint wl_m_ = 0; wl_m_ < (L); wl_m_++) {                                            \
            if (wl_m_ > 0) {                                                                    \
                float wl_c1_ = (PX) * wl_c_ - (PY) * wl_s_;                                     \
                wl_s_ = (PX) * wl_s_ + (PY) * wl_c_;                                            \
                wl_c_ = wl_c1_;                                                                 \
            }                                                                                   \
            wl_qmm_ = (REC)[wl_m_ * (wl_m_ + 1) / 2 + wl_m_].x * wl_qmm_;                       \
            float wl_q1_ = wl_qmm_, wl_q2_ = 0.0f;                                              \
            for (uint wl_l_ = wl_m_; wl_l_ < (L); wl_l_++) {                                    \
                if (wl_l_ > wl_m_) {                                                            \
                    float2 wl_ab_ = (REC)[wl_l_ * (wl_l_ + 1) / 2 + wl_m_];                     \
                    float wl_q_ = wl_ab_.x * ((PZ) * wl_q1_ - wl_ab_.y * wl_q2_);               \
                    wl_q2_ = wl_q1_;                                                            \
                    wl_q1_ = wl_q_;                                                             \
                }                                                                               \
                uint wl_i0_ = wl_l_ * wl_l_ + wl_l_;                                            \
                if (wl_m_ == 0) {                                                               \
                    EMIT(wl_i0_, wl_q1_);                                                       \
                } else {                                                                        \
                    EMIT(wl_i0_ + wl_m_, wl_q1_ * wl_c_);                                       \
                    EMIT(wl_i0_ - wl_m_, wl_q1_ * wl_s_);                                       \
                }                                                                               \
            }                                                                                   \
        }                                                                                       \
    } while (0)

/* table[((i / B) T + t) B + i % B] = Y_i(d_t) Omega_t: a group of the projection streams its B
 * coefficients of one texel as one float8. Entries of padding coefficients (i >= L^2) stay as
 * the host filled them (zero). omega is per face texel (the six faces share it). */
__kernel void wl_sh_table(__global const float *dirs, __global const float *omega, const uint n,
                          const uint T, const uint L, __global const float2 *rec,
                          __global float *table)
{
    uint t = get_global_id(0);
    if (t >= T) return;
    float w = omega[t % (n * n)];
    float dx = dirs[3 * t], dy = dirs[3 * t + 1], dz = dirs[3 * t + 2];
#define WL_SH_EMIT_TABLE(i, v) \
    table[((size_t)((i) / WL_SH_BLOCK) * T + t) * WL_SH_BLOCK + (i) % WL_SH_BLOCK] = (v) * w
    WL_SH_FOREACH(L, dz, dx, dy, rec, WL_SH_EMIT_TABLE);
#undef WL_SH_EMIT_TABLE
}

/* One group per block of B coefficients. Texels are cut into WL_SH_CHUNKS fixed ranges, each
 * summed in texel order, and the range sums are added pairwise up a fixed binary tree; the
 * work-items of a group only share out the ranges and the tree's nodes. coef: Kpad x 3. */
__kernel void wl_sh_project(__global const float *table, __global const float *texels,
                            const uint T, __global float *coef)
{
    __local float8 part[WL_SH_CHUNKS * 3];
    uint blk = get_group_id(0), lid = get_local_id(0), ls = get_local_size(0);
    uint chunk = (T + WL_SH_CHUNKS - 1) / WL_SH_CHUNKS;
    __global const float *rows = table + (size_t)blk * T * WL_SH_BLOCK;
    for (uint c = lid; c < WL_SH_CHUNKS; c += ls) {
        /* A leaf sums runs of WL_SH_RUN texels in order, and the runs pairwise (a binary counter:
         * run j merges with the partial sums of the set low bits of j), so the error bound grows
         * with log2 of the leaf's length, not with the length (docs/STABILITY.md). */
        float8 sr[WL_SH_LEVELS], sg[WL_SH_LEVELS], sb[WL_SH_LEVELS];
        uint t0 = min(T, c * chunk), t1 = min(T, t0 + chunk), runs = 0;
        for (uint u = t0; u < t1; u += WL_SH_RUN, runs++) {
            float8 r = (float8)(0.0f), g = (float8)(0.0f), b = (float8)(0.0f);
            for (uint t = u; t < min(t1, u + WL_SH_RUN); t++) {
                float8 y = vload8(t, rows);
                r += y * texels[3 * t];
                g += y * texels[3 * t + 1];
                b += y * texels[3 * t + 2];
            }
            uint k = 0;
            for (; (runs >> k) & 1u; k++) {
                r = sr[k] + r;
                g = sg[k] + g;
                b = sb[k] + b;
            }
            sr[k] = r;
            sg[k] = g;
            sb[k] = b;
        }
        float8 r = (float8)(0.0f), g = (float8)(0.0f), b = (float8)(0.0f);
        for (uint k = 0; runs >> k; k++)
            if ((runs >> k) & 1u) {
                r = sr[k] + r;
                g = sg[k] + g;
                b = sb[k] + b;
            }
        part[3 * c] = r;
        part[3 * c + 1] = g;
        part[3 * c + 2] = b;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    for (uint s = 1; s < WL_SH_CHUNKS; s <<= 1) {
        for (uint q = lid; q * 2 * s < WL_SH_CHUNKS; q += ls) {
            uint c = q * 2 * s;
            part[3 * c] += part[3 * (c + s)];
            part[3 * c + 1] += part[3 * (c + s) + 1];
            part[3 * c + 2] += part[3 * (c + s) + 2];
        }
        barrier(CLK_LOCAL_MEM_FENCE);
    }
    float v[3 * WL_SH_BLOCK];
    vstore8(part[0], 0, v);
    vstore8(part[1], 1, v);
    vstore8(part[2], 2, v);
    for (uint j = lid; j < WL_SH_BLOCK; j += ls) {
        size_t i = (size_t)blk * WL_SH_BLOCK + j;
        coef[3 * i] = v[j];
        coef[3 * i + 1] = v[WL_SH_BLOCK + j];
        coef[3 * i + 2] = v[2 * WL_SH_BLOCK + j];
    }
}

/* One work-item per texel: L_t = sum_i c_i Y_i(d_t), the basis evaluated on the fly (K terms of a
 * recurrence cost less than streaming a table row). out: interleaved RGB texels. */
__kernel void wl_sh_reconstruct(__global const float *dirs, const uint T, const uint L,
                                __global const float2 *rec, __global const float *coef,
                                __global float *out)
{
    uint t = get_global_id(0);
    if (t >= T) return;
    float dx = dirs[3 * t], dy = dirs[3 * t + 1], dz = dirs[3 * t + 2];
    float r = 0.0f, g = 0.0f, b = 0.0f;
#define WL_SH_EMIT_SUM(i, v)         \
    do {                                                                                        \
        float wl_v_ = (v);                                                                      \
        r += coef[3 * (i)] * wl_v_;                                                             \
        g += coef[3 * (i) + 1] * wl_v_;                                                         \
        b += coef[3 * (i) + 2] * wl_v_;                                                         \
    } while (0)
    WL_SH_FOREACH(L, dz, dx, dy, rec, WL_SH_EMIT_SUM);
#undef WL_SH_EMIT_SUM
    out[3 * t] = r;
    out[3 * t + 1] = g;
    out[3 * t + 2] = b;
}

/* ---- The SH baseline of a transport (lib/double_product/sh_transport.c) -------------------------------------- */

/* WL_SHT_ROWS, rows per work-item of the projection, comes from kernels/wl_contract.h. */

/* The rows' values at texel t, and one step of their sums (named accumulators, not an array:
 * PoCL keeps those in registers, an array of vectors it spills). */
#define WL_SHT_LOAD(t)                                                                          \
    float v0 = p0[t], v1 = p0[N + (t)], v2 = p0[2 * N + (t)], v3 = p0[3 * N + (t)],            \
          v4 = p0[4 * N + (t)], v5 = p0[5 * N + (t)], v6 = p0[6 * N + (t)], v7 = p0[7 * N + (t)]
#define WL_SHT_STEP(t)                                                                          \
    do {                                                                                        \
        WL_SHT_LOAD(t);                                                                         \
        float16 y = vload16(t, tab);                                                            \
        a0 = a0 + v0 * y;                                                                       \
        a1 = a1 + v1 * y;                                                                       \
        a2 = a2 + v2 * y;                                                                       \
        a3 = a3 + v3 * y;                                                                       \
        a4 = a4 + v4 * y;                                                                       \
        a5 = a5 + v5 * y;                                                                       \
        a6 = a6 + v6 * y;                                                                       \
        a7 = a7 + v7 * y;                                                                       \
    } while (0)

#define WL_SHT_BLOCK 256u /* texels per first-level block of wl_sh_project_rows (a multiple of 16) */

/* t[r][i] = sum over texels t of T[r][t] Y_i(d_t) for a chunk of dense transport rows, T already
 * times the solid angle. table[(i / 16) N + t] holds Y_i(d_t) for 16 coefficients as one float16
 * (zero past K). A work-item owns WL_SHT_ROWS rows x 16 coefficients and sums each over t = 0,
 * 1, ..., N - 1 in order within blocks of WL_SHT_BLOCK texels, then the blocks in order (error
 * bound gamma_(B + N / B) instead of gamma_N, docs/STABILITY.md), so every output has one
 * summation order whatever the group size or the chunk. T is padded to a multiple of WL_SHT_ROWS rows. Runs of 16 texels where all of the
 * work-item's rows are +0 (the hemisphere behind a receiver) are skipped, which changes no bit:
 * an accumulator that starts at +0 never becomes -0, and x + (+0) = x. Consecutive work-items
 * share a coefficient block, so its slab of the table stays in cache. */
__kernel void wl_sh_project_rows(__global const float *T, const uint N, const uint rows,
                                 __global const float *table, const uint K, __global float *out)
{
    uint blocks_r = (rows + WL_SHT_ROWS - 1) / WL_SHT_ROWS;
    uint g = get_global_id(0);
    if (g >= blocks_r * ((K + 15) / 16)) return;
    uint cb = g / blocks_r, rb = g % blocks_r;
    __global const float *tab = table + (size_t)cb * N * 16;
    __global const float *p0 = T + (size_t)rb * WL_SHT_ROWS * N;
    float16 a0 = (float16)(0.0f), a1 = a0, a2 = a0, a3 = a0, a4 = a0, a5 = a0, a6 = a0, a7 = a0;
    /* Two-level blocked summation: a* sum one block of WL_SHT_BLOCK texels, s* the blocks. */
    float16 s0 = a0, s1 = a0, s2 = a0, s3 = a0, s4 = a0, s5 = a0, s6 = a0, s7 = a0;
    uint full = N / 16 * 16;
    for (uint t0 = 0; t0 < full; t0 += 16) {
        if (t0 % WL_SHT_BLOCK == 0 && t0) {
            s0 = s0 + a0; s1 = s1 + a1; s2 = s2 + a2; s3 = s3 + a3;
            s4 = s4 + a4; s5 = s5 + a5; s6 = s6 + a6; s7 = s7 + a7;
            a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = (float16)(0.0f);
        }
        uint16 m = as_uint16(vload16(0, p0 + t0)) | as_uint16(vload16(0, p0 + N + t0)) |
                   as_uint16(vload16(0, p0 + 2 * N + t0)) | as_uint16(vload16(0, p0 + 3 * N + t0)) |
                   as_uint16(vload16(0, p0 + 4 * N + t0)) | as_uint16(vload16(0, p0 + 5 * N + t0)) |
                   as_uint16(vload16(0, p0 + 6 * N + t0)) | as_uint16(vload16(0, p0 + 7 * N + t0));
        uint8 m8 = m.lo | m.hi;
        uint4 m4 = m8.lo | m8.hi;
        uint2 m2 = m4.lo | m4.hi;
        if ((m2.x | m2.y) == 0u) continue;
        for (uint t = t0; t < t0 + 16; t++) WL_SHT_STEP(t);
    }
    for (uint t = full; t < N; t++) WL_SHT_STEP(t);
    float16 acc[WL_SHT_ROWS] = {s0 + a0, s1 + a1, s2 + a2, s3 + a3, s4 + a4, s5 + a5, s6 + a6, s7 + a7};
    for (uint r = 0; r < WL_SHT_ROWS; r++) {
        uint row = rb * WL_SHT_ROWS + r;
        if (row >= rows) break;
        float lane[16];
        vstore16(acc[r], 0, lane);
        for (uint j = 0; j < 16 && cb * 16 + j < K; j++) out[(size_t)row * K + cb * 16 + j] = lane[j];
    }
}
#undef WL_SHT_STEP
#undef WL_SHT_LOAD

/* The sum of 16 lanes by one fixed tree (halves, then halves of those). */
static float wl_sum16(float16 a)
{
    float8 h = a.lo + a.hi;
    float4 q = h.lo + h.hi;
    float2 d = q.lo + q.hi;
    return d.x + d.y;
}

/* One frame of the dense K-term product: per row r, albedo_r * sum_i coef[r][i] c_i, for rows
 * [g per, (g + 1) per) of work-item g. coef rows are `stride` floats apart (the stored terms);
 * light is planar (R, G, B), `blocks` x 16 floats each, zero past the K terms used, so the
 * coefficients read past K (finite: the loader checks) add exact zeros. Each row is summed in
 * 16 lanes (i mod 16) in order of i, then by wl_sum16: one order on every device. */
__kernel void wl_sh_relight_rows(__global const float *coef, const uint stride, const uint blocks,
                                 const uint rows, const uint per, __global const float *light,
                                 __global const float4 *albedo, __global float4 *row_out)
{
    uint g = get_global_id(0);
    uint P = blocks * 16u;
    uint r1 = min(rows, (g + 1u) * per);
    for (uint r = g * per; r < r1; r++) {
        __global const float *row = coef + (size_t)r * stride;
        float16 ar = (float16)(0.0f), ag = (float16)(0.0f), ab = (float16)(0.0f);
        for (uint b = 0; b < blocks; b++) {
            float16 t = vload16(0, row + 16u * b);
            ar = ar + t * vload16(b, light);
            ag = ag + t * vload16(b, light + P);
            ab = ab + t * vload16(b, light + 2u * P);
        }
        float4 al = albedo[r];
        row_out[r] = (float4)(al.x * wl_sum16(ar), al.y * wl_sum16(ag), al.z * wl_sum16(ab), 0.0f);
    }
}
