#!/usr/bin/env python3
"""Writes the test texture `core/tests/data/sky/checker.png`: 8 × 8 sRGB texels, a checker of a
warm and a cool colour with a darker top-left texel (which marks the orientation).

    python3 tools/reference/make_texture.py core/tests/data/sky/checker.png
"""
import sys
import numpy as np
import mitsuba as mi

mi.set_variant("scalar_rgb")
n = 8
i, j = np.meshgrid(np.arange(n), np.arange(n))
img = np.where(((i + j) % 2 == 0)[..., None], np.array([230, 150, 60]), np.array([60, 120, 200])).astype(np.uint8)
img[0, 0] = [20, 20, 20]
mi.Bitmap(img, mi.Bitmap.PixelFormat.RGB).write(sys.argv[1])
print(f"wrote {sys.argv[1]}")
