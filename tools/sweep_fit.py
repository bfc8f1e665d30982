#!/usr/bin/env python3
"""Power-law fits of a sweep's error against photon count: error ≈ c · N^slope.

    python3 tools/sweep_fit.py DIR/sweep.csv --n photons --y indirect_rmse [--by gather_rays,precomputed] [--floor F]

Fits log(|y|) against log(N) by least squares within each group of the --by columns (rows
differing only in N), and prints the slope per group. `--floor F` first removes a reference's own
per-pixel noise F from an RMSE in quadrature (sqrt(y² − F²)), leaving this renderer's error.
Standard library only.
"""
import argparse, csv, math
from collections import defaultdict


def fit(xs, ys):
    lx = [math.log(x) for x in xs]
    ly = [math.log(abs(y)) for y in ys]
    n = len(lx)
    mx, my = sum(lx) / n, sum(ly) / n
    sxx = sum((a - mx) ** 2 for a in lx)
    sxy = sum((a - mx) * (b - my) for a, b in zip(lx, ly))
    return sxy / sxx


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("csv")
    ap.add_argument("--n", default="photons", help="the photon-count column")
    ap.add_argument("--y", required=True, help="the error column, e.g. indirect_rmse, caustic_rel_bias, bias_r")
    ap.add_argument("--by", default="", help="comma-separated columns that define a group")
    ap.add_argument("--floor", type=float, default=0.0, help="reference noise to remove in quadrature")
    a = ap.parse_args()
    groups = defaultdict(dict)
    for row in csv.DictReader(open(a.csv)):
        if row.get(a.y, "") in ("", "NaN", "nan"):
            continue
        key = tuple((c, row[c]) for c in a.by.split(",") if c)
        y = float(row[a.y])
        if a.floor:
            y = math.sqrt(max(y * y - a.floor * a.floor, 0.0))
        groups[key][int(row[a.n])] = y  # repeats: identical images, same error
    for key, pts in sorted(groups.items()):
        ns = sorted(pts)
        ys = [pts[n] for n in ns]
        if len(ns) < 2 or any(y == 0 for y in ys):
            continue
        label = ", ".join(f"{c}={v}" for c, v in key) or "all"
        values = "  ".join(f"{n}:{pts[n]:+.5f}" for n in ns)
        print(f"{label}: {a.y} ∝ {a.n}^{fit(ns, ys):+.2f}   ({values})")


if __name__ == "__main__":
    main()
