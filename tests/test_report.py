#!/usr/bin/env python3
"""tools/report.py on synthetic numbers with known answers: the Pareto front, the time and the
number of terms to reach an image error (log-log interpolation, sweep points, "not reached"), the
headline's errors at k and SH-over-wavelet time ratios, and a whole report.md and headline.csv from
a synthetic folder (written only when complete).   usage: test_report.py TOOLS_DIR WORK_DIR"""

import json
import math
import os
import shutil
import sys

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def close(a, b, tol=1e-9):
    return a is not None and b is not None and abs(a - b) <= tol * max(1.0, abs(b))


def rows(method, pts, key="image_rel_l2"):
    return [{"select": method, "terms": k, key: e, "frame_ms": t} for k, e, t in pts]


def test_pareto(R):
    pts = [(0.1, 1.0, "a"), (0.05, 2.0, "b"), (0.05, 1.5, "c"), (0.2, 0.5, "d"), (0.01, 3.0, "e"),
           (0.02, 5.0, "f"), (0.3, 0.6, "g"), (0.2, 0.5, "h")]
    front = [p[2] for p in R.pareto_front(pts)]
    check(front == ["e", "c", "a", "d"], "pareto front %s, expected e c a d" % front)
    check(R.pareto_front([]) == [], "empty pareto front")


def test_time_to_reach(R):
    # Halfway in log(error) between 0.1 and 0.001 is 0.01: halfway in log(time), sqrt(1 * 10).
    t, how = R.time_to_reach(rows("m", [(10, 0.1, 1.0), (100, 0.001, 10.0)]), 0.01)
    check(close(t, math.sqrt(10.0)) and how == "interpolated k=10..100", "interpolation: %s %s" % (t, how))
    # A later, faster point below the target wins (a noisy sweep).
    t, how = R.time_to_reach(rows("m", [(10, 0.1, 1.0), (100, 0.001, 10.0), (200, 5e-4, 2.0)]), 0.01)
    check(close(t, 2.0) and how == "sweep point k=200", "faster later point: %s %s" % (t, how))
    t, how = R.time_to_reach(rows("m", [(9, 0.3, 1.0), (25, 0.2, 2.0)]), 0.05)
    check(t is None and how == "not reached", "not reached: %s %s" % (t, how))
    # Already below at the first point: that point as measured, no extrapolation.
    t, how = R.time_to_reach(rows("m", [(5, 0.004, 0.7), (10, 0.002, 0.9)]), 0.01)
    check(close(t, 0.7) and how == "sweep point k=5", "first point: %s %s" % (t, how))
    # Two crossings (error not monotonic): the faster one. 10->20: f = log(10)/log(20) of a
    # doubling in time.
    pts = [(10, 0.1, 1.0), (20, 0.005, 2.0), (50, 0.02, 3.0), (100, 0.001, 4.0)]
    t, how = R.time_to_reach(rows("m", pts), 0.01)
    check(close(t, 2.0 ** (math.log(10.0) / math.log(20.0))) and how == "interpolated k=10..20",
          "two crossings: %s %s" % (t, how))
    # A zero error (all terms against itself) is reached as measured, not log-interpolated.
    t, how = R.time_to_reach(rows("m", [(10, 0.1, 1.0), (384, 0.0, 3.0)]), 0.01)
    check(close(t, 3.0) and how == "sweep point k=384", "zero error: %s %s" % (t, how))
    # Missing values (no reference) are no points.
    t, how = R.time_to_reach(rows("m", [(10, None, 1.0)], "image_rel_l2_ref"), 0.01, "image_rel_l2_ref")
    check(t is None, "None errors: %s" % t)


def test_terms_to_reach(R):
    # Halfway in log(error) between 0.1 and 0.001 is 0.01: halfway in log(terms), sqrt(10 * 1000) = 100.
    k, how = R.terms_to_reach(rows("m", [(10, 0.1, 1.0), (1000, 0.001, 10.0)]), 0.01)
    check(k == 100 and how == "interpolated k=10..1000", "terms interpolation: %s %s" % (k, how))
    # Rounded up: a quarter of the way from 10 to 1000 in log(error) is 10^1.5 = 31.6 -> 32 terms.
    k, how = R.terms_to_reach(rows("m", [(10, 0.1, 1.0), (1000, 0.001, 10.0)]), 0.1 * 10 ** -0.5)
    check(k == 32, "terms rounded up: %s" % k)
    # A swept point below the target: the fewest terms, even when a later point is faster.
    k, how = R.terms_to_reach(rows("m", [(5, 0.004, 0.9), (10, 0.002, 0.7)]), 0.01)
    check(k == 5 and how == "sweep point k=5", "terms at the first point: %s %s" % (k, how))
    # Not monotonic: the first crossing (10..20) needs fewer terms than the later point 100.
    pts = [(10, 0.1, 1.0), (20, 0.005, 2.0), (50, 0.02, 3.0), (100, 0.001, 4.0)]
    k, how = R.terms_to_reach(rows("m", pts), 0.01)
    want = math.ceil(math.exp(math.log(10) + math.log(10.0) / math.log(20.0) * math.log(2.0)) - 1e-9)
    check(k == want and how == "interpolated k=10..20", "terms, two crossings: %s %s (want %s)" % (k, how, want))
    # A zero error is reached as swept; not reached stays None.
    k, how = R.terms_to_reach(rows("m", [(10, 0.1, 1.0), (384, 0.0, 3.0)]), 0.01)
    check(k == 384 and how == "sweep point k=384", "terms, zero error: %s %s" % (k, how))
    k, how = R.terms_to_reach(rows("m", [(9, 0.3, 1.0), (25, 0.2, 2.0)]), 0.05)
    check(k is None and how == "not reached", "terms not reached: %s %s" % (k, how))


