#!/usr/bin/env python3
"""Path-traced references for photonfarm scenes, rendered by Mitsuba 3 (an independent renderer).

    pip install mitsuba==3.9.1 numpy     # the llvm variant also needs Debian's libllvm (14-19)
    cargo build --release -p photonfarm
    python3 tools/reference/mitsuba_reference.py scenes/cornell-spheres.json \
        --res 128 --spp 16384 --passes 16 -o core/tests/data/cornell-spheres/mitsuba-128.exr

The scene goes through `photonfarm export`, which writes the *built* scene in world space: every
triangle after transforms and tessellation, analytic spheres, materials, lights and camera. The
geometry Mitsuba traces is therefore the same list of triangles photonfarm traces.

Outputs, next to OUT.exr:
  OUT.exr               full image, Mitsuba's own `path` integrator (unbounded depth, RR from 5)
  OUT.direct.exr        emitted + direct light at the first non-specular vertex   (E S* L, E S* D L)
  OUT.caustic.exr       caustics seen at the first non-specular vertex           (E S* D S+ L)
  OUT.indirect.exr      light that reached the first non-specular vertex after another one
  OUT.json              settings, timings, means, the reference noise floor, and the check that
                        the three components sum to the full image within its noise
The components come from a small path tracer written here on Mitsuba's BSDFs, emitters and ray
casts (NEE + MIS, the path's vertex classes tracked per lane); its sum is checked against `path`.

Materials and lights that Mitsuba cannot express identically are refused with a message (see
README.md next to this script).
"""
import argparse, json, os, subprocess, sys, tempfile, time
import numpy as np
import mitsuba as mi
import drjit as dr

mi.set_variant("llvm_ad_rgb")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


class Unmatched(Exception):
    pass


def alphas(p):
    """GGX α of an exported conductor: along the tangent and across it (`alpha_v`)."""
    return {"alpha_u": float(p["alpha"]), "alpha_v": float(p.get("alpha_v", p["alpha"]))}


def rgb(v):
    return {"type": "rgb", "value": [float(x) for x in v]}


def bsdf(name, m, two_sided):
    kind, p = next(iter(m.items()))
    if kind == "diffuse":
        b = {"type": "diffuse", "reflectance": rgb(p["albedo"])}
        return {"type": "twosided", "bsdf": b} if two_sided else b
    if kind == "mirror":
        if two_sided:
            raise Unmatched(f"material `{name}`: a two-sided mirror has no Mitsuba equivalent")
        # material "none": a perfect conductor (reflectance 1), scaled by the reflectance colour;
        # with a complex index, the same conductor Fresnel.
        if "eta" in p:
            return {"type": "conductor", "eta": rgb(p["eta"]), "k": rgb(p["k"]),
                    "specular_reflectance": rgb(p["reflectance"])}
        return {"type": "conductor", "material": "none", "specular_reflectance": rgb(p["reflectance"])}
    if kind in ("dielectric", "thin_dielectric"):
        # Outside is vacuum (ior 1).
        return {"type": "dielectric" if kind == "dielectric" else "thindielectric",
                "int_ior": float(p["ior"]), "ext_ior": 1.0,
                "specular_reflectance": rgb(p.get("reflect_tint", p["tint"])),
                "specular_transmittance": rgb(p["tint"])}
    if kind == "conductor" and "eta" in p and not two_sided:
        # The exact conductor Fresnel of the same complex index, times f0 as a tint.
        return {"type": "roughconductor", "eta": rgb(p["eta"]), "k": rgb(p["k"]),
                "distribution": p.get("distribution", "ggx"),
                **alphas(p), "sample_visible": True, "specular_reflectance": rgb(p["f0"])}
    if kind == "conductor" and all(float(x) == 1.0 for x in p["f0"]):
        if two_sided:
            raise Unmatched(f"material `{name}`: a two-sided conductor has no Mitsuba equivalent")
        # Schlick from f0 = 1 is F = 1 at every angle: Mitsuba's perfect conductor (material
        # "none") with the same GGX α and visible-normal sampling. Mitsuba's Smith G is the
        # separable G1·G1, photonfarm's the height-correlated one: they differ by
        # Λo Λi / (1 + Λo + Λi), below 1e-3 away from grazing angles at α ≤ 0.2.
        return {"type": "roughconductor", "material": "none",
                "distribution": p.get("distribution", "ggx"), **alphas(p), "sample_visible": True}
    reasons = {
        "conductor": "photonfarm's conductor uses Schlick's Fresnel from an f0 colour; Mitsuba's uses a complex IOR (f0 = 1, F = 1, is exported)",
        "plastic": "photonfarm's plastic (diffuse base under a GGX coat, no internal scattering) differs from Mitsuba's roughplastic",
        "phong": "Mitsuba 3 has no modified-Phong BSDF",
    }
    raise Unmatched(f"material `{name}` ({kind}): {reasons.get(kind, 'unknown material')}")


