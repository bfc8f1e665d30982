//! Five glTF models as exporters write them (tests/data/gltf-models, from
//! tools/reference/make_gltf_models.py): no camera and no lights, so photonfarm frames each
//! from a three-quarter view and lights it with its default sky (uniform radiance 1).
//!
//! The closed form: every model is convex (a box, a flat leaf, a convex bottle), so each
//! direction above a surface point sees the sky and nothing else. The radiance leaving a
//! point toward the eye is then its emission plus the directional albedo
//! ∫ f(wo, wi) |wi·ns| dωi over the hemisphere above the geometric normal — computed here
//! by quadrature from glTF 2.0's Appendix B formulas (written again below, in f64), with the
//! texel values the test derives from the generator's tables, its own sRGB decoding,
//! KHR_texture_transform's matrix and the normal map's tangent frame. Glass conserves
//! energy, so the bottle in a white furnace is 1 everywhere.
//!
//! The statistics: the image is rendered twice with independent seeds, so every pixel has
//! its own variance estimate ((a − b)² / 4 for the mean of a and b). Pixels are grouped by
//! the surface block they see (pixels whose footprint straddles a block or face edge are
//! left out); in each group of at least 10 pixels the mean of rendered − oracle must be
//! within 4.5 standard errors of 0 (the pooled per-pixel variances: ≥ 10 degrees of freedom,
//! so a fair image fails one of ~100 group-channel checks with probability ~0.1), plus 2e-3
//! for the oracle's quadrature (checked against a grid twice as fine).

use glam::{DVec3, Vec2};
use photonfarm_core::integrators::{prepare, render_image, RenderSettings};
use photonfarm_core::scene::format::{IntegratorDesc, SceneDesc};
use photonfarm_core::scene::{build, load_file, DirAssets, Scene};
use photonfarm_core::Rgb;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gltf-models")
}

const W: u32 = 96;
const H: u32 = 72;

/// The model's scene, its warnings, and two images by the path tracer (seeds 1 and 2).
fn render(name: &str, spp: u32) -> (Scene, Vec<String>, [Vec<Rgb>; 2]) {
    render_with(name, spp, "pt")
}

/// `render` with another integrator.
fn render_with(name: &str, spp: u32, integrator: &str) -> (Scene, Vec<String>, [Vec<Rgb>; 2]) {
    let path = data().join(name);
    let l = load_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let mut d: SceneDesc = l.desc;
    d.camera.width = W;
    d.camera.height = H;
    d.render.spp = spp;
    d.render.max_depth = 1000;
    d.render.integrator = IntegratorDesc::named(integrator).unwrap();
    let s = build(&d, name, &DirAssets(data())).unwrap_or_else(|e| panic!("{e}"));
    let img = |seed: u64| {
        let mut r = d.render.clone();
        r.seed = seed;
        let settings = RenderSettings::from_desc(&r, &s, name).unwrap();
        let (prepared, _) = prepare(&s, &settings, 0);
        render_image(&s, &prepared, &|| {}).film.pixels()
    };
    let images = [img(1), img(2)];
    (s, l.warnings, images)
}

// ---- glTF 2.0 Appendix B, in f64 ----

#[derive(Clone, Copy, Debug)]
struct Params {
    base: DVec3,
    metallic: f64,
    roughness: f64,
    /// Dielectric f0 (η = 1.5 → 0.04) times KHR_materials_specular's colour, and its weight.
    f0: DVec3,
    specular: f64,
    clearcoat: f64,
    clearcoat_roughness: f64,
}

impl Params {
    fn plain(base: DVec3, metallic: f64, roughness: f64) -> Params {
        Params {
            base,
            metallic,
            roughness,
            f0: DVec3::splat(0.04),
            specular: 1.0,
            clearcoat: 0.0,
            clearcoat_roughness: 0.0,
        }
    }
}

