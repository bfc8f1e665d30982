//! Renderer-core behaviour: determinism across threads and tile order, scale
//! invariance, and direct lighting against analytic values.

mod common;
use common::*;
use glam::Vec3;
use photonfarm_core::film::{tiles, Film};
use photonfarm_core::image_io::{mean, rmse};
use photonfarm_core::integrators::{prepare, render_tile};
use photonfarm_core::rng::{mix64, Domain, Rng};
use photonfarm_core::scene::parse;
use photonfarm_core::Rgb;

#[test]
fn image_is_bit_identical_for_any_thread_count_and_tile_order() {
    let mut d = direct_only(&bundled("cornell-spheres.json", 48));
    d.render.spp = 4;
    let s = scene(&d);
    let one = pool(1).install(|| render(&d, 4));
    let two = pool(2).install(|| render(&d, 4));
    let five = pool(5).install(|| render(&d, 4));
    d.render.tile_size = 8;
    let (prepared, _) = prepare(&s, &settings(&d, &s), 0);
    assert_eq!(one, two);
    assert_eq!(one, five);
    // Shuffled tile order, serially, merged into a film: same image to the bit.
    let mut rects = tiles(48, 48, 8);
    let mut rng = Rng::new(42, Domain::Test, 0, 0);
    for i in (1..rects.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        rects.swap(i, j);
    }
    let mut film = Film::new(48, 48);
    for r in rects {
        film.merge(&render_tile(&s, &prepared, r));
    }
    let shuffled = film.pixels();
    // The same image with tile size 8 as with 32: tiles do not change pixels.
    let whole = pool(2).install(|| render(&d, 4));
    assert_eq!(shuffled, whole);
    let bits = |px: &[Rgb]| {
        px.iter().fold(0u64, |h, p| {
            mix64(h ^ p.x.to_bits() as u64 ^ (p.y.to_bits() as u64) << 32)
        })
    };
    assert_eq!(bits(&one), bits(&shuffled));
    assert!(mean(&one).max_element() > 0.01, "image must not be black");
}

#[test]
fn scaled_scene_renders_the_same_image() {
    let base = bundled("cornell-spheres.json", 32);
    let reference = render(&base, 8);
    let m = mean(&reference).max_element();
    for (s, t) in [
        (1e-3, Vec3::ZERO),
        (1e4, Vec3::ZERO),
        (1.0, Vec3::new(1e3, -2e3, 5e2)),
    ] {
        let img = render(&base.scaled(s, t), 8);
        let e = rmse(&reference, &img);
        // Same random numbers, so only rounding differs: a few pixels at edges may change.
        assert!(e < 0.02 * m, "scale {s} translate {t}: rmse {e} (mean {m})");
    }
}

const PLANE: &str = r#"{
  "camera": { "eye": [0, 0.001, 1], "target": [0, 0, 0], "up": [0, 1, 0], "fov_deg": 0.5, "width": 4, "height": 4 },
  "render": { "spp": 64, "max_depth": 1 },
  "materials": {
    "grey": { "diffuse": { "albedo": [0.5, 0.25, 0.8] } },
    "black": { "diffuse": { "albedo": [0, 0, 0] } }
  },
  "objects": [
    { "shape": { "quad": { "corners": [[-10, -10, 0], [10, -10, 0], [10, 10, 0], [-10, 10, 0]] } }, "material": "grey" }
  ],
  "lights": [ LIGHT ]
}"#;

#[test]
fn point_light_on_plane_matches_inverse_square_law() {
    // Light at height h, offset x: E = I cos θ / d² = I h / d³; L = ρ/π E.
    let light = r#"{ "point": { "position": [0.3, 0, 0.5], "intensity": [2, 2, 2] } }"#;
    let desc = parse(&PLANE.replace("LIGHT", light), "plane").unwrap();
    let img = render(&desc, 1);
    let d = (0.3f32 * 0.3 + 0.25).sqrt();
    let e = 2.0 * 0.5 / (d * d * d);
    let expect = Rgb::new(0.5, 0.25, 0.8) * (e / std::f32::consts::PI);
    let got = mean(&img).as_vec3();
    assert!(
        (got - expect).abs().max_element() < 1e-3 * expect.max_element(),
        "{got} vs {expect}"
    );
}

