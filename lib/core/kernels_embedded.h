/* The OpenCL sources of kernels/, embedded at build time (cmake/EmbedKernels.cmake). */
#ifndef WL_KERNELS_EMBEDDED_H
#define WL_KERNELS_EMBEDDED_H

#include <stddef.h>

typedef struct wl_kernel_source {
    const char *name;            /* file name without .cl */
    const unsigned char *data;   /* the source, NUL-terminated */
    size_t size;                 /* bytes, without the NUL */
    const char *md5;             /* of the text built: the preludes before it, then the file */
} wl_kernel_source;

/* The first wl_kernel_prelude_count entries are the prelude (kernels/wl_contract.h, then
 * kernels/common.cl), prepended in that order to every program; the programs follow. */
extern const wl_kernel_source wl_kernel_sources[];
extern const unsigned wl_kernel_source_count;
extern const unsigned wl_kernel_prelude_count;

#endif
