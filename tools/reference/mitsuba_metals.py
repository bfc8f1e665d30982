#!/usr/bin/env python3
"""Prints the complex indices of refraction (η, k) that Mitsuba 3's rgb variants give each of
its named conductor materials, as the Rust table in core/src/materials/metals.rs:

    python3 tools/reference/mitsuba_metals.py > core/src/materials/metals.rs

Mitsuba tabulates η and k spectrally (from refractiveindex.info) and its rgb variants reduce
them to RGB when the plugin loads; this reads the reduced values back from the plugin, so that
photonfarm's `conductor` with `material="Au"` uses exactly the numbers Mitsuba renders with.
"""
import mitsuba as mi

mi.set_variant("scalar_rgb")
# Mitsuba logs its gamut clamping to standard output; keep the table clean.
mi.set_log_level(mi.LogLevel.Error)
NAMES = ["a-C", "Ag", "Al", "AlAs", "AlSb", "Au", "Be", "Cr", "CsI", "Cu", "Cu2O", "CuO", "d-C",
         "Hg", "HgTe", "Ir", "K", "Li", "MgO", "Mo", "Na_palik", "Nb", "Ni_palik", "Rh", "Se",
         "SiC", "SnTe", "Ta", "Te", "ThF4", "TiC", "TiN", "TiO2", "VC", "V_palik", "VN", "W"]
rows = []
for name in NAMES:
    try:
        b = mi.load_dict({"type": "conductor", "material": name})
    except Exception:
        continue
    p = mi.traverse(b)
    eta = [float(x) for x in p["eta.value"]] if "eta.value" in p else None
    k = [float(x) for x in p["k.value"]] if "k.value" in p else None
    if eta is None or k is None:
        continue
    if len(eta) == 1:
        eta = eta * 3
    if len(k) == 1:
        k = k * 3
    rows.append((name, eta, k))
print("//! Mitsuba 3's named conductors as its rgb variants render them: (name, η, k) per RGB")
print("//! channel, read back from Mitsuba 3.9.1's `conductor` plugin by")
print("//! tools/reference/mitsuba_metals.py (generated; do not edit).")
print()
print("#[rustfmt::skip]")
print("pub const METALS: &[(&str, [f32; 3], [f32; 3])] = &[")
for name, eta, k in rows:
    f = lambda v: "[" + ", ".join(f"{x:.6}" for x in v) + "]"
    print(f'    ("{name}", {f(eta)}, {f(k)}),')
print("];")
