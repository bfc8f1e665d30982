//! Photon maps and the camera: map extremes, fields of view, lenses.

use super::*;

// ---- Photon maps ----

pub(super) fn photons_at(points: &[Vec3], flux: f32) -> Vec<Photon> {
    points
        .iter()
        .map(|&p| Photon::new(p, Vec3::Y, Vec3::splat(flux), Vec3::Y).unwrap())
        .collect()
}

pub(super) fn maps_of(global: Vec<Photon>, radius: f32) -> PhotonMaps {
    let ps = PhotonSettings {
        global_photons: 0,
        caustic_photons: 0,
        global_k: 50,
        caustic_k: 50,
        global_radius: radius,
        caustic_radius: radius,
        gather_rays: 4,
        precomputed_radiance: true,
        gather_specular_bounces: 2,
        caustic_projection: false,
        ic: Default::default(),
        choose_caustic_k: false,
        ic_budget_seconds: None,
        light_budget_seconds: None,
        subsurface_points: 0,
        subsurface_error: 0.0,
    };
    PhotonMaps::build(global, Vec::new(), ps, 8)
}

#[test]
fn all_photons_at_one_point() {
    let m = maps_of(photons_at(&[Vec3::ZERO; 1000], 0.5), 0.1);
    // k = 50 photons all at distance 0: r is 0, the estimate must be 0, not NaN or Inf.
    let e = m.irradiance(Vec3::ZERO, Vec3::Y);
    assert!(e.is_finite());
    let e = m.irradiance(Vec3::new(0.05, 0.0, 0.0), Vec3::Y);
    // 49: the 50th photon set the radius and is left out (k/(k−1) bias otherwise).
    let expect = 49.0 * 0.5 / (PI * 0.05 * 0.05);
    assert!((e.x - expect).abs() < 0.01 * expect, "{e} vs {expect}");
}

#[test]
fn k_larger_than_map_and_one_photon_map() {
    let m = maps_of(photons_at(&[Vec3::ZERO, Vec3::X * 0.01], 1.0), 0.1);
    // Fewer than k photons: the radius is the max radius.
    let e = m.irradiance(Vec3::ZERO, Vec3::Y);
    let expect = 2.0 / (PI * 0.01);
    assert!((e.x - expect).abs() < 0.01 * expect, "{e} vs {expect}");
    let one = maps_of(photons_at(&[Vec3::ZERO], 1.0), 0.1);
    assert!((one.irradiance(Vec3::ZERO, Vec3::Y).x - 1.0 / (PI * 0.01)).abs() < 0.5);
}

#[test]
fn empty_map_and_far_query() {
    let empty = maps_of(Vec::new(), 0.1);
    assert_eq!(empty.irradiance(Vec3::ZERO, Vec3::Y), Rgb::ZERO);
    let m = maps_of(photons_at(&[Vec3::ZERO], 1.0), 0.1);
    assert_eq!(m.irradiance(Vec3::splat(1e6), Vec3::Y), Rgb::ZERO);
}

#[test]
fn flux_at_rgbe_limits() {
    for flux in [1e-30f32, 1e30] {
        let pts: Vec<Vec3> = (0..100)
            .map(|i| Vec3::new(i as f32 * 1e-3, 0.0, 0.0))
            .collect();
        let m = maps_of(photons_at(&pts, flux), 1.0);
        let e = m.irradiance(Vec3::ZERO, Vec3::Y);
        assert!(e.is_finite() && e.x > 0.0, "flux {flux}: {e}");
        let r = 49e-3f32; // the 50th nearest is at 49 mm
        let expect = 49.0 * flux / (PI * r * r); // the 50th sets r and is left out
        assert!(
            ((e.x - expect) / expect).abs() < 0.02,
            "flux {flux}: {e} vs {expect}"
        );
    }
}

#[test]
fn zero_max_radius() {
    let m = maps_of(photons_at(&[Vec3::ZERO; 10], 1.0), 0.0);
    assert_eq!(m.irradiance(Vec3::ZERO, Vec3::Y), Rgb::ZERO);
    let tree = KdTree::build(photons_at(&[Vec3::ZERO; 10], 1.0));
    let mut out = Vec::new();
    tree.knn(Vec3::ZERO, 5, 0.0, &mut out);
    assert_eq!(
        out.len(),
        5,
        "photons exactly at the query are within radius 0"
    );
}

// ---- Camera ----

