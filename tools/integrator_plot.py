#!/usr/bin/env python3
"""Error against time per integrator from a sweep with --integrator and --iterations axes:
one polyline per integrator (log-log), RMSE of [0,1]-clamped images against total seconds.

    python3 tools/integrator_plot.py DIR/sweep.csv -o plot.svg [--title TEXT]

Standard library only; plain SVG.
"""
import argparse, csv, math
from collections import OrderedDict

COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("csv")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--title", default="")
    ap.add_argument("--y", default="rmse_clamped")
    a = ap.parse_args()
    series = OrderedDict()
    for r in csv.DictReader(open(a.csv)):
        series.setdefault(r["integrator"], []).append((float(r["total_s"]), float(r[a.y]), r["iterations"]))
    pts = [p for s in series.values() for p in s]
    lx = [math.log10(p[0]) for p in pts]
    ly = [math.log10(p[1]) for p in pts]
    x0, x1 = min(lx) - 0.1, max(lx) + 0.1
    y0, y1 = min(ly) - 0.1, max(ly) + 0.1
    w, h, m = 640.0, 420.0, 60.0
    px = lambda x: m + (math.log10(x) - x0) / (x1 - x0) * (w - 2 * m)
    py = lambda y: h - m - (math.log10(y) - y0) / (y1 - y0) * (h - 1.5 * m)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0f}" height="{h:.0f}" font-family="sans-serif" font-size="11">',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<line x1="{m}" y1="{h - m}" x2="{w - m}" y2="{h - m}" stroke="black"/>',
           f'<line x1="{m}" y1="{h - m}" x2="{m}" y2="{m / 2}" stroke="black"/>',
           f'<text x="{w / 2}" y="{h - 15}" text-anchor="middle">total time (s, log)</text>',
           f'<text x="14" y="{h / 2}" text-anchor="middle" transform="rotate(-90 14 {h / 2})">{a.y} vs reference (log)</text>',
           f'<text x="{w / 2}" y="16" text-anchor="middle">{a.title}</text>']
    for v in (x0, x1):
        out.append(f'<text x="{px(10 ** v):.1f}" y="{h - m + 16}" text-anchor="middle">{10 ** v:.3g}</text>')
    for v in (y0, y1):
        out.append(f'<text x="{m - 4}" y="{py(10 ** v) + 4:.1f}" text-anchor="end">{10 ** v:.3g}</text>')
    for k, (name, s) in enumerate(series.items()):
        c = COLOURS[k % len(COLOURS)]
        s.sort()
        line = " ".join(f"{px(t):.1f},{py(e):.1f}" for t, e, _ in s)
        out.append(f'<polyline points="{line}" fill="none" stroke="{c}" stroke-width="1.5"/>')
        for t, e, n in s:
            out.append(f'<circle cx="{px(t):.1f}" cy="{py(e):.1f}" r="3" fill="{c}"><title>{name} × {n}</title></circle>')
        out.append(f'<text x="{w - m + 4}" y="{m + 14 * k}" fill="{c}">{name}</text>')
    out.append("</svg>")
    open(a.output, "w").write("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
