/* Private to the library: what the precompute's side files share with their readers (the ".miss"
 * file of image mode, read back by wl_background_from_misses; docs/PRECOMPUTE.md). */
#ifndef WL_PRECOMPUTE_INTERNAL_H
#define WL_PRECOMPUTE_INTERNAL_H

#define WL_MISS_MAGIC "WLMISS01"
#define WL_MISS_VERSION 1u
/* magic, version, width, height, S, job hash, camera (to_world[16], fov_x, near, far,
 * principal offset x, y as f64), zero padding; then width * height u64 masks and a CRC-32. */
#define WL_MISS_HEADER_BYTES 256

#endif
