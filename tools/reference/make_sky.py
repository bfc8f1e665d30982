#!/usr/bin/env python3
"""Writes the test sky `core/tests/data/sky/sky.exr`: a 64 × 32 equirectangular map (Mitsuba's
and photonfarm's mapping: row 0 the zenith, the centre column along +Z) with a blue-to-white
gradient above the horizon, a dim brown ground below it and a small warm sun, smooth enough
(a few texels across every feature) that both renderers' bilinear lookups see the same sky.

    python3 tools/reference/make_sky.py core/tests/data/sky/sky.exr
"""
import sys
import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")
W, H = 64, 32
v = np.arange(H)[:, None] / (H - 1)            # row j at v = j / (H − 1), as both renderers read it
u = (np.arange(W)[None, :] + 0.5) / W          # column i at its centre
theta, phi = v * np.pi, u * 2 * np.pi
d = np.stack([np.sin(phi) * np.sin(theta), np.cos(theta) + 0 * phi, -np.cos(phi) * np.sin(theta)], -1)
up = d[..., 1]
sky = np.where(up[..., None] > 0,
               (1 - up[..., None]) * np.array([1.0, 0.95, 0.9]) + up[..., None] * np.array([0.25, 0.45, 1.0]),
               np.array([0.25, 0.18, 0.12]) * (1 + up[..., None]))
sun_dir = np.array([0.5, 0.6, 0.62]); sun_dir /= np.linalg.norm(sun_dir)
cos_sun = d @ sun_dir
sun = np.exp((cos_sun - 1) / 0.02)[..., None] * np.array([40.0, 30.0, 18.0])
img = (sky + sun).astype(np.float32)
mi.Bitmap(img).write(sys.argv[1])
print(f"wrote {sys.argv[1]}: {W}x{H}, mean {img.reshape(-1, 3).mean(0)}, max {img.max():.1f}")
