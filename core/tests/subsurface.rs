//! Subsurface scattering (diffusion profile + point cloud + hierarchy, `pm`): the hierarchy
//! against the brute-force sum, energy against the dipole's closed forms under a uniform sky,
//! the profiles against a brute-force volumetric path tracer, and determinism through the
//! farm's prepared-data bytes.

mod common;
use common::*;
use photonfarm_core::film::{tiles, Film};
use photonfarm_core::integrators::{prepare, render_tile, Prepared};
use photonfarm_core::materials::diffusion::{Dipole, Model, Single};
use photonfarm_core::materials::{Material, Subsurface};
use photonfarm_core::photon::subsurface::INNER_POINTS;
use photonfarm_core::rng::{Domain, Rng};
use photonfarm_core::scene::format::SceneDesc;
use photonfarm_core::scene::parse;
use photonfarm_core::Rgb;

fn subsurface_scene(res: u32) -> SceneDesc {
    let mut d = bundled("subsurface.json", res);
    d.render.spp = 2;
    if let Some(mut p) = d.render.integrator.pm_mut() {
        p.photons = 50_000;
        p.subsurface_points = 8_000;
    }
    d
}

/// Mo at points over the marble ball through the hierarchy (ε = 0.05) against the plain sum
/// over every point of the cloud, computed here from the shipped points and the profile.
#[test]
fn the_hierarchy_matches_the_brute_force_sum() {
    let d = subsurface_scene(16);
    let s = scene(&d);
    let (prepared, _) = prepare(&s, &settings(&d, &s), 0);
    let Some(pm) = prepared.data_as::<photonfarm_core::integrators::pm::PmData>() else {
        panic!("pm")
    };
    let maps = pm.maps.as_ref().unwrap();
    assert_eq!(maps.subsurface.len(), 2, "two translucent balls");
    let mut worst = 0.0f32;
    for cloud in &maps.subsurface {
        let Material::Subsurface(m) =
            &s.materials[s.objects[cloud.object as usize].material as usize]
        else {
            panic!("not subsurface")
        };
        let mut rng = Rng::new(7, Domain::Test, cloud.object as u64, 0);
        for _ in 0..100 {
            // Near the cloud's points: a point of the cloud moved a little.
            let p = cloud.points[(rng.next_u64() % cloud.points.len() as u64) as usize];
            let x = p.position() + 0.01 * (rng.vec2().extend(rng.f32()) - 0.5);
            // Every point: the disk of ρ² = INNER_POINTS ΔA / π in closed form (times its
            // points' mean Et), the rest by Rd.
            let da = cloud.point_area();
            let rho2 = INNER_POINTS / std::f32::consts::PI * da;
            let (mut inner, mut n_in, mut outer) = (Rgb::ZERO, 0, Rgb::ZERO);
            for q in &cloud.points {
                let r2 = (x - q.position()).length_squared();
                if r2 < rho2 {
                    inner += q.flux();
                    n_in += 1;
                } else {
                    outer += m.profile.rd(r2) * q.flux();
                }
            }
            assert!(n_in > 0, "no point near a point of the cloud");
            let brute = outer + m.profile.rd_disk(rho2) * inner / (n_in as f32 * da);
            let exact = cloud.mo(m, x, 0.0);
            assert!(
                (exact - brute).abs().max_element() <= 1e-4 * brute.max_element(),
                "ε = 0 is not the full sum: {exact} against {brute}"
            );
            let fast = cloud.mo(m, x, 0.05);
            let e = ((fast - brute).abs() / brute.max(Rgb::splat(1e-12))).max_element();
            worst = worst.max(e);
        }
    }
    assert!(worst < 0.02, "hierarchy error {worst}");
    eprintln!("worst relative error of the hierarchy at ε = 0.05: {worst}");
}

