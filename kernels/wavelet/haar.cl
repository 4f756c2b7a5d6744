/* Orthonormal non-standard 2D Haar per cube face (pyramid layout, see include/wavelight.h).
 * One work-item owns a T x T tile (T = 1, 2, 4, 8) of the current low-pass image and runs its
 * log2 T levels in registers; lib/wavelet/haar.c chains passes until one texel per face is left. */

/* Rows of a tile are vectors of the tile width so that each level is a handful of SIMD ops on
 * any device; the element stride lets the first pass read interleaved RGB directly. */
float8 wl_hload8(const __global float *p, ulong es)
{
    if (es == 1) return vload8(0, p);
    return (float8)(p[0], p[es], p[2 * es], p[3 * es], p[4 * es], p[5 * es], p[6 * es], p[7 * es]);
}
float4 wl_hload4(const __global float *p, ulong es)
{
    if (es == 1) return vload4(0, p);
    return (float4)(p[0], p[es], p[2 * es], p[3 * es]);
}
float2 wl_hload2(const __global float *p, ulong es)
{
    if (es == 1) return vload2(0, p);
    return (float2)(p[0], p[es]);
}
float wl_hload1(const __global float *p, ulong es) { return p[0]; }

void wl_hstore8(float8 v, __global float *p, ulong es)
{
    if (es == 1) {
        vstore8(v, 0, p);
        return;
    }
    p[0] = v.s0; p[es] = v.s1; p[2 * es] = v.s2; p[3 * es] = v.s3;
    p[4 * es] = v.s4; p[5 * es] = v.s5; p[6 * es] = v.s6; p[7 * es] = v.s7;
}
void wl_hstore4(float4 v, __global float *p, ulong es)
{
    if (es == 1) {
        vstore4(v, 0, p);
        return;
    }
    p[0] = v.s0; p[es] = v.s1; p[2 * es] = v.s2; p[3 * es] = v.s3;
}
void wl_hstore2(float2 v, __global float *p, ulong es)
{
    if (es == 1) {
        vstore2(v, 0, p);
        return;
    }
    p[0] = v.s0; p[es] = v.s1;
}
void wl_hstore1(float v, __global float *p, ulong es) { p[0] = v; }

/* Interleaves two half rows back into one row (inverse of .even / .odd). */
#define WL_ZIP1(a, b) ((float2)((a), (b)))
#define WL_ZIP2(a, b) ((float4)((a).s0, (b).s0, (a).s1, (b).s1))
#define WL_ZIP4(a, b) \
    ((float8)((a).s0, (b).s0, (a).s1, (b).s1, (a).s2, (b).s2, (a).s3, (b).s3))

/* One level on a W-wide block (W = 2 HW): rows r -> averages lo; details written at band,
 * which points at the block's place (y0, x0) in the face, h columns right / h rows down. */
#define WL_FWD_LEVEL(W, HW, VW, VH)                                                         \
    void wl_haar_fwd_level##W(const VW *r, VH *lo, __global float *band, uint n, uint h)    \
    {                                                                                       \
        __global float *hb = band + h, *vb = band + (size_t)h * n, *db = vb + h;            \
        for (int j = 0; j < HW; j++, hb += n, vb += n, db += n) {                           \
            VH a = r[2 * j].even, b = r[2 * j].odd;                                         \
            VH c = r[2 * j + 1].even, d = r[2 * j + 1].odd;                                 \
            VH s1 = a + b, d1 = a - b, s2 = c + d, d2 = c - d;                              \
            lo[j] = (s1 + s2) * 0.5f;                                                       \
            wl_hstore##HW((d1 + d2) * 0.5f, hb, 1);                                         \
            wl_hstore##HW((s1 - s2) * 0.5f, vb, 1);                                         \
            wl_hstore##HW((d1 - d2) * 0.5f, db, 1);                                         \
        }                                                                                   \
    }
WL_FWD_LEVEL(8, 4, float8, float4)
WL_FWD_LEVEL(4, 2, float4, float2)
WL_FWD_LEVEL(2, 1, float2, float)

/* The orthonormal 4-point butterfly is its own inverse. */
#define WL_INV_LEVEL(W, HW, VW, VH)                                                         \
    void wl_haar_inv_level##W(const VH *lo, VW *r, const __global float *band, uint n,      \
                              uint h)                                                       \
    {                                                                                       \
        const __global float *hb = band + h, *vb = band + (size_t)h * n, *db = vb + h;      \
        for (int j = 0; j < HW; j++, hb += n, vb += n, db += n) {                           \
            VH s = lo[j];                                                                   \
            VH hd = wl_hload##HW(hb, 1), vd = wl_hload##HW(vb, 1), dd = wl_hload##HW(db, 1); \
            VH sp = s + vd, sm = s - vd, hp = hd + dd, hm = hd - dd;                        \
            r[2 * j] = WL_ZIP##HW((sp + hp) * 0.5f, (sp - hp) * 0.5f);                      \
            r[2 * j + 1] = WL_ZIP##HW((sm + hm) * 0.5f, (sm - hm) * 0.5f);                  \
        }                                                                                   \
    }
