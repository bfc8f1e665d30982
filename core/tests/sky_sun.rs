//! `--sky` and `--sun` (core's `Overrides`) against closed forms: a Lambertian sphere under a
//! uniform sky of radiance L reflects ρL (a convex object sees only sky), the sky seen
//! directly is L; a floor under a sun of irradiance E alone reflects ρE/π.

mod common;
use common::*;
use glam::Vec3;
use photonfarm_core::integrators::{Overrides, Sky, Sun};

fn desc(camera: &str, shape: &str) -> photonfarm_core::scene::format::SceneDesc {
    let json = format!(
        r#"{{"camera": {camera},
            "render": {{"spp": 64, "tile_size": 8, "integrator": {{"pt": {{}}}}}},
            "materials": {{"grey": {{"diffuse": {{"albedo": [0.5, 0.5, 0.5]}}}}}},
            "objects": [{{"shape": {shape}, "material": "grey"}}]}}"#
    );
    photonfarm_core::scene::parse(&json, "sky.json").unwrap_or_else(|e| panic!("{e}"))
}

fn render_with(mut d: photonfarm_core::scene::format::SceneDesc, o: Overrides) -> Vec<glam::Vec3> {
    assert!(o.apply(&mut d).unwrap().is_empty());
    let s = scene(&d);
    photonfarm_core::integrators::render_scene(&s, &settings(&d, &s))
        .0
        .film
        .pixels()
        .iter()
        .map(|p| Vec3::new(p.x, p.y, p.z))
        .collect()
}

#[test]
fn a_sphere_under_a_uniform_sky_reflects_albedo_times_sky() {
    let d = desc(
        r#"{"eye": [0, 0, 4], "target": [0, 0, 0], "fov_deg": 40, "width": 32, "height": 32}"#,
        r#"{"sphere": {"center": [0, 0, 0], "radius": 1}}"#,
    );
    let sky = 1.5;
    let px = render_with(
        d,
        Overrides {
            sky: Some(Sky::Radiance(Vec3::splat(sky))),
            ..Default::default()
        },
    );
    // The sphere's image has a radius of 11.4 pixels about the centre.
    let r = |i: usize| {
        let (x, y) = ((i % 32) as f32 + 0.5 - 16.0, (i / 32) as f32 + 0.5 - 16.0);
        (x * x + y * y).sqrt()
    };
    let inner: Vec<f32> = (0..px.len())
        .filter(|&i| r(i) < 8.0)
        .map(|i| px[i].x)
        .collect();
    let n = inner.len() as f32;
    let mean = inner.iter().sum::<f32>() / n;
    let var = inner.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / (n - 1.0);
    let sigma = (var / n).sqrt();
    assert!(
        (mean - 0.5 * sky).abs() < 4.0 * sigma + 1e-4,
        "sphere {mean} ± {sigma} over {n} pixels, expected {}",
        0.5 * sky
    );
    for i in (0..px.len()).filter(|&i| r(i) > 14.0) {
        assert!(
            (px[i] - Vec3::splat(sky)).abs().max_element() < 1e-5,
            "sky pixel {i}: {}",
            px[i]
        );
    }
}

#[test]
fn a_floor_under_the_sun_alone_reflects_albedo_times_irradiance_over_pi() {
    let d = desc(
        r#"{"eye": [0, 3, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov_deg": 40,
            "width": 16, "height": 16}"#,
        r#"{"quad": {"corners": [[-5, 0, 5], [5, 0, 5], [5, 0, -5], [-5, 0, -5]]}}"#,
    );
    let e = Vec3::new(3.0, 2.0, 1.0);
    let px = render_with(
        d,
        Overrides {
            sky: Some(Sky::Radiance(Vec3::ZERO)),
            sun: Some(Sun {
                direction: Vec3::new(0.0, -1.0, 0.0),
                irradiance: e,
            }),
            ..Default::default()
        },
    );
    let want = 0.5 * e / std::f32::consts::PI;
    for (i, p) in px.iter().enumerate() {
        assert!(
            (*p - want).abs().max_element() < 1e-4,
            "pixel {i}: {p}, expected {want}"
        );
    }
}
