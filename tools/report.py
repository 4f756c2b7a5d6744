#!/usr/bin/env python3
"""The plots and report.md of `relight report`, drawn from what it wrote into a folder.

    report.py DIR        DIR holds meta.json, one <env>.csv per environment (the columns of
                         `relight bench --csv`) and the images at k terms (.png tone-mapped by
                         relight, .npy linear for the error maps); writes the plots and, last,
                         DIR/report.md (atomically), so a folder with report.md is complete.
                         Run again on a finished report (whose .npy relight has removed), it
                         redraws the plots and report.md and keeps the error maps.
    report.py --check    exits 0 when numpy and matplotlib import, 3 (with the reason) otherwise.

The decisions (Pareto front, the time to reach an error, the headline) are plain functions
without numpy or matplotlib, so tests/test_report.py checks them on synthetic numbers."""

import csv
import json
import math
import os
import platform
import sys

METHODS = ["magnitude", "transport", "area", "linear", "sh"]
LABELS = {
    "magnitude": "wavelets, magnitude",
    "transport": "wavelets, transport-weighted",
    "area": "wavelets, area-weighted",
    "linear": "linear wavelets",
    "sh": "spherical harmonics",
    "reference": "reference",
    "all": "all terms",
}
COLORS = {"magnitude": "#1f77b4", "transport": "#d62728", "area": "#2ca02c", "linear": "#9467bd", "sh": "#ff7f0e"}
WAVELETS = ["magnitude", "transport"]  # the non-linear wavelets the headline compares with SH
TARGETS = [0.05, 0.01]
HEAT_RANGE = (1e-3, 1.0)  # the error maps' fixed colour scale (log), |B - ref| / mean(ref)
NUMERIC = ["terms", "frame_ms", "transform_ms", "select_ms", "relight_ms", "image_rel_l2", "lighting_rel_l2",
           "nnz_touched", "relight_gbps", "dense_ratio", "image_rel_l2_ref"]


# ---- Reading ----------------------------------------------------------------------------------

def read_csv(path):
    """Rows of a sweep CSV as dicts; numeric columns as floats (terms as int), empty ones None."""
    rows = []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            row = dict(r)
            for k in NUMERIC:
                v = row.get(k, "")
                row[k] = None if v in ("", None) else float(v)
            row["terms"] = int(row["terms"])
            rows.append(row)
    return rows


def by_method(rows):
    """{method: rows sorted by terms}, methods in METHODS order, then any others."""
    out = {}
    for r in rows:
        out.setdefault(r["select"], []).append(r)
    for v in out.values():
        v.sort(key=lambda r: r["terms"])
    order = [m for m in METHODS if m in out] + sorted(m for m in out if m not in METHODS)
    return {m: out[m] for m in order}


# ---- Decisions ------------------------------------------------------------------------------

def pareto_front(points):
    """points: (error, time, payload...) tuples. The ones no other point beats in both error and
    time (at least as good in both, better in one), by ascending error. Ties in both: the first."""
    best = math.inf
    front = []
    for p in sorted(points, key=lambda p: (p[0], p[1])):
        if p[1] < best:
            front.append(p)
            best = p[1]
    return front


def _reach(rows, target, key, field, settle=None):
    """The smallest value of field (frame_ms or terms) at which one method's error key is <=
    target, the reading time_to_reach and terms_to_reach share: every point at or below the
    target is a candidate as swept; between consecutive points (by terms) whose errors straddle
    it, log(field) is interpolated linearly against log(error), then settle(value, a, b) when
    given. Returns (value, how), or (None, "not reached")."""
    pts = sorted((r for r in rows if r.get(key) is not None), key=lambda r: r["terms"])
    best, how = None, "not reached"
    for r in pts:
        if r[key] <= target and (best is None or r[field] < best):
            best, how = r[field], "sweep point k=%d" % r["terms"]
    for a, b in zip(pts, pts[1:]):
        ea, eb = a[key], b[key]
        if not (ea > target >= eb) or eb <= 0 or a[field] <= 0 or b[field] <= 0:
            continue
        f = (math.log(target) - math.log(ea)) / (math.log(eb) - math.log(ea))
        v = math.exp(math.log(a[field]) + f * (math.log(b[field]) - math.log(a[field])))
        if settle:
            v = settle(v, a, b)
        if best is None or v < best:
            best, how = v, "interpolated k=%d..%d" % (a["terms"], b["terms"])
    return best, how


