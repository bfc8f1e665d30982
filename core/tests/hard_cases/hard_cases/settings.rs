//! Degenerate settings and inputs: zero budgets, extreme parameters, bad files.

use super::*;

// ---- Degenerate settings and inputs ----

#[test]
fn max_depth_0_shows_emitters_only() {
    // Depth 0: emission seen directly, nothing else. The uniform emitter is 1 everywhere
    // around the sphere, and the diffuse sphere in front of it is black.
    let mut d = furnace_sphere(r#"{ "diffuse": { "albedo": [0.8, 0.8, 0.8] } }"#, 4);
    d.render.max_depth = 0;
    d.camera.fov_deg = 60.0;
    d.camera.width = 16;
    d.camera.height = 16;
    let out = run(&d, true);
    // Pixels on the sphere's silhouette are partly covered: between 0 and 1.
    assert!(out.px.iter().all(|p| (0.0..=1.0).contains(&p.x)));
    assert!(out.px[0].x == 1.0 && out.px[8 * 16 + 8].x == 0.0);
}

#[test]
fn tile_larger_than_the_image_gives_the_same_image() {
    let mut d = small_cornell(12);
    d.render.tile_size = 5;
    let small = run(&d, true).px;
    d.render.tile_size = 4096;
    assert_eq!(small, run(&d, true).px);
}

#[test]
fn zero_area_emitter_renders_black() {
    // A degenerate (collinear) emitting triangle has no area and no power.
    let extra = r#", { "shape": { "triangle": { "vertices": [[0, 0.5, 0], [0.1, 0.5, 0], [0.2, 0.5, 0]] } },
                      "material": "black", "emission": [1e6, 1e6, 1e6] }"#;
    let out = run(&room_with("", extra).clone_without_lights(), true);
    assert_eq!(max_mean(&out.px), 0.0);
}

#[test]
fn directional_light_parallel_to_the_floor() {
    // Light travelling exactly along the floor: cos θ = 0 on it, so the floor stays black;
    // the wall facing the light is lit.
    let mut d = room_with(
        r#"{ "directional": { "direction": [1, 0, 0], "irradiance": [2, 2, 2] } }"#,
        "",
    );
    d.objects.clear();
    d.objects.push(
        serde_json::from_str(r#"{ "shape": { "quad": { "corners": [[-1, -1, 1], [1, -1, 1], [1, -1, -1], [-1, -1, -1]] } }, "material": "w" }"#)
            .unwrap(),
    );
    look_at_floor_centre(&mut d, 4);
    assert_eq!(max_mean(&run(&d, true).px), 0.0);
}

#[test]
fn spot_light_of_a_tiny_cone() {
    // A 0.5° spot aimed at the floor's centre: Φ ≈ I · π θ² is tiny but direct light on
    // its axis is the full I / h². (Below ~0.03° cos θ rounds to 1 in f32 and the cone
    // closes: a known limit of the cosine form.)
    let mut d = room_with(
        r#"{ "spot": { "position": [0, 1, 0], "target": [0, -1, 0], "intensity": [3, 3, 3], "cone_deg": 0.5, "falloff_start_deg": 0.25 } }"#,
        "",
    );
    let out = run(&d, true);
    assert!(out.px.iter().all(|p| p.is_finite()));
    look_at_floor_centre(&mut d, 4);
    d.camera.fov_deg = 1e-4;
    let got = mean(&run(&d, false).px).x;
    let expect = 0.6 / std::f64::consts::PI * 3.0 / 4.0;
    assert!((got - expect).abs() < 1e-3 * expect, "{got} vs {expect}");
}

#[test]
fn sphere_of_radius_1e_minus_6() {
    // A sphere far below a pixel's footprint: hit rarely, and never with a NaN normal. Its
    // cross-section is ~1e-12 of the room's, so the image is the room's without it.
    let mut d = small_cornell(12);
    d.objects.push(
        serde_json::from_str(r#"{ "shape": { "sphere": { "center": [0, 0, 0], "radius": 1e-6 } }, "material": "glass" }"#)
            .unwrap(),
    );
    let with = run(&d, true);
    let without = run(&small_cornell(12), true);
    assert!(max_mean(&with.px) > 0.0);
    assert_same_image(&without.px, &with.px, 1e-4, "a sphere of radius 1e-6");
}

#[test]
fn prepared_data_of_a_hard_scene_round_trips() {
    // The TIR slab (long photon paths) through bytes: the worker's rebuilt copy renders the
    // same tile as the original.
    use photonfarm_core::integrators::{prepare, render_tile, Prepared};
    let mut d = room_with(
        r#"{ "point": { "position": [0, -0.5, 0], "intensity": [1, 1, 1] } }"#,
        r#", { "shape": { "box": { "min": [-0.8, -0.55, -0.8], "max": [0.8, -0.45, 0.8] } }, "material": "glass" }"#,
    );
    d.materials.insert(
        "glass".into(),
        serde_json::from_str(r#"{ "dielectric": { "ior": 2.4 } }"#).unwrap(),
    );
    pm(&mut d).caustic_photons = 3000;
    let s = scene(&d);
    let (p, _) = prepare(&s, &settings(&d, &s), 0);
    let q = Prepared::from_bytes(&p.to_bytes()).unwrap();
    let rect = photonfarm_core::film::TileRect {
        x0: 0,
        y0: 0,
        width: 12,
        height: 12,
    };
    assert_eq!(
        render_tile(&s, &p, rect).sums,
        render_tile(&s, &q, rect).sums
    );
}

pub(super) trait WithoutLights {
    fn clone_without_lights(&self) -> SceneDesc;
}

impl WithoutLights for SceneDesc {
    fn clone_without_lights(&self) -> SceneDesc {
        let mut d = self.clone();
        d.lights.clear();
        d
    }
}