/// A large translucent ball under a uniform sky of radiance 1, seen at its centre (normal
/// incidence). The sky enters everywhere alike, so Mo = Rd_total · Et on a surface that is
/// flat over the diffusion length, and Lo = Fr(1) + Ft(1) Rd_total (module header of
/// materials/subsurface.rs). With no absorption Rd_total = 1 and the ball is as bright as the
/// sky; with absorption the closed form of Rd_total gives the value. A rough boundary
/// (roughness 0.5) reflects its lobe's albedo R(1) in place of Fr(1) and passes 1 − R.
#[test]
fn a_ball_under_a_uniform_sky_returns_what_the_closed_form_says() {
    for (sigma_a, roughness, label) in [
        (0.0f32, 0.0f32, "no absorption"),
        (2.0, 0.0, "absorbing"),
        (2.0, 0.5, "absorbing, rough boundary"),
    ] {
        // Three independent light passes (seeds): one reads within ±2.3% (σ 1.3% over six
        // seeds), three average to σ ≈ 0.75%, and the bound is 4σ.
        let fields = format!(r#"{DIPOLE}, "roughness": {roughness}"#);
        let mean = sky_ball_mean([sigma_a; 3], [60.0; 3], 3, &fields).x as f64;
        let dp = &Dipole::new(Rgb::splat(sigma_a), Rgb::splat(60.0), 1.3);
        let boundary = Subsurface::new(
            1.3,
            roughness * roughness,
            Rgb::splat(sigma_a),
            Rgb::splat(60.0),
            0.0,
            Model::Dipole,
            Single::None,
        );
        let fr = boundary.reflectance(1.0) as f64;
        // On the unit sphere the area at chord distance c is 2πc dc, exactly as on the
        // plane, but chords end at 2: the profile's tail beyond it is missing,
        // ∫₂^∞ Rd 2πr dr = (α'/2) Σ_z z e^(−σtr √(4 + z²)) / √(4 + z²).
        let tail: f64 = [dp.zr.x, dp.zv.x]
            .iter()
            .map(|&z| {
                let d = (4.0 + z * z).sqrt() as f64;
                0.5 * dp.alpha.x as f64 * z as f64 * (-(dp.sigma_tr.x as f64) * d).exp() / d
            })
            .sum();
        let want = fr + (1.0 - fr) * (dp.rd_total().x as f64 - tail);
        eprintln!("{label}: {mean:.4} against the closed form {want:.4}");
        assert!(
            (mean / want - 1.0).abs() < 0.03,
            "{label}: the ball reads {mean}, the closed form {want}"
        );
    }
}

/// The clouds travel in the prepared data's bytes; tiles rendered from the decoded data, and
/// by 1 or 3 threads, are the single-process image bit for bit.
#[test]
fn subsurface_renders_are_bit_identical_through_the_wire_and_threads() {
    let d = subsurface_scene(24);
    let s = scene(&d);
    let st = settings(&d, &s);
    let (prepared, _) = prepare(&s, &st, 0);
    let back = Prepared::from_bytes(&prepared.to_tile_bytes()).unwrap();
    let image = |p: &Prepared, threads: usize| {
        pool(threads).install(|| {
            let mut film = Film::new(24, 24);
            for r in tiles(24, 24, 8) {
                film.merge(&render_tile(&s, p, r));
            }
            film.pixels()
        })
    };
    let one = image(&prepared, 1);
    assert_eq!(one, image(&prepared, 3));
    assert_eq!(one, image(&back, 2));
    let Some(pm) = back.data_as::<photonfarm_core::integrators::pm::PmData>() else {
        panic!("pm")
    };
    assert_eq!(pm.subsurface.len(), 2);
}

/// Bad subsurface descriptions are refused naming the field.
#[test]
fn bad_subsurface_materials_are_refused() {
    for (m, want) in [
        (
            r#"{"subsurface": {"medium": "jelly"}}"#,
            "unknown medium `jelly`",
        ),
        (
            r#"{"subsurface": {"sigma_a": [1, 1, 1]}}"#,
            "give either `medium`",
        ),
        (
            r#"{"subsurface": {"medium": "marble", "sigma_a": [1, 1, 1], "sigma_s": [1, 1, 1]}}"#,
            "give either `medium`",
        ),
        (
            r#"{"subsurface": {"sigma_a": [1, 1, 1], "sigma_s": [1, 1, 1], "g": 1}}"#,
            "g must be in",
        ),
        (
            r#"{"subsurface": {"sigma_a": [0, 0, 0], "sigma_s": [0, 1, 1]}}"#,
            "must scatter or absorb",
        ),
        (
            r#"{"subsurface": {"sigma_a": [1, 1, 1], "sigma_s": [1, 1, 1], "scale": 2}}"#,
            "is for a named `medium`",
        ),
        (r#"{"subsurface": {"medium": "marble", "ior": -1}}"#, "ior"),
        (
            r#"{"subsurface": {"medium": "marble", "roughness": 1.5}}"#,
            "roughness must be in [0, 1]",
        ),
    ] {
        let mut d = subsurface_scene(8);
        d.materials
            .insert("marble".into(), serde_json::from_str(m).unwrap());
        let e = photonfarm_core::scene::build(
            &d,
            "t.json",
            &photonfarm_core::scene::DirAssets(scenes_dir()),
        )
        .err()
        .unwrap_or_else(|| panic!("{m} accepted"))
        .to_string();
        assert!(
            e.contains("materials.marble.subsurface") && e.contains(want),
            "{m}: {e}"
        );
    }
}

/// The classical dipole without single scattering (the closed forms' model).
const DIPOLE: &str = r#", "profile": "dipole", "single_scattering": "none""#;
/// The default: photon beam diffusion, single scattering toward the lights.
const DEFAULT: &str = "";
/// Every profile, for the comparison table (docs/ACCURACY.md §7).
const PROFILES: [(&str, &str); 6] = [
    ("dipole", DIPOLE),
    (
        "dipole + profile single",
        r#", "profile": "dipole", "single_scattering": "profile""#,
    ),
    ("dipole + lights single", r#", "profile": "dipole""#),
    ("beam", r#", "single_scattering": "none""#),
    (
        "beam + profile single",
        r#", "single_scattering": "profile""#,
    ),
    ("beam + lights single (default)", DEFAULT),
];

/// The mean radiance of the ball under the sky, pm (three seeds) for a medium; `profile`
/// adds fields to the material.
fn sky_ball_mean(sigma_a: [f32; 3], sigma_s: [f32; 3], seeds: u32, profile: &str) -> Rgb {
    sky_ball(sigma_a, sigma_s, seeds, profile).0
}

/// The mean radiance of the ball under the sky and the standard error of the camera pass's
/// own noise (single scattering's light samples), from the spread over pixels and seeds.
fn sky_ball(sigma_a: [f32; 3], sigma_s: [f32; 3], seeds: u32, profile: &str) -> (Rgb, Rgb) {
    let v = |a: [f32; 3]| format!("[{}, {}, {}]", a[0], a[1], a[2]);
    let src = format!(
        r#"{{
  "camera": {{ "eye": [0, 0, 6], "target": [0, 0, 0], "fov_deg": 4, "width": 8, "height": 8 }},
  "render": {{ "spp": 16, "max_depth": 16, "seed": SEED, "integrator": {{ "pm": {{ "photons": 400000, "global_k": 200,
    "caustic_photons": 0, "subsurface_points": 80000, "gather_rays": 0 }} }} }},
  "materials": {{ "m": {{ "subsurface": {{ "ior": 1.3, "sigma_a": {}, "sigma_s": {}{profile} }} }} }},
  "objects": [ {{ "shape": {{ "sphere": {{ "radius": 1 }} }}, "material": "m" }} ],
  "lights": [ {{ "environment": {{ "radiance": [1, 1, 1] }} }} ]
}}"#,
        v(sigma_a),
        v(sigma_s)
    );
    let mut all = Vec::new();
    for seed in 0..seeds {
        let d = parse(&src.replace("SEED", &seed.to_string()), "sky-ball").unwrap();
        let s = scene(&d);
        let (prepared, _) = prepare(&s, &settings(&d, &s), 0);
        let mut film = Film::new(8, 8);
        for r in tiles(8, 8, 8) {
            film.merge(&render_tile(&s, &prepared, r));
        }
        all.extend(film.pixels());
    }
    let n = all.len() as f32;
    let mean = all.iter().copied().sum::<Rgb>() / n;
    let var = all.iter().map(|&p| (p - mean) * (p - mean)).sum::<Rgb>() / (n - 1.0);
    (mean, (var / n).powf(0.5))
}

/// Single scattering toward the lights against brute force: Mitsuba's volpath through the
/// same ball limited to one scattering (max_depth 4 minus 3,
/// tools/reference/subsurface_single_reference.py → volpath-single.json), three media
/// including a forward-scattering one (g 0.7). pm's term is the difference of the same render
/// with `"single_scattering": "lights"` and `"none"` (same seed: the cloud and the boundary's
/// reflection are the same to the bit, so the difference is the term alone); its noise is the
/// spread of the per-pixel differences. Measured: +1.1%, +1.1%, +1.9%, each within 1.1σ of
/// zero (ACCURACY.md §7) — Jensen et al.'s refraction approximation is exact to noise here —
/// so the bound is 4σ.
#[test]
fn single_scattering_toward_the_lights_matches_volpath_limited_to_one_scattering() {
    let j: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(data_dir().join("subsurface/volpath-single.json")).unwrap(),
    )
    .unwrap();
    for m in j["media"].as_array().unwrap() {
        let f = |k: &str| m[k].as_f64().unwrap() as f32;
        let (sa, ss, g) = (f("sigma_a"), f("sigma_s"), f("g"));
        let render = |single: &str| {
            let src = format!(
                r#"{{
  "camera": {{ "eye": [0, 0, 6], "target": [0, 0, 0], "fov_deg": 4, "width": 8, "height": 8 }},
  "render": {{ "spp": 64, "max_depth": 16, "integrator": {{ "pm": {{ "photons": 2000, "caustic_photons": 0,
    "subsurface_points": 64, "gather_rays": 0 }} }} }},
  "materials": {{ "m": {{ "subsurface": {{ "ior": 1.3, "sigma_a": [{sa}, {sa}, {sa}], "sigma_s": [{ss}, {ss}, {ss}],
    "g": {g}, "single_scattering": "{single}" }} }} }},
  "objects": [ {{ "shape": {{ "sphere": {{ "radius": 1 }} }}, "material": "m" }} ],
  "lights": [ {{ "environment": {{ "radiance": [1, 1, 1] }} }} ]
}}"#
            );
            let d = parse(&src, "sky-ball").unwrap();
            let s = scene(&d);
            let (prepared, _) = prepare(&s, &settings(&d, &s), 0);
            let mut film = Film::new(8, 8);
            for r in tiles(8, 8, 8) {
                film.merge(&render_tile(&s, &prepared, r));
            }
            film.pixels()
                .iter()
                .map(|p| p.x as f64)
                .collect::<Vec<f64>>()
        };
        let (with, without) = (render("lights"), render("none"));
        let diff: Vec<f64> = with.iter().zip(&without).map(|(a, b)| a - b).collect();
        let n = diff.len() as f64;
        let got = diff.iter().sum::<f64>() / n;
        let se = (diff.iter().map(|d| (d - got).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
        let (want, want_se) = (m["single"].as_f64().unwrap(), m["stderr"].as_f64().unwrap());
        let name = m["name"].as_str().unwrap();
        let sigma = (se * se + want_se * want_se).sqrt();
        eprintln!(
            "{name}: pm {got:.5} ± {se:.5}, volpath {want:.5} ± {want_se:.5}: {:+.4}",
            got / want - 1.0
        );
        assert!(
            (got - want).abs() < 4.0 * sigma,
            "{name}: single scattering {got} against volpath {want} (σ {sigma})"
        );
    }
}

/// Per medium and channel of tests/data/subsurface/volpath.json: (medium, pm / volpath − 1,
/// the relative σ of the two renders' noise: pm's light passes 1.3% each, measured with iid
/// cloud points and an upper bound since the lattice, three averaged, and its camera pass's
/// standard error over pixels and seeds; volpath its passes' standard error).
fn ball_deviations(profile: &str) -> Vec<(String, [f32; 3], [f32; 3])> {
    let j: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(data_dir().join("subsurface/volpath.json")).unwrap(),
    )
    .unwrap();
    let media = j["media"].as_array().unwrap();
    media
        .iter()
        .map(|m| {
            let f = |k: &str| -> [f32; 3] {
                let a = m[k].as_array().unwrap();
                [0, 1, 2].map(|i| a[i].as_f64().unwrap() as f32)
            };
            let (got, got_se) = sky_ball(f("sigma_a"), f("sigma_s"), 3, profile);
            let (want, se) = (Rgb::from(f("mean")), Rgb::from(f("stderr")));
            let dev = [0, 1, 2].map(|c| got[c] / want[c] - 1.0);
            let sigma = [0, 1, 2].map(|c| {
                (0.0075f32.powi(2) + (got_se[c] / got[c]).powi(2) + (se[c] / want[c]).powi(2))
                    .sqrt()
            });
            let name = m["name"].as_str().unwrap().to_string();
            for c in 0..3 {
                eprintln!(
                    "{name} channel {c}: pm {:.4} volpath {:.4} ± {:.4}: deviation {:+.4} (σ {:.4})",
                    got[c], want[c], se[c], dev[c], sigma[c]
                );
            }
            (name, dev, sigma)
        })
        .collect()
}

