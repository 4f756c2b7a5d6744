/* Per-frame sparse relighting (docs/TRANSPORT.md): one work-group owns one tile of the .wlt file
 * and multiplies its block (dense column slabs and packed sparse entries) by the selected lighting
 * into planar local accumulators; a second kernel resolves rows to pixels and adds the background
 * the pixel's coverage misses. Two product kernels, same per-row arithmetic in the same order:
 * wl_relight_tiles_chunks (CPUs: a work-item owns 16-row chunks, float16 over rows) and
 * wl_relight_tiles_rows (GPUs: a work-item owns rows lid, lid + L, ...). */

#if WL_WLT_SLAB_ROWS != 16
#error "slabs are read as float16 chunks: WL_WLT_SLAB_ROWS (kernels/wl_contract.h) must be 16"
#endif

/* Every row must see the same operations in the same order for any group size. */
#pragma OPENCL FP_CONTRACT OFF

/* Exact half to float for finite halves (the loader rejects the others): the half's bits moved
 * into a float's place are the value times 2^-112, subnormals included. Plain integer and float
 * operations, where PoCL's vload_half is a slow library call. */
static float wl_half_value(ushort h)
{
    float m = as_float(((uint)h & 0x7fffu) << 13) * 0x1p112f;
    return as_float(as_uint(m) | (((uint)h & 0x8000u) << 16));
}

/* Sixteen halves from p (16 × 2 bytes, 2-byte aligned) as floats. Where the device compiler is
 * clang for x86-64 or AArch64 (PoCL's CPU targets), through clang's storage-only __fp16, which
 * becomes one conversion instruction (vcvtph2ps, fcvtl) even without cl_khr_fp16; elsewhere the
 * bit trick above. Both are exact, so the value is the same. */
#if defined(__clang__) && (defined(__x86_64__) || defined(__aarch64__))
typedef __fp16 wl_half16 __attribute__((ext_vector_type(16)));
static float16 wl_load_half16(uint q, __global const ushort *p)
{
    return __builtin_convertvector(__builtin_astype(vload16(q, p), wl_half16), float16);
}
#else
static float16 wl_load_half16(uint q, __global const ushort *p)
{
    uint16 u = convert_uint16(vload16(q, p));
    float16 m = as_float16((u & 0x7fffu) << 13) * 0x1p112f;
    return as_float16(as_uint16(m) | ((u & 0x8000u) << 16));
}
#endif

/* acc + v × l: fused (one rounding) where the device has hardware FMA (WL_HAS_FMA, set by
 * lib/core/context.c from CL_DEVICE_SINGLE_FP_CONFIG), else a multiply and an add. Every kernel below
 * uses it for every term, so the bits are the same for any kernel and group size on a device. */
#ifdef WL_HAS_FMA
#define WL_MAC(acc, v, l) fma((v), (l), (acc))
#else
#define WL_MAC(acc, v, l) ((acc) + (v) * (l))
#endif

#define WL_BATCH 4 /* dense columns applied per pass over a chunk's accumulators */

/* A tile's block: columns (2 or 4 bytes), pad to 4, descriptors (u32: bit 31 dense, exclusive
 * end in payload words), payload. A dense slab is ceil16(rows) halves (ceil16(rows) / 2 words),
 * or in a byte file (WL_WLT_QUANT_BYTE) either that or one f32 scale s and ceil16(rows) signed
 * bytes q (1 + ceil16(rows) / 4 words: never the same length, so the length says which). A byte's
 * value q x s is applied as q times (light x s), one product per slab and light, the same in both
 * kernels. */
typedef struct wl_tile {
    __global const uchar *cols;
    __global const uint *desc;
    __global const uint *payload;
    uint nc, nrows, row0;
} wl_tile;

