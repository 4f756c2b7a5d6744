#!/usr/bin/env python3
"""Check wavelight's colour conversion of tagged EXRs against Mitsuba 3's own reading of them.

    color.py DIR

DIR is what test_color left (tests/formats/test_color.cpp): NAME.exr, an EXR with
chromaticities (or none), NAME-raw.exr, the same pixels untagged, and NAME-ours.exr,
wavelight's reading of NAME.exr written untagged. For
each NAME, Mitsuba (scalar_rgb) reads NAME.exr twice: as mi.Bitmap converted to RGB float32
(what Bitmap::read_exr and Bitmap::convert make of it) and as an envmap emitter (its texture,
less the halo columns). Both must equal ours to float precision: |ours - mitsuba| <= tol *
(1 + |mitsuba|), tol 2e-6 for float files and 1e-3 (one half ulp, as Mitsuba rounds converted
half pixels back to half) for half files. The distance of the unconverted pixels is printed
beside it, to show what the check would see without the conversion. Exits 1 on a failure."""
import sys

import mitsuba as mi
import numpy as np

CASES = [("ap0", 2e-6), ("rec2020-d50-half", 1e-3), ("xyz", 2e-6), ("rec709", 2e-6),
         ("near709", 2e-6), ("far709", 2e-6), ("untagged", 2e-6)]


def rgb(bitmap):
    b = bitmap.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False)
    return np.array(b, dtype=np.float64)


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    d = sys.argv[1]
    mi.set_variant("scalar_rgb")
    fail = []
    for name, tol in CASES:
        tagged = f"{d}/{name}.exr"
        ours = rgb(mi.Bitmap(f"{d}/{name}-ours.exr"))
        bitmap = rgb(mi.Bitmap(tagged))
        em = mi.load_dict({"type": "envmap", "filename": tagged})
        tex = np.array(mi.traverse(em)["data"], dtype=np.float64)
        w = bitmap.shape[1]
        if tex.shape[1] == w + 2:  # Mitsuba >= 3.9 keeps one halo column on each side
            tex = tex[:, 1:-1]
        raw = rgb(mi.Bitmap(f"{d}/{name}-raw.exr"))  # the pixels, had the tag been ignored
        line = [name]
        for what, m in (("bitmap", bitmap), ("envmap", tex)):
            if m.shape != ours.shape:
                fail.append(f"{name}: {what} is {m.shape}, ours {ours.shape}")
                continue
            err = float(np.max(np.abs(ours - m) / (1 + np.abs(m))))
            line.append(f"{what} {err:.3g}")
            if not err <= tol:
                fail.append(f"{name}: {what} differs by {err:.3g} > {tol:g}")
        line.append(f"(tol {tol:g}; Mitsuba's bitmap vs unconverted file values "
                    f"{float(np.max(np.abs(raw - bitmap) / (1 + np.abs(bitmap)))):.3g})")
        print(" ".join(line))
    for f in fail:
        print("FAIL:", f)
    sys.exit(1 if fail else 0)


if __name__ == "__main__":
    main()
