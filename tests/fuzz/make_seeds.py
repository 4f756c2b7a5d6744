#!/usr/bin/env python3
"""Writes the seed inputs of the fuzz corpora that are made from text (tests/fuzz/corpus/<target>/
seed-*): scenes, meshes, .wlt journal records and the hostile inputs of
tests/hostile/make_hostile.py. Run it from the
repository root after changing a seed's source; the binary seeds of .wlt, .sh, .miss and images
are copied from files the tools write (docs/RELIABILITY.md says how).

Usage: tests/fuzz/make_seeds.py HOSTILE_DIR   (a folder make_hostile.py wrote)"""
import glob
import os
import re
import struct
import sys
import zlib

root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
corpus = os.path.join(root, "tests", "fuzz", "corpus")


def put(target, name, data):
    os.makedirs(os.path.join(corpus, target), exist_ok=True)
    with open(os.path.join(corpus, target, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def scenes(hostile):
    # The repository's scenes, their files renamed to the harness's stubs (fuzz_scene.c).
    for path in sorted(glob.glob(os.path.join(root, "tests", "e2e", "*.xml")) +
                       glob.glob(os.path.join(root, "data", "scenes", "*.xml"))):
        text = open(path).read()
        text = re.sub(r'value="[^"]*\.exr"', 'value="env.exr"', text)
        text = re.sub(r'value="[^"]*\.ply"', 'value="mesh.ply"', text)
        text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
        put("scene", "seed-" + os.path.basename(path), text)
    # Plugins the repository's scenes do not use.
    put("scene", "seed-meshes.xml", '''<scene version="3.0.0">
<default name="a" value="0.5"/>
<bsdf type="twosided" id="two"><bsdf type="roughconductor"><string name="distribution" value="beckmann"/>
<float name="alpha" value="$a"/></bsdf></bsdf>
<sensor type="perspective"><float name="fov" value="45"/><string name="fov_axis" value="y"/>
<float name="near_clip" value="0.1"/><float name="far_clip" value="100"/>
<transform name="to_world"><matrix value="1 0 0 0 0 1 0 0 0 0 1 5 0 0 0 1"/></transform>
<film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="8"/></film></sensor>
<shape type="obj"><string name="filename" value="mesh.obj"/><ref id="two"/>
<transform name="to_world"><rotate z="1" angle="45"/><scale x="2" y="1" z="1"/></transform></shape>
<shape type="ply"><string name="filename" value="mesh.ply"/><boolean name="flip_normals" value="true"/>
<bsdf type="diffuse"><float name="reflectance" value="0.3"/></bsdf></shape>
<shape type="obj"><string name="filename" value="tri.obj"/><boolean name="face_normals" value="true"/></shape>
<emitter type="constant"><rgb name="radiance" value="1, 0.5, 0.25"/></emitter>
</scene>''')
    for name in ("bomb_memory", "bomb_time", "int_overflow", "camera_offset", "camera_far",
                 "camera_near", "camera_lookat"):
        put("scene", "hostile-" + name + ".xml", open(os.path.join(hostile, name + ".xml")).read())
    put("scene", "hostile-deep.xml", '<scene version="3.0.0">' + "<a>" * 100)


def meshes(hostile):
    # First byte: bit 0 = PLY or OBJ, bit 1 = the scene's or the vertex-mode reader (fuzz_mesh.c).
    ply = open(os.path.join(hostile, "quad.ply")).read()
    put("mesh", "seed-quad.ply", b"\0" + ply.encode())
    tri = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
           "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
           "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
           "0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n")
    put("mesh", "seed-tri-normals.ply", b"\0" + tri.encode())
    head = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n"
            "property float y\nproperty float z\nelement face 2\n"
            "property list uchar int vertex_indices\nend_header\n").encode()
    body = struct.pack("<12f", 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0)
    body += struct.pack("<B3i", 3, 0, 1, 2) + struct.pack("<B3i", 3, 0, 2, 3)
    put("mesh", "seed-binary.ply", b"\0" + head + body)
    put("mesh", "seed-quad.obj", b"\1" + open(os.path.join(hostile, "quad.obj"), "rb").read())
    put("mesh", "seed-normals.obj", b"\1v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\n"
        b"f 1/1/1 2/1/1 3/1/1\no second\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf -3 -2 -1\n")
    # The same files through the vertex-mode reader (bit 1 of the first byte).
    for path in sorted(glob.glob(os.path.join(corpus, "mesh", "seed-*"))):
        name = os.path.basename(path)
        if not name.startswith("seed-v-"):
            data = open(path, "rb").read()
            put("mesh", "seed-v-" + name[5:], bytes([data[0] | 2]) + data[1:])
    for name in ("bad_index.ply", "huge_count.ply"):
        put("mesh", "hostile-" + name, b"\0" + open(os.path.join(hostile, name), "rb").read())


def journal_record(rows, N=24):
    """One record of the .wlt journal (lib/formats/wlt.c journal_append) for fuzz_journal's job."""
    head, idx, val = b"", b"", b""
    for pixel, entries in rows:
        head += struct.pack("<I5fI", pixel, 0.5, 0.5, 0.5, 1.0, 2.0, len(entries))
        idx += b"".join(struct.pack("<I", i) for i, _ in entries)
        val += b"".join(struct.pack("<H", h) for _, h in entries)
    body = head + idx + val
    body += b"\0" * (-len(body) % 8) + struct.pack("<%dd" % N, *([0.25] * N))
    h = b"WLJC" + struct.pack("<IQI", len(rows), len(body), zlib.crc32(body))
    return h + struct.pack("<I", zlib.crc32(h)) + body


def journals():
    half1, half_half = 0x3C00, 0x3800
    full = [(p, [(0, half1), (5, half_half), (23, half1)]) for p in range(4)]
    rest = [(p, [(1, half1)]) for p in range(4, 8)]
    put("journal", "seed-two-records", journal_record(full) + journal_record(rest))
    put("journal", "seed-torn-tail", journal_record(full) + journal_record(rest)[:-7])
    put("journal", "seed-short-then-more", journal_record(full[:2]) + journal_record(rest))
    put("journal", "seed-empty-rows", journal_record([(p, []) for p in range(4)]))
    put("journal", "seed-empty", b"")


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    scenes(sys.argv[1])
    meshes(sys.argv[1])
    journals()


if __name__ == "__main__":
    main()
