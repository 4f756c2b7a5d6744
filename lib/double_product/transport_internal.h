/* Private to lib/double_product: the transport object that the loader (transport.c) builds and
 * the per-frame product (product.c) reads. */
#ifndef WL_TRANSPORT_INTERNAL_H
#define WL_TRANSPORT_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "core/wl_internal.h"
#include "formats/wlt.h"

struct wl_transport_t {
    wl_context ctx; /* retained */
    wl_wlt_meta meta;
    size_t pixels, rows, tiles, pixels_with_rows;
    uint64_t nnz, bytes, sec_bytes[WL_WLT_SECTIONS];
    uint32_t index_bytes, quantization;
    float *importance;
    uint32_t *touched_host;    /* tiles x {entries, payload bytes} of the last timed frame */
    uint64_t list_bytes;       /* the tiles' column lists and descriptors (an upper bound per
                                  frame: the merge reads only parts of them) */
    uint64_t last_payload, last_rows_bytes;
    cl_mem tiles_dir, blocks, row_factor, pixel_rows, row_out, touched, background, out;
    cl_mem rank;               /* tiles x rank_words {bits, count below}, or a dummy */
    cl_mem row_end, leftover;  /* per row: its pixel if it ends a pixel that lies in its tile (the
                                  product kernel writes that pixel), else a WL_ROW_* mark; the
                                  pixels left to the resolve (no rows, or rows in two tiles) */
    size_t leftover_count;
    size_t fused_pixels, straddle_rows; /* pixels the product kernels write; rows through row_out */
    cl_uint rank_words;        /* 0: no rank table (the kernel searches the column lists) */
    void *blocks_host;         /* CPU devices: the host memory behind `blocks` (see upload) */
    size_t blocks_host_bytes;
};

#endif
