/* Non-linear approximation of lighting: the priority key of every planar RGB Haar coefficient, an
 * exact radix select of the k largest keys (ties to the lower index), their compaction in index
 * order, the gather of a fixed index set (linear wavelets), and the scatter back to a dense planar
 * vector. Only integer counts cross work-items, so the result is the same on every device and
 * work-group size. */

/* The key is defined as IEEE single arithmetic in a fixed order; a fused multiply-add would round
 * differently on devices that have one. */
#pragma OPENCL FP_CONTRACT OFF

/* WL_SEL_BINS, WL_SEL_PASSES, WL_SEL_MAX_LOCAL (the host never launches larger groups: the scan
 * arrays below) and the WL_SEL_* schemes come from kernels/wl_contract.h. */

/* The square of wl_haar_support_area: 1 for a scaling coefficient, 1 / h^4 in a band of size h.
 * A power of two, so weighting by it rounds nothing. */
static float wl_support_area_sq(uint n, uint i)
{
    uint nn = n * n;
    uint li = i % nn;
    uint y = li / n, x = li - y * n;
    uint mx = max(x, y);
    if (mx == 0u) return 1.0f;
    uint lg = 31u - clz(mx);
    return as_float((127u - 4u * lg) << 23);
}

/* Non-negative priorities as uints order like the floats; -0 and NaN become 0 (never preferred). */
static uint wl_priority_key(float p) { return p > 0.0f ? as_uint(p) : 0u; }

/* The contiguous slice of [0, count) that member `part` of `parts` owns. */
static void wl_slice(uint count, uint part, uint parts, uint *lo, uint *hi)
{
    uint per = count / parts, extra = count % parts;
    *lo = part * per + min(part, extra);
    *hi = *lo + per + (part < extra ? 1u : 0u);
}

/* This work-item's indices: groups own fixed slices of [0, n_total) (set by the host, not by the
 * group size), and work-items own sub-slices of their group's. */
static void wl_my_range(uint n_total, uint *lo, uint *hi)
{
    uint glo, ghi;
    wl_slice(n_total, get_group_id(0), get_num_groups(0), &glo, &ghi);
    uint a, b;
    wl_slice(ghi - glo, get_local_id(0), get_local_size(0), &a, &b);
    *lo = glo + a;
    *hi = glo + b;
}

/* A group of one work-item (what CPUs get) owns its histogram and skips the locked instruction. */
#define WL_HIST_ADD(hist, bin, count)                                                       \
    do {                                                                                    \
        if (get_local_size(0) == 1u)                                                        \
            (hist)[bin] += (count);                                                         \
        else                                                                                \
            atomic_add(&(hist)[bin], (count));                                              \
    } while (0)

/* Adds runs of equal digits with one atomic each: a CPU pays a locked instruction per atomic,
 * and neighbouring coefficients often share a digit (always, for ties). */
#define WL_RUN_ADD(hist, run_bin, run, d)                                                   \
    do {                                                                                    \
        if ((d) != (run_bin)) {                                                             \
            if (run) WL_HIST_ADD(hist, run_bin, run);                                       \
            (run_bin) = (d);                                                                \
            (run) = 0u;                                                                     \
        }                                                                                   \
        (run)++;                                                                            \
    } while (0)

static void wl_zero_hist(__local uint *h)
{
    for (uint b = get_local_id(0); b < WL_SEL_BINS; b += get_local_size(0)) h[b] = 0u;
    barrier(CLK_LOCAL_MEM_FENCE);
}

static void wl_store_hist(__local uint *h, __global uint *hist, uint pass)
{
    barrier(CLK_LOCAL_MEM_FENCE);
    __global uint *row = hist + ((size_t)pass * get_num_groups(0) + get_group_id(0)) * WL_SEL_BINS;
    for (uint b = get_local_id(0); b < WL_SEL_BINS; b += get_local_size(0)) row[b] = h[b];
}

/* Consumes the histograms of `pass` (digit bits 24 - 8 pass) taken under state `pass`, and leaves
 * state pass + 1 in st = {prefix, mask, remaining}. Every group computes the same state from the
 * same counts; group 0 also stores it for the next launch. state[0] is {0, 0, k}. */