#[test]
fn disk_area_light_irradiance_matches_closed_form() {
    // A two-sided emitting disk of radius r at height h above the point seen: E = π L r² / (r² + h²).
    let light = r#"{ "directional": { "direction": [0, 0, -1], "irradiance": [0, 0, 0] } }"#;
    let mut desc = parse(&PLANE.replace("LIGHT", light), "plane").unwrap();
    desc.lights.clear();
    let disk = r#"{ "shape": { "disk": { "center": [0, 0, 0.5], "normal": [0, 0, -1], "radius": 0.4, "segments": 256 } },
                   "material": "black", "emission": [3, 3, 3] }"#;
    desc.objects.push(serde_json::from_str(disk).unwrap());
    // The camera looks through the disk's hole-free back: put it below the plane looking up? Instead
    // move the camera to the side with a tiny FOV aimed at the origin.
    desc.camera.eye = Vec3::new(2.0, 0.0, 0.2);
    desc.camera.up = Vec3::Z;
    let img = render(&desc, 256);
    let (r, h) = (0.4f32, 0.5f32);
    // A 256-gon has area (n/2) sin(2π/n) r²; its irradiance at the centre is that of a disk of equal
    // solid angle to within 1e-4 relative.
    let e = std::f32::consts::PI * 3.0 * r * r / (r * r + h * h);
    let expect = Rgb::new(0.5, 0.25, 0.8) * (e / std::f32::consts::PI);
    let got = mean(&img).as_vec3();
    assert!(
        (got - expect).abs().max_element() < 0.02 * expect.max_element(),
        "{got} vs {expect}"
    );
}

/// `--time` plans by changing a prepared render's sampling: the result must be the image a
/// fresh prepare with those settings gives (so the recorded settings repeat it), and the
/// pilot must leave the prepared data as it found it.
#[test]
fn a_time_budget_changes_only_spp_and_gather_rays() {
    use photonfarm_core::integrators::{budget, render_image};
    let mut d = bundled("cornell-spheres.json", 24);
    pm(&mut d).photons = 20_000;
    pm(&mut d).caustic_photons = 5_000;
    pm(&mut d).gather_rays = 4;
    d.render.spp = 2;
    let s = scene(&d);
    let (mut p, _) = prepare(&s, &settings(&d, &s), 0);
    let before = render_image(&s, &p, &|| {}).film.pixels();
    let plan = budget::plan(&s, &mut p, 0.5, None);
    assert!(
        plan.spp >= 1 && (1..=64).contains(&plan.gather_rays),
        "{plan:?}"
    );
    assert_eq!(plan.candidates.len(), 4, "{plan:?}");
    assert!(
        plan.candidates
            .iter()
            .all(|c| c.variance > 0.0 && c.seconds_per_sample > 0.0),
        "{plan:?}"
    );
    assert_eq!(
        render_image(&s, &p, &|| {}).film.pixels(),
        before,
        "the pilot changed the render"
    );
    p.set_sampling(3, 2);
    let changed = render_image(&s, &p, &|| {}).film.pixels();
    let mut fresh = d.clone();
    fresh.render.spp = 3;
    pm(&mut fresh).gather_rays = 2;
    let (q, _) = prepare(&s, &settings(&fresh, &s), 0);
    assert_eq!(changed, render_image(&s, &q, &|| {}).film.pixels());
    assert_ne!(changed, before);
}

