#!/usr/bin/env python3
"""Writes the hostile inputs of docs/RELIABILITY.md into a folder, for tests/hostile.cmake.

Usage: make_hostile.py OUT_DIR [VALID.wlt]

Each input is small and reproduces one defect found by fuzzing or reading the code (issue 9);
the table in docs/RELIABILITY.md says what each now answers. With VALID.wlt (a finished
transport with its .miss beside it), the inputs that need a valid transport next to them are
made too: a .sh whose K spins the square test, and a .miss whose camera holds a NaN.
Standard library only, so that it runs on any Python 3."""
import os
import struct
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "support"))
import wlcontainer  # noqa: E402


def write(out, name, data):
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(os.path.join(out, name), mode) as f:
        f.write(data)


def scenes(out):
    # 1. $param expansion bomb, memory: each <default> repeats the previous one 8 times.
    write(out, "bomb_memory.xml",
          '<scene version="3.0.0"><default name="a0" value="' + "x" * 16 + '"/>' +
          "".join('<default name="a%d" value="%s"/>' % (i, "$a%d" % (i - 1) * 8)
                  for i in range(1, 12)) + '<shape type="$a11"/></scene>')
    # 2. $param expansion bomb, time: XML entities multiply the $ references cheaply.
    write(out, "bomb_time.xml",
          '<!DOCTYPE s [<!ENTITY a "$x$x$x$x$x$x$x$x"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;">'
          '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;">]>'
          '<scene version="3.0.0"><default name="x" value="yyyyyyyyyyyyyyyy"/><shape type="' +
          "&d;" * 16 + '"/></scene>')
    # 3. Deep nesting: 400000 unclosed elements (1.2 MB).
    write(out, "deep.xml", '<scene version="3.0.0">' + "<a>" * 400000)
    # 4. An integer that passes a "> LONG_MAX" test after rounding to double.
    sensor = ('<sensor type="perspective"><float name="fov" value="40"/>%s'
              '<film type="hdrfilm"><integer name="width" value="%s"/>'
              '<integer name="height" value="8"/></film></sensor>')
    cube = '<shape type="cube"/>'
    write(out, "int_overflow.xml", '<scene version="3.0.0">' +
          sensor % ("", "9223372036854775807") + cube + "</scene>")
    # 5. Camera values that made Embree abort the precompute.
    write(out, "camera_offset.xml", '<scene version="3.0.0">' + sensor.replace(
        "%s<film", '<float name="principal_point_offset_x" value="1e100"/>%s<film') %
        ("", "8") + cube + "</scene>")
    write(out, "camera_far.xml", '<scene version="3.0.0">' + sensor % (
        '<transform name="to_world"><lookat origin="0,0,1e39" target="0,0,0"/></transform>', "8") +
        cube + "</scene>")
    write(out, "camera_near.xml", '<scene version="3.0.0">' + sensor % (
        '<float name="near_clip" value="1e300"/><float name="far_clip" value="1e301"/>', "8") +
        cube + "</scene>")
    write(out, "camera_lookat.xml", '<scene version="3.0.0">' + sensor % (
        '<transform name="to_world"><lookat origin="0,0,1" target="0,0,1"/></transform>', "8") +
        cube + "</scene>")
    # 8. Meshes: a quad OBJ through the vertex-mode reader (a use after free), and a PLY whose
    # face names vertex 1000000 of 3 (Assimp crashed in its post-processing).
    write(out, "quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    # The same quad as the mesh beside a vertex-mode transport (T.wlt.ply), which the vertex
    # reader reads as it is (tests/hostile.cmake puts it there).
    write(out, "quad.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
          "property float y\nproperty float z\nelement face 1\n"
          "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
          "4 0 1 2 3\n")
    write(out, "quad_obj.xml", '<scene version="3.0.0">' + sensor % ("", "8") +
          '<shape type="obj"><string name="filename" value="quad.obj"/></shape></scene>')
    write(out, "bad_index.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
          "property float y\nproperty float z\nelement face 1\n"
          "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
          "3 0 1 1000000\n")
    write(out, "bad_index.xml", '<scene version="3.0.0"><shape type="ply">'
          '<string name="filename" value="bad_index.ply"/></shape></scene>')
    # Faces of no vertices (found by fuzz_mesh): Assimp's triangulation aborted on an assertion.
    write(out, "empty_faces.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
          "property float y\nproperty float z\nelement face 2\n"
          "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0\n0\n")
    write(out, "empty_faces.xml", '<scene version="3.0.0"><shape type="ply">'
          '<string name="filename" value="empty_faces.ply"/></shape></scene>')
    # A mangled "element" line (found by fuzz_mesh): Assimp's PLY reader never returned.
    write(out, "mangled.ply", "ply\nformat ascii 1.0\nelemeXt vertex 3\nproperty float x\n"
          "property float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n")
    write(out, "mangled.xml", '<scene version="3.0.0"><shape type="ply">'
          '<string name="filename" value="mangled.ply"/></shape></scene>')
    # A PLY header that claims far more elements than the file holds (Assimp allocated for them).
    write(out, "huge_count.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
          "property float x\nproperty float y\nproperty float z\nelement face 1\n"
          "property list uchar int vertex_indices\nend_header\n" + "\0" * 64)
    write(out, "huge_count.xml", '<scene version="3.0.0"><shape type="ply">'
          '<string name="filename" value="huge_count.ply"/></shape></scene>')


def exr_attr(name, type_name, value):
    return name.encode() + b"\0" + type_name.encode() + b"\0" + struct.pack("<i", len(value)) + value


def environments(out):
    # 10. A tiled EXR of under a kilobyte (48 tiles of 8192 x 8192, all but one missing) whose
    # header claims 65536 x 46000 RGBA halves (24 GB as floats): refused from its header, before
    # any pixel is read.
    w, h = 65536, 46000
    chlist = b"".join(c.encode() + b"\0" + struct.pack("<iB3xii", 1, 0, 1, 1) for c in "ABGR") + b"\0"
    header = (b"\x76\x2f\x31\x01" + struct.pack("<i", 2 | 0x200) +
              exr_attr("channels", "chlist", chlist) +
              exr_attr("compression", "compression", b"\x00") +
              exr_attr("dataWindow", "box2i", struct.pack("<iiii", 0, 0, w - 1, h - 1)) +
              exr_attr("displayWindow", "box2i", struct.pack("<iiii", 0, 0, w - 1, h - 1)) +
              exr_attr("lineOrder", "lineOrder", b"\x00") +
              exr_attr("pixelAspectRatio", "float", struct.pack("<f", 1.0)) +
              exr_attr("screenWindowCenter", "v2f", struct.pack("<ff", 0, 0)) +
              exr_attr("screenWindowWidth", "float", struct.pack("<f", 1.0)) +
              exr_attr("tiles", "tiledesc", struct.pack("<IIB", 8192, 8192, 0)) + b"\0")
    tiles = 8 * 6
    tile = struct.pack("<iiiii", 0, 0, 0, 0, 16) + b"\0" * 16  # tile (0, 0), level 0, 16 bytes
    first = len(header) + 8 * tiles
    write(out, "huge.exr", header + struct.pack("<Q", first) * tiles + tile)


def beside_transport(out, wlt):
    with open(wlt, "rb") as f:
        transport = f.read()
    with open(wlt + ".miss", "rb") as f:
        miss = bytearray(f.read())
    # 6. A .sh beside a valid .wlt whose K = 0xFFFFFFFF made the square test spin forever.
    write(out, "k.wlt", transport)
    write(out, "k.wlt.miss", bytes(miss))
    # The .sh container (lib/formats/sht.c): META (u32 K first), no rows.
    meta = struct.pack("<I", 0xFFFFFFFF) + b"\0" * 60
    write(out, "k.wlt.sh", wlcontainer.build("WLSHROWS", 2, [("META", meta), ("ALBD", b""),
                                                             ("COEF", b"")]))
    # 7. A .miss whose camera holds a NaN (to_world[0], at byte 24 of META), with valid checksums.
    write(out, "nan.wlt", transport)
    meta_at = wlcontainer.sections(miss)["META"][0]
    struct.pack_into("<d", miss, meta_at + 24, float("nan"))
    write(out, "nan.wlt.miss", bytes(wlcontainer.reseal(miss)))


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    scenes(out)
    environments(out)
    if len(sys.argv) == 3:
        beside_transport(out, sys.argv[2])


if __name__ == "__main__":
    main()
