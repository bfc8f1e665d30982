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
    // The caustic map's flux on the floor under the glass sphere (x 0.42, z 0.25, radius 0.35,
    // resting on the floor) against the ball lens integrated directly. About 22k photons of
    // equal flux land in the disk: 4σ of their count is 2.7%. The map also holds the few paths
    // by way of the mirror sphere, which the integral omits (measured together: +0.5%).
    const RD: f64 = 0.2;
    const TOLERANCE: f64 = 0.03;
    let origin = s.world_origin.as_vec3();
    let under: Vec<_> = pass
        .caustic
        .iter()
        .filter(|p| {
            let q = p.position() + origin;
            q.y < -0.99
                && (Vec3::new(q.x, 0.0, q.z) - Vec3::new(0.42, 0.0, 0.25)).length() < RD as f32
        })
        .collect();
    let stored: f64 = under.iter().map(|p| p.flux().x as f64).sum();
    let truth = ball_lens_flux_in_disk(RD);
    eprintln!(
        "caustic flux under the glass sphere: map {stored:.5} ({} photons), ball lens {truth:.5}",
        under.len()
    );
    assert!(
        (stored / truth - 1.0).abs() < TOLERANCE,
        "caustic flux under the glass sphere: map {stored:.5} vs the ball lens's {truth:.5}"
    );
}

