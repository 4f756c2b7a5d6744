"""The library's sectioned container (lib/io/io.h, docs/FORMATS.md) for test scripts: build one,
read its table, reseal one after an edit. Bytes 0..7 magic, u32 version, u32 section count,
u32 alignment, u32 header bytes (32 + 32 x count + 4), u64 file bytes; per section tag[4], u32 0,
u64 offset, u64 bytes, u32 CRC-32, u32 0; the CRC-32 of all that; sections at multiples of the
alignment, zeros between."""
import struct
import zlib


def build(magic, version, sections, align=64):
    """sections: [(tag, bytes)] in order."""
    count = len(sections)
    hb = 32 + 32 * count + 4
    at, table, body = hb, b"", b""
    for tag, data in sections:
        off = (at + align - 1) // align * align
        body += b"\0" * (off - at) + data
        table += tag.encode() + struct.pack("<IQQII", 0, off, len(data), zlib.crc32(data), 0)
        at = off + len(data)
    head = magic.encode() + struct.pack("<IIIIQ", version, count, align, hb, at) + table
    return head + struct.pack("<I", zlib.crc32(head)) + body


def sections(b):
    """{tag: (offset, size)} of a container's table (not validated)."""
    count = struct.unpack_from("<I", b, 12)[0]
    out = {}
    for s in range(count):
        e = 32 + 32 * s
        off, n = struct.unpack_from("<QQ", b, e + 8)
        out[b[e:e + 4].decode("latin-1")] = (off, n)
    return out


def reseal(b):
    """Recomputes every section's CRC and the header's, in place (b: bytearray)."""
    count = struct.unpack_from("<I", b, 12)[0]
    for s in range(count):
        e = 32 + 32 * s
        off, n = struct.unpack_from("<QQ", b, e + 8)
        struct.pack_into("<I", b, e + 24, zlib.crc32(bytes(b[off:off + n])))
    hb = 32 + 32 * count + 4
    struct.pack_into("<I", b, hb - 4, zlib.crc32(bytes(b[:hb - 4])))
    return b