/// The default profile against brute-force truth: Mitsuba 3's volpath through the same
/// dielectric sphere and homogeneous medium under the same sky
/// (tools/reference/subsurface_reference.py, tests/data/subsurface/volpath.json). The model is
/// an approximation; each medium's deviation |pm / volpath − 1| must stay within the accuracy
/// docs/ACCURACY.md §7 claims for it (plus 4σ of the two renders' noise), so a better model
/// passes and a worse one fails.
///
/// What the claims say: beam diffusion with single scattering toward the lights is within 4%
/// on high-albedo media (the half-space profile's tail runs past the ball's far side; measured
/// −2.5% to −3.4%), within 2.5% at albedo 0.8 and on skin's green and blue, and within 18% on
/// skin's red, whose diffusion length (0.37) is a third of the radius, so that light crossing
/// the ball is not in a half-space model (measured −16%). The classical dipole lost about twice
/// as much on every high-albedo medium (−6.9% white, −9.5% at albedo 0.95, −23% skin's red).
#[test]
fn the_profile_stays_within_its_claimed_accuracy_of_volpath() {
    const CLAIMED: [(&str, [f32; 3]); 5] = [
        ("white (no absorption)", [0.04, 0.04, 0.04]),
        ("grey (albedo 0.95)", [0.04, 0.04, 0.04]),
        ("dark (albedo 0.8)", [0.025, 0.025, 0.025]),
        ("marble at 0.1 units/mm", [0.04, 0.05, 0.025]),
        ("skin1 at 0.1 units/mm", [0.18, 0.07, 0.035]),
    ];
    let got = ball_deviations(DEFAULT);
    assert_eq!(got.len(), CLAIMED.len());
    for ((name, dev, sigma), (want_name, claimed)) in got.iter().zip(CLAIMED) {
        assert_eq!(name, want_name);
        for c in 0..3 {
            assert!(
                dev[c].abs() < claimed[c] + 4.0 * sigma[c],
                "{name} channel {c}: the profile deviates by {:+.4} from volpath, more than the claimed {:.3} (+ 4σ = {:.4})",
                dev[c],
                claimed[c],
                4.0 * sigma[c]
            );
        }
    }
}

