#!/usr/bin/env python3
"""Writes a plant-like occluder as a binary little-endian PLY (float x y z, uint8 count + int32
indices): stems rising from one base and bending outwards, each with thin pointed leaves along
it, in all a few thousand triangles. Deterministic (a fixed seed and Python's own random module,
no numpy: the same file on every run), so data/fetch.sh makes it instead of fetching it.

    make_plant.py OUT.ply [--seed N]

The plant stands on y = 0 around the origin, about 1.3 units tall and 1 wide. Its leaves are
single-sided sheets: give them a twosided bsdf. Used by data/scenes/plant.xml."""

import math
import os
import random
import struct
import sys

STEMS = 9                # stems from the base
LEAVES_PER_STEM = 11     # leaves along each stem, alternating sides
STEM_SEGMENTS = 8        # rings along a stem
STEM_SIDES = 5           # sides of a stem's section
LEAF_SEGMENTS = 8        # sections along a leaf (4 triangles between two, 2 to the tip)


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def scale(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def norm(a):
    n = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
    return (a[0] / n, a[1] / n, a[2] / n)


def stem_curve(rng, k):
    """A stem as a function of t in [0, 1]: a quadratic Bezier from the base, leaning outwards."""
    az = 2 * math.pi * (k + rng.uniform(-0.3, 0.3)) / STEMS
    lean = rng.uniform(0.25, 0.55)
    h = rng.uniform(0.9, 1.3)
    out = (math.cos(az), 0.0, math.sin(az))
    p0 = (0.03 * out[0], 0.0, 0.03 * out[2])
    p1 = add((0.0, 0.55 * h, 0.0), scale(out, 0.1 * lean))
    p2 = add((0.0, h, 0.0), scale(out, lean))

    def at(t):
        a, b, c = (1 - t) ** 2, 2 * (1 - t) * t, t * t
        return add(add(scale(p0, a), scale(p1, b)), scale(p2, c))

    def tangent(t):
        d = add(add(scale(p0, -2 * (1 - t)), scale(p1, 2 - 4 * t)), scale(p2, 2 * t))
        return norm(d)

    return at, tangent, az


def build(seed):
    rng = random.Random(seed)
    verts, faces = [], []

    def tube(at, tangent, r0, r1):
        base = len(verts)
        for i in range(STEM_SEGMENTS + 1):
            t = i / STEM_SEGMENTS
            c, d = at(t), tangent(t)
            u = norm(cross(d, (0.0, 0.0, 1.0) if abs(d[2]) < 0.9 else (1.0, 0.0, 0.0)))
            v = cross(d, u)
            r = r0 + (r1 - r0) * t
            for j in range(STEM_SIDES):
                a = 2 * math.pi * j / STEM_SIDES
                verts.append(add(c, add(scale(u, r * math.cos(a)), scale(v, r * math.sin(a)))))
        for i in range(STEM_SEGMENTS):
            for j in range(STEM_SIDES):
                a = base + i * STEM_SIDES + j
                b = base + i * STEM_SIDES + (j + 1) % STEM_SIDES
                faces.append((a, b, b + STEM_SIDES))
                faces.append((a, b + STEM_SIDES, a + STEM_SIDES))

    def leaf(origin, axis, side, length, width, droop, twist):
        """A pointed blade from origin along axis, widest at 40% of its length, curving down."""
        up = (0.0, 1.0, 0.0)
        base = len(verts)
        for i in range(LEAF_SEGMENTS):
            t = i / LEAF_SEGMENTS
            w = width * (0.15 + 0.85 * math.sin(math.pi * min(1.0, t / 0.8) ** 0.7))
            c = add(origin, add(scale(axis, length * t), scale(up, -droop * length * t * t)))
            s = add(scale(side, math.cos(twist * t)), scale(up, math.sin(twist * t)))
            verts.append(add(c, scale(s, -w)))
            verts.append(add(c, scale(up, 0.15 * w)))  # a shallow fold along the midrib
            verts.append(add(c, scale(s, w)))
        verts.append(add(origin, add(scale(axis, length), scale(up, -droop * length))))  # the tip
        for i in range(LEAF_SEGMENTS - 1):
            for j in range(2):
                a = base + 3 * i + j
                faces.append((a, a + 1, a + 4))
                faces.append((a, a + 4, a + 3))
        tip = len(verts) - 1
        last = base + 3 * (LEAF_SEGMENTS - 1)
        faces.append((last, last + 1, tip))
        faces.append((last + 1, last + 2, tip))

    for k in range(STEMS):
        at, tangent, az = stem_curve(rng, k)
        tube(at, tangent, 0.012, 0.004)
        for m in range(LEAVES_PER_STEM):
            t = 0.25 + 0.75 * (m + rng.uniform(0.0, 0.6)) / LEAVES_PER_STEM
            p, d = at(t), tangent(t)
            # Leaves alternate around the stem and grow out and up from it.
            phi = az + (math.pi / 2 if m % 2 else -math.pi / 2) + rng.uniform(-0.5, 0.5)
            out = (math.cos(phi), 0.0, math.sin(phi))
            axis = norm(add(scale(out, 1.0), scale(d, rng.uniform(0.3, 0.8))))
            side = norm(cross(axis, (0.0, 1.0, 0.0)))
            length = rng.uniform(0.16, 0.3) * (1.15 - 0.4 * t)
            leaf(p, axis, side, length, length * rng.uniform(0.14, 0.22), rng.uniform(0.2, 0.6),
                 rng.uniform(-0.6, 0.6))
    return verts, faces


def write_ply(path, verts, faces):
    head = ("ply\nformat binary_little_endian 1.0\ncomment data/make_plant.py\n"
            "element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
            "element face %d\nproperty list uchar int vertex_indices\nend_header\n" % (len(verts), len(faces)))
    body = bytearray(head.encode("ascii"))
    for v in verts:
        body += struct.pack("<3f", *v)
    for f in faces:
        body += struct.pack("<B3i", 3, *f)
    tmp = path + ".tmp"
    with open(tmp, "wb") as fh:
        fh.write(body)
    os.replace(tmp, path)


def main(argv):
    args = argv[1:]
    seed = 11
    if len(args) == 3 and args[1] == "--seed":
        seed = int(args[2])
        args = args[:1]
    if len(args) != 1 or args[0].startswith("-"):
        sys.stderr.write(__doc__)
        return 2
    verts, faces = build(seed)
    write_ply(args[0], verts, faces)
    print("%s: %d vertices, %d triangles (seed %d)" % (args[0], len(verts), len(faces), seed))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
