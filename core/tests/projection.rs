//! Projection maps: caustic photons emitted toward specular objects only must carry the same
//! flux as photons emitted everywhere, raise the caustic yield, and leave the image unchanged.

mod common;

use common::{bundled, pm_prepared, scene, settings};
use photonfarm_core::image_io::{read_exr, rmse};
use photonfarm_core::integrators::pm::Terms;
use photonfarm_core::integrators::render_image;
use photonfarm_core::light::{EmissionSample, Light};
use photonfarm_core::photon::projection::{Projection, Target};
use photonfarm_core::photon::shoot::{shoot, Emission, MapKind};
use photonfarm_core::rng::{Domain, Rng};
use photonfarm_core::scene::{build, parse, DirAssets};
use photonfarm_core::Rgb;
use std::path::Path;

fn hits(t: &Target, e: &EmissionSample) -> bool {
    let d = e.ray.d.normalize();
    let oc = t.center - e.ray.o;
    let b = oc.dot(d);
    b > 0.0 && oc.length_squared() - b * b <= t.radius * t.radius
}

/// Two overlapping mirror spheres, a small one apart, and one light of each kind.
const SCENE: &str = r#"{
  "camera": {"eye": [0, 0, 5], "target": [0, 0, 0], "fov_deg": 40, "width": 8, "height": 8},
  "materials": {"m": {"mirror": {}}, "d": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}},
  "objects": [
    {"shape": {"sphere": {"center": [0, -0.5, 0], "radius": 0.4}}, "material": "m"},
    {"shape": {"sphere": {"center": [0.3, -0.4, 0.1], "radius": 0.3}}, "material": "m"},
    {"shape": {"sphere": {"center": [-0.8, -0.8, -0.5], "radius": 0.05}}, "material": "m"},
    {"shape": {"quad": {"corners": [[-2,-1,2],[2,-1,2],[2,-1,-2],[-2,-1,-2]]}}, "material": "d"},
    {"shape": {"quad": {"corners": [[-0.3,1.5,-0.3],[0.3,1.5,-0.3],[0.3,1.5,0.3],[-0.3,1.5,0.3]]}},
     "material": "d", "emission": [5, 5, 5]}
  ],
  "lights": [
    {"point": {"position": [1, 1, 1], "intensity": [2, 2, 2]}},
    {"spot": {"position": [-1, 1.2, 0.5], "target": [0, -0.5, 0], "intensity": [3, 3, 3],
              "cone_deg": 25, "falloff_start_deg": 10}},
    {"directional": {"direction": [0.3, -1, 0.2], "irradiance": [1, 1, 1]}}
  ]
}"#;

/// Mean and standard error of the flux a light sends into each target, over `n` samples.
fn flux_into_targets(
    n: u64,
    targets: &[Target],
    mut sample: impl FnMut(&mut Rng) -> Option<EmissionSample>,
) -> Vec<(f64, f64)> {
    let mut sums = vec![(0.0f64, 0.0f64); targets.len()];
    for i in 0..n {
        let mut rng = Rng::new(11, Domain::CausticPhotons, i, 0);
        if let Some(e) = sample(&mut rng) {
            for (s, t) in sums.iter_mut().zip(targets) {
                if hits(t, &e) {
                    let f = e.beta.x as f64;
                    s.0 += f;
                    s.1 += f * f;
                }
            }
        }
    }
    sums.iter()
        .map(|&(s, s2)| {
            let mean = s / n as f64;
            let var = (s2 / n as f64 - mean * mean).max(0.0);
            (mean, (var / n as f64).sqrt())
        })
        .collect()
}

