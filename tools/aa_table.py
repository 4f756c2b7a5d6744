#!/usr/bin/env python3
"""Error and cost of the precompute's pixel patterns against Mitsuba 3 (docs/PRECOMPUTE.md,
"Adaptive pixel sampling").

    aa_table.py SCENE.xml [--res 128] [--cube 32] [--spp 1024] [--passes 4] [--work DIR]
                [--relight build/cli/relight] [--threads 2] [--patterns 1,2,4,A]
                [-D name=value ...]

For each pattern (1, 2, 4: `--samples S`; A: the default adaptive pattern; A:T:M: adaptive with
--aa-tolerance T --aa-max M) runs `relight precompute` and `relight render --terms all`, renders
the scene once with Mitsuba's direct integrator (tests/mitsuba/render.py, scalar_rgb, in passes
for the standard error), and prints a table: relative L2 ||ours - mitsuba|| / ||mitsuba|| over the
pixels fully covered by geometry (all of 6 x 6 stratified camera rays per pixel hit a shape,
traced with Mitsuba), the precompute's wall and CPU seconds and its rays. Mitsuba's own noise on
those pixels (||stderr|| / ||mitsuba||) is printed too, and each error with it taken out in
quadrature (sqrt(rel^2 - noise^2), an estimate of the error against the noiseless image).
Scenes that name ../.cache/armadillo.ply get it made from data/meshes/armadillo.off first.
Run from the repository root."""
import argparse
import os
import re
import subprocess
import sys
import time