WL_INV_LEVEL(8, 4, float8, float4)
WL_INV_LEVEL(4, 2, float4, float2)
WL_INV_LEVEL(2, 1, float2, float)

/* Work-item g -> tile (tx, ty) of face f of signal s; tiles per row is 2^lt. */
#define WL_TILE_INDEX                                                                       \
    uint g = (uint)get_global_id(0);                                                        \
    if (g >= tiles) return;                                                                 \
    uint tmask = (1u << lt) - 1u;                                                           \
    uint tx = g & tmask, ty = (g >> lt) & tmask, sf = g >> (2 * lt);                        \
    uint s = sf / WL_FACES, f = sf - s * WL_FACES;

/* Forward pass over an m x m image (element (s,f,y,x) at src + s src_sig + (f m^2 + y m + x)
 * src_elem) into the coefficients coef (planar, n x n faces) and the (m/T)^2 low-pass image dst
 * (element (s,f,y,x) at dst + s dst_sig + f dst_face + y dst_row + x). */
#define WL_FWD_ARGS                                                                         \
    const __global float *src, ulong src_sig, ulong src_elem, uint m, __global float *coef, \
        uint n, __global float *dst, ulong dst_sig, ulong dst_face, uint dst_row, uint lt,  \
        uint tiles
#define WL_FWD_PROLOGUE(T, VT)                                                              \
    WL_TILE_INDEX                                                                           \
    const __global float *p =                                                               \
        src + s * src_sig + ((ulong)f * m * m + (ulong)ty * T * m + tx * T) * src_elem;     \
    ulong row = (ulong)m * src_elem;                                                        \
    VT r[T];                                                                                \
    for (int j = 0; j < T; j++, p += row) r[j] = wl_hload##T(p, src_elem);                  \
    __global float *face = coef + (ulong)sf * n * n;                                        \
    __global float *out = dst + s * dst_sig + f * dst_face + (ulong)ty * dst_row + tx;

__kernel void wl_haar_fwd1(WL_FWD_ARGS)
{
    WL_FWD_PROLOGUE(1, float)
    (void)face; /* no level to write: n = 1 */
    *out = r[0];
}

__kernel void wl_haar_fwd2(WL_FWD_ARGS)
{
    WL_FWD_PROLOGUE(2, float2)
    float l1[1];
    wl_haar_fwd_level2(r, l1, face + (size_t)ty * n + tx, n, m >> 1);
    *out = l1[0];
}

__kernel void wl_haar_fwd4(WL_FWD_ARGS)
{
    WL_FWD_PROLOGUE(4, float4)
    float2 l2[2];
    float l1[1];
    wl_haar_fwd_level4(r, l2, face + (size_t)(2 * ty) * n + 2 * tx, n, m >> 1);
    wl_haar_fwd_level2(l2, l1, face + (size_t)ty * n + tx, n, m >> 2);
    *out = l1[0];
}

__kernel void wl_haar_fwd8(WL_FWD_ARGS)
{
    WL_FWD_PROLOGUE(8, float8)
    float4 l4[4];
    float2 l2[2];
    float l1[1];
    wl_haar_fwd_level8(r, l4, face + (size_t)(4 * ty) * n + 4 * tx, n, m >> 1);
    wl_haar_fwd_level4(l4, l2, face + (size_t)(2 * ty) * n + 2 * tx, n, m >> 2);
    wl_haar_fwd_level2(l2, l1, face + (size_t)ty * n + tx, n, m >> 3);
    *out = l1[0];
}

/* Inverse pass: the (m/T)^2 low-pass image lo plus the details in coef rebuild the m x m image
 * dst (element (s,f,y,x) at dst + s dst_sig + (f m^2 + y m + x) dst_elem). */
#define WL_INV_ARGS                                                                         \
    const __global float *lo, ulong lo_sig, ulong lo_face, uint lo_row,                     \
        const __global float *coef, uint n, __global float *dst, ulong dst_sig,             \
        ulong dst_elem, uint m, uint lt, uint tiles
#define WL_INV_PROLOGUE                                                                     \
    WL_TILE_INDEX                                                                           \
    float l1[1];                                                                            \
    l1[0] = lo[s * lo_sig + f * lo_face + (ulong)ty * lo_row + tx];                         \
    const __global float *face = coef + (ulong)sf * n * n;
