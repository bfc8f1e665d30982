//! Estimators: every integrator in furnaces and under a constant sky.

use super::*;

// ---- Estimators ----

/// Irradiance-cache records where every gather ray escapes (a lone floor under a black sky:
/// E = 0, no hit distance, so no harmonic mean) and in the furnace (every ray hits, at the
/// same distance): finite records, finite radii, no NaN in the image.
#[test]
fn irradiance_cache_degenerate_gathers() {
    let lone = r#"{
      "camera": { "eye": [0, 2, 2], "target": [0, 0, 0], "fov_deg": 50, "width": 16, "height": 16 },
      "render": { "spp": 2, "integrator": { "pm": { "photons": 5000, "caustic_photons": 0, "irradiance_cache": "on" } } },
      "materials": { "w": { "diffuse": { "albedo": [0.8, 0.8, 0.8] } } },
      "objects": [ { "shape": { "quad": { "corners": [[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]] } }, "material": "w" } ],
      "lights": [ { "point": { "position": [0, 1, 0], "intensity": [1, 1, 1] } } ]
    }"#;
    let furnace = r#"{
      "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 8, "height": 8 },
      "render": { "spp": 2, "integrator": { "pm": { "photons": 20000, "caustic_photons": 0, "irradiance_cache": "on" } } },
      "materials": { "m": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
      "objects": [ { "shape": { "sphere": { "radius": 1 } }, "material": "m", "emission": [1, 1, 1], "two_sided": true } ]
    }"#;
    for (name, src) in [("lone floor", lone), ("furnace", furnace)] {
        let out = run(&desc(src), true);
        let cache = out.maps.as_ref().and_then(|m| m.cache.as_ref());
        let cache = cache.unwrap_or_else(|| panic!("{name}: no cache"));
        assert!(!cache.records.is_empty(), "{name}: no records");
        for r in &cache.records {
            assert!(r.r.is_finite() && r.r > 0.0, "{name}: radius {}", r.r);
            let all: &[f32] = bytemuck::cast_slice(std::slice::from_ref(r));
            assert!(all.iter().all(|x| x.is_finite()), "{name}: {r:?}");
        }
        if name == "lone floor" {
            assert!(
                cache.records.iter().all(|r| r.e == [0.0; 3]),
                "light from nowhere"
            );
        }
    }
}

#[test]
fn furnace_at_albedo_0_99() {
    let src = r#"{
      "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 8, "height": 8 },
      "render": { "spp": 4, "max_depth": 4096, "integrator": { "pm": { "photons": 1000000, "caustic_photons": 0, "gather_rays": 16, "global_k": 100 } } },
      "materials": { "m": { "diffuse": { "albedo": [0.99, 0.99, 0.99] } } },
      "objects": [ { "shape": { "sphere": { "radius": 1 } }, "material": "m", "emission": [1, 1, 1], "two_sided": true } ]
    }"#;
    let out = run(&desc(src), true);
    let got = mean(&out.px).x;
    // L = Le / (1 − ρ) = 100. Bias from truncated paths would show as a shortfall: max_depth
    // bounds photon paths too, and 64 would give Σ_{n≤65} ρⁿ = 48; at 4096, ρ^4096 ≈ 1e-18. A path
    // stores ~100 photons here, so 1M photons are ~10k paths: the map's total flux has ~1%
    // noise (geometric path lengths); 100k photons (1k paths) gave ±3% and could not tell.
    assert!((got - 100.0).abs() < 4.0, "furnace ρ=0.99: {got} vs 100");
}

/// Every integrator (`base`'s pm settings for pm; ppm with 20k photons per iteration)
/// and whether it is only consistent (its merge disks add an O(r²) bias).
pub(super) fn every_integrator(
    base: &SceneDesc,
) -> Vec<(
    &'static str,
    photonfarm_core::scene::format::IntegratorDesc,
    bool,
)> {
    use photonfarm_core::scene::format::{IntegratorDesc, PpmDesc};
    vec![
        ("pm", base.render.integrator.clone(), true),
        ("pt", IntegratorDesc::named("pt").unwrap(), false),
        ("lt", IntegratorDesc::named("lt").unwrap(), false),
        (
            "ppm",
            IntegratorDesc::new(
                "ppm",
                &PpmDesc {
                    photons: 20_000,
                    ..Default::default()
                },
            ),
            true,
        ),
        ("bpt", IntegratorDesc::named("bpt").unwrap(), false),
        ("bpm", IntegratorDesc::named("bpm").unwrap(), true),
        ("vcm", IntegratorDesc::named("vcm").unwrap(), true),
    ]
}

