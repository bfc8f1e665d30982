#!/usr/bin/env python3
"""Prints the tables Mitsuba 3's rgb variants reduce a wavelength:value spectrum with (the
CIE 1931 2° colour matching functions and the D65 illuminant, both tabulated every 5 nm from
360 to 830 nm and interpolated linearly), as core/src/scene/mitsuba/cie.rs:

    python3 tools/reference/mitsuba_cie.py > core/src/scene/mitsuba/cie.rs

Read back from Mitsuba itself (`mi.cie1931_xyz`, `mi.cie_d65`), so the import converts with
exactly the numbers Mitsuba does (core/src/scene/mitsuba/spectrum.rs has the conversion).
"""
import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
print("//! CIE 1931 x̄ ȳ z̄ and D65 every 5 nm from 360 to 830 nm, as Mitsuba 3.9.1 tabulates")
print("//! them, read back by tools/reference/mitsuba_cie.py (generated; do not edit).")
print()
print(f"/// Mitsuba's `MI_CIE_Y_NORMALIZATION`.")
print(f"pub const Y_NORMALIZATION: f64 = {mi.MI_CIE_Y_NORMALIZATION!r};")
print()
print("/// (x̄, ȳ, z̄, D65) at 360, 365, …, 830 nm.")
print("#[rustfmt::skip]")
print("pub const TABLE: [[f32; 4]; 95] = [")
for i in range(95):
    l = 360.0 + 5.0 * i
    x, y, z = (float(c) for c in mi.cie1931_xyz(l))
    d = float(mi.cie_d65(l))
    # The shortest decimal that reads back as the same f32.
    print("    [" + ", ".join(str(np.float32(c)) for c in (x, y, z, d)) + "],")
print("];")