def test_headline(R):
    methods = {
        "magnitude": rows("magnitude", [(10, 0.1, 0.5), (100, 0.001, 2.0)]),
        "transport": rows("transport", [(10, 0.2, 0.5), (100, 0.02, 1.0)]),
        "sh": rows("sh", [(25, 0.1, 1.0), (81, 0.05, 2.0), (144, 0.001, 16.0)]),
    }
    h = R.headline(methods, k=100)
    check(h["at_k"]["sh"] == (81, 0.05), "SH at 100: %s (the largest K <= 100)" % (h["at_k"]["sh"],))
    check(h["at_k"]["magnitude"] == (100, 0.001), "magnitude at 100: %s" % (h["at_k"]["magnitude"],))
    # 1%: SH halfway in log between (81, 0.05, 2) and (144, 0.001, 16)? log(0.01/0.05)/log(0.001/0.05)
    f = math.log(0.2) / math.log(0.02)
    t_sh = math.exp(math.log(2.0) + f * math.log(8.0))
    t_mag = math.sqrt(0.5 * 2.0)  # 0.01 is halfway between 0.1 and 0.001
    check(close(h["reach"]["sh"][0.01][0], t_sh), "SH reaches 1%% at %s, expected %s" % (h["reach"]["sh"][0.01][0],
                                                                                        t_sh))
    check(close(h["ratio"][("magnitude", 0.01)], t_sh / t_mag), "ratio SH/magnitude at 1%%: %s" %
          h["ratio"][("magnitude", 0.01)])
    check(h["reach"]["transport"][0.01] == (None, "not reached"), "transport never reaches 1%")
    # Terms: magnitude reaches 1% halfway in log between k=10 and k=100, ceil(31.62) = 32; SH at
    # 5% on its k=81 point; transport 5% between 10 and 100 at log(0.25)/log(0.1) of the way.
    check(h["terms"]["magnitude"][0.01] == (32, "interpolated k=10..100"), "magnitude terms to 1%%: %s" %
          (h["terms"]["magnitude"][0.01],))
    check(h["terms"]["sh"][0.05] == (81, "sweep point k=81"), "SH terms to 5%%: %s" % (h["terms"]["sh"][0.05],))
    want = math.ceil(10 * 10 ** (math.log(0.25) / math.log(0.1)) - 1e-9)
    check(h["terms"]["transport"][0.05][0] == want, "transport terms to 5%%: %s, want %s" %
          (h["terms"]["transport"][0.05], want))
    check(h["terms"]["transport"][0.01] == (None, "not reached"), "transport terms: not reached")
    check(h["ratio"][("transport", 0.01)] is None, "no ratio when a method does not reach it")
    # 5%: SH's sweep point k=81 sits exactly on it; faster than the interpolation from k=25.
    check(close(h["reach"]["sh"][0.05][0], 2.0), "SH reaches 5%% at its k=81 point: %s" % (h["reach"]["sh"][0.05],))
    # SH's best is 0.1% (K=144, 16 ms): magnitude reaches it at its k=100 point in 2 ms, transport not.
    check(h["sh_best"] == 0.001 and h["terms"]["magnitude"][0.001] == (100, "sweep point k=100") and
          close(h["ratio"][("magnitude", 0.001)], 8.0) and h["reach"]["transport"][0.001][0] is None,
          "SH's best: %s %s" % (h.get("sh_best"), h["terms"]["magnitude"].get(0.001)))
    v = R.verdict([h], ["synthetic.exr"])
    check("**SH's best image error** (the smallest in its sweep): synthetic.exr: 0.100% (K=144, 16 ms); the "
          "wavelets reach it, magnitude with 100 terms in 2 ms: the faster wavelet scheme is 8× faster than SH (an "
          "order of magnitude: no)." in v, "verdict at SH's best: %s" % v)
    check("**1% image error**: synthetic.exr: the faster wavelet scheme is 4.7× faster than SH (an order of "
          "magnitude: no)" in v, "verdict at 1%%: %s" % v)
    fast = {"magnitude": rows("magnitude", [(10, 0.1, 0.05), (100, 0.001, 0.2)]), "sh": methods["sh"]}
    v = R.verdict([R.headline(fast, k=100)], ["fast.exr"])
    check("fast.exr: the faster wavelet scheme is 47× faster than SH (an order of magnitude: yes)" in v,
          "verdict for a 47x faster wavelet: %s" % v)
    sh_fast = {"magnitude": rows("magnitude", [(10, 0.1, 4.0), (100, 0.001, 16.0)]), "sh": methods["sh"]}
    v = R.verdict([R.headline(sh_fast, k=100)], ["shfast.exr"])
    check("shfast.exr: SH is 1.7× faster than the faster wavelet scheme (an order of magnitude: no)" in v,
          "verdict when SH is faster: %s" % v)
    slow = {"magnitude": rows("magnitude", [(10, 0.3, 0.05)]), "sh": methods["sh"]}
    v = R.verdict([R.headline(slow, k=100)], ["slow.exr"])
    check("slow.exr: only SH reaches it" in v, "verdict when only SH gets there: %s" % v)
    h2 = R.headline({"magnitude": methods["magnitude"]}, k=100)
    check(h2["ratio"] == {} and "sh" not in h2["reach"], "no SH rows: no ratios")