static void wl_decide(__global const uint *hist, __global uint *state, uint pass, uint k,
                      __local uint *tot, __local uint *st)
{
    uint groups = get_num_groups(0);
    for (uint b = get_local_id(0); b < WL_SEL_BINS; b += get_local_size(0)) {
        uint sum = 0u;
        for (uint g = 0; g < groups; g++) sum += hist[((size_t)pass * groups + g) * WL_SEL_BINS + b];
        tot[b] = sum;
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (get_local_id(0) == 0) {
        uint prefix = pass ? state[4 * pass] : 0u;
        uint mask = pass ? state[4 * pass + 1] : 0u;
        uint rem = pass ? state[4 * pass + 2] : k;
        uint shift = 24u - 8u * pass;
        uint above = 0u;
        /* rem never exceeds the keys under the prefix, so some bin always takes it. */
        for (int b = WL_SEL_BINS - 1; b >= 0; b--) {
            uint c = tot[b];
            if (above + c >= rem) {
                prefix |= (uint)b << shift;
                mask |= 0xffu << shift;
                rem -= above;
                break;
            }
            above += c;
        }
        st[0] = prefix;
        st[1] = mask;
        st[2] = rem;
        if (get_group_id(0) == 0) {
            state[4 * (pass + 1)] = prefix;
            state[4 * (pass + 1) + 1] = mask;
            state[4 * (pass + 1) + 2] = rem;
        }
    }
    barrier(CLK_LOCAL_MEM_FENCE);
}

/* Priority keys of all coefficients, one per work-item (vectorizes on CPUs, coalesces on GPUs).
 * The key is the squared priority |c|^2 w^2, which orders like |c| w but needs no square root:
 * OpenCL lets sqrt err by 3 ulp, which would make ties device dependent, while + and * are
 * correctly rounded everywhere. Evaluated as ((r r + g g) + b b) * (w w), one rounding each.
 * coef: planar [3][total]; weights: total floats (read for the transport scheme only). */
__kernel void wl_select_keys(__global const float *coef, __global const float *weights,
                             const uint n, const uint total, const uint scheme,
                             __global uint *keys)
{
    uint i = get_global_id(0);
    if (i >= total) return;
    float r = coef[i], g = coef[total + i], b = coef[2u * (size_t)total + i];
    float q = r * r;
    q = q + g * g;
    q = q + b * b;
    if (scheme == WL_SEL_TRANSPORT) {
        float w = weights[i];
        q = q * (w * w);
    } else if (scheme == WL_SEL_AREA) {
        q = q * wl_support_area_sq(n, i);
    }
    keys[i] = wl_priority_key(q);
}

/* Radix pass `pass` (digit bits 24 - 8 pass): first decides the previous digit (none for pass 0),
 * then histograms this one among the keys that still match the prefix. */
__kernel void wl_select_hist(__global const uint *keys, const uint total, const uint k,
                             const uint pass, __global uint *hist, __global uint *state)
{
    __local uint h[WL_SEL_BINS];
    __local uint st[3];
    uint prefix = 0u, mask = 0u, shift = 24u - 8u * pass;
    if (pass > 0u) {
        wl_decide(hist, state, pass - 1u, k, h, st);
        prefix = st[0];
        mask = st[1];
        barrier(CLK_LOCAL_MEM_FENCE); /* h held the totals */
    }
    wl_zero_hist(h);
    uint lo, hi;
    wl_my_range(total, &lo, &hi);
    uint run_bin = 0u, run = 0u;
    for (uint i = lo; i < hi; i++) {
        uint key = keys[i];
        if ((key & mask) == prefix) WL_RUN_ADD(h, run_bin, run, (key >> shift) & 0xffu);
    }
    if (run) WL_HIST_ADD(h, run_bin, run);
    wl_store_hist(h, hist, pass);
}

/* Decides the last digit, so state 4 holds the k-th largest key K and how many keys equal to K
 * are kept; then counts per group the keys above K and equal to K: totals[2 g], totals[2 g + 1]. */
__kernel void wl_select_count(__global const uint *keys, const uint total, const uint k,
                              __global const uint *hist, __global uint *state,
                              __global uint *totals)
{
    __local uint tot[WL_SEL_BINS];
    __local uint st[3];
    __local uint cnt[2];
    wl_decide(hist, state, WL_SEL_PASSES - 1u, k, tot, st);
    uint kth = st[0];
    if (get_local_id(0) == 0) cnt[0] = cnt[1] = 0u;
    barrier(CLK_LOCAL_MEM_FENCE);
    uint lo, hi;
    wl_my_range(total, &lo, &hi);
    uint above = 0u, equal = 0u;
    for (uint i = lo; i < hi; i++) {
        uint key = keys[i];
        above += key > kth;
        equal += key == kth;
    }
    atomic_add(&cnt[0], above);
    atomic_add(&cnt[1], equal);
    barrier(CLK_LOCAL_MEM_FENCE);
    if (get_local_id(0) == 0) {
        totals[2 * get_group_id(0)] = cnt[0];
        totals[2 * get_group_id(0) + 1] = cnt[1];
    }
}

/* Writes the kept coefficients in index order: all keys above K, and the first `remaining` keys
 * equal to K. An element's slot is (kept keys above K before it) + min(keys equal to K before
 * it, remaining). out_rgb is interleaved, 3 floats per kept coefficient. */
__kernel void wl_select_emit(__global const float *coef, __global const uint *keys,
                             const uint total, __global const uint *state,
                             __global const uint *totals, __global uint *out_index,
                             __global float *out_rgb)
{
    __local uint above_before[WL_SEL_MAX_LOCAL];
    __local uint equal_before[WL_SEL_MAX_LOCAL];
    uint kth = state[4 * WL_SEL_PASSES], rem = state[4 * WL_SEL_PASSES + 2];
    uint lid = get_local_id(0);
    uint lo, hi;
    wl_my_range(total, &lo, &hi);
    uint above = 0u, equal = 0u;
    for (uint i = lo; i < hi; i++) {
        uint key = keys[i];
        above += key > kth;
        equal += key == kth;
    }
    above_before[lid] = above;
    equal_before[lid] = equal;
    barrier(CLK_LOCAL_MEM_FENCE);
    if (lid == 0) {
        uint a = 0u, e = 0u;
        for (uint g = 0; g < get_group_id(0); g++) {
            a += totals[2 * g];
            e += totals[2 * g + 1];
        }
        for (uint w = 0; w < get_local_size(0); w++) {
            uint ta = above_before[w], te = equal_before[w];
            above_before[w] = a;
            equal_before[w] = e;
            a += ta;
            e += te;
        }
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    above = above_before[lid];
    equal = equal_before[lid];
    for (uint i = lo; i < hi; i++) {
        uint key = keys[i];
        uint slot;
        if (key > kth) {
            slot = above + min(equal, rem);
            above++;
        } else if (key == kth && equal < rem) {
            slot = above + equal;
            equal++;
        } else {
            continue;
        }
        out_index[slot] = i;
        out_rgb[3u * (size_t)slot] = coef[i];
        out_rgb[3u * (size_t)slot + 1u] = coef[total + i];
        out_rgb[3u * (size_t)slot + 2u] = coef[2u * (size_t)total + i];
    }
}

/* Sparse to dense: planar[c][index[j]] = rgb[3 j + c]; planar is zeroed by the host. */
__kernel void wl_select_scatter(__global const uint *index, __global const float *rgb,
                                const uint count, const uint total, __global float *planar)
{
    uint j = get_global_id(0);
    if (j >= count) return;
    uint i = index[j];
    planar[i] = rgb[3u * (size_t)j];
    planar[total + i] = rgb[3u * (size_t)j + 1u];
    planar[2u * (size_t)total + i] = rgb[3u * (size_t)j + 2u];
}

/* A fixed index set (linear wavelets: the k coarsest coefficients, ascending, chosen on the host
 * once per (n, k)) to the selection format: out_index[j] = index[j], out_rgb[3 j + c] =
 * planar[c][index[j]]. Copies only, so it is exact on every device. */
__kernel void wl_select_gather(__global const float *coef, const uint total,
                               __global const uint *index, const uint count,
                               __global uint *out_index, __global float *out_rgb)
{
    uint j = get_global_id(0);
    if (j >= count) return;
    uint i = index[j];
    out_index[j] = i;
    out_rgb[3u * (size_t)j] = coef[i];
    out_rgb[3u * (size_t)j + 1u] = coef[total + i];
    out_rgb[3u * (size_t)j + 2u] = coef[2u * (size_t)total + i];
}