/// The radial profile on a slab lit by a small lamp (tests/data/subsurface/slab.json), against
/// volpath on the same box (tools/reference/subsurface_slab_reference.py →
/// slab-volpath.json): per annulus around the lamp's foot, (lo, hi, pm / volpath − 1, its σ:
/// volpath's standard error, 2–6% per annulus, and pm's seed-to-seed spread, 0.6%).
fn slab_deviations(profile: &str) -> Vec<(f64, f64, f64, f64)> {
    let dir = data_dir().join("subsurface");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("slab-volpath.json")).unwrap())
            .unwrap();
    let src = std::fs::read_to_string(dir.join("slab.json")).unwrap();
    let medium = r#""sigma_s": [2, 2, 2]"#;
    assert!(src.contains(medium));
    let src = src.replace(medium, &format!("{medium}{profile}"));
    let d = parse(&src, "slab.json").unwrap();
    let s = scene(&d);
    let (prepared, _) = prepare(&s, &settings(&d, &s), 0);
    let n = d.camera.width as usize;
    let mut film = Film::new(n as u32, n as u32);
    for r in tiles(n as u32, n as u32, 32) {
        film.merge(&render_tile(&s, &prepared, r));
    }
    let px = film.pixels();
    let upp = 2.0 * 30.0 * 6f64.to_radians().tan() / n as f64;
    let bins = j["bins"].as_array().unwrap();
    bins.iter()
        .enumerate()
        .map(|(b, bin)| {
            let (lo, hi) = (bin[0].as_f64().unwrap(), bin[1].as_f64().unwrap());
            let (mut sum, mut count) = (0.0f64, 0);
            for y in 0..n {
                for x in 0..n {
                    let r = ((x as f64 + 0.5 - n as f64 / 2.0)
                        .hypot(y as f64 + 0.5 - n as f64 / 2.0))
                        * upp;
                    if r >= lo && r < hi {
                        sum += px[y * n + x].element_sum() as f64 / 3.0;
                        count += 1;
                    }
                }
            }
            let got = sum / count as f64;
            let want = j["mean"][b].as_f64().unwrap();
            let se = j["stderr"][b].as_f64().unwrap() / want;
            let dev = got / want - 1.0;
            let sigma = (se * se + 0.006f64.powi(2)).sqrt();
            eprintln!(
                "r ∈ [{lo}, {hi}): pm {got:.6} volpath {want:.6} ± {:.1}%: deviation {dev:+.4} (σ {sigma:.4})",
                100.0 * se
            );
            (lo, hi, dev, sigma)
        })
        .collect()
}

