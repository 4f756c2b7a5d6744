/* The sample patterns: S x S jittered pixel samples (box filter), S x S sub-cells per cube texel
 * and the per-texel permutation that gives each pixel sample one sub-cell of every texel, so
 * that the S^2 samples of a pixel use every sub-cell exactly once (docs/PRECOMPUTE.md). */
#include <math.h>
#include <stdlib.h>

#include "trace/sampling.h"

#define PIXEL_SEED 0x5157a11e5eedULL
#define TEXEL_SEED 0x7e4e15ULL

uint64_t wl_hash64(uint64_t x)
{
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

void wl_pixel_sample(unsigned x, unsigned y, unsigned width, unsigned S, unsigned j, double *px,
                     double *py)
{
    if (S == 0) S = 1;
    uint64_t pixel = (uint64_t)y * width + x;
    uint64_t h = wl_hash64((pixel << 6 | (j & 63u)) ^ PIXEL_SEED);
    /* 24-bit uniforms are exact in float and double: the pattern reads the same everywhere. */
    double ux = (double)(h >> 40) * 0x1p-24, uy = (double)((h >> 16) & 0xffffffu) * 0x1p-24;
    *px = x + ((j % S) + ux) / S;
    *py = y + ((j / S) + uy) / S;
}

/* Kensler's hashed permutation of [0, l) ("Correlated Multi-Jittered Sampling", 2013): a
 * bijection for every key p, different keys giving unrelated orders; cycle walking keeps it in
 * range for any l. */
static unsigned kensler_permute(unsigned i, unsigned l, uint32_t p)
{
    uint32_t w = l - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    uint32_t v = i;
    do {
        v ^= p;
        v *= 0xe170893du;
        v ^= p >> 16;
        v ^= (v & w) >> 4;
        v ^= p >> 8;
        v *= 0x0929eb3fu;
        v ^= p >> 23;
        v ^= (v & w) >> 1;
        v *= 1u | p >> 27;
        v *= 0x6935fa69u;
        v ^= (v & w) >> 11;
        v *= 0x74dcb303u;
        v ^= (v & w) >> 2;
        v *= 0x9e501cc3u;
        v ^= (v & w) >> 2;
        v *= 0xc860a3dfu;
        v &= w;
        v ^= v >> 5;
    } while (v >= l);
    return (unsigned)((v + p) % l);
}

unsigned wl_texel_stratum(uint32_t texel, unsigned S, unsigned j)
{
    if (S <= 1) return 0;
    unsigned l = S * S;
    return kensler_permute(j % l, l, (uint32_t)wl_hash64((uint64_t)texel ^ TEXEL_SEED << 32));
}

/* A sub-cell is texel (i S + si, j S + sj) of a cube of n S texels per edge: the same face
 * coordinates, so the solid angles of the S^2 sub-cells sum to their texel's. */
void wl_subcell_eval(unsigned n, unsigned S, unsigned face, unsigned i, unsigned j, unsigned s,
                     double dir[3], double *omega)
{
    unsigned si = i * S + s % S, sj = j * S + s / S;
    wl_cube_texel_dir(n * S, face, si, sj, 0.5, 0.5, dir);
    *omega = wl_cube_texel_solid_angle(n * S, si, sj);
}

wl_subcell *wl_subcells_by_sample(unsigned n, unsigned S)
{
    size_t N = (size_t)6 * n * n, L = (size_t)S * S;
    wl_subcell *out = malloc(N * L * sizeof *out);
    if (!out) return NULL;
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                uint32_t t = (uint32_t)(((size_t)f * n + j) * n + i);
                for (unsigned k = 0; k < L; k++) {
                    double d[3], om;
                    wl_subcell_eval(n, S, f, i, j, wl_texel_stratum(t, S, k), d, &om);
                    wl_subcell *c = &out[k * N + t];
                    c->d[0] = (float)d[0];
                    c->d[1] = (float)d[1];
                    c->d[2] = (float)d[2];
                    c->omega = (float)om;
                }
            }
    return out;
}