#[test]
fn projected_emission_carries_the_same_flux_into_every_specular_object() {
    let desc = parse(SCENE, "projection.json").unwrap();
    let scene = build(&desc, "projection.json", &DirAssets(".".into())).unwrap();
    let pm = Projection::new(&scene).expect("three mirror spheres are targets");
    assert_eq!(pm.targets.len(), 3);
    for (li, light) in scene.lights.iter().enumerate() {
        let n = 200_000;
        let full = flux_into_targets(n, &pm.targets, |r| light.sample_le(r, &scene.bvh.prims));
        let proj = flux_into_targets(n, &pm.targets, |r| pm.sample_le(light, r, &scene.bvh.prims));
        for (k, (f, p)) in full.iter().zip(&proj).enumerate() {
            let sigma = (f.1 * f.1 + p.1 * p.1).sqrt();
            assert!(
                (f.0 - p.0).abs() <= 4.0 * sigma + 1e-9,
                "light {li}, target {k}: full {:.5} ± {:.5}, projected {:.5} ± {:.5}",
                f.0,
                f.1,
                p.0,
                p.1
            );
            // Projection wastes nothing: its estimate is far less noisy.
            if f.0 > 0.0 {
                assert!(
                    p.1 < f.1,
                    "light {li}, target {k}: projection did not reduce noise"
                );
            }
        }
    }
    // A point light's flux into one sphere is I·Ω exactly: every projected sample carries it.
    let point = scene
        .lights
        .iter()
        .find(|l| matches!(l, Light::Point { .. }))
        .unwrap();
    let Light::Point { p, intensity } = *point else {
        unreachable!()
    };
    let i = intensity.x as f64;
    let t = pm.targets[2];
    let sin2 = (t.radius as f64).powi(2) / (t.center - p).length_squared() as f64;
    let omega = 2.0 * std::f64::consts::PI * (1.0 - (1.0 - sin2).sqrt());
    let proj = flux_into_targets(100_000, &pm.targets, |r| {
        pm.sample_le(point, r, &scene.bvh.prims)
    });
    let (mean, sigma) = proj[2];
    assert!(
        (mean - i * omega).abs() <= 4.0 * sigma && sigma < 0.05 * mean,
        "tiny sphere: {mean} ± {sigma} vs I·Ω {}",
        i * omega
    );
}

/// A map's total flux and its standard error. Each emitted path is one sample X of the flux
/// it stored (0 for most under full emission); the total is Σ X over the N paths, with
/// variance N Var(X) ≈ Σ X² − (Σ X)² / N. Caustic paths store at most one photon (they end
/// at the first diffuse surface), so X² is a photon's flux squared.
fn total_flux(photons: &[photonfarm_core::photon::record::Photon], emitted: u64) -> (f64, f64) {
    let (s, s2) = photons.iter().fold((0.0f64, 0.0f64), |(s, s2), p| {
        let f = p.flux().x as f64;
        (s + f, s2 + f * f)
    });
    (s, (s2 - s * s / emitted as f64).max(0.0).sqrt())
}

fn caustic_map(emission: Emission, budget: usize, seed: u64) -> (f64, (f64, f64), Vec<Rgb>) {
    let desc = bundled("cornell-spheres.json", 128);
    let s = scene(&desc);
    let (photons, stats) = shoot(&s, MapKind::Caustic, emission, budget, seed, u32::MAX);
    let total = total_flux(&photons, stats.emitted);
    let mut settings = settings(&desc, &s);
    settings.spp = 4;
    assert!(
        settings.update_integrator(|pm: &mut photonfarm_core::integrators::pm::PmSettings| {
            pm.photons.gather_rays = 0;
            pm.terms = Terms::CAUSTIC;
        })
    );
    let prepared = pm_prepared(&settings, Vec::new(), photons);
    let img = render_image(&s, &prepared, &|| {}).film.pixels();
    (stats.yield_fraction(), total, img)
}

/// Mean and standard error of the mean.
fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