/// `--time` renders its samples in rounds to the budget's end (`rounds`): cut at the
/// integrator's span, the rounds must give one pass's image at the spp that ran, bit for bit
/// (pm's caustic memo restarts at spans; pt cuts anywhere), and record that spp.
#[test]
fn a_render_in_rounds_is_one_pass_at_the_spp_that_ran() {
    use photonfarm_core::integrators::{render_image, rounds};
    use photonfarm_core::scene::format::IntegratorDesc;
    for (name, cuts) in [("pm", vec![16, 16, 5]), ("pt", vec![3, 1, 2])] {
        let mut d = bundled("cornell-spheres.json", 24);
        if name == "pm" {
            pm(&mut d).photons = 20_000;
            pm(&mut d).caustic_photons = 20_000;
            pm(&mut d).gather_rays = 1;
        } else {
            d.render.integrator = IntegratorDesc::named("pt").unwrap();
        }
        let s = scene(&d);
        let (mut p, _) = prepare(&s, &settings(&d, &s), 0);
        let mut left = cuts.clone().into_iter();
        let (out, ran) = rounds::render_rounds(&s, &mut p, &|| {}, |_, _| left.next().unwrap_or(0))
            .expect("the integrator's samples can be cut");
        let spp: u32 = cuts.iter().sum();
        assert_eq!(ran.iter().map(|r| r.samples).collect::<Vec<_>>(), cuts);
        assert_eq!(p.settings.spp, spp, "{name}: the spp that ran is recorded");
        let mut one = d.clone();
        one.render.spp = spp;
        let (q, _) = prepare(&s, &settings(&one, &s), 0);
        let pass = render_image(&s, &q, &|| {});
        let (a, b) = (out.film.pixels(), pass.film.pixels());
        let differ = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{name}: pixels unlike one pass's");
        assert_eq!(out.stats.samples, pass.stats.samples, "{name}");
        // A cut off the span ends the render (pm's memo would not restart there).
        if name == "pm" {
            let mut left = [5, 11].into_iter();
            let (_, ran) =
                rounds::render_rounds(&s, &mut p, &|| {}, |_, _| left.next().unwrap_or(0)).unwrap();
            assert_eq!(ran.len(), 1, "{ran:?}");
            assert_eq!(p.settings.spp, 5);
        }
    }
}

/// Direct lighting skips tracing a BSDF-sampled ray that misses every area light's box: the
/// test must never skip a ray that hits an emitter. Brute force over random rays from random
/// points of every bundled scene (axis-parallel directions included), against the scene's own
/// closest hit; it must also reject most rays, or it buys nothing.
#[test]
fn emitter_box_test_never_misses_an_emitter() {
    use photonfarm_core::geometry::Ray;
    for name in [
        "cornell-box",
        "cornell-spheres",
        "thin-wall",
        "glossy-floor",
    ] {
        let scene = common::scene(&common::bundled(&format!("{name}.json"), 16));
        let (lo, hi) = scene.bounds;
        let (mut hits, mut rejected, n) = (0, 0, 200_000u64);
        for i in 0..n {
            let mut rng = Rng::new(3, Domain::Test, i, 0);
            let o = lo + (hi - lo) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
            let mut d = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 2.0 - 1.0;
            if i % 7 == 0 {
                // Axis-parallel rays: zero components make the slab arithmetic 0 × ∞.
                d = [Vec3::X, Vec3::NEG_Y, Vec3::Z][(i / 7 % 3) as usize];
            }
            let ray = Ray {
                o,
                d,
                t_max: f32::INFINITY,
            };
            let may = scene.may_hit_emitter(&ray);
            rejected += u64::from(!may);
            if let Some(hit) = scene.intersect(&ray) {
                if scene.objects[hit.object as usize].light.is_some() {
                    hits += 1;
                    assert!(may, "{name}: ray {i} hits a light the box test rejected");
                }
            }
        }
        if scene.emitter_bounds.is_empty() {
            // Point lights only (glossy-floor): nothing to find, every ray skips its trace.
            assert_eq!((hits, rejected), (0, n), "{name}");
            continue;
        }
        assert!(hits > 100, "{name}: only {hits} rays hit a light");
        assert!(rejected > n / 2, "{name}: rejected only {rejected} of {n}");
    }
}