/// D × V (V = G / (4 |n·l| |n·v|)) for GGX with the height-correlated Smith G in its closed
/// form (Heitz 2014, eq. 99): what the specification's reference viewer uses.
fn specular_dv(alpha: f64, nh: f64, nl: f64, nv: f64) -> f64 {
    let a2 = alpha * alpha;
    let t = nh * nh * (a2 - 1.0) + 1.0;
    let d = a2 / (PI * t * t);
    let v =
        0.5 / (nl * (nv * nv * (1.0 - a2) + a2).sqrt() + nv * (nl * nl * (1.0 - a2) + a2).sqrt());
    d * v
}

fn schlick(f0: DVec3, c: f64) -> DVec3 {
    f0 + (DVec3::ONE - f0) * (1.0 - c.abs()).powi(5)
}

fn brdf(p: &Params, n: DVec3, wo: DVec3, wi: DVec3) -> DVec3 {
    let (nl, nv) = (n.dot(wi), n.dot(wo));
    if nl <= 0.0 || nv <= 0.0 {
        return DVec3::ZERO;
    }
    let h = (wo + wi).normalize();
    let (c, nh) = (wo.dot(h), n.dot(h));
    let spec = specular_dv(p.roughness * p.roughness, nh, nl, nv);
    let fr = schlick(p.f0.min(DVec3::ONE), c);
    let dielectric = p.base / PI * (1.0 - p.specular * fr.max_element()) + fr * (p.specular * spec);
    let metal = schlick(p.base, c) * spec;
    let base = dielectric * (1.0 - p.metallic) + metal * p.metallic;
    let fc = p.clearcoat * schlick(DVec3::splat(0.04), c).x;
    let coat = specular_dv(
        (p.clearcoat_roughness * p.clearcoat_roughness).max(1e-3),
        nh,
        nl,
        nv,
    );
    base * (1.0 - fc) + DVec3::splat(fc * coat)
}

/// ∫ f(wo, wi) max(wi·ns, 0) dωi over the hemisphere of `ng`, midpoint rule in (cos θ, φ)
/// about ng with `k` × 2k cells.
fn albedo(p: &Params, ns: DVec3, ng: DVec3, wo: DVec3, k: usize) -> DVec3 {
    let (t, b) = ng.any_orthonormal_pair();
    let mut sum = DVec3::ZERO;
    for i in 0..k {
        let z = (i as f64 + 0.5) / k as f64;
        let r = (1.0 - z * z).sqrt();
        for j in 0..2 * k {
            let phi = PI * (j as f64 + 0.5) / k as f64;
            let wi = t * (r * phi.cos()) + b * (r * phi.sin()) + ng * z;
            sum += brdf(p, ns, wo, wi) * ns.dot(wi).max(0.0);
        }
    }
    sum * (2.0 * PI / (2 * k * k) as f64)
}

fn srgb8(linear: f64) -> u8 {
    let s = if linear <= 0.0031308 {
        linear * 12.92
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round().clamp(0.0, 255.0) as u8
}

/// The linear value of an 8-bit sRGB texel (IEC 61966-2-1).
fn srgb_texel(c: f64) -> f64 {
    let s = srgb8(c) as f64 / 255.0;
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

fn srgb_colour(c: [f64; 3]) -> DVec3 {
    DVec3::new(srgb_texel(c[0]), srgb_texel(c[1]), srgb_texel(c[2]))
}

fn byte(x: f64) -> f64 {
    (x * 255.0).round().clamp(0.0, 255.0) / 255.0
}

/// The generator's unit box: per face its outward normal and the directions of increasing
/// glTF u (`U`) and decreasing glTF v (`V`, the image's up), with N = U × V.
fn box_faces() -> Vec<(DVec3, DVec3, DVec3)> {
    let mut faces = Vec::new();
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            let mut n = DVec3::ZERO;
            n[axis] = sign;
            let mut u = DVec3::ZERO;
            let mut v = DVec3::ZERO;
            u[(axis + 1) % 3] = 1.0;
            v[(axis + 2) % 3] = 1.0;
            if sign < 0.0 {
                std::mem::swap(&mut u, &mut v);
            }
            faces.push((n, u, v));
        }
    }
    faces
}

