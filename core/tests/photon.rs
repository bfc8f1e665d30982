//! Photon mapping against independent truth: an analytic furnace, energy
//! conservation of the photon pass, and an independent renderer's Cornell box.

mod common;
use common::*;
use glam::Vec3;
use photonfarm_core::image_io::{mean, read_exr, rmse_clamped};
use photonfarm_core::integrators::pm::PmData;
use photonfarm_core::integrators::Prepared;
use photonfarm_core::photon::{shoot_maps, PhotonMaps, PhotonSettings};
use photonfarm_core::scene::format::SceneDesc;
use photonfarm_core::scene::parse;
use photonfarm_core::Rgb;
use std::path::Path;

/// The pipeline's render and the data it prepared.
fn photon_render(d: &SceneDesc, spp: u32) -> (Vec<Rgb>, Prepared) {
    let (out, prepared, _) = render_pipeline(d, spp);
    (out.film.pixels(), prepared)
}

fn pm_data(p: &Prepared) -> &PmData {
    let Some(d) = p.data_as::<photonfarm_core::integrators::pm::PmData>() else {
        panic!("not pm data")
    };
    d
}

fn maps(p: &Prepared) -> &PhotonMaps {
    pm_data(p).maps.as_ref().expect("photon maps")
}

/// Inside a closed sphere that emits Le on both sides and reflects with albedo ρ,
/// radiance is Le / (1 − ρ) everywhere.
fn furnace(rho: f32) -> SceneDesc {
    let src = format!(
        r#"{{
      "camera": {{ "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 8, "height": 8 }},
      "render": {{ "max_depth": 64, "integrator": {{ "pm": {{ "photons": 60000, "caustic_photons": 0, "gather_rays": 16, "global_k": 80 }} }} }},
      "materials": {{ "m": {{ "diffuse": {{ "albedo": [{rho}, {rho}, {rho}] }} }} }},
      "objects": [ {{ "shape": {{ "sphere": {{ "radius": 1 }} }}, "material": "m", "emission": [1, 1, 1], "two_sided": true }} ]
    }}"#
    );
    parse(&src, "furnace").unwrap()
}

#[test]
fn furnace_matches_analytic_radiance() {
    for rho in [0.3f32, 0.5, 0.8] {
        let (img, _) = photon_render(&furnace(rho), 4);
        let expect = 1.0 / (1.0 - rho);
        let got = mean(&img);
        let err = (got - glam::DVec3::splat(expect as f64))
            .abs()
            .max_element()
            / expect as f64;
        assert!(
            err < 0.03,
            "ρ={rho}: got {got}, expected {expect} (rel err {err:.4})"
        );
        assert!(img.iter().all(|p| p.is_finite() && p.min_element() >= 0.0));
    }
}

#[test]
fn stored_flux_matches_geometric_series() {
    // Inward power Φ = π A Le (half of the two-sided emitter); every bounce stores ρ^n Φ.
    for rho in [0.3f32, 0.8] {
        let d = furnace(rho);
        let s = scene(&d);
        let mut ps = PhotonSettings::from_desc(&pm(&mut d.clone()), &s);
        ps.global_photons = 100_000;
        let pass = shoot_maps(&s, &ps, 1, u32::MAX);
        let sum: Rgb = pass.global.iter().map(|p| p.flux()).sum();
        let phi_in = std::f32::consts::PI * 4.0 * std::f32::consts::PI * 1.0;
        let expect = phi_in / (1.0 - rho);
        let err = (sum.x - expect).abs() / expect;
        assert!(
            err < 0.02,
            "ρ={rho}: stored {sum}, expected {expect} ({err:.4})"
        );
        // Whole paths are kept, so the budget may be exceeded by one path's photons.
        assert!(
            (100_000..100_100).contains(&pass.global.len()),
            "{}",
            pass.global.len()
        );
    }
}

/// `max_depth` bounds photon paths: under max_depth D a global photon has at most D − 1
/// segments (it is first used two segments from the eye), and each depth n stores ρ^(n−1) Φ,
/// the terms of the truncated series.
#[test]
fn photon_depths_follow_the_truncated_geometric_series() {
    let rho = 0.8f32;
    let d = furnace(rho);
    let s = scene(&d);
    let mut ps = PhotonSettings::from_desc(&pm(&mut d.clone()), &s);
    ps.global_photons = 100_000;
    let max_depth = 4;
    let pass = shoot_maps(&s, &ps, 1, max_depth);
    let phi_in = std::f32::consts::PI * 4.0 * std::f32::consts::PI * 1.0;
    let mut by_depth = [0f32; 8];
    for p in &pass.global {
        by_depth[p.depth() as usize] += p.flux().x;
    }
    assert_eq!(by_depth[0], 0.0);
    for (n, &sum) in by_depth.iter().enumerate().skip(1) {
        let expect = if n < max_depth as usize {
            phi_in * rho.powi(n as i32 - 1)
        } else {
            0.0
        };
        assert!(
            (sum - expect).abs() <= 0.03 * phi_in,
            "depth {n}: stored {sum}, expected {expect}"
        );
    }
}

