/* Real spherical harmonics on the device (lib/sh.c, docs/CONVENTIONS.md): the basis table
 * Y_i(d_t) Omega_t of a cube size, the projection of RGB lighting onto it by a fixed reduction
 * tree, and the reconstruction of texels from coefficients. */

/* Each sum has one order and one rounding per operation on every device, so a group size (which
 * only decides which work-item runs which part of the tree) cannot change a result. */
#pragma OPENCL FP_CONTRACT OFF

#define WL_SH_BLOCK 8    /* coefficients per projection group: one float8 lane each (lib/sh.c) */
#define WL_SH_CHUNKS 128 /* leaves of the reduction tree over texels, a power of two */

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
        float8 r = (float8)(0.0f), g = (float8)(0.0f), b = (float8)(0.0f);
        uint t0 = min(T, c * chunk), t1 = min(T, t0 + chunk);
        for (uint t = t0; t < t1; t++) {
            float8 y = vload8(t, rows);
            r += y * texels[3 * t];
            g += y * texels[3 * t + 1];
            b += y * texels[3 * t + 2];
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