/// What the oracle knows of one point: its group (for the statistics) and the radiance
/// toward the eye; None where the point is too near an edge of its block.
type Oracle<'a> = dyn Fn(DVec3, DVec3) -> Option<(u32, DVec3)> + 'a;

/// A pixel's oracle value where the four corners of its footprint and its centre agree on
/// the group; `at(p, wo)` is evaluated at the centre's hit (or the centre ray's escape).
fn pixel_oracle(scene: &Scene, x: u32, y: u32, at: &Oracle) -> Option<(u32, DVec3)> {
    let probe = |u: Vec2| -> Option<(u32, DVec3)> {
        let ray = scene.camera.generate_ray(x, y, u, Vec2::splat(0.5));
        let wo = -ray.d.normalize().as_dvec3();
        let o = scene.world_origin + ray.o.as_dvec3();
        at(o, wo)
    };
    let centre = probe(Vec2::splat(0.5))?;
    for u in [
        Vec2::new(0.0, 0.0),
        Vec2::new(0.999, 0.0),
        Vec2::new(0.0, 0.999),
        Vec2::new(0.999, 0.999),
    ] {
        if probe(u)?.0 != centre.0 {
            return None;
        }
    }
    Some(centre)
}

/// The ray from `o` toward −`wo` against the unit box: the face it enters and the hit.
fn box_hit(o: DVec3, wo: DVec3) -> Option<(usize, DVec3)> {
    let d = -wo;
    let (mut t_near, mut t_far, mut face) = (f64::NEG_INFINITY, f64::INFINITY, 0);
    for a in 0..3 {
        let t0 = (-0.5 - o[a]) / d[a];
        let t1 = (0.5 - o[a]) / d[a];
        let (lo, hi) = if t0 < t1 { (t0, t1) } else { (t1, t0) };
        if lo > t_near {
            t_near = lo;
            // Entering through the face on the side the ray comes from.
            face = 2 * a + if d[a] < 0.0 { 0 } else { 1 };
        }
        t_far = t_far.min(hi);
    }
    (t_near <= t_far && t_near > 0.0).then(|| (face, o + d * t_near))
}

/// The block (i across, j down the image) under glTF texture coordinates, if it is at
/// least 1.5 texels (of 64) inside one.
fn block(u: f64, v: f64) -> Option<(usize, usize)> {
    let cell = |x: f64| {
        let t = x.rem_euclid(1.0) * 64.0;
        let (a, b) = (((t - 1.5) / 16.0).floor(), ((t + 1.5) / 16.0).floor());
        (a == b && (0.0..4.0).contains(&a)).then_some(a as usize)
    };
    Some((cell(u)?, cell(v)?))
}

/// A box face's glTF (u, v) at a point on it.
fn face_uv(face: (DVec3, DVec3, DVec3), p: DVec3) -> (f64, f64) {
    let (n, u, v) = face;
    let q = p - n * 0.5;
    (q.dot(u) + 0.5, 0.5 - q.dot(v))
}

