//! Lights: tiny, huge, distant and degenerate emitters against analytic values.

use super::*;

// ---- Lights ----

#[test]
fn light_inside_closed_glass_sphere() {
    let mut d = small_cornell(16);
    d.objects
        .retain(|o| o.name.as_deref() != Some("light") && o.material != "glass");
    d.objects.push(
        serde_json::from_str(r#"{ "shape": { "sphere": { "center": [0, 0, 0], "radius": 0.3 } }, "material": "glass" }"#)
            .unwrap(),
    );
    d.lights.push(
        serde_json::from_str(r#"{ "point": { "position": [0, 0, 0], "intensity": [2, 2, 2] } }"#)
            .unwrap(),
    );
    let out = run(&d, true);
    let maps = out.maps.unwrap();
    // Every photon leaves through the glass: all light reaching diffuse surfaces first is caustic.
    assert!(
        maps.caustic.len() > 1000,
        "caustic photons: {}",
        maps.caustic.len()
    );
    assert!(max_mean(&out.px) > 0.0);
}

pub(super) fn room_with(light: &str, extra: &str) -> SceneDesc {
    desc(&format!(
        r#"{{
      "camera": {{ "eye": [0, 0, 0.9], "target": [0, 0, 0], "fov_deg": 90, "width": 12, "height": 12 }},
      "render": {{ "spp": 4, "integrator": {{ "pm": {{ "photons": 10000, "caustic_photons": 0, "gather_rays": 4 }} }} }},
      "materials": {{ "w": {{ "diffuse": {{ "albedo": [0.6, 0.6, 0.6] }} }}, "black": {{ "diffuse": {{ "albedo": [0, 0, 0] }} }} }},
      "objects": [ {{ "shape": {{ "box": {{}} }}, "material": "w", "transform": {{ "scale": [-1, 1, 1] }} }} {extra} ],
      "lights": [ {light} ]
    }}"#
    ))
}

/// Looks straight down at the floor's centre (0, −1, 0) with a 0.5° view, direct light only.
pub(super) fn look_at_floor_centre(d: &mut SceneDesc, spp: u32) {
    d.render.max_depth = 1;
    d.render.spp = spp;
    d.camera.eye = Vec3::new(0.0, 0.0, 0.0);
    d.camera.target = Vec3::new(0.0, -1.0, 0.0);
    d.camera.up = Vec3::Z;
    d.camera.fov_deg = 0.5;
    d.camera.width = 4;
    d.camera.height = 4;
}

#[test]
fn light_touching_a_wall() {
    // A 0.4 × 0.4 two-sided emitter 1e-7 below the ceiling.
    let extra = r#", { "shape": { "quad": { "corners": [[-0.2, 0.9999999, -0.2], [0.2, 0.9999999, -0.2], [0.2, 0.9999999, 0.2], [-0.2, 0.9999999, 0.2]] } },
                      "material": "black", "emission": [10, 10, 10], "two_sided": true }"#;
    let mut d = room_with("", extra).clone_without_lights();
    let out = run(&d, true);
    assert!(max_mean(&out.px) > 0.0);
    // The floor below it (h = 2) gets E = π L F, with F the form factor of four 0.2 × 0.2
    // corner rectangles: F = 4/(2π) · 2 X/√(1+X²) atan(X/√(1+X²)), X = 0.1.
    look_at_floor_centre(&mut d, 256);
    let x = 0.1f64;
    let r = (1.0 + x * x).sqrt();
    let f = 4.0 / (2.0 * std::f64::consts::PI) * 2.0 * x / r * (x / r).atan();
    let expect = 0.6 / std::f64::consts::PI * std::f64::consts::PI * 10.0 * f;
    let got = mean(&run(&d, false).px).x;
    // Area sampling of a small square 2 away: cos²/d² varies by < 6% over it, so 4096
    // samples leave < 0.1% noise; the 1e-7 gap to the ceiling must not lose light.
    assert!((got - expect).abs() < 5e-3 * expect, "{got} vs {expect}");
}

