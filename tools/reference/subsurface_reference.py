#!/usr/bin/env python3
"""Brute-force truth for subsurface scattering: Mitsuba 3's `volpath` (unbiased volumetric path
tracing) through a smooth dielectric sphere (radius 1, ior 1.3) filled with a homogeneous,
isotropically scattering medium, under a uniform sky of radiance 1, seen at its centre
(the camera of `core/tests/subsurface.rs`: eye (0, 0, 6), 4° vertical field of view, 8 × 8
pixels). Writes, per medium, the mean radiance of the image and its standard error (from the
spread of independent passes) to `core/tests/data/subsurface/volpath.json`:

    python3 tools/reference/subsurface_reference.py core/tests/data/subsurface/volpath.json

With `--roughness R`, the boundary is a GGX `roughdielectric` of α = R² (photonfarm's
perceptual roughness) and the media are the white, grey, dark and marble ones:

    python3 tools/reference/subsurface_reference.py core/tests/data/subsurface/volpath-rough.json --roughness 0.5

Needs mitsuba==3.9.1 and numpy (tools/reference/README.md).
"""
import json
import sys
import time

import numpy as np
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")

MEDIA = [
    # name, sigma_a, sigma_s (inverse scene units, isotropic)
    ("white (no absorption)", [0.0, 0.0, 0.0], [20.0, 20.0, 20.0]),
    ("grey (albedo 0.95)", [1.0, 1.0, 1.0], [19.0, 19.0, 19.0]),
    ("dark (albedo 0.8)", [4.0, 4.0, 4.0], [16.0, 16.0, 16.0]),
    ("marble at 0.1 units/mm", [0.021, 0.041, 0.071], [21.9, 26.2, 30.0]),
    ("skin1 at 0.1 units/mm", [0.32, 1.7, 4.8], [7.4, 8.8, 10.1]),
]
PASSES, SPP = 32, 512


def boundary(roughness):
    if roughness > 0:
        return {"type": "roughdielectric", "distribution": "ggx", "alpha": roughness ** 2,
                "int_ior": 1.3, "ext_ior": 1.0}
    return {"type": "dielectric", "int_ior": 1.3, "ext_ior": 1.0}


def scene(sigma_a, sigma_s, roughness=0.0, g=0.0, max_depth=-1, spp=SPP):
    """The ball under the sky; `sigma_a`, `sigma_s` per channel (inverse scene units)."""
    sa, ss = np.array(sigma_a, dtype=np.float64), np.array(sigma_s, dtype=np.float64)
    st = sa + ss
    medium = {
        "type": "homogeneous",
        # RGB values must be ≤ 1 in an RGB variant: the largest becomes `scale`.
        "sigma_t": {"type": "rgb", "value": (st / st.max()).tolist()},
        "scale": float(st.max()),
        "albedo": {"type": "rgb", "value": (ss / st).tolist()},
    }
    if g != 0.0:
        medium["phase"] = {"type": "hg", "g": g}
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": max_depth, "rr_depth": 1000},
        "sensor": {
            "type": "perspective", "fov": 4, "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 6], target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": spp},
        },
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": [1, 1, 1]}},
        "ball": {
            "type": "sphere", "radius": 1,
            "bsdf": boundary(roughness),
            "interior": medium,
        },
    })


def main():
    roughness = float(sys.argv[sys.argv.index("--roughness") + 1]) if "--roughness" in sys.argv else 0.0
    media = MEDIA
    if roughness > 0:
        media = [m for m in MEDIA if m[0].startswith(("white", "grey", "dark", "marble"))]
    out = {"integrator": "mitsuba 3.9.1 volpath", "passes": PASSES, "spp_per_pass": SPP, "roughness": roughness,
           "media": []}
    for name, sa, ss in media:
        sc = scene(sa, ss, roughness)
        t0 = time.time()
        means = []
        for k in range(PASSES):
            img = np.array(mi.render(sc, seed=k), dtype=np.float64)[..., :3]
            means.append(img.reshape(-1, 3).mean(axis=0))
        means = np.array(means)
        m = means.mean(axis=0)
        se = means.std(axis=0, ddof=1) / np.sqrt(PASSES)
        out["media"].append({"name": name, "sigma_a": sa, "sigma_s": ss, "mean": m.tolist(), "stderr": se.tolist(),
                             "seconds": time.time() - t0})
        print(f"{name}: {m} ± {se} ({time.time() - t0:.1f} s)", flush=True)
    with open(sys.argv[1], "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