import mitsuba as mi
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def off_to_ply(off, ply):
    """OFF triangles -> binary PLY with area-weighted vertex normals, scaled to height 1, centred in
    x and z, standing on y = 0 (so relight and Mitsuba read the very same mesh)."""
    tok = open(off).read().split()
    if tok[0] != "OFF":
        sys.exit(f"aa_table.py: {off} is not an OFF file")
    nv, nf = int(tok[1]), int(tok[2])
    v = np.array(tok[4:4 + 3 * nv], dtype=np.float64).reshape(-1, 3)
    rest = np.array(tok[4 + 3 * nv:], dtype=np.int64)
    faces = []
    i = 0
    for _ in range(nf):
        k = rest[i]
        poly = rest[i + 1:i + 1 + k]
        for j in range(1, k - 1):
            faces.append((poly[0], poly[j], poly[j + 1]))
        i += k + 1
    f = np.array(faces, dtype=np.int64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    v = (v - [(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2]) / (hi[1] - lo[1])
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for c in range(3):
        np.add.at(n, f[:, c], fn)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {nv}\nproperty float x\n"
            f"property float y\nproperty float z\nproperty float nx\nproperty float ny\n"
            f"property float nz\nelement face {len(f)}\nproperty list uchar int vertex_indices\n"
            f"end_header\n").encode()
    vert = np.hstack([v, n]).astype("<f4")
    face = np.zeros(len(f), dtype=[("k", "u1"), ("i", "<i4", 3)])
    face["k"] = 3
    face["i"] = f
    tmp = ply + ".tmp"
    with open(tmp, "wb") as out:
        out.write(head)
        out.write(vert.tobytes())
        out.write(face.tobytes())
    os.replace(tmp, ply)


def coverage_mask(scene, res, m=6):
    """1 where all m x m stratified camera rays of the pixel hit a shape."""
    sensor = scene.sensors()[0]
    mask = np.ones((res, res), dtype=bool)
    for y in range(res):
        for x in range(res):
            ok = True
            for j in range(m * m):
                u = (x + (j % m + 0.5) / m) / res
                v = (y + (j // m + 0.5) / m) / res
                ray, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(u, v), mi.Point2f(0.5, 0.5))
                if not scene.ray_test(ray):
                    ok = False
                    break
            mask[y, x] = ok
    return mask


def load(path):
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        sys.exit(f"aa_table.py: {' '.join(cmd)} failed:\n{r.stdout}{r.stderr}")
    return r.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--res", type=int, default=128)
    ap.add_argument("--cube", type=int, default=32)
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--passes", type=int, default=4)
    ap.add_argument("--work", default="out/aa_table")
    ap.add_argument("--relight", default=os.path.join(ROOT, "build", "cli", "relight"))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--patterns", default="1,2,4,A")
    ap.add_argument("-D", action="append", default=[], metavar="name=value")
    a = ap.parse_args()
    scene_xml = os.path.abspath(a.scene)
    name = os.path.splitext(os.path.basename(scene_xml))[0]
    work = os.path.abspath(os.path.join(a.work, name))
    os.makedirs(work, exist_ok=True)
    if "../.cache/armadillo.ply" in open(scene_xml).read():
        ply = os.path.join(ROOT, "data", ".cache", "armadillo.ply")
        if not os.path.exists(ply):
            os.makedirs(os.path.dirname(ply), exist_ok=True)
            off_to_ply(os.path.join(ROOT, "data", "meshes", "armadillo.off"), ply)
    defs = [f"res={a.res}"] + a.D
    dargs = [x for d in defs for x in ("-D", d)]

    mitsuba = os.path.join(work, f"mitsuba-{a.res}-{a.spp}.exr")
    if not os.path.exists(mitsuba):
        t0 = time.time()
        run([sys.executable, os.path.join(ROOT, "tests", "mitsuba", "render.py"), scene_xml, mitsuba,
             "--spp", str(a.spp), "--passes", str(a.passes)] + dargs)
        print(f"mitsuba: {a.spp} spp, {time.time() - t0:.0f} s", flush=True)
    ref = load(mitsuba)
    err = load(mitsuba[:-4] + "-stderr.exr")
    mi.set_variant("scalar_rgb")
    mask_path = os.path.join(work, f"mask-{a.res}.npy")
    if os.path.exists(mask_path):
        mask = np.load(mask_path)
    else:
        mask = coverage_mask(mi.load_file(scene_xml, **dict(d.split("=", 1) for d in defs)), a.res)
        np.save(mask_path, mask)
    norm = np.linalg.norm(ref[mask])
    noise = np.linalg.norm(err[mask]) / norm

    rows = []
    for p in a.patterns.split(","):
        if p == "A":
            opt, label = [], "adaptive (default)"
        elif p.startswith("A:"):
            _, tol, mx = p.split(":")
            opt, label = ["--aa-tolerance", tol, "--aa-max", mx], f"adaptive T {tol}, max {mx}"
        else:
            opt, label = ["--samples", p], f"--samples {p}"
        wlt = os.path.join(work, f"T-{p.replace(':', '_')}.wlt")
        out = run([a.relight, "precompute", scene_xml, *dargs, "--cube", str(a.cube), "--threads",
                   str(a.threads), *opt, "-o", wlt])
        tm = re.search(r"total ([0-9.]+) s wall; ([0-9.]+) s CPU", out)
        rays = re.search(r"rays: (\d+) camera, (\d+) occlusion", out)
        ad = re.search(r"adaptive \(tolerance [^)]*\): (\d+) pixels from 2 .*?, (\d+) refined .*?; (\d+) edge", out)
        img = os.path.join(work, f"all-{p.replace(':', '_')}.exr")
        run([a.relight, "render", wlt, "--terms", "all", "-o", img])
        ours = load(img)
        rel = np.linalg.norm((ours - ref)[mask]) / norm
        rows.append((label, rel, np.sqrt(max(rel * rel - noise * noise, 0.0)), float(tm.group(1)), float(tm.group(2)),
                     int(rays.group(1)) + int(rays.group(2)),
                     f"{ad.group(1)} / {ad.group(2)} / {ad.group(3)}" if ad else "-"))
        print(f"{label}: rel L2 {100 * rel:.2f}%, {tm.group(1)} s wall, {tm.group(2)} s CPU", flush=True)

    print(f"\n{name}, {a.res}x{a.res}, cube 6x{a.cube}x{a.cube}, {mask.sum()} fully covered pixels; "
          f"Mitsuba direct {a.spp} spp, its noise {100 * noise:.2f}% rel L2 on them")
    print(f"command: tools/aa_table.py {a.scene} --res {a.res} --cube {a.cube} --spp {a.spp} "
          f"--passes {a.passes} --patterns {a.patterns}" + "".join(f" -D {d}" for d in a.D))
    print("| pattern | rel. L2 vs Mitsuba | less its noise | precompute wall s | CPU s | rays | pixels: 2 samples / refined / edge |")
    print("|---|---|---|---|---|---|---|")
    for label, rel, net, wall, cpu, nr, ref_px in rows:
        print(f"| {label} | {100 * rel:.2f}% | {100 * net:.2f}% | {wall:.1f} | {cpu:.1f} | {nr / 1e6:.0f} M | {ref_px} |")


if __name__ == "__main__":
    main()