#[test]
fn point_light_exactly_on_a_surface() {
    // On the one-sided ceiling: photons leaving upward meet its back and die, so exactly
    // half the power Φ = 4πI enters, and a closed room of albedo ρ stores Φ/2 · 1/(1 − ρ).
    let mut d = room_with(
        r#"{ "point": { "position": [0, 1, 0], "intensity": [3, 3, 3] } }"#,
        "",
    );
    pm(&mut d).photons = 40_000;
    let out = run(&d, true);
    let maps = out.maps.unwrap();
    let stored: f64 = maps.global.photons.iter().map(|p| p.flux().x as f64).sum();
    let rho = 0.6f64;
    let expect = 4.0 * std::f64::consts::PI * 3.0 / 2.0 / (1.0 - rho);
    // Per emitted path the stores are B·K: B ~ Bernoulli(1/2) (enters), K geometric with
    // mean 1/(1−ρ) and variance ρ/(1−ρ)², so the relative variance per path is 1 + 2ρ and
    // N ≈ stored · 2(1−ρ) paths were emitted: 4σ = 4 √((1 + 2ρ)/N) ≈ 3.3% here; a light
    // whose whole power entered would be off by 100%.
    let paths = maps.global.photons.len() as f64 * 2.0 * (1.0 - rho);
    let tol = 4.0 * ((1.0 + 2.0 * rho) / paths).sqrt();
    assert!(
        (stored / expect - 1.0).abs() < tol,
        "stored {stored} vs {expect} (tol {tol:.4})"
    );
    // The floor straight below: L = ρ/π · I / h², h = 2.
    look_at_floor_centre(&mut d, 16);
    let got = mean(&run(&d, false).px).x;
    let expect = rho / std::f64::consts::PI * 3.0 / 4.0;
    assert!((got - expect).abs() < 1e-3 * expect, "{got} vs {expect}");
}

#[test]
fn zero_power_light_renders_black_without_hanging() {
    let out = run(
        &room_with(
            r#"{ "point": { "position": [0, 0, 0], "intensity": [0, 0, 0] } }"#,
            "",
        ),
        true,
    );
    assert_eq!(max_mean(&out.px), 0.0);
    // No light has power: the analysis turns every photon pass off.
    assert!(out.maps.is_none());
}

#[test]
fn light_power_ratio_of_1e9() {
    let both = r#"{ "point": { "position": [0, 0.5, 0], "intensity": [1e4, 1e4, 1e4] } },
                  { "point": { "position": [0.5, 0, 0], "intensity": [1e-5, 1e-5, 1e-5] } }"#;
    let strong = r#"{ "point": { "position": [0, 0.5, 0], "intensity": [1e4, 1e4, 1e4] } }"#;
    let a = run(&room_with(both, ""), true);
    let b = run(&room_with(strong, ""), true);
    // The weak light is invisible next to the strong one; the image must not be disturbed.
    let m = max_mean(&b.px);
    assert!(m > 0.0);
    assert!(
        (max_mean(&a.px) - m).abs() < 0.05 * m,
        "{} vs {m}",
        max_mean(&a.px)
    );
}

#[test]
fn tiny_area_light_of_huge_radiance_matches_point_light() {
    // A 1e-3 × 1e-3 two-sided quad (1e-6 of a wall) emitting L has Φ = 2πAL; a point light
    // of equal power has I = Φ/(4π). Direct light on the floor agrees at this distance.
    let side = 1e-3f32;
    let l = 1e6f32;
    let phi = 2.0 * PI * side * side * l;
    let i = phi / (4.0 * PI);
    let h = side / 2.0;
    let quad = format!(
        r#", {{ "shape": {{ "quad": {{ "corners": [[-{h}, 0.5, -{h}], [{h}, 0.5, -{h}], [{h}, 0.5, {h}], [-{h}, 0.5, {h}]] }} }},
              "material": "black", "emission": [{l}, {l}, {l}], "two_sided": true }}"#
    );
    let mut a = room_with("", &quad).clone_without_lights();
    let mut b = room_with(
        &format!(r#"{{ "point": {{ "position": [0, 0.5, 0], "intensity": [{i}, {i}, {i}] }} }}"#),
        "",
    );
    // Look straight down at the floor point below the light: there the quad's intensity per
    // side is L·A (cos θ = 1) = Φ/(2π), twice the point light's Φ/(4π), so the floor is exactly
    // twice as bright (to within the quad's 1e-3 extent and the sample noise).
    for d in [&mut a, &mut b] {
        d.render.max_depth = 1;
        d.render.spp = 16;
        d.camera.eye = Vec3::new(0.0, 0.3, 0.0);
        d.camera.target = Vec3::new(0.0, -1.0, 0.0);
        d.camera.up = Vec3::Z;
        d.camera.fov_deg = 0.5;
    }
    let (ma, mb) = (max_mean(&run(&a, false).px), max_mean(&run(&b, false).px));
    assert!(mb > 0.0);
    assert!(
        (ma / mb - 2.0).abs() < 0.02,
        "tiny area light {ma} vs point light {mb}: ratio {}",
        ma / mb
    );
}