#[test]
fn camera_inside_an_object() {
    let mut d = small_cornell(12);
    d.camera.eye = Vec3::new(-0.42, -0.65, -0.35); // centre of the mirror sphere
    d.camera.target = Vec3::new(0.0, -0.65, -0.35);
    let out = run(&d, true);
    // From inside a reflector, every ray sees its black back side.
    assert_eq!(max_mean(&out.px), 0.0);
}

#[test]
fn camera_inside_glass_sphere() {
    // At the centre of a glass sphere in a uniform emitter every ray meets the surface
    // head-on; reflections keep weight 1 and the way out multiplies radiance by η², so the
    // image is exactly η² (radiance L/η² is invariant), at zero variance.
    let mut d = furnace_sphere(r#"{ "dielectric": { "ior": 1.5 } }"#, 4);
    d.camera.eye = Vec3::ZERO;
    d.camera.target = Vec3::new(0.3, 0.2, -1.0);
    d.camera.fov_deg = 90.0;
    d.camera.width = 8;
    d.camera.height = 8;
    d.render.max_depth = 32;
    let out = run(&d, true);
    for p in &out.px {
        assert!((p.x - 2.25).abs() < 1e-4, "{p} vs η² = 2.25");
    }
}

#[test]
fn glass_and_mirror_spheres_in_a_furnace() {
    // Seen from outside, glass in a uniform emitter is invisible (exactly 1: the η² in and
    // out cancel); a mirror of reflectance 0.7 shows 0.7.
    for (m, expect) in [
        (r#"{ "dielectric": { "ior": 1.5 } }"#, 1.0f32),
        (r#"{ "mirror": { "reflectance": [0.7, 0.7, 0.7] } }"#, 0.7),
    ] {
        let mut d = furnace_sphere(m, 4);
        d.render.max_depth = 32;
        let out = run(&d, true);
        for p in &out.px {
            assert!((p.x - expect).abs() < 1e-4, "{m}: {p} vs {expect}");
        }
    }
}

#[test]
fn fov_1_and_170_degrees() {
    // A headlight (point light at the eye) on a plane at distance 1: a ray θ off the axis
    // sees L = ρ/π · I cos³θ. Each pixel's expected value is that averaged over the pixel,
    // by quadrature through the camera's raster → direction map written out here.
    for fov in [1.0f32, 170.0] {
        let spp = 64;
        let mut d = desc(
            r#"{
          "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 12, "height": 12 },
          "render": { "spp": 64, "max_depth": 1 },
          "materials": { "w": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
          "objects": [ { "shape": { "quad": { "corners": [[-100, -100, -1], [100, -100, -1], [100, 100, -1], [-100, 100, -1]] } }, "material": "w" } ],
          "lights": [ { "point": { "position": [0, 0, 0], "intensity": [1, 1, 1] } } ]
        }"#,
        );
        d.camera.fov_deg = fov;
        let out = run(&d, false);
        let t = (fov.to_radians() * 0.5).tan() as f64;
        let q = 32;
        for y in 0..12 {
            for x in 0..12 {
                let (mut m, mut m2) = (0.0f64, 0.0f64);
                for i in 0..q {
                    for j in 0..q {
                        let sx = (2.0 * (x as f64 + (i as f64 + 0.5) / q as f64) / 12.0 - 1.0) * t;
                        let sy = (1.0 - 2.0 * (y as f64 + (j as f64 + 0.5) / q as f64) / 12.0) * t;
                        let cos = 1.0 / (1.0 + sx * sx + sy * sy).sqrt();
                        let l = 0.5 / std::f64::consts::PI * cos.powi(3);
                        m += l;
                        m2 += l * l;
                    }
                }
                let n = (q * q) as f64;
                let (m, var) = (m / n, (m2 / n - (m / n).powi(2)).max(0.0));
                // 4σ of a 64-sample mean of the jittered pixel, plus f32 rounding.
                let tol = 4.0 * (var / spp as f64).sqrt() + 1e-5 * m + 1e-7;
                let got = out.px[y * 12 + x].x as f64;
                assert!(
                    (got - m).abs() < tol,
                    "fov {fov} pixel ({x}, {y}): {got} vs {m} ± {tol}"
                );
            }
        }
    }
}

#[test]
fn resolution_1x1_and_1x4096() {
    for (w, h) in [(1, 1), (1, 4096)] {
        let mut d = small_cornell(1);
        d.camera.width = w;
        d.camera.height = h;
        d.render.spp = 1;
        let out = run(&d, true);
        assert_eq!(out.px.len(), (w * h) as usize);
        assert_eq!(out.stats.samples, (w * h) as u64);
    }
}