def time_to_reach(rows, target, key="image_rel_l2"):
    """The smallest frame time at which one method's image error is <= target.

    rows: that method's sweep points (dicts with terms, frame_ms and key). Between consecutive
    points (by terms) whose errors straddle the target, the time is interpolated linearly in
    log(time) against log(error); every point at or below the target is a candidate as measured.
    Returns (ms, how) with how = "interpolated k=a..b" or "sweep point k=a", or (None, "not
    reached")."""
    return _reach(rows, target, key, "frame_ms")


def terms_to_reach(rows, target, key="image_rel_l2"):
    """The fewest terms with which one method's image error is <= target.

    The same reading of the sweep as time_to_reach, in terms instead of time: between
    consecutive points whose errors straddle the target, log(terms) is interpolated linearly
    against log(error) and rounded up to a whole term; every point at or below the target is a
    candidate as swept. Returns (terms, how) with how as time_to_reach's, or (None, "not
    reached")."""
    return _reach(rows, target, key, "terms",
                  lambda k, a, b: min(b["terms"], max(a["terms"] + 1, int(math.ceil(k - 1e-9)))))


def at_terms(rows, k, key="image_rel_l2"):
    """The point with the most terms <= k (k itself when swept), or None."""
    pts = [r for r in rows if r["terms"] <= k and r.get(key) is not None]
    return max(pts, key=lambda r: r["terms"]) if pts else None


def headline(methods, k=100, key="image_rel_l2", targets=TARGETS):
    """For one environment: the error of each method at k terms (SH: the largest swept K <= k),
    the time and the number of terms each needs to reach each target, and SH's time over each
    wavelet scheme's."""
    out = {"k": k, "key": key, "at_k": {}, "reach": {}, "terms": {}, "ratio": {}}
    for m, rows in methods.items():
        p = at_terms(rows, k, key)
        out["at_k"][m] = (p["terms"], p[key]) if p else None
        out["reach"][m] = {t: time_to_reach(rows, t, key) for t in targets}
        out["terms"][m] = {t: terms_to_reach(rows, t, key) for t in targets}
    if "sh" in methods:
        for w in WAVELETS:
            if w not in methods:
                continue
            for t in targets:
                ts, tw = out["reach"]["sh"][t][0], out["reach"][w][t][0]
                out["ratio"][(w, t)] = ts / tw if ts is not None and tw is not None and tw > 0 else None
        # SH's best: the smallest error SH reaches in the sweep, and what each method needs for it
        # (the comparison that is left when SH never reaches a target).
        pts = [r for r in methods["sh"] if r.get(key) is not None]
        if pts:
            e = min(r[key] for r in pts)
            out["sh_best"] = e
            for m, rows in methods.items():
                out["reach"][m][e] = time_to_reach(rows, e, key)
                out["terms"][m][e] = terms_to_reach(rows, e, key)
            for w in WAVELETS:
                if w in methods:
                    ts, tw = out["reach"]["sh"][e][0], out["reach"][w][e][0]
                    out["ratio"][(w, e)] = ts / tw if ts is not None and tw is not None and tw > 0 else None
    return out


# ---- Formatting -------------------------------------------------------------------------------

def fmt_err(e):
    if e is None:
        return "-"
    if e == 0:
        return "0"
    if e >= 0.01:
        return "%.2f%%" % (100 * e)
    return "%.3f%%" % (100 * e) if e >= 1e-4 else "%.2g" % e