def make_folder(R, work, floor=2e-3):
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    d = os.path.join(work, "rep")
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    header = ["select", "terms", "frame_ms", "transform_ms", "select_ms", "relight_ms", "image_rel_l2",
              "lighting_rel_l2", "nnz_touched", "relight_gbps", "dense_ratio", "env", "image_rel_l2_ref"]
    lines = [",".join(header)]
    for m, pts in [("magnitude", [(10, 0.1, 0.5), (100, 0.001, 2.0), (384, 0.0, 4.0)]),
                   ("sh", [(25, 0.1, 1.0), (100, 0.03, 16.0)])]:
        for k, e, t in pts:
            lines.append("%s,%d,%g,0.1,0.1,%g,%g,0.5,1000,1.0,10.0,syn.exr,%g" % (m, k, t, t, e, e + floor))
    with open(os.path.join(d, "syn.csv"), "w") as f:
        f.write("\n".join(lines) + "\n")
    ref = np.ones((4, 6, 3), np.float32)
    images = []
    for name, scale in [("reference", 1.0), ("magnitude-100", 1.01), ("sh-100", 1.2)]:
        np.save(os.path.join(d, "syn-%s.npy" % name), ref * scale)
        plt.imsave(os.path.join(d, "syn-%s.png" % name), np.clip(ref * scale * 0.5, 0, 1))
        method = name.split("-")[0]
        images.append({"method": method, "terms": 0 if method == "reference" else 100,
                       "png": "syn-%s.png" % name, "npy": "syn-%s.npy" % name})
    meta = {"command": "relight report T.wlt --env syn.exr -o rep",
            "transport": {"path": "T.wlt", "width": 6, "height": 4, "cube": 8, "terms": 384, "rows": 24,
                          "nnz": 1000, "bytes": 4096, "threshold": 0.0015, "sh_terms": 100, "samples": 1},
            "scene": "scene.xml", "defines": ["res=4"],
            "device": {"index": 0, "platform": "P", "name": "D", "version": "OpenCL 3.0", "compute_units": 2,
                       "triad_gbps": 12.5},
            "reps": 3, "k": 100, "reference": "brute force", "methods": ["magnitude", "sh"], "preamble": None,
            "envs": [{"path": "/x/syn.exr", "name": "syn.exr", "stem": "syn", "exposure": 0.5, "images": images}]}
    with open(os.path.join(d, "meta.json"), "w") as f:
        json.dump(meta, f)
    return d