/// Checks the images against the oracle group by group; returns the number of groups.
fn check(name: &str, scene: &Scene, images: &[Vec<Rgb>; 2], at: &Oracle) -> usize {
    use std::collections::BTreeMap;
    // Per group: Σ (rendered − oracle) and Σ of the pixels' variance estimates.
    let mut groups: BTreeMap<u32, (usize, DVec3, DVec3)> = BTreeMap::new();
    for y in 0..H {
        for x in 0..W {
            let Some((g, expected)) = pixel_oracle(scene, x, y, at) else {
                continue;
            };
            let k = (y * W + x) as usize;
            let (a, b) = (images[0][k].as_dvec3(), images[1][k].as_dvec3());
            let e = groups.entry(g).or_default();
            e.0 += 1;
            e.1 += 0.5 * (a + b) - expected;
            e.2 += (a - b) * (a - b) / 4.0;
        }
    }
    let mut worst = (0.0f64, 0u32);
    let mut used = 0;
    for (&g, &(count, sum, var)) in &groups {
        if count < 10 {
            continue;
        }
        used += 1;
        let n = count as f64;
        let mean = sum / n;
        let se = DVec3::new(var.x.sqrt(), var.y.sqrt(), var.z.sqrt()) / n;
        if std::env::var_os("PF_GROUPS").is_some() {
            eprintln!("{name} group {g:4} n {count:3} mean {mean:.5} se {se:.5}");
        }
        for c in 0..3 {
            let bound = 4.5 * se[c] + 2e-3;
            assert!(
                mean[c].abs() <= bound,
                "{name}: group {g} ({count} pixels), channel {c}: rendered − closed form = {:.5} \
                 (bound {bound:.5}, standard error {:.5})",
                mean[c],
                se[c]
            );
            if mean[c].abs() / bound > worst.0 {
                worst = (mean[c].abs() / bound, g);
            }
        }
    }
    eprintln!(
        "{name}: {used} groups, worst |mean| / bound {:.2} (group {})",
        worst.0, worst.1
    );
    used
}

/// The oracle of a box whose face k, block (i, j) has material `params(k, i, j)`, shading
/// normal from `tilt(i, j)` (tangent-space x, y) and emission `emit(i, j)`; `uv` maps the
/// face's glTF coordinates to the texture's (KHR_texture_transform).
fn box_oracle<'a>(
    params: &'a dyn Fn(usize, usize, usize) -> Params,
    tilt: &'a dyn Fn(usize, usize) -> (f64, f64),
    emit: &'a dyn Fn(usize, usize) -> DVec3,
    uv: &'a dyn Fn(f64, f64) -> (f64, f64),
    k: usize,
) -> impl Fn(DVec3, DVec3) -> Option<(u32, DVec3)> + 'a {
    let faces = box_faces();
    move |o, wo| {
        let (f, p) = box_hit(o, wo)?;
        let (u, v) = face_uv(faces[f], p);
        let (u, v) = uv(u, v);
        let (i, j) = block(u, v)?;
        let (ng, tu, tv) = faces[f];
        let (tx, ty) = tilt(i, j);
        // The map's texel, as the generator quantised it, read back as 2c − 1.
        let q = |x: f64| 2.0 * byte(0.5 * x + 0.5) - 1.0;
        let tz = (1.0 - tx * tx - ty * ty).max(0.0).sqrt();
        let ns = (tu * q(tx) + tv * q(ty) + ng * q(tz)).normalize();
        let l = albedo(&params(f, i, j), ns, ng, wo, k) + emit(i, j);
        // Seen from below its shading normal a point is black: the sign is part of the
        // group, so that a pixel straddling that terminator is left out.
        let lit = (wo.dot(ns) > 0.0) as usize;
        Some((((f * 16 + j * 4 + i) * 2 + lit) as u32, l))
    }
}

const CRATE_COLOURS: [[[f64; 3]; 4]; 4] = [
    [
        [0.8, 0.2, 0.1],
        [0.1, 0.6, 0.2],
        [0.2, 0.3, 0.9],
        [0.9, 0.8, 0.1],
    ],
    [
        [0.5, 0.5, 0.5],
        [0.9, 0.4, 0.7],
        [0.1, 0.8, 0.8],
        [0.6, 0.3, 0.1],
    ],
    [
        [0.3, 0.9, 0.4],
        [0.7, 0.7, 0.2],
        [0.2, 0.1, 0.5],
        [0.95, 0.95, 0.95],
    ],
    [
        [0.4, 0.2, 0.6],
        [0.05, 0.05, 0.05],
        [0.8, 0.5, 0.3],
        [0.3, 0.5, 0.7],
    ],
];
const FACE_COLOURS: [[f64; 3]; 6] = [
    [1.0, 1.0, 1.0],
    [1.0, 0.5, 0.5],
    [0.5, 1.0, 0.5],
    [0.5, 0.5, 1.0],
    [1.0, 1.0, 0.25],
    [0.75, 0.75, 0.75],
];

