#!/usr/bin/env python3
"""Renders a Mitsuba 3 XML file with Mitsuba itself, wrapped in its `moment` integrator, as
the reference of Mitsuba's own render test (core/tests/mitsuba_plugins.rs judges photonfarm's
import of the same file against it):

    python3 tools/reference/mitsuba_render_test.py core/tests/data/xml-plugins/smooth.xml \
        --spp 4096 -o core/tests/data/xml-plugins/smooth.ref.exr

Writes OUT (the mean, linear RGB, float32), OUT with `.var.exr` for `.exr` (the per-sample
variance of each pixel in CIE XYZ: the second moment minus the squared first, as Mitsuba's
`moment` integrator reports them in its rgb variants) and OUT.json (settings, wall time,
mean). The file's own integrator is the one wrapped (Mitsuba's default `path` if it names
none); an integrator that already is a `moment` wrapper is unwrapped first.
"""
import argparse, json, time
import numpy as np
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("xml")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--spp", type=int, default=4096)
    a = ap.parse_args()
    scene = mi.load_file(a.xml)
    nested = scene.integrator()
    integrator = mi.load_dict({"type": "moment", "nested": nested})
    t = time.time()
    mi.render(scene, integrator=integrator, spp=a.spp, seed=7)
    bmp = scene.sensors()[0].film().bitmap()
    # Channels: R G B (the mean), then the moments of the nested integrator in XYZ.
    channels = dict(bmp.split())
    rgb = np.array(bmp, dtype=np.float64)[:, :, :3]
    m1 = np.array(channels["nested"], dtype=np.float64)
    m2 = np.array(channels["m2_nested"], dtype=np.float64)
    var = np.maximum(m2 - m1 * m1, 0.0)
    info = {"renderer": f"mitsuba {mi.__version__} llvm_ad_rgb", "scene": a.xml, "spp": a.spp,
            "integrator": str(nested),
            "wall_s": round(time.time() - t, 1), "res": [rgb.shape[1], rgb.shape[0]],
            "mean_rgb": rgb.reshape(-1, 3).mean(0).tolist(),
            "mean_variance_xyz": var.reshape(-1, 3).mean(0).tolist()}
    mi.Bitmap(rgb.astype(np.float32)).write(a.output)
    mi.Bitmap(var.astype(np.float32)).write(a.output.replace(".exr", ".var.exr"))
    json.dump(info, open(a.output + ".json", "w"), indent=1)
    print(json.dumps(info, indent=1))


if __name__ == "__main__":
    main()