static wl_tile wl_tile_open(__global const uint *tiles, __global const uchar *blocks, uint wide,
                            uint tile_rows, uint rows, uint t)
{
    wl_tile tl;
    const ulong off = (ulong)tiles[4 * t] | ((ulong)tiles[4 * t + 1] << 32);
    tl.nc = tiles[4 * t + 2];
    tl.row0 = t * tile_rows;
    tl.nrows = min(tile_rows, rows - tl.row0);
    tl.cols = blocks + off;
    const uint desc_at = (tl.nc * (wide ? 4u : 2u) + 3u) & ~3u;
    tl.desc = (__global const uint *)(tl.cols + desc_at);
    tl.payload = tl.desc + tl.nc;
    return tl;
}

static uint wl_col(wl_tile tl, uint wide, uint c)
{
    return wide ? ((__global const uint *)tl.cols)[c] : (uint)((__global const ushort *)tl.cols)[c];
}

/* First c in [lo, n) with column >= j: gallop from lo (matches are near each other), then
 * bisect. */
static uint wl_seek_col(wl_tile tl, uint wide, uint lo, uint n, uint j)
{
    uint hi = lo, step = 1;
    while (hi < n && wl_col(tl, wide, hi) < j) {
        lo = hi + 1;
        hi += step;
        step += step;
    }
    hi = min(hi, n);
    while (lo < hi) {
        uint mid = lo + (hi - lo) / 2;
        if (wl_col(tl, wide, mid) < j) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

static uint wl_seek_sel(__global const uint *sel, uint lo, uint n, uint j)
{
    uint hi = lo, step = 1;
    while (hi < n && sel[hi] < j) {
        lo = hi + 1;
        hi += step;
        step += step;
    }
    hi = min(hi, n);
    while (lo < hi) {
        uint mid = lo + (hi - lo) / 2;
        if (sel[mid] < j) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

/* The matches of the tile's columns and the selection, in ascending column order: walks the
 * shorter list and searches the other from the last match. Returns 0 when done; *c the column
 * slot, *s the selection slot. Group-uniform: it depends on the tile and the selection only. */
typedef struct wl_merge {
    uint a, b; /* next position in the walked list, search start in the other */
} wl_merge;

/* The tile's rank table, when the transport has one (lib/double_product/transport.c, build_rank): per 32
 * columns a bit mask of those the tile stores and the count of its columns below them, so a
 * selected column is found, or found absent, in one load. The search below it is a chain of
 * dependent loads and mispredicted branches per match; these lookups are independent, so the
 * core keeps many in flight. */
typedef struct wl_rank {
    __global const uint2 *words; /* NULL: no table, search the column list */
} wl_rank;

static int wl_next_match(wl_tile tl, uint wide, __global const uint *sel, uint sel_count,
                         wl_rank rk, wl_merge *m, uint *c, uint *s)
{
    if (rk.words && sel_count <= tl.nc) {
        while (m->a < sel_count) {
            const uint j = sel[m->a++];
            const uint2 w = rk.words[j >> 5];
            const uint bit = j & 31u;
            if ((w.x >> bit) & 1u) {
                *c = w.y + popcount(w.x & ((1u << bit) - 1u));
                *s = m->a - 1;
                return 1;
            }
        }
        return 0;
    }
    if (sel_count <= tl.nc) {
        while (m->a < sel_count && m->b < tl.nc) {
            uint j = sel[m->a++];
            uint lo = wl_seek_col(tl, wide, m->b, tl.nc, j);
            m->b = lo;
            if (lo < tl.nc && wl_col(tl, wide, lo) == j) {
                *c = lo;
                *s = m->a - 1;
                m->b = lo + 1;
                return 1;
            }
        }
    } else {
        while (m->a < tl.nc && m->b < sel_count) {
            uint j = wl_col(tl, wide, m->a++);
            uint lo = wl_seek_sel(sel, m->b, sel_count, j);
            m->b = lo;
            if (lo < sel_count && sel[lo] == j) {
                *c = m->a - 1;
                *s = lo;
                m->b = lo + 1;
                return 1;
            }
        }
    }
    return 0;
}

/* Adds sparse column words [b, e) times the light to the rows in [lo, hi) (the caller's). */
static void wl_add_sparse(__global const uint *pl, uint b, uint e, float lr, float lg, float lb,
                          __local float *acc, uint P, uint lo, uint hi)
{
    for (uint k = b; k < e; k++) {
        uint w = pl[k], r = w >> 16;
        if (r < lo || r >= hi) continue;
        float v = wl_half_value((ushort)w);
        acc[r] = WL_MAC(acc[r], v, lr);
        acc[P + r] = WL_MAC(acc[P + r], v, lg);
        acc[2 * P + r] = WL_MAC(acc[2 * P + r], v, lb);
    }
}

/* Software prefetch where the compiler has it for the device (PoCL's CPU targets); a no-op
 * elsewhere. */
#if defined(__clang__) && (defined(__x86_64__) || defined(__aarch64__))
#define WL_PREFETCH(p) __builtin_prefetch((p), 0, 3)
#else
#define WL_PREFETCH(p) ((void)(p))
#endif

#define WL_HALVES 1u /* a dense slab of halves */
#define WL_BYTES 2u  /* a dense slab of a scale and bytes */
#define WL_RING 64  /* matches found but not yet applied, at most */
#define WL_FILL 32  /* matches found per refill */
#define WL_AHEAD 16 /* matches whose data is prefetched ahead of their use */

/* The matches found but not yet applied: a ring of payload word ranges [b, e), selection slots
 * and dense flags. Entries [tail, pf) have been prefetched, [pf, head) not yet. */
typedef struct wl_ring {
    uint b[WL_RING], e[WL_RING], s[WL_RING], dense[WL_RING]; /* dense: 0, WL_HALVES, WL_BYTES */
    uint head, tail, pf;
    int done; /* no matches left */
} wl_ring;

/* Finds up to WL_FILL more matches. Done in a burst of its own, apart from the arithmetic: each
 * match's lookups (rank word or column search, then its descriptors) are loads that miss the
 * cache, independent from one match to the next only here, where the core can keep many in
 * flight; interleaved with the slab arithmetic each would stall the core for its latency. */
static void wl_ring_fill(wl_tile tl, uint wide, __global const uint *sel, uint sel_count,
                         wl_rank rk, uint half_words, wl_merge *m, wl_ring *q)
{
    /* Two passes, so that neither waits on the other's loads: the matches' column slots first,
     * then their descriptors. */
    const uint first = q->head;
    uint c, s;
    for (uint k = 0; k < WL_FILL; k++) {
        if (!wl_next_match(tl, wide, sel, sel_count, rk, m, &c, &s)) {
            q->done = 1;
            break;
        }
        const uint i = q->head++ % WL_RING;
        q->b[i] = c;
        q->s[i] = s;
    }
    for (uint h = first; h != q->head; h++) {
        const uint i = h % WL_RING, c = q->b[i];
        const uint d = tl.desc[c], b = c ? tl.desc[c - 1] & ~WL_WLT_DENSE_FLAG : 0u;
        const uint e = d & ~WL_WLT_DENSE_FLAG;
        q->b[i] = b;
        q->e[i] = e;
        q->dense[i] = (d & WL_WLT_DENSE_FLAG) ? (e - b == half_words ? WL_HALVES : WL_BYTES) : 0u;
    }
}

/* Keeps the data of the next WL_AHEAD matches on its way: every cache line of each, one match
 * per match taken, so the misses stay at a steady rate (a frame's slabs are 512-byte pieces
 * scattered through the tile's block, too short for the hardware prefetcher). */
static void wl_ring_prefetch(wl_tile tl, wl_ring *q)
{
    while (q->pf < q->head && q->pf - q->tail < WL_AHEAD) {
        const uint i = q->pf++ % WL_RING, b = q->b[i], e = q->e[i];
        for (uint k = b; k < e; k += 16u) WL_PREFETCH(tl.payload + k);
        if (e > b) WL_PREFETCH(tl.payload + e - 1u);
    }
}

/* Adds the queued dense slabs (nb of them) to the chunks [q0, q1): per chunk three float16
 * accumulators, each slab's 16 values converted to floats and multiplied by its light. boff: the
 * slabs' first payload words. Half slabs (bytes 0): 16 halves a chunk. Byte slabs (bytes 1):
 * boff is the first byte's word (after the scale), the lights already multiplied by the slab
 * scales, 16 signed bytes a chunk, converted exactly. Called only through the two wrappers below
 * with a constant `bytes`, so each inlined copy keeps one load and no branch. */
static void wl_apply_slabs(wl_tile tl, __local float *acc, uint P, uint q0, uint q1, uint nb,
                           const uint *boff, const float *br, const float *bg, const float *bb,
                           const int bytes)
{
    for (uint q = q0; q < q1; q++) {
        __local float *pr = acc + 16u * q;
        float16 R = vload16(0, pr), G = vload16(0, pr + P), B = vload16(0, pr + 2u * P);
        for (uint i = 0; i < nb; i++) {
            /* Bytes: one aligned 16-byte load (they start on a payload word); as a char16
             * pointer clang split it into a 2-byte load, three inserts and an 8-byte load. */
            float16 v = bytes ? convert_float16(as_char16(vload4(q, tl.payload + boff[i])))
                              : wl_load_half16(q, (__global const ushort *)(tl.payload + boff[i]));
            R = WL_MAC(R, v, br[i]);
            G = WL_MAC(G, v, bg[i]);
            B = WL_MAC(B, v, bb[i]);
        }
        vstore16(R, 0, pr);
        vstore16(G, 0, pr + P);
        vstore16(B, 0, pr + 2u * P);
    }
}

static void wl_apply_batch(wl_tile tl, __local float *acc, uint P, uint q0, uint q1, uint nb,
                           const uint *boff, const float *br, const float *bg, const float *bb)
{
    wl_apply_slabs(tl, acc, P, q0, q1, nb, boff, br, bg, bb, 0);
}

static void wl_apply_batch8(wl_tile tl, __local float *acc, uint P, uint q0, uint q1, uint nb,
                            const uint *boff, const float *br, const float *bg, const float *bb)
{
    wl_apply_slabs(tl, acc, P, q0, q1, nb, boff, br, bg, bb, 1);
}

/* row_end marks (kernels/wl_contract.h): WL_ROW_STRADDLES, the row's pixel has rows in another
 * tile too; WL_ROW_INNER, not its pixel's last row (that one adds it). */

/* A pixel's value from its rows' sums: rows summed in file order, then the background in the
 * part of the footprint no row covers. The resolve kernels and the product kernels' own
 * epilogue (wl_tile_finish) all come here, so a pixel has the same bits whichever writes it. */
static void wl_pixel_value(float3 *sum, float *cov, float4 v, float coverage)
{
    sum->x = sum->x + v.x;
    sum->y = sum->y + v.y;
    sum->z = sum->z + v.z;
    *cov = *cov + coverage;
}

static void wl_pixel_store(float3 sum, float cov, __global const float *background,
                           uint has_background, uint p, __global float *out)
{
    if (has_background) {
        float w = max(0.0f, 1.0f - cov);
        sum.x = sum.x + w * background[3 * p];
        sum.y = sum.y + w * background[3 * p + 1];
        sum.z = sum.z + w * background[3 * p + 2];
    }
    out[3 * p] = sum.x;
    out[3 * p + 1] = sum.y;
    out[3 * p + 2] = sum.z;
}

/* After a tile's product (all its work-items past the barrier): row r of the tile, from the
 * accumulators. A row whose pixel lies wholly in this tile is summed into the pixel here by the
 * pixel's last row (row_end = the pixel), and written nowhere else; a row of a pixel that
 * straddles two tiles goes to row_out, for the resolve of the leftover pixels. */
static void wl_tile_finish(wl_tile tl, uint r, __local const float *acc, uint P,
                           __global const float4 *row_factor, __global float4 *row_out,
                           __global const uint *row_end, __global const uint *pixel_rows,
                           __global const float *background, uint has_background,
                           __global float *out)
{
    const uint g = tl.row0 + r, p = row_end[g];
    if (p == WL_ROW_INNER) return;
    if (p == WL_ROW_STRADDLES) {
        float4 f = row_factor[g];
        row_out[g] = (float4)(acc[r] * f.x, acc[P + r] * f.y, acc[2u * P + r] * f.z, 0.0f);
        return;
    }
    float3 sum = (float3)(0.0f);
    float cov = 0.0f;
    for (uint i = pixel_rows[2 * p]; i <= g; i++) {
        const uint li = i - tl.row0;
        float4 f = row_factor[i];
        wl_pixel_value(&sum, &cov,
                       (float4)(acc[li] * f.x, acc[P + li] * f.y, acc[2u * P + li] * f.z, 0.0f), f.w);
    }
    wl_pixel_store(sum, cov, background, has_background, p, out);
}

/* CPUs: work-item lid owns the 16-row chunks [q0, q1) of the tile; dense columns are applied up
 * to WL_BATCH per pass over a chunk (three float16 accumulators in registers), sparse ones entry
 * by entry; matches come through a ring (wl_ring_fill, wl_ring_prefetch). No barriers: nobody
 * touches another's rows. acc: 3 planes of P floats (R, G, B), P = tile_rows rounded up to 16
 * (slabs carry that padding). touched: {entries, bytes} per tile. rank: the rank table
 * (rank_words per tile) or, with rank_words 0, a dummy. */
__kernel void wl_relight_tiles_chunks(__global const uint *tiles, __global const uchar *blocks,
                                      const uint wide, const uint tile_rows, const uint rows,
                                      __global const uint *sel_index,
                                      __global const float *sel_rgb, const uint sel_count,
                                      __global const float4 *row_factor, __global float4 *row_out,
                                      __global uint *touched, __global const uint2 *rank,
                                      const uint rank_words, __global const uint *row_end,
                                      __global const uint *pixel_rows,
                                      __global const float *background, const uint has_background,
                                      __global float *out, __local float *acc)
{
    const uint t = get_group_id(0), lid = get_local_id(0), L = get_local_size(0);
    const wl_tile tl = wl_tile_open(tiles, blocks, wide, tile_rows, rows, t);
    const wl_rank rk = {rank_words ? rank + (ulong)t * rank_words : NULL};
    const uint P = (tile_rows + 15u) & ~15u, chunks = (tl.nrows + 15u) / 16u;
    const uint per = (chunks + L - 1u) / L, q0 = min(chunks, lid * per), q1 = min(chunks, q0 + per);
    const uint half_words = ((tl.nrows + 15u) & ~15u) / 2u;
    for (uint q = q0; q < q1; q++) {
        vstore16((float16)0.0f, 0, acc + 16u * q);
        vstore16((float16)0.0f, 0, acc + P + 16u * q);
        vstore16((float16)0.0f, 0, acc + 2u * P + 16u * q);
    }
    uint streamed = 0, bytes = 0, nb = 0, kind = 0; /* kind: the queued slabs' */
    uint boff[WL_BATCH];
    float br[WL_BATCH], bg[WL_BATCH], bb[WL_BATCH];
    wl_merge m = {0u, 0u};
    wl_ring ring;
    ring.head = ring.tail = ring.pf = 0u;
    ring.done = 0;
    while (1) {
        if (!ring.done && ring.head - ring.tail <= WL_RING - WL_FILL)
            wl_ring_fill(tl, wide, sel_index, sel_count, rk, half_words, &m, &ring);
        wl_ring_prefetch(tl, &ring);
        if (ring.tail == ring.head) break;
        const uint i = ring.tail++ % WL_RING;
        const uint s = ring.s[i], b = ring.b[i], e = ring.e[i], dense = ring.dense[i];
        if (dense) {
            /* A batch holds one kind of slab; another kind flushes it first (order kept). */
            if (nb && dense != kind) {
                if (kind == WL_BYTES) wl_apply_batch8(tl, acc, P, q0, q1, nb, boff, br, bg, bb);
                else wl_apply_batch(tl, acc, P, q0, q1, nb, boff, br, bg, bb);
                nb = 0;
            }
            kind = dense;
            const int by = dense == WL_BYTES;
            const float f = by ? as_float(tl.payload[b]) : 1.0f;
            boff[nb] = by ? b + 1u : b;
            br[nb] = by ? sel_rgb[3 * s] * f : sel_rgb[3 * s];
            bg[nb] = by ? sel_rgb[3 * s + 1] * f : sel_rgb[3 * s + 1];
            bb[nb] = by ? sel_rgb[3 * s + 2] * f : sel_rgb[3 * s + 2];
            if (++nb == WL_BATCH) {
                if (by) wl_apply_batch8(tl, acc, P, q0, q1, nb, boff, br, bg, bb);
                else wl_apply_batch(tl, acc, P, q0, q1, nb, boff, br, bg, bb);
                nb = 0;
            }
            streamed += tl.nrows;
            bytes += 4u * (e - b) + 4u;
        } else {
            /* Flush the batch first: each row sees its columns in ascending order. */
            if (nb && kind == WL_BYTES) wl_apply_batch8(tl, acc, P, q0, q1, nb, boff, br, bg, bb);
            else if (nb) wl_apply_batch(tl, acc, P, q0, q1, nb, boff, br, bg, bb);
            nb = 0;
            wl_add_sparse(tl.payload, b, e, sel_rgb[3 * s], sel_rgb[3 * s + 1], sel_rgb[3 * s + 2],
                          acc, P, 16u * q0, 16u * q1);
            streamed += e - b;
            bytes += 4u * (e - b) + 4u;
        }
    }
    if (nb && kind == WL_BYTES) wl_apply_batch8(tl, acc, P, q0, q1, nb, boff, br, bg, bb);
    else if (nb) wl_apply_batch(tl, acc, P, q0, q1, nb, boff, br, bg, bb);
    barrier(CLK_LOCAL_MEM_FENCE); /* a pixel's rows may be another work-item's */
    for (uint r = 16u * q0; r < min(16u * q1, tl.nrows); r++)
        wl_tile_finish(tl, r, acc, P, row_factor, row_out, row_end, pixel_rows, background,
                       has_background, out);
    if (lid == 0) {
        touched[2 * t] = streamed;
        touched[2 * t + 1] = bytes;
    }
}

/* GPUs: work-item lid owns rows lid, lid + L, ... (coalesced slab reads); the same additions per
 * row in the same order as the chunk kernel, so both give the same bits. */
__kernel void wl_relight_tiles_rows(__global const uint *tiles, __global const uchar *blocks,
                                    const uint wide, const uint tile_rows, const uint rows,
                                    __global const uint *sel_index, __global const float *sel_rgb,
                                    const uint sel_count, __global const float4 *row_factor,
                                    __global float4 *row_out, __global uint *touched,
                                    __global const uint2 *rank, const uint rank_words,
                                    __global const uint *row_end, __global const uint *pixel_rows,
                                    __global const float *background, const uint has_background,
                                    __global float *out, __local float *acc)
{
    const uint t = get_group_id(0), lid = get_local_id(0), L = get_local_size(0);
    const wl_tile tl = wl_tile_open(tiles, blocks, wide, tile_rows, rows, t);
    const wl_rank rk = {rank_words ? rank + (ulong)t * rank_words : NULL};
    const uint P = (tile_rows + 15u) & ~15u;
    const uint half_words = ((tl.nrows + 15u) & ~15u) / 2u;
    for (uint r = lid; r < tl.nrows; r += L) acc[r] = acc[P + r] = acc[2u * P + r] = 0.0f;
    uint streamed = 0, bytes = 0, c, s;
    wl_merge m = {0u, 0u};
    while (wl_next_match(tl, wide, sel_index, sel_count, rk, &m, &c, &s)) {
        uint w = tl.desc[c], b = c ? tl.desc[c - 1] & ~WL_WLT_DENSE_FLAG : 0u;
        const uint e = w & ~WL_WLT_DENSE_FLAG;
        float lr = sel_rgb[3 * s], lg = sel_rgb[3 * s + 1], lb = sel_rgb[3 * s + 2];
        if ((w & WL_WLT_DENSE_FLAG) && e - b != half_words) {
            const float f = as_float(tl.payload[b]);
            const float fr = lr * f, fg = lg * f, fb = lb * f;
            __global const char *slab = (__global const char *)(tl.payload + b + 1u);
            for (uint r = lid; r < tl.nrows; r += L) {
                float v = (float)slab[r];
                acc[r] = WL_MAC(acc[r], v, fr);
                acc[P + r] = WL_MAC(acc[P + r], v, fg);
                acc[2u * P + r] = WL_MAC(acc[2u * P + r], v, fb);
            }
            streamed += tl.nrows;
            bytes += 4u * (e - b) + 4u;
        } else if (w & WL_WLT_DENSE_FLAG) {
            __global const ushort *slab = (__global const ushort *)(tl.payload + b);
            for (uint r = lid; r < tl.nrows; r += L) {
                float v = wl_half_value(slab[r]);
                acc[r] = WL_MAC(acc[r], v, lr);
                acc[P + r] = WL_MAC(acc[P + r], v, lg);
                acc[2u * P + r] = WL_MAC(acc[2u * P + r], v, lb);
            }
            streamed += tl.nrows;
            bytes += 4u * (e - b) + 4u;
        } else {
            for (uint k = b; k < e; k++) {
                uint x = tl.payload[k], r = x >> 16;
                if (r % L != lid) continue;
                float v = wl_half_value((ushort)x);
                acc[r] = WL_MAC(acc[r], v, lr);
                acc[P + r] = WL_MAC(acc[P + r], v, lg);
                acc[2u * P + r] = WL_MAC(acc[2u * P + r], v, lb);
            }
            streamed += e - b;
            bytes += 4u * (e - b) + 4u;
        }
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    for (uint r = lid; r < tl.nrows; r += L)
        wl_tile_finish(tl, r, acc, P, row_factor, row_out, row_end, pixel_rows, background,
                       has_background, out);
    if (lid == 0) {
        touched[2 * t] = streamed;
        touched[2 * t + 1] = bytes;
    }
}

/* pixel_rows: {first row, row count} per pixel; row_factor.w the row's coverage. Rows are summed
 * in file order; the background fills the part of the footprint no row covers. */
static void wl_resolve_pixel(uint p, __global const uint *pixel_rows, __global const float4 *row_out,
                             __global const float4 *row_factor, __global const float *background,
                             uint has_background, __global float *out)
{
    const uint first = pixel_rows[2 * p], count = pixel_rows[2 * p + 1];
    float3 sum = (float3)(0.0f);
    float cov = 0.0f;
    for (uint i = first; i < first + count; i++)
        wl_pixel_value(&sum, &cov, row_out[i], row_factor[i].w);
    wl_pixel_store(sum, cov, background, has_background, p, out);
}

/* Every pixel (the SH baseline's rows, lib/double_product/sh_transport.c). */
__kernel void wl_relight_resolve(__global const uint *pixel_rows, __global const float4 *row_out,
                                 __global const float4 *row_factor,
                                 __global const float *background, const uint has_background,
                                 const uint pixels, __global float *out)
{
    const uint p = get_global_id(0);
    if (p < pixels)
        wl_resolve_pixel(p, pixel_rows, row_out, row_factor, background, has_background, out);
}

/* The pixels the product kernels leave (lib/double_product/transport.c, build_finish): those without rows and
 * those whose rows straddle two tiles. */
__kernel void wl_relight_resolve_list(__global const uint *list, const uint count,
                                      __global const uint *pixel_rows,
                                      __global const float4 *row_out,
                                      __global const float4 *row_factor,
                                      __global const float *background, const uint has_background,
                                      __global float *out)
{
    const uint i = get_global_id(0);
    if (i < count)
        wl_resolve_pixel(list[i], pixel_rows, row_out, row_factor, background, has_background, out);
}