#define WL_INV_EPILOGUE(T)                                                                  \
    __global float *p =                                                                     \
        dst + s * dst_sig + ((ulong)f * m * m + (ulong)ty * T * m + tx * T) * dst_elem;     \
    ulong row = (ulong)m * dst_elem;                                                        \
    for (int j = 0; j < T; j++, p += row) wl_hstore##T(r[j], p, dst_elem);

__kernel void wl_haar_inv1(WL_INV_ARGS)
{
    WL_INV_PROLOGUE
    (void)face;
    float *r = l1;
    WL_INV_EPILOGUE(1)
}

__kernel void wl_haar_inv2(WL_INV_ARGS)
{
    WL_INV_PROLOGUE
    float2 r[2];
    wl_haar_inv_level2(l1, r, face + (size_t)ty * n + tx, n, m >> 1);
    WL_INV_EPILOGUE(2)
}

__kernel void wl_haar_inv4(WL_INV_ARGS)
{
    WL_INV_PROLOGUE
    float2 l2[2];
    float4 r[4];
    wl_haar_inv_level2(l1, l2, face + (size_t)ty * n + tx, n, m >> 2);
    wl_haar_inv_level4(l2, r, face + (size_t)(2 * ty) * n + 2 * tx, n, m >> 1);
    WL_INV_EPILOGUE(4)
}

__kernel void wl_haar_inv8(WL_INV_ARGS)
{
    WL_INV_PROLOGUE
    float2 l2[2];
    float4 l4[4];
    float8 r[8];
    wl_haar_inv_level2(l1, l2, face + (size_t)ty * n + tx, n, m >> 3);
    wl_haar_inv_level4(l2, l4, face + (size_t)(2 * ty) * n + 2 * tx, n, m >> 2);
    wl_haar_inv_level8(l4, r, face + (size_t)(4 * ty) * n + 4 * tx, n, m >> 1);
    WL_INV_EPILOGUE(8)
}

/* Forward pass for contiguous input (element stride 1), two levels: one work-item owns a strip
 * of four rows of a face and walks it eight columns at a time. On CPUs this streams at close to
 * memory speed, where one tile per work-item is bound by per-item overhead; the arithmetic is
 * that of wl_haar_fwd4, so both paths give bit-identical coefficients. Needs m >= 8. */
__kernel void wl_haar_fwd_strip4(WL_FWD_ARGS)
{
    uint g = (uint)get_global_id(0);
    if (g >= tiles) return;
    uint q = m >> 2, h = m >> 1;
    uint sf = g / q, y = g - sf * q;
    uint s = sf / WL_FACES, f = sf - s * WL_FACES;
    const __global float *r = src + s * src_sig + (ulong)f * m * m + (ulong)(4 * y) * m;
    __global float *face = coef + (ulong)sf * n * n;
    __global float *lo = dst + s * dst_sig + f * dst_face + (ulong)y * dst_row;
    uint y1 = 2 * y;
    __global float *h0 = face + (ulong)y1 * n + h, *v0 = face + (ulong)(y1 + h) * n;
    __global float *h2 = face + (ulong)y * n + q, *v2 = face + (ulong)(y + q) * n;
    for (uint x = 0; x < q; x += 2) {
        float8 A = vload8(0, r + 4 * x), B = vload8(0, r + m + 4 * x);
        float8 C = vload8(0, r + 2 * m + 4 * x), D = vload8(0, r + 3 * m + 4 * x);
        float4 s1 = A.even + A.odd, d1 = A.even - A.odd, s2 = B.even + B.odd, d2 = B.even - B.odd;
        float4 s3 = C.even + C.odd, d3 = C.even - C.odd, s4 = D.even + D.odd, d4 = D.even - D.odd;
        uint x1 = 2 * x;
        vstore4((d1 + d2) * 0.5f, 0, h0 + x1);
        vstore4((s1 - s2) * 0.5f, 0, v0 + x1);
        vstore4((d1 - d2) * 0.5f, 0, v0 + h + x1);
        vstore4((d3 + d4) * 0.5f, 0, h0 + n + x1);
        vstore4((s3 - s4) * 0.5f, 0, v0 + n + x1);
        vstore4((d3 - d4) * 0.5f, 0, v0 + n + h + x1);
        float4 l0 = (s1 + s2) * 0.5f, l1 = (s3 + s4) * 0.5f;
        float2 t1 = l0.even + l0.odd, e1 = l0.even - l0.odd;
        float2 t2 = l1.even + l1.odd, e2 = l1.even - l1.odd;
        vstore2((e1 + e2) * 0.5f, 0, h2 + x);
        vstore2((t1 - t2) * 0.5f, 0, v2 + x);
        vstore2((e1 - e2) * 0.5f, 0, v2 + q + x);
        vstore2((t1 + t2) * 0.5f, 0, lo + x);
    }
}
