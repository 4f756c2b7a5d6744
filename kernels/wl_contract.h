/* The host-kernel contract: every constant that both the host (lib/, C11) and the kernels
 * (kernels/, OpenCL C 1.2) rely on, defined once. Plain #defines, valid in both languages; the
 * host includes it (lib/core/wl_internal.h, lib/formats/wlt.h), and lib/core/context.c prepends
 * it, then kernels/common.cl, to every program it builds. Changing a value here changes every
 * embedded program's MD5 (cmake/EmbedKernels.cmake), so no stale kernel binary survives it. */
#ifndef WL_CONTRACT_H
#define WL_CONTRACT_H

/* Cube faces (docs/CONVENTIONS.md). */
#define WL_FACES 6

/* .wlt tile blocks (docs/TRANSPORT.md; lib/formats/wlt.c writes and checks them,
 * kernels/double_product/sparse_product.cl reads them): bit 31 of a column's descriptor word
 * marks a dense slab; the other bits are the column's exclusive end in payload words. */
#define WL_WLT_DENSE_FLAG 0x80000000u
/* A dense slab is padded to a multiple of this many rows: the product reads it as float16
 * chunks (the kernel refuses to build with another value). */
#define WL_WLT_SLAB_ROWS 16

/* The per-row marks of row_end (lib/double_product/transport.c, build_finish; read by the product
 * kernels' wl_tile_finish); any other value is the pixel the row finishes. */
#define WL_ROW_STRADDLES 0xffffffffu /* the row's pixel has rows in another tile too */
#define WL_ROW_INNER 0xfffffffeu     /* not its pixel's last row; that one adds it */

/* The SH projection of lighting (lib/sphere/sh.c, kernels/sphere/sh.cl wl_sh_project). */
#define WL_SH_BLOCK 8    /* coefficients per projection group: one float8 lane each */
#define WL_SH_CHUNKS 128 /* leaves of its reduction tree over texels, a power of two */
#define WL_SH_RUN 16     /* texels a leaf sums in order before its pairwise cascade */

/* The SH projection of transport rows (lib/double_product/sh_transport.c, kernels/sphere/sh.cl
 * wl_sh_project_rows): rows per work-item; the host pads a chunk to a multiple of it. */
#define WL_SHT_ROWS 8u
/* SH terms per block of the row projection's table and of the SH product (kernels/sphere/sh.cl
 * reads a block as one float16; the kernel refuses to build with another value). */
#define WL_SHT_TERM_BLOCK 16

/* The lighting selection (lib/wavelet/select.c, kernels/wavelet/select.cl): the radix select's
 * digits (bins per pass, passes over a 32-bit key), the largest group the host launches (the
 * kernels' scan arrays), and the schemes as the kernel takes them (the values of the public
 * wl_select_scheme, checked in lib/wavelet/select.c). */
#define WL_SEL_BINS 256
#define WL_SEL_PASSES 4
#define WL_SEL_MAX_LOCAL 256
#define WL_SEL_MAGNITUDE 0
#define WL_SEL_TRANSPORT 1
#define WL_SEL_AREA 2

/* The triple product's quadtree keys (lib/triple_product/tripling.c writes them,
 * kernels/triple_product/triple.cl reads them; docs/TRIPLE.md): face << 24 | Morton code of the
 * square's top-left texel (18 bits) << 6 | depth (4 bits) << 2 | type (2 bits); and the ancestor
 * stack of the walk, depths 0 .. log2 WL_CUBE_MAX (512). */
#define WL_TRIPLE_KEY_FACE_SHIFT 24
#define WL_TRIPLE_KEY_MORTON_SHIFT 6
#define WL_TRIPLE_KEY_MORTON_MASK 0x3ffffu
#define WL_TRIPLE_KEY_NODE_SHIFT 2   /* key >> 2: the square (face, Morton code, depth) */
#define WL_TRIPLE_KEY_DEPTH_MASK 15u /* of key >> WL_TRIPLE_KEY_NODE_SHIFT */
#define WL_TRIPLE_KEY_TYPE_MASK 3u   /* H, V, D (the scaling value: 0 at depth 0) */
#define WL_TRIPLE_STACK 10

#endif
