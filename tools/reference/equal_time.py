#!/usr/bin/env python3
"""Equal-time comparison: photonfarm `render --time T` against Mitsuba 3's `path` integrator
(llvm variant) rendering the same exported scene for the same wall time, both as a user runs
them (Mitsuba's interpreter start-up, import and JIT included). Errors against a committed
reference: RMSE and RMSE of both images clamped to [0, 1]. Run with nothing else on the machine.

    python3 tools/reference/equal_time.py scenes/cornell-spheres.json --time 15 --res 256 \\
        --reference core/tests/data/cornell-spheres/mitsuba-256.exr

Mitsuba's spp for T is found from two timed calibration runs (its time is start-up + spp × slope);
the final run's own wall time is what the table reports. Needs what mitsuba_reference.py needs.
"""
import argparse, json, os, resource, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def timed(cmd):
    """Runs cmd; returns (wall seconds, CPU seconds of the child)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.time()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    wall = time.time() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def mitsuba_render(scene, res, spp, out, photonfarm, sampler):
    """One Mitsuba `path` render of the exported scene (run in its own process)."""
    sys.path.insert(0, HERE)
    import mitsuba_reference as ref  # sets the llvm variant
    import mitsuba as mi
    ex = json.loads(subprocess.run([photonfarm, "export", scene], check=True, capture_output=True).stdout)
    with tempfile.TemporaryDirectory() as tmp:
        d = ref.to_mitsuba(ex, tmp, res, spp, sampler)
        d["integrator"] = {"type": "path", "max_depth": -1}
        img = mi.render(mi.load_dict(d))
        mi.util.write_bitmap(out, img)


def read(path):
    import numpy as np
    import mitsuba as mi
    mi.set_variant("scalar_rgb")
    return np.array(mi.Bitmap(path), dtype=np.float64)[:, :, :3]


def errors(img, ref):
    import numpy as np
    rmse = float(np.sqrt(np.mean((img - ref) ** 2)))
    c = lambda x: np.clip(x, 0.0, 1.0)
    return rmse, float(np.sqrt(np.mean((c(img) - c(ref)) ** 2)))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--time", type=float, default=15.0)
    ap.add_argument("--res", type=int, default=256)
    ap.add_argument("--reference", required=True)
    ap.add_argument("--photonfarm", default=os.path.join(ROOT, "target", "release", "photonfarm"))
    ap.add_argument("--out", default=tempfile.mkdtemp(prefix="equal-time-"))
    ap.add_argument("--pf-args", action="append", default=None,
                    help="extra photonfarm render flags, e.g. '--integrator vcm --spp 1'; repeat it to time "
                         "several photonfarm configurations against the same Mitsuba run")
    ap.add_argument("--sampler", default="independent", help="Mitsuba's sampler (its default: independent)")
    ap.add_argument("--mitsuba-render", nargs=2, metavar=("SPP", "OUT"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.mitsuba_render:
        mitsuba_render(a.scene, a.res, int(a.mitsuba_render[0]), a.mitsuba_render[1], a.photonfarm, a.sampler)
        return
    os.makedirs(a.out, exist_ok=True)
    me = [sys.executable, os.path.abspath(__file__), a.scene, "--res", str(a.res),
          "--reference", a.reference, "--photonfarm", a.photonfarm, "--sampler", a.sampler,
          "--mitsuba-render"]
    # Calibrate: wall(spp) = start-up + spp × slope.
    s1, s2 = 16, 128
    w1, _ = timed(me + [str(s1), os.path.join(a.out, "cal1.exr")])
    w2, _ = timed(me + [str(s2), os.path.join(a.out, "cal2.exr")])
    slope = max((w2 - w1) / (s2 - s1), 1e-6)
    spp = max(1, int((a.time - (w1 - s1 * slope)) / slope))
    m_out = os.path.join(a.out, "mitsuba.exr")
    m_wall, m_cpu = timed(me + [str(spp), m_out])
    ref = read(a.reference)
    m_err = errors(read(m_out), ref)
    # The reference's own noise adds its variance to both MSEs; without it (an unbiased
    # estimate of the MSE against the truth): sqrt(MSE − stderr²). References without a
    # recorded stderr (photonfarm's own long runs) count as noiseless.
    meta = a.reference + ".json" if os.path.exists(a.reference + ".json") else os.path.splitext(a.reference)[0] + ".json"
    se = json.load(open(meta)).get("stderr_rms", 0.0) if os.path.exists(meta) else 0.0
    net = lambda e: max(e * e - se * se, 0.0) ** 0.5
    rows = [f"| {os.path.basename(a.scene)} | {a.res}² | Mitsuba path ({a.sampler}), {spp} spp | {m_wall:.1f} | {m_cpu:.1f} "
            f"| {m_err[0]:.5f} | {m_err[1]:.5f} |"]
    for k, extra in enumerate(a.pf_args or [""]):
        p_out = os.path.join(a.out, f"photonfarm{k}.exr")
        stats = os.path.join(a.out, f"photonfarm{k}.json")
        p_wall, p_cpu = timed([a.photonfarm, "render", a.scene, "--width", str(a.res), "--height", str(a.res),
                               "--time", str(a.time), "-q", "-o", p_out, "--stats-json", stats] + extra.split())
        p_err = errors(read(p_out), ref)
        print(f"reference stderr_rms {se:.5f}; RMSE without it: Mitsuba {net(m_err[0]):.5f}, "
              f"photonfarm [{extra}] {net(p_err[0]):.5f} ({net(p_err[0]) / max(net(m_err[0]), 1e-12):.2f}×)")
        st = json.load(open(stats))
        chosen = st.get("budget") or {}
        what = (f"{chosen.get('spp')} spp × {chosen.get('gather_rays')} gather" if chosen
                else f"{st.get('iterations')} iterations × {st.get('spp')} spp")
        rows.append(f"| | | photonfarm {st.get('integrator')} --time {a.time:g} {extra}, {st.get('sampler')} ({what}) "
                    f"| {p_wall:.1f} | {p_cpu:.1f} | {p_err[0]:.5f} ({p_err[0] / m_err[0]:.2f}×) | {p_err[1]:.5f} ({p_err[1] / m_err[1]:.2f}×) |")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
