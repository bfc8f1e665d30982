#!/usr/bin/env python3
"""Brute-force truth for the subsurface profile: Mitsuba 3's `volpath` on a slab (a 12 × 6 × 12
box, ior 1.3, σa 0.02, σs 2, isotropic) lit by a small disk lamp (radius 0.1, radiance 1,
0.3 above the centre, facing down), seen from 30 above (12° vertical field of view, 64 × 64).
Writes the radial profile of the outgoing radiance (mean over channels, per annulus around the
lamp's foot) with each annulus's standard error from the spread of independent passes:

    python3 tools/reference/subsurface_slab_reference.py core/tests/data/subsurface/slab-volpath.json

The photonfarm twin is `core/tests/data/subsurface/slab.json`; the annuli are those of
`core/tests/subsurface.rs`. Needs mitsuba==3.9.1 and numpy (tools/reference/README.md).
"""
import json
import sys
import time

import numpy as np
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")
SA, SS = 0.02, 2.0
PASSES, SPP, N = 16, 256, 64
# Annuli [lo, hi) in scene units around the lamp's foot.
BINS = [(0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 1.0), (1.0, 1.4), (1.4, 1.8), (1.8, 2.2), (2.2, 2.6), (2.6, 3.0)]


def scene():
    st = SA + SS
    T = mi.ScalarTransform4f()
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": -1, "rr_depth": 1000},
        "sensor": {"type": "perspective", "fov": 12, "fov_axis": "y",
                   "to_world": T.look_at(origin=[0, 30, 0], target=[0, 0, 0], up=[0, 0, -1]),
                   "film": {"type": "hdrfilm", "width": N, "height": N, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": SPP}},
        "lamp": {"type": "disk", "to_world": T.translate([0, 0.3, 0]).rotate([1, 0, 0], 90).scale(0.1),
                 "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [1, 1, 1]}}},
        "slab": {"type": "cube", "to_world": T.translate([0, -3, 0]).scale([6, 3, 6]),
                 "bsdf": {"type": "dielectric", "int_ior": 1.3, "ext_ior": 1.0},
                 "interior": {"type": "homogeneous", "sigma_t": {"type": "rgb", "value": [1, 1, 1]}, "scale": st,
                              "albedo": {"type": "rgb", "value": [SS / st] * 3}}},
    })


def profile(img):
    y, x = np.mgrid[0:N, 0:N] + 0.5
    r = np.hypot(x - N / 2, y - N / 2) * (2 * 30 * np.tan(np.radians(6)) / N)
    g = img[..., :3].mean(axis=2)
    return [float(g[(r >= lo) & (r < hi)].mean()) for lo, hi in BINS]


sc = scene()
t0 = time.time()
rows = np.array([profile(np.array(mi.render(sc, seed=k), dtype=np.float64)) for k in range(PASSES)])
out = {"integrator": "mitsuba 3.9.1 volpath", "passes": PASSES, "spp_per_pass": SPP, "bins": BINS,
       "mean": rows.mean(axis=0).tolist(), "stderr": (rows.std(axis=0, ddof=1) / np.sqrt(PASSES)).tolist(),
       "seconds": time.time() - t0}
with open(sys.argv[1], "w") as f:
    json.dump(out, f, indent=1)
print(json.dumps(out))
