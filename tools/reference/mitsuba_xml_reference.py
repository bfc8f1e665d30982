#!/usr/bin/env python3
"""Renders a Mitsuba 3 XML file with Mitsuba itself (`mi.load_file`), as ground truth for
photonfarm's importer of the same file (core/tests/reference.rs, `xml_scenes_match_mitsuba`).

    python3 tools/reference/mitsuba_xml_reference.py core/tests/data/xml/cornell-box.xml \
        --spp 16384 --passes 16 -o core/tests/data/xml/cornell-box.mitsuba.exr

The file's `$spp` default is overridden by --spp / --passes (each pass renders spp / passes
samples with its own seed); OUT.exr.json records the settings, the mean and the noise floor
(`stderr_rms`: RMS standard error per pixel and channel, from the passes' spread).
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
    ap.add_argument("--passes", type=int, default=8)
    a = ap.parse_args()
    spp_pass = max(1, a.spp // a.passes)
    scene = mi.load_file(a.xml, spp=spp_pass)
    t = time.time()
    imgs = np.stack([np.array(mi.render(scene, seed=p), dtype=np.float64)[:, :, :3] for p in range(a.passes)])
    mean = imgs.mean(0)
    err = np.sqrt(imgs.var(0, ddof=1) / a.passes)
    info = {"renderer": f"mitsuba {mi.__version__} llvm_ad_rgb", "scene": a.xml, "spp": spp_pass * a.passes,
            "passes": a.passes, "wall_s": round(time.time() - t, 1), "res": [mean.shape[1], mean.shape[0]],
            "mean_rgb": mean.reshape(-1, 3).mean(0).tolist(), "stderr_rms": float(np.sqrt(np.mean(err ** 2)))}
    mi.Bitmap(mean.astype(np.float32)).write(a.output)
    json.dump(info, open(a.output + ".json", "w"), indent=1)
    print(json.dumps(info, indent=1))


if __name__ == "__main__":
    main()