/// The furnace for every integrator: inside a closed sphere that emits Le = 1 and reflects
/// diffusely with ρ = 0.5, radiance is Le / (1 − ρ) = 2 everywhere (max_depth 64 leaves
/// ρ⁶⁵ ≈ 3e-20 out). Each integrator's image mean over 4 seeds must be within 4 standard
/// errors of 2 (the seeds' spread) plus 0.5% for the consistent ones (their merge disks lie
/// on a curved surface: the disk's area is off by O(r²) of the sphere's radius). Through
/// a pinhole and through a thin lens.
#[test]
fn furnace_for_every_integrator() {
    use photonfarm_core::integrators::render_progressive;
    let src = r#"{
      "camera": { "eye": [0, 0, 0], "target": [0, 0, -1], "fov_deg": 60, "width": 16, "height": 16 },
      "render": { "spp": 16, "max_depth": 64, "integrator": { "pm": { "photons": 100000, "caustic_photons": 0 } } },
      "materials": { "m": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } } },
      "objects": [ { "shape": { "sphere": { "radius": 1 } }, "material": "m", "emission": [1, 1, 1], "two_sided": true } ]
    }"#;
    let base = desc(src);
    for (name, integrator, consistent, lens) in every_integrator(&base)
        .into_iter()
        .flat_map(|c| [(c.clone(), 0.0), (c, 0.3)])
        .map(|((name, i, c), lens)| (format!("{name}, lens radius {lens}"), i, c, lens))
    {
        let means: Vec<f64> = (0..4u64)
            .map(|seed| {
                let mut d = base.clone();
                // A thin lens focused at 0.5 sees the same uniform radiance.
                d.camera.aperture_radius = lens;
                d.camera.focus_distance = Some(0.5);
                d.render.integrator = integrator.clone();
                d.render.seed = seed;
                let s = scene(&d);
                let st = settings(&d, &s);
                let p = render_progressive(&s, &st, &|done, _| done >= 8);
                let px = p.output.film.pixels();
                assert!(px.iter().all(|v| v.is_finite()), "{name}: non-finite pixel");
                mean(&px).x as f64
            })
            .collect();
        let m = means.iter().sum::<f64>() / 4.0;
        let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 3.0;
        let tol = 4.0 * (var / 4.0).sqrt() + if consistent { 0.01 } else { 0.0 } + 1e-4;
        eprintln!("furnace {name}: {m:.5} (seeds {means:.4?}), tolerance {tol:.4}");
        assert!(
            (m - 2.0).abs() < tol,
            "furnace {name}: {m} vs 2 (tol {tol:.4})"
        );
    }
}

/// A diffuse sphere (ρ = 0.6) under a constant environment L = 1.5 and nothing else: a
/// convex surface sees only the sky, so its radiance is ρ L everywhere, and rays that miss
/// it read L. Every integrator, through its own use of the environment: light sampling and
/// escaped rays with MIS (pt, pm, bpt, vcm), photons shot from the scene-covering disk
/// (ppm, bpm, vcm's merges) and light paths connected to the camera (lt, which cannot see
/// the sky itself: its misses read 0). Means over the pixels wholly on or off the sphere,
/// 4 seeds, within 4 standard errors plus 1% for the consistent ones (merge disks on a
/// curved surface).
#[test]
fn sphere_under_a_constant_sky_for_every_integrator() {
    use photonfarm_core::integrators::render_progressive;
    let src = r#"{
      "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "fov_deg": 30, "width": 16, "height": 16 },
      "render": { "spp": 16, "max_depth": 64, "integrator": { "pm": { "photons": 50000, "caustic_photons": 0 } } },
      "materials": { "m": { "diffuse": { "albedo": [0.6, 0.6, 0.6] } } },
      "objects": [ { "shape": { "sphere": { "radius": 0.5 } }, "material": "m" } ],
      "lights": [ { "environment": { "radiance": [1.5, 1.5, 1.5] } } ]
    }"#;
    let base = desc(src);
    let s0 = scene(&base);
    // Pixels whose four corners all hit (or all miss) the sphere.
    let cam = &s0.camera;
    let corners = |x: u32, y: u32| {
        [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].map(|(u, v)| {
            let ray = cam.generate_ray(x, y, glam::Vec2::new(u, v), glam::Vec2::ZERO);
            s0.intersect(&ray).is_some()
        })
    };
    let class: Vec<Option<bool>> = (0..16 * 16)
        .map(|i| {
            let c = corners(i % 16, i / 16);
            if c.iter().all(|&h| h) {
                Some(true)
            } else if c.iter().all(|&h| !h) {
                Some(false)
            } else {
                None
            }
        })
        .collect();
    assert!(class.iter().filter(|c| **c == Some(true)).count() > 20);
    // pm is exact here (no indirect light reaches a convex sphere): no merge-disk allowance.
    for (name, integrator, consistent) in every_integrator(&base)
        .into_iter()
        .map(|(n, i, c)| (n, i, c && n != "pm"))
    {
        let runs: Vec<(f64, f64)> = (0..4u64)
            .map(|seed| {
                let mut d = base.clone();
                d.render.integrator = integrator.clone();
                d.render.seed = seed;
                let s = scene(&d);
                let st = settings(&d, &s);
                let p = render_progressive(&s, &st, &|done, _| done >= 4);
                let px = p.output.film.pixels();
                assert!(px.iter().all(|v| v.is_finite()), "{name}: non-finite pixel");
                let avg = |on: bool| {
                    let v: Vec<f64> = px
                        .iter()
                        .zip(&class)
                        .filter(|(_, c)| **c == Some(on))
                        .map(|(p, _)| p.x as f64)
                        .collect();
                    v.iter().sum::<f64>() / v.len() as f64
                };
                (avg(true), avg(false))
            })
            .collect();
        for (what, want, pick) in [
            ("sphere", 0.6 * 1.5, 0usize),
            ("sky", if name == "lt" { 0.0 } else { 1.5 }, 1),
        ] {
            let v: Vec<f64> = runs
                .iter()
                .map(|r| if pick == 0 { r.0 } else { r.1 })
                .collect();
            let m = v.iter().sum::<f64>() / 4.0;
            let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / 3.0;
            let tol = 4.0 * (var / 4.0).sqrt() + if consistent { 0.01 * want } else { 0.0 } + 1e-4;
            eprintln!("constant sky, {name}, {what}: {m:.5} (seeds {v:.4?}), want {want}, tolerance {tol:.4}");
            assert!(
                (m - want).abs() < tol,
                "{name} {what}: {m} vs {want} (tol {tol:.4})"
            );
        }
    }
}
