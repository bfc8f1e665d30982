//! Materials: index-1 and high-index glass, furnace spheres, directional albedo.

use super::*;

// ---- Materials ----

pub(super) fn sphere_room(material: &str) -> SceneDesc {
    let mut d = small_cornell(16);
    d.materials
        .insert("test".into(), serde_json::from_str(material).unwrap());
    for o in &mut d.objects {
        if o.material == "glass" || o.material == "mirror" {
            o.material = "test".into();
        }
    }
    d
}

#[test]
fn ior_1_glass_is_invisible() {
    // Index-1 glass bends nothing; the shadow its shadow rays still cast (they stop at any
    // primitive) is filled by the caustic map, whose photons pass straight through.
    let mut glass = sphere_room(r#"{ "dielectric": { "ior": 1.0 } }"#);
    let mut empty = small_cornell(16);
    empty
        .objects
        .retain(|o| o.material != "glass" && o.material != "mirror");
    glass.render.spp = 256;
    empty.render.spp = 256;
    let reseed = |d: &SceneDesc| {
        let mut d = d.clone();
        d.render.seed = 1;
        d
    };
    // Clamped to [0, 1]: the light's own edge pixels (radiance ≫ 1) would dominate.
    let (g0, g1) = (run(&glass, true).px, run(&reseed(&glass), true).px);
    let (e0, e1) = (run(&empty, true).px, run(&reseed(&empty), true).px);
    // Seed-to-seed RMSE is √2 σ of one image; if glass is invisible, glass − empty has
    // variance σ_g² + σ_e² at most (less where they share random numbers). The RMSE of
    // 768 values is itself uncertain by ~2.5%: 1.2 leaves 4σ of that and the caustic
    // estimate's blur at the shadow's edge.
    let (ng, ne) = (rmse_clamped(&g0, &g1), rmse_clamped(&e0, &e1));
    let bound = 1.2 * ((ng * ng + ne * ne) / 2.0).sqrt();
    let e = rmse_clamped(&g0, &e0);
    let shadowed = rmse_clamped(&run(&glass, false).px, &run(&empty, false).px);
    eprintln!("ior 1: rmse {e:.5}, bound {bound:.5}, without the caustic map {shadowed:.5}");
    assert!(e < bound, "ior 1: rmse {e:.5} > {bound:.5}");
    assert!(
        shadowed > 2.0 * bound,
        "the shadow must show without the caustic map"
    );
}

#[test]
fn ior_3_glass() {
    // Index 3 reflects a quarter of the light head-on and traps much of the rest for several
    // bounces; in a uniform emitter of radiance 1 a lossless sphere is still invisible
    // (exactly 1 at zero variance: every path splits by Fresnel with weight 1, the η² in and
    // out cancel), and in the room it focuses a caustic.
    let mut d = furnace_sphere(r#"{ "dielectric": { "ior": 3.0 } }"#, 4);
    d.render.max_depth = 64;
    for p in &run(&d, true).px {
        assert!((p.x - 1.0).abs() < 1e-4, "ior 3 in a furnace: {p} vs 1");
    }
    let out = run(&sphere_room(r#"{ "dielectric": { "ior": 3.0 } }"#), true);
    assert!(!out.maps.unwrap().caustic.is_empty());
}

#[test]
fn total_internal_reflection_loop_terminates() {
    // A point light inside a glass slab: most photons are trapped by TIR and must still end.
    let d = room_with(
        r#"{ "point": { "position": [0, -0.5, 0], "intensity": [1, 1, 1] } }"#,
        r#", { "shape": { "box": { "min": [-0.8, -0.55, -0.8], "max": [0.8, -0.45, 0.8] } }, "material": "glass" }"#,
    );
    let mut d = d;
    d.materials.insert(
        "glass".into(),
        serde_json::from_str(r#"{ "dielectric": { "ior": 2.4 } }"#).unwrap(),
    );
    pm(&mut d).caustic_photons = 5000;
    let t = std::time::Instant::now();
    let out = run(&d, true);
    assert!(t.elapsed().as_secs() < 60);
    // Energy: the caustic map holds the light that left the slab (every wall is diffuse), at
    // most the light's power Φ = 4π I and at least the part of the direct escape cones that
    // Fresnel lets through: 1 − cos θc = 1 − √(1 − 1/2.4²) = 0.091 of Φ, × (1 − R) ≥ 0.8. A
    // walk that gained energy in the loop, or lost the escaping light, fails.
    let maps = out.maps.unwrap();
    let phi = 4.0 * std::f64::consts::PI;
    let stored: f64 = maps.caustic.photons.iter().map(|p| p.flux().x as f64).sum();
    assert!(
        (0.07 * phi..=1.02 * phi).contains(&stored),
        "caustic flux {stored:.4} vs the light's power {phi:.4}"
    );
}

/// A sphere of `material` (radius 0.3) inside a uniform two-sided emitter of radiance 1 and
/// albedo 0, seen head-on through a 0.5° view: the image is the directional albedo a(n).
pub(super) fn furnace_sphere(material: &str, spp: u32) -> SceneDesc {
    desc(&format!(
        r#"{{
      "camera": {{ "eye": [0, 0, 1.5], "target": [0, 0, 0], "fov_deg": 0.5, "width": 4, "height": 4 }},
      "render": {{ "spp": {spp}, "integrator": {{ "pm": {{ "photons": 2000, "caustic_photons": 2000, "gather_rays": 2 }} }} }},
      "materials": {{ "m": {material}, "black": {{ "diffuse": {{ "albedo": [0, 0, 0] }} }} }},
      "objects": [ {{ "shape": {{ "sphere": {{ "radius": 0.3 }} }}, "material": "m" }},
                   {{ "shape": {{ "sphere": {{ "radius": 3 }} }}, "material": "black", "emission": [1, 1, 1], "two_sided": true }} ]
    }}"#
    ))
}

/// ∫ f(n, wi) cos θi dωi by stratified quadrature over the hemisphere.
pub(super) fn directional_albedo(f: impl Fn(Vec3) -> f32) -> f64 {
    let k = 1500;
    let mut sum = 0.0f64;
    for i in 0..k {
        for j in 0..k {
            let u = glam::Vec2::new((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
            let wi = sample_uniform_sphere(u);
            if wi.z > 0.0 {
                sum += (f(wi) * wi.z) as f64;
            }
        }
    }
    sum * 4.0 * PI as f64 / (k * k) as f64
}

#[test]
fn glossy_roughness_0_and_1() {
    use photonfarm_core::materials::{
        fresnel_dielectric, Conductor, Material, Plastic, TransportMode,
    };
    let n = Vec3::Z;
    let plastic = |alpha: f32| {
        Material::Plastic(Plastic {
            diffuse: Rgb::splat(0.5),
            specular: Rgb::ONE,
            ior: 1.5,
            alpha,
        })
    };
    // Roughness 0 is clamped to α = 1e-3, a lobe too narrow for quadrature: its specular
    // albedo is F(1) · G ≈ F(1) (G = 1 − O(α²)); the diffuse part is smooth.
    let f0 = ((1.5f64 - 1.0) / 2.5).powi(2);
    let plastic_diffuse = directional_albedo(|wi| {
        0.5 / PI * (1.0 - fresnel_dielectric(1.0, 1.5)) * (1.0 - fresnel_dielectric(wi.z, 1.5))
    });
    let cases = [
        (
            r#"{ "conductor": { "f0": [1, 1, 1], "roughness": 0 } }"#.to_string(),
            1.0,
        ),
        (
            r#"{ "conductor": { "f0": [1, 1, 1], "roughness": 1 } }"#.to_string(),
            directional_albedo(|wi| {
                Material::Conductor(Conductor {
                    f0: Rgb::ONE,
                    alpha: 1.0,
                    alpha_v: 1.0,
                    eta_k: None,
                    distribution: Default::default(),
                })
                .eval(n, wi, TransportMode::Radiance)
                .x
            }),
        ),
        (
            r#"{ "plastic": { "diffuse": [0.5, 0.5, 0.5], "roughness": 0 } }"#.to_string(),
            f0 + plastic_diffuse,
        ),
        (
            r#"{ "plastic": { "diffuse": [0.5, 0.5, 0.5], "roughness": 1 } }"#.to_string(),
            directional_albedo(|wi| plastic(1.0).eval(n, wi, TransportMode::Radiance).x),
        ),
    ];
    for (m, expect) in cases {
        let out = run(&furnace_sphere(&m, 256), true);
        let px: Vec<f64> = out.px.iter().map(|p| p.x as f64).collect();
        let got = px.iter().sum::<f64>() / px.len() as f64;
        // 4σ of the mean of 16 pixels, from their spread, plus 1e-3 for the quadrature and
        // the O(α²) of the clamped lobe.
        let var = px.iter().map(|v| (v - got).powi(2)).sum::<f64>() / (px.len() - 1) as f64;
        let tol = 4.0 * (var / px.len() as f64).sqrt() + 1e-3;
        assert!(
            (got - expect).abs() < tol,
            "{m}: {got} vs {expect} (tol {tol:.4})"
        );
    }
}

#[test]
fn albedo_1_furnace_does_not_blow_up() {
    // Closed white room, albedo 1: Russian roulette never ends a path, the bounce cap does;
    // every stored photon still carries exactly Φ / emitted (no flux growth along a path).
    let mut d = room_with(
        r#"{ "point": { "position": [0, 0, 0], "intensity": [1, 1, 1] } }"#,
        "",
    );
    d.materials.insert(
        "w".into(),
        serde_json::from_str(r#"{ "diffuse": { "albedo": [1, 1, 1] } }"#).unwrap(),
    );
    pm(&mut d).photons = 20_000;
    let s = scene(&d);
    let ps = PhotonSettings::from_desc(&pm(&mut d), &s);
    let t = std::time::Instant::now();
    let pass = shoot_maps(&s, &ps, 0, d.render.max_depth);
    assert!(
        t.elapsed().as_secs() < 30,
        "photon pass did not terminate promptly"
    );
    // The budget is met with whole paths: at most one path (≤ 4096 bounces) over it.
    assert!(
        (20_000..20_000 + 4096).contains(&pass.global.len()),
        "{}",
        pass.global.len()
    );
    let expect = 4.0 * PI / pass.global_stats.emitted as f32;
    for p in &pass.global {
        assert!(
            (p.flux().x - expect).abs() <= expect / 128.0,
            "{} vs {expect}",
            p.flux().x
        );
    }
    let out = run(&d, true);
    assert!(max_mean(&out.px) > 0.0);
}

#[test]
fn albedo_0_reflects_nothing() {
    let mut d = room_with(
        r#"{ "point": { "position": [0, 0, 0], "intensity": [1, 1, 1] } }"#,
        "",
    );
    d.materials.insert(
        "w".into(),
        serde_json::from_str(r#"{ "diffuse": { "albedo": [0, 0, 0] } }"#).unwrap(),
    );
    let out = run(&d, true);
    assert_eq!(max_mean(&out.px), 0.0);
}