/// Light tracing's image is its light pass's splats: bit-identical for 1, 2 and 5 threads,
/// and unchanged by `Prepared::to_bytes` / `from_bytes` (what a farm ships); tiles add nothing.
#[test]
fn light_tracing_is_bit_identical_for_any_thread_count() {
    use photonfarm_core::integrators::Prepared;
    let mut d = bundled("cornell-box.json", 32);
    d.render.integrator = photonfarm_core::scene::format::IntegratorDesc::named("lt").unwrap();
    let lt = |d: &photonfarm_core::scene::format::SceneDesc| render_pipeline(d, 2).0.film.pixels();
    let one = pool(1).install(|| lt(&d));
    let two = pool(2).install(|| lt(&d));
    let five = pool(5).install(|| lt(&d));
    assert_eq!(one, two);
    assert_eq!(one, five);
    assert!(mean(&one).max_element() > 0.01, "image must not be black");
    let s = scene(&d);
    let mut st = settings(&d, &s);
    st.spp = 2;
    let (prepared, _) = prepare(&s, &st, 0);
    let back = Prepared::from_bytes(&prepared.to_bytes()).unwrap();
    let mut film = Film::new(32, 32);
    for r in tiles(32, 32, 8) {
        film.merge(&render_tile(&s, &back, r));
    }
    assert!(back.add_light_image(&mut film));
    assert_eq!(film.pixels(), one);
    // A splat image of another size is refused, not added.
    assert!(!back.add_light_image(&mut Film::new(8, 8)));
}

/// A progressive render (ppm: a fresh map per iteration) is bit-identical for any thread
/// count, and its first iteration is the one-iteration render.
#[test]
fn progressive_render_is_bit_identical_for_any_thread_count() {
    use photonfarm_core::integrators::render_progressive;
    use photonfarm_core::scene::format::{IntegratorDesc, PpmDesc};
    let mut d = bundled("cornell-spheres.json", 32);
    d.render.integrator = IntegratorDesc::new(
        "ppm",
        &PpmDesc {
            photons: 5000,
            ..Default::default()
        },
    );
    d.render.spp = 2;
    let s = scene(&d);
    let st = settings(&d, &s);
    let run = |threads: usize, n: u32| {
        pool(threads).install(|| {
            render_progressive(&s, &st, &|done, _| done >= n)
                .output
                .film
                .pixels()
        })
    };
    let one = run(1, 3);
    assert_eq!(one, run(2, 3));
    assert_eq!(one, run(5, 3));
    assert_ne!(one, run(2, 1), "iterations must add fresh light passes");
    assert_eq!(run(2, 1), render_pipeline(&d, 2).0.film.pixels());
    assert!(mean(&one).max_element() > 0.01, "image must not be black");
}

/// `bpt`, `bpm` and `vcm` over three iterations are bit-identical for 1, 2 and 5 threads,
/// and a light pass shipped through `Prepared::to_bytes` / `from_bytes` renders the same
/// tiles and splats. vcm runs again through a thin lens (lens samples on both sides).
#[test]
fn bidirectional_renders_are_bit_identical_for_any_thread_count() {
    use photonfarm_core::integrators::{render_progressive, Prepared};
    use photonfarm_core::scene::format::IntegratorDesc;
    for (integrator, lens) in [
        (IntegratorDesc::named("bpt").unwrap(), 0.0),
        (IntegratorDesc::named("bpm").unwrap(), 0.0),
        (IntegratorDesc::named("vcm").unwrap(), 0.0),
        (IntegratorDesc::named("vcm").unwrap(), 0.1),
    ] {
        let mut d = bundled("cornell-spheres.json", 24);
        d.render.integrator = integrator;
        d.camera.aperture_radius = lens;
        d.camera.focus_distance = Some(3.5);
        d.render.spp = 2;
        let s = scene(&d);
        let st = settings(&d, &s);
        let run = |threads: usize, n: u32| {
            pool(threads).install(|| {
                render_progressive(&s, &st, &|done, _| done >= n)
                    .output
                    .film
                    .pixels()
            })
        };
        let one = run(1, 3);
        assert_eq!(one, run(2, 3));
        assert_eq!(one, run(5, 3));
        assert!(mean(&one).max_element() > 0.01, "image must not be black");
        let (prepared, _) = prepare(&s, &st, 0);
        let back = Prepared::from_bytes(&prepared.to_bytes()).unwrap();
        let mut film = Film::new(24, 24);
        for r in tiles(24, 24, 8) {
            film.merge(&render_tile(&s, &back, r));
        }
        assert!(back.add_light_image(&mut film));
        assert_eq!(film.pixels(), run(2, 1));
    }
}