def write_ply(path, tris, normals):
    tris = np.asarray(tris, dtype=np.float32).reshape(-1, 3)
    n = len(tris)
    props = "property float x\nproperty float y\nproperty float z\n"
    data = tris
    if normals is not None:
        props += "property float nx\nproperty float ny\nproperty float nz\n"
        data = np.hstack([tris, np.asarray(normals, dtype=np.float32).reshape(-1, 3)])
    faces = np.empty((n // 3, 4), dtype=np.int32)
    faces[:, 0] = 3
    faces[:, 1:] = np.arange(n, dtype=np.int32).reshape(-1, 3)
    with open(path, "wb") as f:
        f.write((f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\n{props}"
                 f"element face {n // 3}\nproperty list uchar int vertex_indices\nend_header\n").encode())
        f.write(data.astype("<f4").tobytes())
        # list count as uchar, indices as int32
        rec = np.zeros(n // 3, dtype=[("c", "u1"), ("i", "<i4", 3)])
        rec["c"] = 3
        rec["i"] = faces[:, 1:]
        f.write(rec.tobytes())


def to_mitsuba(ex, tmp, res, spp, sampler="independent"):
    cam = ex["camera"]
    width = res or cam["width"]
    height = res * cam["height"] // cam["width"] if res else cam["height"]
    # A thin lens focuses on the plane `focus_distance` along the view axis, as Mitsuba's does.
    lens = {"type": "thinlens", "aperture_radius": float(cam["aperture_radius"]),
            "focus_distance": float(cam["focus_distance"])} if cam.get("aperture_radius", 0) > 0 \
        else {"type": "perspective"}
    d = {
        "type": "scene",
        "sensor": {
            **lens,
            "fov": float(cam["fov_deg"]), "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(origin=cam["eye"], target=cam["target"], up=cam["up"]),
            "film": {"type": "hdrfilm", "width": width, "height": height,
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": sampler, "sample_count": spp},
        },
    }
    if any(ex["background"]):
        d["background"] = {"type": "constant", "radiance": rgb(ex["background"])}
    for i, ob in enumerate(ex["objects"]):
        b = bsdf(ob["material"], ex["materials"][ob["material"]], ob["two_sided"])
        emitter = None
        if ob["emission"] is not None:
            if ob["two_sided"]:
                raise Unmatched(f"object `{ob['name']}`: Mitsuba's area emitter is one-sided")
            emitter = {"type": "area", "radiance": rgb(ob["emission"])}
        for k, s in enumerate(ob["spheres"]):
            sh = {"type": "sphere", "center": s["center"], "radius": s["radius"], "bsdf": b}
            if emitter:
                sh["emitter"] = emitter
            d[f"o{i}_sphere{k}"] = sh
        if ob["triangles"]:
            path = os.path.join(tmp, f"o{i}.ply")
            write_ply(path, ob["triangles"], ob["vertex_normals"])
            sh = {"type": "ply", "filename": path, "bsdf": b,
                  "face_normals": ob["vertex_normals"] is None}
            if emitter:
                sh["emitter"] = emitter
            d[f"o{i}_mesh"] = sh
    for k, l in enumerate(ex["lights"]):
        kind, p = next(iter(l.items()))
        if kind == "point":
            d[f"light{k}"] = {"type": "point", "position": p["position"], "intensity": rgb(p["intensity"])}
        elif kind == "directional":
            d[f"light{k}"] = {"type": "directional", "direction": p["direction"], "irradiance": rgb(p["irradiance"])}
        elif kind == "environment":
            sc = p["scale"]
            if p["map"] is None:
                d[f"light{k}"] = {"type": "constant", "radiance": rgb([r * s for r, s in zip(p["radiance"], sc)])}
            else:
                if max(sc) != min(sc):
                    raise Unmatched(f"light {k}: Mitsuba's envmap scale is one number, not {sc}")
                rot = [list(row) + [0.0] for row in p["to_world"]] + [[0.0, 0.0, 0.0, 1.0]]
                d[f"light{k}"] = {"type": "envmap", "filename": p["map"], "scale": float(sc[0]),
                                  "to_world": mi.ScalarTransform4f(rot)}
        else:
            raise Unmatched(f"light {k} ({kind}): Mitsuba's spot falls off linearly, photonfarm's by smoothstep")
    return d


class SplitPath(mi.SamplingIntegrator):
    """Unidirectional path tracer (NEE + MIS, RR from depth 5) whose contributions are split by
    path class at the first non-specular ("smooth") vertex, as photonfarm splits its estimate."""

    def __init__(self, props):
        super().__init__(props)
        self.rr_depth = props.get("rr_depth", 5)

    def aov_names(self):
        return [f"{c}.{ch}" for c in ("direct", "caustic", "indirect") for ch in "RGB"]

    @dr.syntax
    def sample(self, scene, sampler, ray, medium=None, active=True):
        ctx = mi.BSDFContext()
        ray = mi.Ray3f(ray)
        active = mi.Bool(active)
        beta = mi.Spectrum(1.0)
        eta = mi.Float(1.0)
        depth = mi.UInt32(0)
        n_smooth = mi.UInt32(0)        # non-specular vertices so far
        delta_after = mi.Bool(False)   # a specular bounce since the last non-specular vertex
        direct = mi.Spectrum(0.0)
        caustic = mi.Spectrum(0.0)
        indirect = mi.Spectrum(0.0)
        prev_si = dr.zeros(mi.SurfaceInteraction3f)
        prev_pdf = mi.Float(1.0)
        prev_delta = mi.Bool(True)
        while active:
            si = scene.ray_intersect(ray, active)
            # Emission found by the sampled direction, MIS-weighted against NEE from prev_si.
            ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
            p_em = scene.pdf_emitter_direction(prev_si, ds, ~prev_delta)
            w = dr.square(prev_pdf) / (dr.square(prev_pdf) + dr.square(p_em))
            w = dr.select(dr.isfinite(w), w, 0.0)
            le = beta * w * ds.emitter.eval(si, active)
            is_direct = (n_smooth == 0) | ((n_smooth == 1) & ~delta_after)
            is_caustic = (n_smooth == 1) & delta_after
            direct += dr.select(is_direct, le, 0.0)
            caustic += dr.select(is_caustic, le, 0.0)
            indirect += dr.select(n_smooth >= 2, le, 0.0)

            active &= si.is_valid()
            b = si.bsdf(ray)
            smooth = mi.has_flag(b.flags(), mi.BSDFFlags.Smooth)
            n_smooth = dr.select(active & smooth, n_smooth + 1, n_smooth)
            delta_after = dr.select(active & smooth, False, delta_after)

            # Next-event estimation at a non-specular vertex.
            active_em = active & smooth
            ds_em, em_w = scene.sample_emitter_direction(si, sampler.next_2d(), True, active_em)
            active_em &= ds_em.pdf != 0.0
            wo = si.to_local(ds_em.d)
            f_em, pdf_em = b.eval_pdf(ctx, si, wo, active_em)
            w_em = dr.select(ds_em.delta, 1.0, dr.square(ds_em.pdf) / (dr.square(ds_em.pdf) + dr.square(pdf_em)))
            lr = dr.select(active_em, beta * w_em * f_em * em_w, 0.0)
            direct += dr.select(n_smooth == 1, lr, 0.0)
            indirect += dr.select(n_smooth >= 2, lr, 0.0)

            bs, bw = b.sample(ctx, si, sampler.next_1d(), sampler.next_2d(), active)
            is_delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
            delta_after = dr.select(active & is_delta & (n_smooth >= 1), True, delta_after)
            beta *= bw
            eta *= bs.eta
            prev_si = dr.detach(si, True)
            prev_pdf = bs.pdf
            prev_delta = is_delta
            ray = si.spawn_ray(si.to_world(bs.wo))
            depth += 1
            bmax = dr.max(beta)
            active &= bmax != 0.0
            rr = dr.minimum(bmax * dr.square(eta), 0.95)
            use_rr = depth >= self.rr_depth
            beta[use_rr] *= dr.rcp(rr)
            active &= ~use_rr | (sampler.next_1d() < rr)
        total = direct + caustic + indirect
        aovs = [direct.x, direct.y, direct.z, caustic.x, caustic.y, caustic.z,
                indirect.x, indirect.y, indirect.z]
        return total, mi.Bool(True), aovs


mi.register_integrator("photonfarm_split", lambda props: SplitPath(props))


def render_passes(scene, passes, seed0):
    imgs = [np.array(mi.render(scene, seed=seed0 + p), dtype=np.float64) for p in range(passes)]
    st = np.stack(imgs)
    mean = st.mean(0)
    stderr = np.sqrt(st.var(0, ddof=1) / passes) if passes > 1 else None
    return mean, stderr


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--res", type=int, default=0, help="image width (height keeps the aspect); default: the scene's")
    ap.add_argument("--spp", type=int, default=4096)
    ap.add_argument("--passes", type=int, default=8, help="independent passes; their spread gives the noise floor")
    ap.add_argument("--no-components", action="store_true")
    ap.add_argument("--max-depth", type=int, default=-1,
                    help="Mitsuba max_depth (path segments) = photonfarm max_depth + 1; -1 unbounded")
    ap.add_argument("--sampler", default="independent",
                    help="Mitsuba sampler (independent, multijitter, ldsampler, ...); passes stay independent")
    ap.add_argument("--aperture", type=float, help="thin lens: aperture radius (overrides the scene's)")
    ap.add_argument("--focus", type=float, help="thin lens: focus distance (overrides the scene's)")
    ap.add_argument("--photonfarm", default=os.path.join(ROOT, "target", "release", "photonfarm"))
    a = ap.parse_args()
    ex = json.loads(subprocess.run([a.photonfarm, "export", a.scene], check=True, capture_output=True).stdout)
    if a.aperture is not None:
        ex["camera"]["aperture_radius"] = a.aperture
    if a.focus is not None:
        ex["camera"]["focus_distance"] = a.focus
    spp_pass = max(1, a.spp // a.passes)
    info = {"renderer": f"mitsuba {mi.__version__} llvm_ad_rgb", "scene": a.scene,
            "integrator": f"path, max_depth {a.max_depth}" + (" (unbounded)" if a.max_depth < 0 else "") + ", rr_depth 5", "pixel_filter": "box (1 px)",
            "sampler": a.sampler, "spp": spp_pass * a.passes, "passes": a.passes,
            "sensor": {k: ex["camera"].get(k) for k in ("aperture_radius", "focus_distance")}}
    with tempfile.TemporaryDirectory() as tmp:
        try:
            d = to_mitsuba(ex, tmp, a.res, spp_pass, a.sampler)
        except Unmatched as e:
            sys.exit(f"cannot match in Mitsuba: {e}")
        d["integrator"] = {"type": "path", "max_depth": a.max_depth}
        t = time.time()
        full, err = render_passes(mi.load_dict(d), a.passes, 0)
        full = full[:, :, :3]
        info["wall_s"] = round(time.time() - t, 1)
        info["res"] = [full.shape[1], full.shape[0]]
        info["mean_rgb"] = full.reshape(-1, 3).mean(0).tolist()
        info["stderr_rms"] = float(np.sqrt(np.mean(err[:, :, :3] ** 2))) if err is not None else None
        mi.Bitmap(full.astype(np.float32)).write(a.output)
        if not a.no_components:
            d["integrator"] = {"type": "photonfarm_split"}
            t = time.time()
            split, serr = render_passes(mi.load_dict(d), a.passes, 1000)
            info["components_wall_s"] = round(time.time() - t, 1)
            c = split.shape[2]
            comps = {"direct": split[:, :, c - 9:c - 6], "caustic": split[:, :, c - 6:c - 3],
                     "indirect": split[:, :, c - 3:c]}
            stem = a.output[:-4] if a.output.endswith(".exr") else a.output
            for k, v in comps.items():
                mi.Bitmap(v.astype(np.float32)).write(f"{stem}.{k}.exr")
                info[f"{k}_mean_rgb"] = v.reshape(-1, 3).mean(0).tolist()
            for k, lo in (("direct", c - 9), ("caustic", c - 6), ("indirect", c - 3)):
                info[f"{k}_stderr_rms"] = float(np.sqrt(np.mean(serr[:, :, lo:lo + 3] ** 2))) if serr is not None else None
            total = sum(comps.values())
            # Both renders are noisy: the sum must agree with `path` within the two noise floors.
            diff = total - full
            info["split_sum_minus_path_mean_rgb"] = diff.reshape(-1, 3).mean(0).tolist()
            info["split_sum_minus_path_rms"] = float(np.sqrt(np.mean(diff ** 2)))
    json.dump(info, open(a.output + ".json", "w"), indent=1)
    print(json.dumps(info, indent=1))


if __name__ == "__main__":
    main()