/// The textured box: base colour texture under KHR_texture_transform, times a colour per
/// face (COLOR_0, linear, f32 in the file).
#[test]
fn crate_base_colour_texture_transform_and_vertex_colours() {
    let (scene, warnings, images) = render("crate.glb", 128);
    assert!(
        warnings
            .iter()
            .all(|w| w.contains("default sky") || w.contains("three-quarter")),
        "{warnings:?}"
    );
    let oracle = box_oracle(&crate_params, &flat, &dark, &crate_uv, 48);
    let groups = check("crate.glb", &scene, &images, &oracle);
    assert!(groups >= 12, "only {groups} blocks seen whole");
}

const METALLIC: [[f64; 4]; 4] = [
    [0.0, 1.0, 0.0, 1.0],
    [1.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0, 1.0],
    [1.0, 1.0, 0.0, 0.0],
];
const ROUGHNESS: [[f64; 4]; 4] = [
    [0.5, 0.5, 0.8, 0.8],
    [0.8, 0.5, 0.5, 0.8],
    [0.5, 0.8, 0.8, 0.5],
    [0.8, 0.8, 0.5, 0.5],
];
const TILT: [[(f64, f64); 4]; 4] = [
    [(0.0, 0.0), (0.4, 0.0), (0.0, 0.4), (-0.4, 0.0)],
    [(0.0, -0.4), (0.0, 0.0), (0.3, 0.3), (-0.3, 0.3)],
    [(0.4, 0.0), (0.0, 0.0), (0.0, -0.4), (0.0, 0.4)],
    [(-0.3, -0.3), (0.3, -0.3), (0.0, 0.0), (0.4, 0.0)],
];
const EMISSIVE: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.5, 0.0],
];
const HELMET_BASE: [[[f64; 3]; 4]; 4] = [
    [
        [0.9, 0.7, 0.3],
        [0.8, 0.8, 0.8],
        [0.3, 0.5, 0.8],
        [0.9, 0.3, 0.3],
    ],
    [
        [0.6, 0.6, 0.6],
        [0.2, 0.2, 0.2],
        [0.95, 0.6, 0.4],
        [0.4, 0.8, 0.4],
    ],
    [
        [0.7, 0.4, 0.9],
        [0.5, 0.7, 0.9],
        [0.8, 0.8, 0.3],
        [0.6, 0.4, 0.3],
    ],
    [
        [0.9, 0.9, 0.9],
        [0.3, 0.3, 0.3],
        [0.5, 0.2, 0.2],
        [0.2, 0.6, 0.6],
    ],
];

/// The crate's texture coordinates under its KHR_texture_transform: uv′ = T R S uv with R's
/// columns (cos, sin), (−sin, cos): offset (¼, ½), a quarter turn.
fn crate_uv(u: f64, v: f64) -> (f64, f64) {
    let (s, c) = (PI / 2.0).sin_cos();
    (c * u - s * v + 0.25, s * u + c * v + 0.5)
}

/// The crate's block colour times its face's COLOR_0, roughness 0.6.
fn crate_params(f: usize, i: usize, j: usize) -> Params {
    let base = srgb_colour(CRATE_COLOURS[j][i]) * DVec3::from(FACE_COLOURS[f]);
    Params::plain(base, 0.0, 0.6)
}

/// The helmet's block: base colour, metallic (blue) and roughness (green) as quantised.
fn helmet_params(_: usize, i: usize, j: usize) -> Params {
    Params::plain(
        srgb_colour(HELMET_BASE[j][i]),
        byte(METALLIC[j][i]),
        byte(ROUGHNESS[j][i]),
    )
}

fn helmet_tilt(i: usize, j: usize) -> (f64, f64) {
    TILT[j][i]
}

/// The emissive texel × emissiveFactor × KHR_materials_emissive_strength.
fn helmet_emit(i: usize, j: usize) -> DVec3 {
    DVec3::splat(srgb_texel(EMISSIVE[j][i])) * DVec3::new(1.0, 0.75, 0.5) * 2.0
}

