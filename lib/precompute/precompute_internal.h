/* Private to the library: what the precompute's side files share with their readers (the ".miss"
 * file of image mode, read back by wl_background_from_misses; docs/PRECOMPUTE.md). */
#ifndef WL_PRECOMPUTE_INTERNAL_H
#define WL_PRECOMPUTE_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "scene/scene.h"
#include "formats/wlt.h"

#define WL_MISS_MAGIC "WLMISS01"
#define WL_MISS_VERSION 1u
/* magic, version, width, height, S, job hash, camera (to_world[16], fov_x, near, far,
 * principal offset x, y as f64), zero padding; then width * height u64 masks and a CRC-32. */
#define WL_MISS_HEADER_BYTES 256

/* A validated .miss file in memory (lib/formats/miss.c): pointers into the caller's bytes. */
typedef struct wl_miss_view {
    unsigned width, height, S; /* pixels, samples per pixel edge */
    uint64_t job_hash;
    wl_camera camera;          /* the precompute's, checked by wl_camera_problem */
    const uint8_t *masks;      /* width * height u64: bit j set = sample j missed */
} wl_miss_view;

/* Checks everything a reader relies on, needing no device: magic, version, size, checksum,
 * S in [1, WL_MAX_SAMPLES], the camera, no mask bit past S^2. On failure err holds the code and
 * a message for the caller to prefix with the path. */
wl_result wl_miss_parse(const uint8_t *data, size_t size, wl_miss_view *v, wl_wlt_error *err);

#endif