#[test]
fn cornell_box_matches_independent_reference() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cornell-box");
    let (w, h, reference) = read_exr(&dir.join("mitsuba-path-64.exr")).unwrap();
    assert_eq!((w, h), (64, 64));
    let mut desc = bundled("cornell-box.json", 64);
    pm(&mut desc).photons = 100_000;
    pm(&mut desc).gather_rays = 8;
    let (img, prepared) = photon_render(&desc, 16);
    // The analysis turns the caustic map off: the box has no specular surface.
    assert!(pm_data(&prepared).caustic.is_empty());
    let m = mean(&img);
    let r = mean(&reference);
    let rel = ((m - r).abs() / r).max_element();
    let e = rmse_clamped(&img, &reference);
    eprintln!("cornell 64²: mean {m} vs {r} (rel {rel:.4}), clamped rmse {e:.4}");
    // Mean within 2% per channel: the indirect term is a quarter of the image and its photon-map
    // bias at 100k photons is −3…−4% (docs/ACCURACY.md), ≈ −1% of the total; the reference's
    // noise on the mean is 0.0025/64 per channel, ours at 16 spp below 0.1%.
    assert!(rel < 0.02, "mean {m} vs reference {r}");
    // Per pixel and per block the comparison is core/tests/reference.rs's, with tolerances from
    // both sides' noise; the RMSE is printed here, not bounded by a number without a derivation.
    // Direct light alone is far off: the test would catch missing indirect light.
    let direct = render(&desc, 16);
    assert!(((mean(&direct) - r).abs() / r).max_element() > 0.2);
}

#[test]
fn photon_maps_and_images_are_identical_for_any_thread_count() {
    let mut desc = bundled("cornell-spheres.json", 24);
    pm(&mut desc).photons = 20_000;
    pm(&mut desc).caustic_photons = 10_000;
    let (a, pa) = pool(1).install(|| photon_render(&desc, 2));
    let (b, pb) = pool(3).install(|| photon_render(&desc, 2));
    let (ma, mb) = (maps(&pa), maps(&pb));
    assert_eq!(pa.to_bytes(), pb.to_bytes());
    assert_eq!(ma.global.photons, mb.global.photons);
    assert_eq!(ma.caustic.photons, mb.caustic.photons);
    assert_eq!(ma.precomputed.photons, mb.precomputed.photons);
    assert_eq!(a, b);
    assert!(!ma.caustic.is_empty());
}

#[test]
fn glass_sphere_focuses_a_caustic() {
    let mut desc = bundled("cornell-spheres.json", 32);
    pm(&mut desc).caustic_photons = 50_000;
    let s = scene(&desc);
    let mut ps = PhotonSettings::from_desc(&pm(&mut desc), &s);
    ps.global_photons = 0;
    photonfarm_core::effects::analyze(&s, &mut ps, 8, desc.render.effects);
    assert_eq!(ps.caustic_photons, 50_000);
    let pass = shoot_maps(&s, &ps, 0, desc.render.max_depth);
    // Caustic photons concentrate under the glass sphere (x ≈ 0.42, z ≈ 0.25 on the floor).
    let origin = s.world_origin.as_vec3();
    let under = pass
        .caustic
        .iter()
        .filter(|p| {
            let q = p.position() + origin;
            q.y < -0.99 && (Vec3::new(q.x, 0.0, q.z) - Vec3::new(0.42, 0.0, 0.25)).length() < 0.2
        })
        .count();
    let floor_share = 0.04f32 * std::f32::consts::PI / 4.0; // the disk's share of the floor area
    let frac = under as f32 / pass.caustic.len() as f32;
    assert!(
        frac > 10.0 * floor_share,
        "only {frac:.3} of caustic photons under the glass sphere"
    );
}

/// Uniform photons of equal flux on a unit square: irradiance is exactly 1 everywhere. The
/// k-nearest estimate Σ Φ / (π r_k²) over all k photons overestimates it by k/(k−1), because
/// the k-th photon sits on the disk's edge; the estimator must not.
#[test]
fn k_nearest_irradiance_is_unbiased_on_uniform_photons() {
    let n = 200_000u64;
    let mut rng =
        photonfarm_core::rng::Rng::new(3, photonfarm_core::rng::Domain::GlobalPhotons, 0, 0);
    let photons: Vec<_> = (0..n)
        .map(|_| {
            let u = rng.vec2();
            photonfarm_core::photon::record::Photon::new(
                Vec3::new(u.x, u.y, 0.0),
                Vec3::Z,
                Vec3::splat(1.0 / n as f32),
                Vec3::Z,
            )
            .unwrap()
        })
        .collect();
    for k in [8usize, 50] {
        let settings = PhotonSettings {
            global_photons: n as usize,
            caustic_photons: 0,
            global_k: k,
            caustic_k: k,
            global_radius: 1.0,
            caustic_radius: 1.0,
            gather_rays: 0,
            precomputed_radiance: false,
            gather_specular_bounces: 2,
            caustic_projection: false,
            ic: Default::default(),
            choose_caustic_k: false,
            subsurface_points: 0,
            subsurface_error: 0.0,
        };
        let maps = PhotonMaps::build(photons.clone(), Vec::new(), settings, 8);
        let queries = 4000;
        let mut sum = 0.0f64;
        for i in 0..queries {
            let mut q =
                photonfarm_core::rng::Rng::new(4, photonfarm_core::rng::Domain::Camera, i, 0);
            let u = q.vec2() * 0.6 + glam::Vec2::splat(0.2);
            sum += maps.irradiance(Vec3::new(u.x, u.y, 0.0), Vec3::Z).x as f64;
        }
        let mean = sum / queries as f64;
        // One estimate's relative noise is ~1/√(k−1); 4000 queries bring the mean's to < 0.6% at k = 8.
        let tol = 4.0 / ((k as f64 - 1.0) * queries as f64).sqrt();
        assert!(
            (mean - 1.0).abs() < tol,
            "k = {k}: mean irradiance {mean:.4}, expected 1 ± {tol:.4} (k/(k−1) = {:.4})",
            k as f64 / (k as f64 - 1.0)
        );
    }
}