def test_write_report(R, work):
    d = make_folder(R, work)
    R.write_report(d)
    md = open(os.path.join(d, "report.md")).read()
    for want in ["wavelets, magnitude", "spherical harmonics", "Pareto front", "## syn.exr", "12.50 GB/s",
                 "relight report T.wlt --env syn.exr -o rep", "syn-plots.png", "syn-errors.png",
                 "![magnitude](syn-magnitude-100.png)", "3.20% (K=100)", "0.300% (k=100)", "3.00% (K=100)", "against all wavelet terms"]:
        check(want in md, "report.md lacks %r" % want)
    # The terms each method needs: magnitude reaches 5% and 1% against the reference (error + 2e-3)
    # between k=10 and k=100; SH (3.2% at K=100) reaches 5% only.
    check("5%: terms, SH / magnitude / transport" in md, "report.md has the terms columns")
    import csv
    with open(os.path.join(d, "headline.csv"), newline="") as f:
        hl = list(csv.DictReader(f))
    check(list(hl[0].keys()) == R.HEADLINE_CSV if hl else False, "headline.csv header")
    # 2 errors (reference, all terms) x 3 targets (5%, 1%, SH's best) x 2 methods.
    check(len(hl) == 12, "headline.csv has %d rows, expected 12" % len(hl))
    got = {(r["error"], r["target"], r["method"]): r for r in hl}
    # SH's best against the reference is 3.2% (K=100, 16 ms); magnitude reaches it between k=10
    # and k=100, at f of the way in log(error).
    f = math.log(0.032 / 0.102) / math.log(0.003 / 0.102)
    r = got.get(("reference", "0.032", "magnitude"))
    check(r is not None and r["target_kind"] == "sh_best" and r["terms"] == str(math.ceil(10 * 10 ** f - 1e-9))
          and close(float(r["frame_ms"]), 0.5 * 4 ** f, 1e-5), "headline.csv magnitude to SH's best: %s" % r)
    r = got.get(("reference", "0.032", "sh"))
    check(r is not None and r["terms"] == "100" and r["frame_ms"] == "16", "headline.csv SH to its best: %s" % r)
    check("**SH's best image error** (the smallest in its sweep): syn.exr: 3.20% (K=100, 16 ms); the wavelets "
          "reach it, magnitude with 22 terms in 0.789 ms: the faster wavelet scheme is 20× faster than SH (an "
          "order of magnitude: yes)" in md, "report.md: the verdict at SH's best")
    r = got.get(("reference", "0.01", "magnitude"))
    f = math.log(0.01 / 0.102) / math.log(0.003 / 0.102)
    want = math.ceil(10 * 10 ** f - 1e-9)
    check(r is not None and r["terms"] == str(want) and r["terms_how"] == "interpolated k=10..100" and
          close(float(r["frame_ms"]), 0.5 * 4 ** f, 1e-5), "headline.csv magnitude to 1%%: %s (want %d)" % (r, want))
    r = got.get(("reference", "0.01", "sh"))
    check(r is not None and r["terms"] == "" and r["frame_ms"] == "" and r["terms_how"] == "not reached" and
          r["terms_at_k"] == "100" and close(float(r["error_at_k"]), 0.032), "headline.csv SH to 1%%: %s" % r)
    r = got.get(("all_terms", "0.05", "sh"))
    f = math.log(0.05 / 0.1) / math.log(0.03 / 0.1)
    check(r is not None and r["terms"] == str(math.ceil(25 * 4 ** f - 1e-9)), "headline.csv SH to 5%%, all terms: %s"
          % r)
    check(not os.path.exists(os.path.join(d, "headline.csv.tmp")), "no headline.csv.tmp left")
    # The sentence says whether 10x holds.
    check("an order of magnitude: " in md, "report.md has the verdict")
    for f in ["syn-plots.png", "syn-errors.png"]:
        check(os.path.getsize(os.path.join(d, f)) > 1000, "%s drawn" % f)
    check(not os.path.exists(os.path.join(d, "report.md.tmp")), "no report.md.tmp left")
    # Written again without the arrays (relight removes them): the maps are kept, the rest redrawn.
    for f in os.listdir(d):
        if f.endswith(".npy"):
            os.remove(os.path.join(d, f))
    os.remove(os.path.join(d, "report.md"))
    R.write_report(d)
    check(os.path.exists(os.path.join(d, "report.md")) and os.path.exists(os.path.join(d, "syn-errors.png")),
          "a finished folder is written again")
    # A reference within 0.1% of the all-terms image: one headline table, and a sentence instead.
    d1 = make_folder(R, os.path.join(work, "close"), floor=1e-4)
    R.write_report(d1)
    md = open(os.path.join(d1, "report.md")).read()
    check("against all wavelet terms" not in md and "hardly move" in md and "3.01% (K=100)" in md,
          "close reference: a single headline table")
    # A folder whose CSV is missing gets no report.md at all.
    d2 = make_folder(R, os.path.join(work, "broken"))
    os.remove(os.path.join(d2, "syn.csv"))
    try:
        R.write_report(d2)
        check(False, "write_report succeeded without its CSV")
    except OSError:
        pass
    check(not os.path.exists(os.path.join(d2, "report.md")), "a failed report left report.md")


def main():
    tools, work = sys.argv[1], sys.argv[2]
    sys.path.insert(0, tools)
    import report as R
    os.makedirs(work, exist_ok=True)
    test_pareto(R)
    test_time_to_reach(R)
    test_terms_to_reach(R)
    test_headline(R)
    test_write_report(R, work)
    print("test_report: %s" % ("%d failures" % len(failures) if failures else "all passed"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
