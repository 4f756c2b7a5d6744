/* Editing files of the library's container (lib/io/io.h, docs/FORMATS.md) in tests and fuzz
 * harnesses: find a section by tag, and reseal a mutated file (every section's CRC whose bytes lie
 * inside the buffer, then the header's), so that a mutation reaches the checks behind the CRCs. */
#ifndef WL_TEST_CONTAINER_EDIT_H
#define WL_TEST_CONTAINER_EDIT_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "io/io.h"

#define WL_TEST_NO_SECTION ((size_t)-1)

static inline uint32_t wl_test_get32(const uint8_t *b, size_t at)
{
    uint32_t v;
    memcpy(&v, b + at, 4);
    return v;
}

/* The table entry of the section tagged tag (its offset in the file), or WL_TEST_NO_SECTION. */
static inline size_t wl_test_section_entry(const uint8_t *b, size_t size, const char *tag)
{
    if (size < 36) return WL_TEST_NO_SECTION;
    uint32_t count = wl_test_get32(b, 12);
    for (uint32_t s = 0; s < count && 32 + 32 * (size_t)s + 32 <= size; s++)
        if (!memcmp(b + 32 + 32 * (size_t)s, tag, 4)) return 32 + 32 * (size_t)s;
    return WL_TEST_NO_SECTION;
}

/* Offset of the section's bytes, or WL_TEST_NO_SECTION. */
static inline size_t wl_test_section(const uint8_t *b, size_t size, const char *tag, uint64_t *bytes)
{
    size_t e = wl_test_section_entry(b, size, tag);
    if (e == WL_TEST_NO_SECTION) return e;
    uint64_t off, n;
    memcpy(&off, b + e + 8, 8);
    memcpy(&n, b + e + 16, 8);
    if (bytes) *bytes = n;
    return off <= size ? (size_t)off : WL_TEST_NO_SECTION;
}

static inline void wl_test_reseal(uint8_t *b, size_t size)
{
    if (size < 36) return;
    uint32_t count = wl_test_get32(b, 12);
    if (count > WL_CONTAINER_MAX_SECTIONS) count = WL_CONTAINER_MAX_SECTIONS;
    size_t hb = 32 + 32 * (size_t)count + 4;
    for (uint32_t s = 0; s < count && 32 + 32 * (size_t)s + 32 <= size; s++) {
        uint8_t *e = b + 32 + 32 * (size_t)s;
        uint64_t off, n;
        memcpy(&off, e + 8, 8);
        memcpy(&n, e + 16, 8);
        if (off <= size && n <= size - off) {
            uint32_t c = wl_crc32(0, b + off, (size_t)n);
            memcpy(e + 24, &c, 4);
        }
    }
    if (hb <= size) {
        uint32_t c = wl_crc32(0, b, hb - 4);
        memcpy(b + hb - 4, &c, 4);
    }
}

#endif
