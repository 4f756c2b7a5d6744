#!/usr/bin/env python3
"""Compare two RGB EXR images: ours (A) against a yardstick (B, e.g. Mitsuba's).

    compare.py A.exr B.exr [--sigma B-stderr.exr] [--blur R] [--scale-a S] [--rotate-a]
               [--max-mean-rel X] [--max-rel-l2 X] [--max-z Z --max-z-frac F]

Metrics, over the mask (pixels where either image is finite; all of them here):
  mean_rel   max over channels of |mean_A - mean_B| / mean_B (the image means per channel);
  rel_l2     ||A - B|| / ||B|| over all pixels and channels, after a (2R+1)^2 box blur of both
             images when --blur R is given (edges clamped), which averages Monte Carlo noise
             and the pixel-footprint sampling of silhouettes and shadow edges;
  z          per pixel and channel |A - B| / sqrt(sigma^2 + (1e-3 B)^2) with sigma B's standard
             error (--sigma; render.py --passes writes it); the 1e-3 B floor stands for our own
             discretization. z_frac is the fraction of pixels whose largest z exceeds --max-z.
--scale-a / --rotate-a (90 degrees) inject a deliberate error into A, to show a check fails.
Prints one line of metrics and exits 1 when a given bound is exceeded."""
import argparse
import sys

import mitsuba as mi
import numpy as np


def load(path):
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def box_blur(img, r):
    if r <= 0:
        return img
    h, w, _ = img.shape
    out = np.empty_like(img)
    for y in range(h):
        for x in range(w):
            out[y, x] = img[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1].reshape(-1, 3).mean(axis=0)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--sigma")
    ap.add_argument("--blur", type=int, default=0)
    ap.add_argument("--scale-a", type=float, default=1.0)
    ap.add_argument("--rotate-a", action="store_true")
    ap.add_argument("--max-mean-rel", type=float)
    ap.add_argument("--max-rel-l2", type=float)
    ap.add_argument("--max-z", type=float)
    ap.add_argument("--max-z-frac", type=float, default=0.0)
    args = ap.parse_args()
    mi.set_variant("scalar_rgb")
    a, b = load(args.a), load(args.b)
    if a.shape != b.shape:
        sys.exit(f"compare.py: {args.a} is {a.shape}, {args.b} is {b.shape}")
    if args.rotate_a:
        a = np.rot90(a).copy()
    a = a * args.scale_a
    mask = np.isfinite(a).all(axis=-1) & np.isfinite(b).all(axis=-1)
    ma, mb = a[mask].mean(axis=0), b[mask].mean(axis=0)
    mean_rel = float(np.max(np.abs(ma - mb) / mb))
    ab, bb = box_blur(a, args.blur), box_blur(b, args.blur)
    rel_l2 = float(np.linalg.norm((ab - bb)[mask]) / np.linalg.norm(bb[mask]))
    line = (f"mean_rel={mean_rel:.4g} rel_l2={rel_l2:.4g} (blur {args.blur}) "
            f"mean_a={ma[0]:.5g},{ma[1]:.5g},{ma[2]:.5g} mean_b={mb[0]:.5g},{mb[1]:.5g},{mb[2]:.5g}")
    fail = []
    if args.sigma:
        s = load(args.sigma)
        z = (np.abs(a - b) / np.sqrt(s * s + (1e-3 * b) ** 2 + 1e-30)).max(axis=-1)[mask]
        zq = np.quantile(z, [0.5, 0.9, 0.99])
        line += f" z_median={zq[0]:.3g} z_p90={zq[1]:.3g} z_p99={zq[2]:.3g} z_max={z.max():.3g}"
        if args.max_z is not None:
            frac = float((z > args.max_z).mean())
            line += f" z_frac(>{args.max_z:g})={frac:.4g}"
            if frac > args.max_z_frac:
                fail.append(f"{frac:.4g} of the pixels are more than {args.max_z:g} sigma off "
                            f"(allowed {args.max_z_frac:g})")
    if args.max_mean_rel is not None and not mean_rel <= args.max_mean_rel:
        fail.append(f"mean_rel {mean_rel:.4g} > {args.max_mean_rel:g}")
    if args.max_rel_l2 is not None and not rel_l2 <= args.max_rel_l2:
        fail.append(f"rel_l2 {rel_l2:.4g} > {args.max_rel_l2:g}")
    print(line)
    for f in fail:
        print("FAIL:", f)
    sys.exit(1 if fail else 0)


if __name__ == "__main__":
    main()