/// The default's radial deviation on the slab against its claimed accuracy (docs/ACCURACY.md
/// §7), within 4σ: up to +15% within 0.6 of the lamp's foot, where its light enters obliquely
/// (the lamp is 0.3 above) and beam diffusion's multiple scattering is the normal-incidence
/// term (measured +10% and +14%); within 8% past it (measured −0.4…+7%). The classical
/// dipole: −6.5% and +11% near, within ±9% past; single scattering from the profile instead of
/// the lights: +22% and +16% near.
#[test]
fn the_slab_profile_stays_within_its_claimed_accuracy_of_volpath() {
    const CLAIMED: [f64; 9] = [0.15, 0.15, 0.08, 0.08, 0.08, 0.08, 0.08, 0.08, 0.08];
    for ((lo, hi, dev, sigma), claimed) in slab_deviations(DEFAULT).into_iter().zip(CLAIMED) {
        assert!(
            dev.abs() < claimed + 4.0 * sigma,
            "r ∈ [{lo}, {hi}): deviation {dev:+.4} from volpath, more than the claimed {claimed:.2} (+ 4σ {:.4})",
            4.0 * sigma
        );
    }
}

/// The table of docs/ACCURACY.md §7: every profile against volpath, on the ball and the slab.
/// `cargo test --release -p photonfarm-core --test subsurface -- --ignored --nocapture`
#[test]
#[ignore = "a measurement (about 3 minutes in release), not a check"]
fn every_profile_against_volpath() {
    let mut out = String::from("| profile | medium | deviation (R, G, B) |\n|---|---|---|\n");
    for (label, profile) in PROFILES {
        for (name, dev, _) in ball_deviations(profile) {
            out += &format!(
                "| {label} | ball, {name} | {:+.1}%, {:+.1}%, {:+.1}% |\n",
                100.0 * dev[0],
                100.0 * dev[1],
                100.0 * dev[2]
            );
        }
        let slab: Vec<String> = slab_deviations(profile)
            .iter()
            .map(|(_, _, d, _)| format!("{:+.1}%", 100.0 * d))
            .collect();
        out += &format!("| {label} | slab, per annulus | {} |\n", slab.join(", "));
    }
    println!("{out}");
}