/// No normal map, no emission, no texture transform.
fn flat(_: usize, _: usize) -> (f64, f64) {
    (0.0, 0.0)
}
fn dark(_: usize, _: usize) -> DVec3 {
    DVec3::ZERO
}
fn same_uv(u: f64, v: f64) -> (f64, f64) {
    (u, v)
}

/// All five core textures: base colour, metallic-roughness (blue, green), a normal map,
/// occlusion (noted, not used) and emission × factor × KHR_materials_emissive_strength.
#[test]
fn helmet_with_all_five_textures() {
    let (scene, warnings, images) = render("helmet.glb", 128);
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("occlusion texture is not used")),
        "{warnings:?}"
    );
    let oracle = box_oracle(&helmet_params, &helmet_tilt, &helmet_emit, &same_uv, 48);
    let groups = check("helmet.glb", &scene, &images, &oracle);
    assert!(groups >= 12, "only {groups} blocks seen whole");
}

/// The bidirectional path tracer reads the same maps from the light side: light vertices
/// on the textured, normal-mapped, vertex-coloured surfaces, the textured emitter's own
/// light paths, connections through the adjoint BSDF with shading normals.
#[test]
fn bidirectional_paths_see_the_same_textures() {
    let (scene, _, images) = render_with("helmet.glb", 32, "bpt");
    let oracle = box_oracle(&helmet_params, &helmet_tilt, &helmet_emit, &same_uv, 48);
    let groups = check("helmet.glb (bpt)", &scene, &images, &oracle);
    assert!(groups >= 12, "only {groups} blocks seen whole");
    let (scene, _, images) = render_with("crate.glb", 32, "bpt");
    let oracle = box_oracle(&crate_params, &flat, &dark, &crate_uv, 48);
    let groups = check("crate.glb (bpt)", &scene, &images, &oracle);
    assert!(groups >= 12, "only {groups} blocks seen whole");
}

/// KHR_materials_clearcoat and KHR_materials_specular on a uniform box.
#[test]
fn coated_box_clearcoat_and_specular() {
    let (scene, warnings, images) = render("coated.glb", 128);
    assert!(
        warnings
            .iter()
            .all(|w| w.contains("default sky") || w.contains("three-quarter")),
        "{warnings:?}"
    );
    let p = Params {
        base: DVec3::new(0.7, 0.2, 0.1),
        metallic: 0.0,
        roughness: 0.7,
        f0: DVec3::new(1.0, 0.8, 0.6) * 0.04,
        specular: 0.6,
        clearcoat: 0.8,
        clearcoat_roughness: 0.5,
    };
    let params = move |_: usize, _: usize, _: usize| p;
    let oracle = box_oracle(&params, &flat, &dark, &same_uv, 48);
    let groups = check("coated.glb", &scene, &images, &oracle);
    assert!(groups >= 12, "only {groups} blocks seen whole");
}

