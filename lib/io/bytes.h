/* Little-endian fields of the file formats (.wlt, its journal, .sh): unaligned loads and stores
 * through memcpy. The library is built for little-endian hosts only (checked in CMakeLists.txt),
 * so a field's bytes are the host's. */
#ifndef WL_BYTES_H
#define WL_BYTES_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

static inline void wl_put32(uint8_t *b, size_t at, uint32_t v) { memcpy(b + at, &v, 4); }
static inline void wl_put64(uint8_t *b, size_t at, uint64_t v) { memcpy(b + at, &v, 8); }
static inline void wl_putf(uint8_t *b, size_t at, float v) { memcpy(b + at, &v, 4); }
static inline void wl_putd(uint8_t *b, size_t at, double v) { memcpy(b + at, &v, 8); }

static inline uint32_t wl_get32(const uint8_t *b, size_t at)
{
    uint32_t v;
    memcpy(&v, b + at, 4);
    return v;
}
static inline uint64_t wl_get64(const uint8_t *b, size_t at)
{
    uint64_t v;
    memcpy(&v, b + at, 8);
    return v;
}
static inline float wl_getf(const uint8_t *b, size_t at)
{
    float v;
    memcpy(&v, b + at, 4);
    return v;
}
static inline double wl_getd(const uint8_t *b, size_t at)
{
    double v;
    memcpy(&v, b + at, 8);
    return v;
}

#endif
