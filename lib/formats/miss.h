/* Private to the library: the ".miss" side file of an image-mode precompute (out_path + ".miss",
 * docs/FORMATS.md): per pixel, which of its S x S camera samples missed the scene, and the camera
 * they were traced from, so a render can fill those samples with the environment. Written by the
 * precompute, read by wl_background_from_misses and wl_miss_info_read; no device needed. */
#ifndef WL_MISS_H
#define WL_MISS_H

#include <stddef.h>
#include <stdint.h>

#include "io/io.h"
#include "scene/scene.h"

#define WL_MISS_MAGIC "WLMISS01" /* version 1 had the same magic and its version at byte 8 */
#define WL_MISS_VERSION 2u       /* 2: in the library's container (docs/FORMATS.md) */
#define WL_MISS_META_BYTES 256u

/* A .miss file: what the writer is given, and what the parser finds (pointers into its bytes). */
typedef struct wl_miss_view {
    unsigned width, height, S; /* pixels, samples per pixel edge (the adaptive pattern's grid M) */
    unsigned adaptive;         /* 1: the adaptive pixel pattern (docs/PRECOMPUTE.md); 0: fixed */
    double tolerance;          /* the adaptive pattern's aa_tolerance; 0 when fixed */
    uint64_t job_hash;
    wl_camera camera;          /* the precompute's, checked by wl_camera_problem */
    const uint8_t *masks;      /* width * height u64: bit j set = sample j missed */
} wl_miss_view;

/* Checks everything a reader relies on: the frame, META, S in [1, WL_MAX_SAMPLES], the camera,
 * no mask bit past S^2. On failure err holds the code and a message for the caller to prefix
 * with the path. */
wl_result wl_miss_parse(const uint8_t *data, size_t size, wl_miss_view *v, wl_io_error *err);
/* Maps path and parses it (lib/formats/miss_info.c, in the library target): on success *v points
 * into *data, which the caller unmaps with wl_file_unmap(*data, *size); on failure the context's
 * message names the file and nothing stays mapped. */
wl_result wl_miss_map(wl_context ctx, const char *path, wl_miss_view *v, const uint8_t **data,
                      size_t *size);
/* Writes v (masks: width * height u64, host order) to path atomically. */
wl_result wl_miss_write(const char *path, const wl_miss_view *v, wl_io_error *err);

#endif
