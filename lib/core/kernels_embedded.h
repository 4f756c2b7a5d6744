/* The OpenCL sources of kernels/, embedded at build time (cmake/EmbedKernels.cmake). */
#ifndef WL_KERNELS_EMBEDDED_H
#define WL_KERNELS_EMBEDDED_H

#include <stddef.h>

typedef struct wl_kernel_source {
    const char *name;            /* file name without .cl */
    const unsigned char *data;   /* the source, NUL-terminated */
    size_t size;                 /* bytes, without the NUL */
    const char *md5;             /* of the source file */
} wl_kernel_source;

extern const wl_kernel_source wl_kernel_sources[];
extern const unsigned wl_kernel_source_count;

#endif