def fmt_target(t):
    return "%g%%" % (100 * t)


def fmt_ms(t):
    return "-" if t is None else ("%.3g ms" % t)


def fmt_reach(r):
    t, how = r
    return "not reached" if t is None else "%s (%s)" % (fmt_ms(t), how)


def fmt_terms(r):
    """A terms_to_reach result in a table: the count, "-" when not reached, "" when unknown."""
    if r is None:
        return "-"
    return "-" if r[0] is None else "%d" % r[0]


def fmt_ratio(x):
    return "-" if x is None else ("%.2g×" % x if x < 10 else "%.0f×" % x)


def md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def machine():
    model = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": model, "cores": os.cpu_count(), "os": platform.platform(), "python": platform.python_version()}


# ---- Plots ------------------------------------------------------------------------------------

def plot_env(plt, methods, stem, out_dir, has_ref, title):
    """Image error and lighting error against terms, frame time against image error (Pareto)."""
    panels = [("image_rel_l2", "image error vs all terms")]
    if has_ref:
        panels.append(("image_rel_l2_ref", "image error vs brute-force reference"))
    panels.append(("lighting_rel_l2", "lighting error"))
    fig, axes = plt.subplots(1, len(panels) + 1, figsize=(4.2 * (len(panels) + 1), 3.6), dpi=90)
    for ax, (key, label) in zip(axes, panels):
        # Zero errors have no place on log axes, nor the float rounding of a lighting with every term.
        floor = 1e-6 if key == "lighting_rel_l2" else 0
        for m, rows in methods.items():
            pts = [(r["terms"], r[key]) for r in rows if r[key] is not None and r[key] > floor and r["terms"] > 0]
            if pts:
                ax.loglog(*zip(*pts), "o-", ms=3, color=COLORS.get(m), label=LABELS.get(m, m))
        ax.set_xlabel("terms")
        ax.set_ylabel("relative L2")
        ax.set_title(label, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    ax = axes[-1]
    key = "image_rel_l2_ref" if has_ref else "image_rel_l2"
    pts = []
    for m, rows in methods.items():
        mp = [(r[key], r["frame_ms"], m, r["terms"]) for r in rows if r[key] is not None and r[key] > 0]
        pts += mp
        if mp:
            ax.loglog([p[0] for p in mp], [p[1] for p in mp], "o", ms=3, color=COLORS.get(m),
                      label=LABELS.get(m, m))
    front = pareto_front(pts)
    if front:
        ax.step([p[0] for p in front], [p[1] for p in front], where="post", color="k", lw=1, label="Pareto front")
        ax.loglog([p[0] for p in front], [p[1] for p in front], "o", ms=7, mfc="none", mec="k")
    for t in TARGETS:
        ax.axvline(t, color="gray", ls=":", lw=1)
    ax.set_xlabel("image error (%s)" % ("vs reference" if has_ref else "vs all terms"))
    ax.set_ylabel("frame time (ms, median)")
    ax.set_title("frame time against image error", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    name = "%s-plots.png" % stem
    fig.savefig(os.path.join(out_dir, name))
    plt.close(fig)
    return name, front


def heat_maps(plt, np, env, out_dir):
    """|B - ref| / mean(ref) per pixel (mean over RGB) of each image against the first (the
    reference), on the fixed log colour scale HEAT_RANGE; returns the file and each rel. L2."""
    from matplotlib.colors import LogNorm
    imgs = env["images"]
    name = "%s-errors.png" % env["stem"]
    # relight report removes the arrays once the report is complete: a finished folder keeps its
    # maps when the report is written again (after a change to this script).
    if not os.path.exists(os.path.join(out_dir, imgs[0]["npy"])) and os.path.exists(os.path.join(out_dir, name)):
        return name, None
    ref = np.load(os.path.join(out_dir, imgs[0]["npy"])).astype(np.float64)
    mean = float(ref.mean())
    others = imgs[1:]
    fig, axes = plt.subplots(1, max(1, len(others)), figsize=(2.6 * max(1, len(others)) + 0.8, 2.9), dpi=90,
                             squeeze=False)
    errs = []
    im = None
    for ax, info in zip(axes[0], others):
        b = np.load(os.path.join(out_dir, info["npy"])).astype(np.float64)
        err = np.abs(b - ref).mean(axis=2) / mean if mean > 0 else np.zeros(b.shape[:2])
        rel = float(np.sqrt(((b - ref) ** 2).sum() / max((ref ** 2).sum(), 1e-300)))
        errs.append(rel)
        im = ax.imshow(np.clip(err, *HEAT_RANGE), norm=LogNorm(*HEAT_RANGE), cmap="inferno")
        ax.set_title("%s, %d\nrel. L2 %s" % (LABELS.get(info["method"], info["method"]), info["terms"],
                                             fmt_err(rel)), fontsize=8)
        ax.axis("off")
    if im is not None:
        cb = fig.colorbar(im, ax=axes[0].tolist(), fraction=0.03, pad=0.02)
        cb.set_label("|B - ref| / mean(ref)", fontsize=8)
        cb.ax.tick_params(labelsize=7)
    fig.savefig(os.path.join(out_dir, name))
    plt.close(fig)
    return name, errs


# ---- The report -------------------------------------------------------------------------------

HEADLINE_CSV = ["env", "error", "target_kind", "target", "method", "terms", "terms_how", "frame_ms", "frame_how", "k",
                "terms_at_k", "error_at_k"]


def write_headline_csv(path, heads, names, errors):
    """The headline's numbers, one row per (environment, target, method): the terms and the frame
    time that reach the target (empty when not reached), how each was read off the sweep, and the
    method's error at k terms. Targets: 5% and 1% (target_kind "fixed") and SH's smallest error
    in the sweep ("sh_best"). errors names, per entry of heads, the image error it used
    ("reference": against the brute-force reference, "all_terms": against every wavelet term).
    Written through a temporary file and renamed."""
    lines = [",".join(HEADLINE_CSV)]
    for name, h, error in zip(names, heads, errors):
        for t in TARGETS + ([h["sh_best"]] if h.get("sh_best") is not None else []):
            kind = "fixed" if t in TARGETS else "sh_best"
            for m in h["reach"]:
                terms, terms_how = h["terms"][m][t]
                ms, ms_how = h["reach"][m][t]
                ak = h["at_k"].get(m)
                lines.append(",".join([
                    name, error, kind, "%.6g" % t, m, "" if terms is None else "%d" % terms, terms_how,
                    "" if ms is None else "%.6g" % ms, ms_how, "%d" % h["k"], "" if ak is None else "%d" % ak[0],
                    "" if ak is None else "%.6g" % ak[1]]))
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, path)


def headline_rows(heads, names, key_label):
    rows = []
    for name, h in zip(names, heads):
        sh = h["at_k"].get("sh")
        cells = [name, ("%s (K=%d)" % (fmt_err(sh[1]), sh[0])) if sh else "-"]
        for w in WAVELETS:
            a = h["at_k"].get(w)
            cells.append(("%s (k=%d)" % (fmt_err(a[1]), a[0])) if a else "-")
        for t in TARGETS:
            for m in ["sh"] + WAVELETS:
                r = h["reach"].get(m, {}).get(t)
                cells.append(fmt_ms(r[0]) if r and r[0] is not None else ("not reached" if r else "-"))
            cells.append(" / ".join(fmt_ratio(h["ratio"].get((w, t))) for w in WAVELETS))
            cells.append(" / ".join(fmt_terms(h["terms"].get(m, {}).get(t)) for m in ["sh"] + WAVELETS))
        rows.append(cells)
    header = ["environment", "SH at %d" % heads[0]["k"]] + ["%s at %d" % (w, heads[0]["k"]) for w in WAVELETS]
    for t in TARGETS:
        header += ["%s: SH" % fmt_target(t)] + ["%s: %s" % (fmt_target(t), w) for w in WAVELETS]
        header += ["%s: SH time over magnitude's / transport's" % fmt_target(t)]
        header += ["%s: terms, SH / magnitude / transport" % fmt_target(t)]
    return "Image error %s.\n\n" % key_label + md_table(header, rows)


def verdict(heads, names):
    """One sentence per target on whether wavelets are >= 10x faster than SH at that accuracy."""
    lines = []
    for t in TARGETS:
        parts = []
        for name, h in zip(names, heads):
            rs = [h["ratio"].get((w, t)) for w in WAVELETS]
            rs = [r for r in rs if r is not None]
            sh_reach = h["reach"].get("sh", {}).get(t, (None,))[0]
            w_reach = [h["reach"].get(w, {}).get(t, (None,))[0] for w in WAVELETS]
            if "sh" not in h["reach"]:
                parts.append("%s: no SH rows" % name)
            elif sh_reach is None and any(x is not None for x in w_reach):
                parts.append("%s: SH never reaches it in the sweep, the wavelets do" % name)
            elif sh_reach is None:
                parts.append("%s: neither reaches it" % name)
            elif not rs:
                parts.append("%s: only SH reaches it" % name)
            else:
                best = max(rs)
                if best >= 1:
                    speed = "the faster wavelet scheme is %s faster than SH" % fmt_ratio(best)
                else:
                    speed = "SH is %s faster than the faster wavelet scheme" % fmt_ratio(1 / best)
                parts.append("%s: %s (an order of magnitude: %s)" % (name, speed, "yes" if best >= 10 else "no"))
        lines.append("- **%s image error**: " % fmt_target(t) + "; ".join(parts) + ".")
    parts = []
    for name, h in zip(names, heads):
        e = h.get("sh_best")
        if e is None:
            continue
        sh_ms, sh_k = h["reach"]["sh"][e][0], h["terms"]["sh"][e][0]
        ws = ["%s with %s terms in %s" % (w, h["terms"][w][e][0], fmt_ms(h["reach"][w][e][0])) for w in WAVELETS
              if w in h["reach"] and h["reach"][w][e][0] is not None]
        rs = [h["ratio"].get((w, e)) for w in WAVELETS]
        rs = [r for r in rs if r is not None]
        s = "%s: %s (K=%s, %s); " % (name, fmt_err(e), sh_k, fmt_ms(sh_ms))
        if not rs:
            s += "no wavelet scheme reaches it in the sweep"
        else:
            best = max(rs)
            s += "the wavelets reach it, %s: " % ", ".join(ws)
            s += ("the faster wavelet scheme is %s faster than SH" % fmt_ratio(best) if best >= 1 else
                  "SH is %s faster than the faster wavelet scheme" % fmt_ratio(1 / best))
            s += " (an order of magnitude: %s)" % ("yes" if best >= 10 else "no")
        parts.append(s)
    if parts:
        lines.append("- **SH's best image error** (the smallest in its sweep): " + "; ".join(parts) + ".")
    return "\n".join(lines)


def write_report(out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    with open(os.path.join(out_dir, "meta.json")) as f:
        meta = json.load(f)
    has_ref = meta.get("reference") == "brute force"
    k = int(meta.get("k", 100))
    tr = meta["transport"]
    dev = meta["device"]
    md = []
    md.append("# Speed against error: %s" % os.path.basename(tr["path"]))
    md.append("")
    if meta.get("preamble"):
        with open(meta["preamble"]) as f:
            md.append(f.read().strip())
            md.append("")
    md.append("Written by:\n\n```sh\n%s\n```\n" % meta["command"])
    md.append("Transport: %ux%u pixels, %d rows, cube 6×%d×%d (%d wavelet terms), threshold %g, %.1f MiB%s; "
              "%d samples per pixel%s." % (
                  tr["width"], tr["height"], tr["rows"], tr["cube"], tr["cube"], tr["terms"], tr["threshold"],
                  tr["bytes"] / 2 ** 20,
                  (", SH transport with %d terms" % tr["sh_terms"]) if tr["sh_terms"] else ", no SH transport",
                  tr["samples"] * tr["samples"] if tr["samples"] else 0,
                  (" (the scene %s%s)" % (meta["scene"], (" -D " + " -D ".join(meta["defines"])) if meta["defines"]
                                          else "")) if meta.get("scene") else " (unknown: no --scene)"))
    md.append("")

    envs, heads, heads_all, names, sections, tables, floors = meta["envs"], [], [], [], [], [], []
    for env in envs:
        rows = read_csv(os.path.join(out_dir, env["stem"] + ".csv"))
        methods = by_method(rows)
        names.append(env["name"])
        key = "image_rel_l2_ref" if has_ref else "image_rel_l2"
        heads.append(headline(methods, k, key))
        heads_all.append(headline(methods, k, "image_rel_l2"))
        floors.append(max([r["image_rel_l2_ref"] or 0 for r in rows if r["terms"] == tr["terms"]] or [0]))
        plots, front = plot_env(plt, methods, env["stem"], out_dir, has_ref, env["name"])
        heat, errs = heat_maps(plt, np, env, out_dir)
        s = ["## %s" % env["name"], "", "![%s: error against terms, frame time against error](%s)" % (env["name"], plots),
             ""]
        s.append("Pareto front (frame time against image error %s): for each accuracy, the fastest method." %
                 ("against the reference" if has_ref else "against all terms"))
        s.append("")
        s.append(md_table(["image error", "method", "terms", "frame time (median)"],
                          [[fmt_err(p[0]), LABELS.get(p[2], p[2]), p[3], fmt_ms(p[1])] for p in front]))
        s.append("")
        s.append("Images at k = %d (SH: the largest square K <= k it stores), tone-mapped alike (exposure %+.2f "
                 "stops, sRGB), and the error maps against the %s:" % (k, env["exposure"], LABELS[env["images"][0]
                                                                                                   ["method"]]))
        s.append("")
        s.append(md_table(["%s%s" % (LABELS.get(i["method"], i["method"]),
                                     "" if i["method"] in ("reference", "all") else ", %d" % i["terms"])
                           for i in env["images"]],
                          [["![%s](%s)" % (i["method"], i["png"]) for i in env["images"]]]))
        s.append("")
        s.append("![error maps](%s)" % heat)
        s.append("")
        s.append("Error maps: |B − ref| / mean(ref) per pixel (mean over RGB), on a fixed logarithmic colour "
                 "scale from %g to %g (clipped at both ends)." % HEAT_RANGE)
        s.append("")
        sections.append("\n".join(s))
        cols = ["select", "terms", "frame_ms", "transform_ms", "select_ms", "relight_ms", "image_rel_l2"]
        cols += ["image_rel_l2_ref"] if has_ref else []
        cols += ["lighting_rel_l2", "nnz_touched", "relight_gbps", "dense_ratio"]
        body = []
        for r in rows:
            cells = []
            for c in cols:
                v = r[c]
                if c == "select":
                    cells.append(v)
                elif v is None:
                    cells.append("")
                elif c in ("terms", "nnz_touched"):
                    cells.append("%d" % v)
                elif c.endswith("_ms") or c in ("relight_gbps", "dense_ratio"):
                    cells.append("%.4g" % v)
                else:
                    cells.append("%.4g" % v)
            body.append(cells)
        tables.append("### %s\n\n%s\n" % (env["name"], md_table(cols, body)))

    md.append("## Headline: non-linear wavelets against SH")
    md.append("")
    md.append("The paper's claim: for accurate images, non-linear wavelets are an order of magnitude faster than "
              "linear SH. Here, per environment: the image error at %d terms (SH: %d coefficients or the largest "
              "square below), and the smallest frame time at which each method reaches 5%% and 1%% image error, "
              "interpolated linearly in log(time) against log(error) between the two sweep points that straddle "
              "it (or the fastest sweep point at or below it; \"not reached\" when no point of the sweep gets "
              "there), SH's time over each wavelet scheme's, and the fewest terms (SH: coefficients) each "
              "needs, read off the sweep the same way in log(terms), rounded up (\"-\": not reached); below "
              "the table, the smallest error SH reaches in its sweep and what each wavelet scheme needs to "
              "match it; [headline.csv](headline.csv) holds these numbers and how each was read. A frame is the "
              "whole per-frame work: lighting transform (Haar, or the SH projection), selection, product and "
              "resolve." % (k, k))
    md.append("")
    errors = [("reference" if has_ref else "all_terms", heads)] + ([("all_terms", heads_all)] if has_ref else [])
    write_headline_csv(os.path.join(out_dir, "headline.csv"), [h for _, hs in errors for h in hs],
                       names * len(errors), [e for e, hs in errors for _ in hs])
    md.append(headline_rows(heads, names, "against the brute-force reference" if has_ref else "against all terms"))
    md.append("")
    md.append(verdict(heads, names))
    md.append("")
    if has_ref and max(floors) >= 1e-3:
        md.append(headline_rows(heads_all, names, "against all wavelet terms (the transport's own best image)"))
        md.append("")
        md.append(verdict(heads_all, names))
        md.append("")
    elif has_ref:
        md.append("Against the image with every wavelet term instead of the reference, the numbers hardly move: "
                  "that image is within %s of the reference under every environment here (the threshold and "
                  "half precision of the stored transport)." % fmt_err(max(floors)))
        md.append("")
    md.append("## How to read it")
    md.append("")
    md.append("- Methods: %s." % "; ".join("**%s** (`%s`)" % (LABELS[m], m) for m in METHODS
                                            if m in meta["methods"]))
    md.append("- Image error: relative L2 over all pixels and channels, %s. Lighting error: solid-angle weighted "
              "relative L2 of the approximated cubemap." %
              ("against the brute-force reference (`wl_reference_render`, same cube and samples, double precision) "
               "and against the image with every wavelet term" if has_ref else "against the image with every "
              "wavelet term"))
    md.append("- Times: medians of %d frames per point. frame_ms is one frame queued as an application would; "
              "transform_ms, select_ms and relight_ms are the stages, each waited for. Points with zero error "
              "(all terms against itself), and lighting errors below 1e-6 (float rounding with every term), are "
              "left off the log axes." % meta["reps"])
    md.append("")
    md.extend(sections)
    m = machine()
    md.append("## Machine and device")
    md.append("")
    md.append(md_table(["", ""], [
        ["CPU", m["cpu"]], ["cores", m["cores"]], ["OS", m["os"]],
        ["OpenCL device", "[%d] %s / %s" % (dev["index"], dev["platform"], dev["name"])],
        ["device version", dev["version"]], ["compute units", dev["compute_units"]],
        ["triad bandwidth (3 × 128 MiB, median of 10)", "%.2f GB/s" % dev["triad_gbps"]],
        ["Python (plots)", m["python"]]]))
    md.append("")
    md.append("## Every number")
    md.append("")
    md.append("The same as the CSVs beside this file (%s)." % ", ".join("[%s.csv](%s.csv)" % (e["stem"], e["stem"])
                                                                        for e in envs))
    md.append("")
    md.extend(tables)
    tmp = os.path.join(out_dir, "report.md.tmp")
    with open(tmp, "w") as f:
        f.write("\n".join(md).rstrip() + "\n")
    os.replace(tmp, os.path.join(out_dir, "report.md"))


def check():
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        sys.stderr.write("report.py: %s (%s needs numpy and matplotlib: pip install -r "
                         "tools/python-requirements.txt)\n" % (e, sys.executable))
        return 3
    return 0


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        sys.stderr.write(__doc__)
        return 2
    rc = check()
    if rc or argv[1] == "--check":
        return rc
    write_report(argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