/// The flux through the glass sphere of cornell-spheres that lands on the floor within `rd` of
/// the sphere's foot, by direct integration, as the caustic map should hold it: lamp points on a
/// grid, directions stratified over the cone the sphere subtends from each (every one hits it),
/// each ray split at every interface by Fresnel's equations (reflected rays leave; refracted
/// ones cross, exit or reflect inside up to 16 times), the leaving rays intersected with the
/// floor. Independent of the renderer: Snell's and Fresnel's laws and a ray–sphere
/// intersection written out here, in f64.
fn ball_lens_flux_in_disk(rd: f64) -> f64 {
    use glam::DVec3;
    let (c, r, n_glass) = (DVec3::new(0.42, -0.65, 0.25), 0.35f64, 1.5f64);
    let foot = DVec3::new(0.42, -1.0, 0.25);
    let (x0, x1, z0, z1, y_lamp, le) = (-0.23, 0.23, -0.18, 0.2, 0.99, 18.387f64);
    let fresnel = |cos_i: f64, n_i: f64, n_t: f64| -> f64 {
        let sin_t = n_i / n_t * (1.0 - cos_i * cos_i).max(0.0).sqrt();
        if sin_t >= 1.0 {
            return 1.0;
        }
        let cos_t = (1.0 - sin_t * sin_t).sqrt();
        let rs = (n_i * cos_i - n_t * cos_t) / (n_i * cos_i + n_t * cos_t);
        let rp = (n_t * cos_i - n_i * cos_t) / (n_t * cos_i + n_i * cos_t);
        0.5 * (rs * rs + rp * rp)
    };
    // Direction d refracted through the surface of normal n (n · d < 0) from index n_i to n_t.
    let refract = |d: DVec3, n: DVec3, n_i: f64, n_t: f64| -> DVec3 {
        let eta = n_i / n_t;
        let cos_i = -n.dot(d);
        let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
        (eta * d + (eta * cos_i - k.sqrt()) * n).normalize()
    };
    let reflect = |d: DVec3, n: DVec3| d - 2.0 * d.dot(n) * n;
    // Flux `w` leaving the sphere along `d` from `o`: counted where it meets the floor in the disk.
    let floor = |o: DVec3, d: DVec3, w: f64| -> f64 {
        if d.y >= 0.0 {
            return 0.0;
        }
        let p = o + d * ((-1.0 - o.y) / d.y);
        if (p - foot).length() < rd {
            w
        } else {
            0.0
        }
    };
    // The far intersection of a ray from inside the sphere.
    let exit = |o: DVec3, d: DVec3| -> DVec3 {
        let oc = o - c;
        let b = oc.dot(d);
        let disc = b * b - (oc.length_squared() - r * r);
        o + d * (-b + disc.max(0.0).sqrt())
    };
    let (n_pts, n_dir) = (24, 96);
    let area = (x1 - x0) * (z1 - z0);
    let mut total = 0.0;
    for i in 0..n_pts {
        for j in 0..n_pts {
            let p = DVec3::new(
                x0 + (x1 - x0) * (i as f64 + 0.5) / n_pts as f64,
                y_lamp,
                z0 + (z1 - z0) * (j as f64 + 0.5) / n_pts as f64,
            );
            let to_c = c - p;
            let dist = to_c.length();
            let axis = to_c / dist;
            let cos_a = (1.0 - (r / dist).powi(2)).sqrt();
            let omega = 2.0 * std::f64::consts::PI * (1.0 - cos_a);
            let (t1, t2) = {
                let t1 = if axis.x.abs() < 0.9 {
                    DVec3::X
                } else {
                    DVec3::Z
                };
                let t1 = axis.cross(t1).normalize();
                (t1, axis.cross(t1))
            };
            for u in 0..n_dir {
                for v in 0..n_dir {
                    let cos_t = 1.0 - (u as f64 + 0.5) / n_dir as f64 * (1.0 - cos_a);
                    let sin_t = (1.0 - cos_t * cos_t).sqrt();
                    let phi = 2.0 * std::f64::consts::PI * (v as f64 + 0.5) / n_dir as f64;
                    let d = (axis * cos_t + t1 * sin_t * phi.cos() + t2 * sin_t * phi.sin())
                        .normalize();
                    // The lamp faces down: dΦ = Le cos θ dω dA.
                    let w = le * (-d.y) * omega / (n_dir * n_dir) as f64 * area
                        / (n_pts * n_pts) as f64;
                    // Entry: the near intersection.
                    let oc = p - c;
                    let b = oc.dot(d);
                    let disc = b * b - (oc.length_squared() - r * r);
                    if disc < 0.0 {
                        continue;
                    }
                    let hit = p + d * (-b - disc.sqrt());
                    let n = (hit - c) / r;
                    let f = fresnel(-n.dot(d), 1.0, n_glass);
                    total += floor(hit, reflect(d, n), w * f);
                    let (mut o, mut dir, mut wi) =
                        (hit, refract(d, n, 1.0, n_glass), w * (1.0 - f));
                    for _ in 0..16 {
                        let q = exit(o, dir);
                        let n_in = -(q - c) / r;
                        let f = fresnel(-n_in.dot(dir), n_glass, 1.0);
                        if f < 1.0 {
                            total += floor(q, refract(dir, n_in, n_glass, 1.0), wi * (1.0 - f));
                        }
                        o = q;
                        dir = reflect(dir, n_in);
                        wi *= f;
                    }
                }
            }
        }
    }
    total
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
            ic_budget_seconds: None,
            light_budget_seconds: None,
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

/// A budgeted light pass (`PhotonSettings::light_budget_seconds`) records the global photons
/// it gave the map, and the unbudgeted pass with that count shoots the same map bit for bit
/// (what makes a `--time` render repeatable from its recorded settings). A budget nothing fits
/// keeps the probe's map (a sixteenth of the photons asked for, at least 20k); an ample one
/// stops at the photons asked for and says what it predicted.
#[test]
fn a_budgeted_light_pass_is_repeated_by_its_recorded_photons() {
    use photonfarm_core::integrators::pm::{PmReport, PmSettings};
    let mut desc = bundled("cornell-box.json", 16);
    pm(&mut desc).photons = 480_000;
    pm(&mut desc).irradiance_cache = photonfarm_core::scene::format::Toggle::Off;
    let s = scene(&desc);
    let run = |budget: Option<f32>, photons: Option<usize>| {
        let mut st = settings(&desc, &s);
        st.update_integrator::<PmSettings>(|pm| {
            pm.photons.light_budget_seconds = budget;
            if let Some(n) = photons {
                pm.photons.global_photons = n;
            }
        });
        let (prepared, report) = photonfarm_core::integrators::prepare(&s, &st, 0);
        let pm = prepared.settings.integrator_as::<PmSettings>().unwrap();
        assert_eq!(pm.photons.light_budget_seconds, None, "the budget is spent");
        let map: Vec<u8> = bytemuck::cast_slice(&pm_data(&prepared).global).to_vec();
        let budget = report.get::<PmReport>().unwrap().light_budget.clone();
        (pm.photons.global_photons, map, budget)
    };
    let (tiny, tiny_map, tiny_report) = run(Some(1e-9), None);
    assert_eq!(tiny, 30_000, "no budget fits more than the probe");
    let tiny_report = tiny_report.expect("a budget report");
    assert_eq!(
        (tiny_report.probe_photons, tiny_report.most_photons),
        (30_000, 480_000)
    );
    assert_eq!(tiny_map, run(None, Some(30_000)).1);
    let (ample, ample_map, ample_report) = run(Some(1e6), None);
    assert_eq!(
        ample, 480_000,
        "an ample budget stops at the photons asked for"
    );
    assert_eq!(ample_map, run(None, Some(480_000)).1);
    assert!(ample_report.unwrap().predicted_seconds > 0.0);
    assert!(ample_map.len() > tiny_map.len());
    assert!(run(None, None).2.is_none(), "no budget, no report");
}