/// Alpha MASK: through the leaf's cut-out the sky (1) is seen; on it, its albedo.
#[test]
fn leaf_alpha_mask_cuts_out_the_quad() {
    let (scene, warnings, images) = render("leaf.glb", 64);
    assert!(
        warnings
            .iter()
            .all(|w| w.contains("default sky") || w.contains("three-quarter")),
        "{warnings:?}"
    );
    let n = DVec3::ONE.normalize();
    let a = DVec3::new(1.0, -1.0, 0.0).normalize();
    let b = n.cross(a);
    let leaf = Params::plain(srgb_colour([0.2, 0.6, 0.15]), 0.0, 0.9);
    let mut seen = [0usize; 2];
    let oracle = |o: DVec3, wo: DVec3| -> Option<(u32, DVec3)> {
        let d = -wo;
        let t = -o.dot(n) / d.dot(n);
        let p = o + d * t;
        let (s, r) = (2.0 * p.dot(a), 2.0 * p.dot(b));
        if t <= 0.0 || s.abs() > 1.0 || r.abs() > 1.0 {
            // Beside the quad (its edges are in the "sky" group only when well clear).
            return (s.abs().max(r.abs()) > 1.05 || t <= 0.0).then_some((0, DVec3::ONE));
        }
        let (u, v) = ((s + 1.0) / 2.0, (1.0 - r) / 2.0);
        let e = ((u - 0.5) / 0.4).powi(2) + ((v - 0.5) / 0.25).powi(2);
        // Two texels (of 128) clear of the ellipse, where bilinear alpha crosses ½.
        let margin = 2.0 * 2.0 / 128.0 / 0.25;
        if e > 1.0 + margin {
            Some((0, DVec3::ONE))
        } else if e < 1.0 - margin {
            let side = if wo.dot(n) > 0.0 { n } else { -n };
            Some((1, albedo(&leaf, side, side, wo, 48)))
        } else {
            None
        }
    };
    for y in 0..H {
        for x in 0..W {
            if let Some((g, _)) = pixel_oracle(&scene, x, y, &oracle) {
                seen[g as usize] += 1;
            }
        }
    }
    assert!(
        seen[0] > 100 && seen[1] > 100,
        "sky / leaf pixels: {seen:?}"
    );
    check("leaf.glb", &scene, &images, &oracle);
}

/// A closed glass bottle (transmission, ior, volume) in a white furnace: 1 everywhere.
#[test]
fn glass_bottle_conserves_energy_in_a_white_furnace() {
    let (scene, warnings, images) = render("bottle.glb", 64);
    assert!(
        warnings
            .iter()
            .all(|w| w.contains("default sky") || w.contains("three-quarter")),
        "{warnings:?}"
    );
    let glass = scene
        .materials
        .iter()
        .filter(|m| matches!(m, photonfarm_core::materials::Material::Dielectric(_)))
        .count();
    assert_eq!(glass, 1, "the bottle is not one dielectric");
    // Every pixel in one group: the whole image is the furnace's 1.
    let all = |_: DVec3, _: DVec3| Some((0, DVec3::ONE));
    check("bottle.glb", &scene, &images, &all);
    // And the bottle is in the picture, not beside it.
    let hits = (0..W * H)
        .filter(|k| {
            let r = scene
                .camera
                .generate_ray(k % W, k / W, Vec2::splat(0.5), Vec2::splat(0.5));
            scene.intersect(&r).is_some()
        })
        .count();
    assert!(
        hits > (W * H / 10) as usize,
        "the bottle covers {hits} pixels"
    );
}

/// The oracle's quadrature is converged: twice as fine a grid moves it by < 1e-3.
#[test]
fn the_oracle_quadrature_is_converged() {
    let p = Params::plain(DVec3::new(0.9, 0.5, 0.2), 1.0, 0.5);
    let q = Params {
        clearcoat: 0.8,
        clearcoat_roughness: 0.5,
        ..Params::plain(DVec3::new(0.3, 0.6, 0.2), 0.0, 0.5)
    };
    let ng = DVec3::Z;
    let ns = DVec3::new(0.4, 0.0, 0.9).normalize();
    for wo in [DVec3::new(0.3, 0.2, 0.9), DVec3::new(-0.8, 0.1, 0.3)] {
        let wo = wo.normalize();
        for (params, n) in [(&p, ng), (&p, ns), (&q, ng)] {
            let (a, b) = (albedo(params, n, ng, wo, 48), albedo(params, n, ng, wo, 96));
            assert!((a - b).abs().max_element() < 1e-3, "{a} vs {b}");
        }
    }
    // A Lambertian check of the quadrature itself: ρ/π over the hemisphere is ρ.
    let mut lambert = Params::plain(DVec3::splat(0.5), 0.0, 1.0);
    lambert.specular = 0.0;
    let a = albedo(&lambert, ng, ng, DVec3::Z, 48);
    assert!((a - DVec3::splat(0.5)).abs().max_element() < 1e-4, "{a}");
}