#[test]
fn projection_maps_raise_caustic_yield_and_leave_the_caustics_unchanged() {
    let budget = 40_000;
    let runs = |e: Emission| -> Vec<_> { (0..4).map(|k| caustic_map(e, budget, 5 + k)).collect() };
    let (full, proj) = (runs(Emission::Full), runs(Emission::Projected));
    // Yield. Under full emission a path can store a caustic photon only if it is aimed at a
    // specular object, so yield_full ≤ p_aim, the share of emitted rays that hit a target's
    // bounding sphere (occlusion and absorption only lower it), measured here from the light's
    // own sampling. Projection aims every path at a target, so the ratio is ≈ 1 / p_aim; at
    // least half of it is required (paths aimed at a bounding cone that miss the object or are
    // absorbed on it cost the rest). Measured: 7.1% → 90.4% (12.8×), p_aim ≈ 0.08.
    let desc = bundled("cornell-spheres.json", 16);
    let s = scene(&desc);
    let targets = Projection::new(&s).unwrap().targets;
    let n = 200_000u64;
    let aimed = (0..n)
        .filter(|&i| {
            let mut rng = Rng::new(21, Domain::CausticPhotons, i, 0);
            let Some((li, _, _)) = s.light_distr.sample(rng.f32()) else {
                return false;
            };
            s.lights[li]
                .sample_le(&mut rng, &s.bvh.prims)
                .is_some_and(|e| targets.iter().any(|t| hits(t, &e)))
        })
        .count();
    let p_aim = aimed as f64 / n as f64;
    let se_aim = (p_aim * (1.0 - p_aim) / n as f64).sqrt();
    let (yield_full, yield_proj) = (full[0].0, proj[0].0);
    assert!(
        yield_full <= p_aim + 4.0 * se_aim,
        "full-emission yield {yield_full:.4} above the aimed share {p_aim:.4}"
    );
    assert!(
        yield_proj / yield_full > 0.5 / p_aim,
        "yield {yield_full:.4} → {yield_proj:.4}, aimed share {p_aim:.4}"
    );
    // The same flux within 4σ of the two maps' Monte Carlo errors.
    let ((f, se_f), (p, se_p)) = (full[0].1, proj[0].1);
    assert!(
        (f - p).abs() <= 4.0 * se_f.hypot(se_p),
        "caustic map flux {f} ± {se_f} vs {p} ± {se_p}"
    );
    // Against Mitsuba's caustic term (independent): not worse with projection, beyond 4σ of
    // the two means of 4 maps each (the spread across seeds gives each mean's error).
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cornell-spheres");
    let (_, _, reference) = read_exr(&data.join("mitsuba-128.caustic.exr")).unwrap();
    let errors = |r: &[(f64, (f64, f64), Vec<Rgb>)]| -> Vec<f64> {
        r.iter().map(|(_, _, img)| rmse(img, &reference)).collect()
    };
    let ((e_full, se_full), (e_proj, se_proj)) = (mean_se(&errors(&full)), mean_se(&errors(&proj)));
    assert!(
        e_proj <= e_full + 4.0 * se_full.hypot(se_proj),
        "caustic RMSE {e_full:.5} ± {se_full:.5} without projection, {e_proj:.5} ± {se_proj:.5} with"
    );
    eprintln!("yield {yield_full:.4} → {yield_proj:.4} (aimed {p_aim:.4}); RMSE {e_full:.5} ± {se_full:.5} → {e_proj:.5} ± {se_proj:.5}");
}

/// Two lights of similar power, one a point light just above the mirror sphere: projected
/// photons pick lights by the power they aim at specular objects, not by power alone. The map
/// must carry the same flux as full emission, and the yield must still rise.
#[test]
fn projected_light_selection_keeps_the_caustic_flux() {
    let mut desc = bundled("cornell-spheres.json", 16);
    desc.lights
        .push(photonfarm_core::scene::format::LightDesc::Point {
            position: glam::Vec3::new(-0.42, -0.23, -0.35),
            intensity: glam::Vec3::splat(0.5),
        });
    let s = scene(&desc);
    let pm = Projection::new(&s).unwrap();
    // Selection differs from power: the point light gets a larger share than its power's.
    let point = s
        .lights
        .iter()
        .position(|l| matches!(l, Light::Point { .. }))
        .unwrap();
    assert!(pm.light_distr.pmf(point) > 1.5 * s.light_distr.pmf(point));
    let budget = 40_000;
    let (full, full_stats) = shoot(&s, MapKind::Caustic, Emission::Full, budget, 9, u32::MAX);
    let (proj, proj_stats) = shoot(
        &s,
        MapKind::Caustic,
        Emission::Projected,
        budget,
        9,
        u32::MAX,
    );
    let (f, se_f) = total_flux(&full, full_stats.emitted);
    let (p, se_p) = total_flux(&proj, proj_stats.emitted);
    assert!(
        (f - p).abs() <= 4.0 * se_f.hypot(se_p),
        "caustic flux {f} ± {se_f} vs {p} ± {se_p}"
    );
    assert!(proj_stats.yield_fraction() > 5.0 * full_stats.yield_fraction());
}
