#!/usr/bin/env python3
"""Brute-force truth for single scattering alone: Mitsuba 3's `volpath` through the ball of
`subsurface_reference.py` (smooth dielectric, radius 1, ior 1.3, uniform sky of radiance 1, seen
at its centre), rendered with max_depth 4 and 3. Their difference is the light that scattered
exactly once in the medium: camera → boundary → one scattering → boundary → sky is depth 4;
with max_depth 3 only the boundary's reflection and light crossing unscattered remain (and
unscattered light reaching depth 4 through an internal reflection is e^(−2 σt) ≈ 0 here).
Writes, per medium, the mean and standard error of that difference (independent passes) to
`core/tests/data/subsurface/volpath-single.json`:

    python3 tools/reference/subsurface_single_reference.py core/tests/data/subsurface/volpath-single.json

Needs mitsuba==3.9.1 and numpy (tools/reference/README.md).
"""
import json
import os
import sys
import time

import numpy as np
import mitsuba as mi

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from subsurface_reference import scene  # noqa: E402  (the same ball, sky and camera)

MEDIA = [
    # name, sigma_a, sigma_s (inverse scene units, per channel alike), g
    ("white (no absorption)", 0.0, 20.0, 0.0),
    ("dark (albedo 0.8)", 4.0, 16.0, 0.0),
    ("forward (albedo 0.95, g 0.7)", 1.0, 19.0, 0.7),
]
PASSES, SPP = 16, 1024

out = {"integrator": "mitsuba 3.9.1 volpath, max_depth 4 minus 3", "passes": PASSES, "spp_per_pass": SPP,
       "media": []}
for name, sa, ss, g in MEDIA:
    t0 = time.time()
    diffs = []
    s4, s3 = (scene([sa] * 3, [ss] * 3, g=g, max_depth=d, spp=SPP) for d in (4, 3))
    for k in range(PASSES):
        m4 = np.array(mi.render(s4, seed=k), dtype=np.float64)[..., :3].mean()
        m3 = np.array(mi.render(s3, seed=1000 + k), dtype=np.float64)[..., :3].mean()
        diffs.append(m4 - m3)
    diffs = np.array(diffs)
    m, se = diffs.mean(), diffs.std(ddof=1) / np.sqrt(PASSES)
    out["media"].append({"name": name, "sigma_a": sa, "sigma_s": ss, "g": g, "single": m, "stderr": se,
                         "seconds": time.time() - t0})
    print(f"{name}: single scattering {m:.5f} ± {se:.5f} ({time.time() - t0:.1f} s)", flush=True)
with open(sys.argv[1], "w") as f:
    json.dump(out, f, indent=1)
