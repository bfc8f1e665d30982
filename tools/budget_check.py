#!/usr/bin/env python3
"""Where a `photonfarm render --time T` (pm) spends its budget, phase by phase, from
`--stats-json` and the command's own wall time; checks the issue #29 bar: the whole command
within T + 10%, and no phase the plan did not predict or bound above 10% of T.

    python3 tools/budget_check.py target/release/photonfarm --time 15 scenes/*.json

Phases: the light pass (photon shooting, kD-trees, precomputed radiance: bounded to a tenth of
T, predicted by its probe map), the irradiance cache (probe + pre-pass: bounded to a fifth of T, predicted by
the probe), the pilot, the render (predicted by the pilot), and the rest (load, output).
Run with nothing else on the machine.
"""
import argparse, json, os, subprocess, sys, tempfile, time

ap = argparse.ArgumentParser()
ap.add_argument("photonfarm")
ap.add_argument("--time", type=float, default=15.0)
ap.add_argument("scenes", nargs="+")
a = ap.parse_args()
print(f"| scene | wall s (≤ {1.1 * a.time:.1f}) | light pass s: probe + rest (predicted) | irradiance cache s: probe + pre-pass (predicted) | pilot s | render s (predicted) | rest s | bar |")
print("|---|---|---|---|---|---|---|---|")
ok_all = True
with tempfile.TemporaryDirectory() as tmp:
    for scene in a.scenes:
        stats = os.path.join(tmp, "s.json")
        t0 = time.monotonic()
        r = subprocess.run([a.photonfarm, "render", scene, "--time", str(a.time), "-o",
                            os.path.join(tmp, "x.exr"), "--stats-json", stats, "--quiet"],
                           capture_output=True, text=True)
        wall = time.monotonic() - t0
        if r.returncode != 0:
            print(f"| {scene} | failed: {r.stderr.strip().splitlines()[-1]} |")
            ok_all = False
            continue
        d = json.load(open(stats))
        p, b = d.get("photons") or {}, d.get("budget") or {}
        light = sum(p.get(k, 0.0) for k in ("shoot_seconds", "kdtree_build_seconds", "precompute_seconds"))
        lb = p.get("light_budget") or {}
        ic = p.get("irradiance_cache") or {}
        icb = ic.get("budget") or {}
        probe, pre = icb.get("probe_seconds", 0.0), ic.get("seconds", 0.0)
        pilot, render = b.get("pilot_seconds", 0.0), d["render_seconds"]
        rest = wall - light - probe - pre - pilot - render
        # The light pass and the cache are bounded (by a tenth and a fifth of T) and predicted
        # by their probes; the rest is predicted by nothing and must stay small.
        bar = wall <= 1.1 * a.time and light <= 0.1 * a.time * 1.1 and rest <= 0.1 * a.time \
            and (not ic or probe + pre <= 0.2 * a.time * 1.1)
        ok_all &= bar
        ic_cell = f"{probe:.2f} + {pre:.2f} ({icb.get('predicted_seconds', 0.0):.2f}, {icb.get('rays', '-')} rays)" if ic else "off"
        light_cell = f"{light:.2f} ({lb.get('probe_seconds', 0.0):.2f} + {lb.get('predicted_seconds', 0.0):.2f}, {lb.get('photons', '-')} photons)" if lb else f"{light:.2f}"
        print(f"| {os.path.basename(scene)} | {wall:.1f} | {light_cell} | {ic_cell} | {pilot:.2f} | "
              f"{render:.2f} ({b.get('predicted_seconds', 0.0):.2f}) | {rest:.2f} | {'met' if bar else 'NOT met'} |")
sys.exit(0 if ok_all else 1)
