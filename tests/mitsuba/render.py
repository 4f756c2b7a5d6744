#!/usr/bin/env python3
"""Render a wavelight e2e scene with Mitsuba 3 (scalar_rgb) and its `direct` integrator.

    render.py SCENE.xml OUT.exr --spp N [--passes P] [--seed S] [-D name=value ...]

Loads the same XML file the precompute reads (mi.load_file with the defines), replaces its
integrator by `direct` (one bounce of environment light, as the transport T holds) and renders
P independent passes of N / P samples per pixel (seeds S, S+1, ...). Writes their mean to
OUT.exr and, when P > 1, the standard error of that mean per pixel and channel to
OUT-stderr.exr (sample standard deviation over the passes / sqrt(P)), so compare.py can check
per pixel against the Monte Carlo noise. The scene's film should have a box rfilter (the
precompute's pixel footprint)."""
import argparse
import sys
import time

import mitsuba as mi
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--spp", type=int, required=True)
    ap.add_argument("--passes", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-D", action="append", default=[], metavar="name=value")
    a = ap.parse_args()
    if a.passes < 1 or a.spp % a.passes:
        sys.exit("render.py: --spp must be a multiple of --passes")
    defines = {}
    for d in a.D:
        name, eq, value = d.partition("=")
        if not eq or not name:
            sys.exit(f"render.py: -D wants name=value, not {d!r}")
        defines[name] = value
    mi.set_variant("scalar_rgb")
    t0 = time.time()
    scene = mi.load_file(a.scene, **defines)
    integrator = mi.load_dict({"type": "direct"})
    film = scene.sensors()[0].film()
    rf = str(film.rfilter())
    if not rf.startswith("BoxFilter"):
        sys.exit(f"render.py: {a.scene}: the film's rfilter is {rf.split('[')[0]}, not box")
    imgs = []
    for p in range(a.passes):
        img = mi.render(scene, integrator=integrator, spp=a.spp // a.passes, seed=a.seed + p)
        imgs.append(np.array(img, dtype=np.float64)[..., :3])
    imgs = np.stack(imgs)
    mean = imgs.mean(axis=0)
    mi.Bitmap(mean.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(a.out)
    msg = f"{a.out}: {mean.shape[1]}x{mean.shape[0]}, {a.spp} spp in {a.passes} pass(es)"
    if a.passes > 1:
        err = imgs.std(axis=0, ddof=1) / np.sqrt(a.passes)
        path = a.out[:-4] + "-stderr.exr" if a.out.endswith(".exr") else a.out + "-stderr.exr"
        mi.Bitmap(err.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(path)
        msg += f", standard error -> {path}"
    print(f"{msg}; mean {mean.reshape(-1, 3).mean(axis=0)}, {time.time() - t0:.1f} s")


if __name__ == "__main__":
    main()
