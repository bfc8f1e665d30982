//! The bidirectional integrators' MIS: for random paths of the bundled scenes, the weights
//! that `bpt`, `bpm` and `vcm` give every strategy able to make the path sum to one.
//!
//! A path is a camera walk's first k non-specular vertices z_k … z_1 (k ≤ 4) and a point z_0
//! that light sampling picks from z_1. The camera subpath's MIS state is built by the
//! integrator's own update (`vcm::arrive`) from the eye toward z_0, the light subpath's from
//! z_0 toward z_k, and each strategy's weight by the integrator's own weight functions:
//! a camera path hitting the light at z_0, light sampling at z_1, connections z_s–z_{s+1},
//! light tracing z_k–lens, and merges at z_1 … z_k. Strategies a mode does not run are left
//! out (so `bpm`'s merges alone must sum to one), which also checks that each mode's factors
//! remove exactly what it does not run.

mod common;
use common::*;
use glam::{Vec2, Vec3};
use photonfarm_core::integrators::mis::{MisFactors, SubpathMis};
use photonfarm_core::integrators::vcm::{self, Mode, Prev, VcmSettings};
use photonfarm_core::light::Light;
use photonfarm_core::materials::TransportMode;
use photonfarm_core::path::{walk, Event, PathVertex, Step, Walk};
use photonfarm_core::rng::{Domain, Rng};
use photonfarm_core::scene::{Intersection, Scene};
use photonfarm_core::shading::Shading;
use photonfarm_core::Rgb;

/// A camera walk's leading non-specular vertices (camera order), at most `max`, and the lens
/// point it left from.
fn camera_vertices<'a>(scene: &'a Scene, rng: &mut Rng, max: u32) -> (Vec3, Vec<PathVertex<'a>>) {
    let cam = &scene.camera;
    let (x, y) = (
        (rng.f32() * cam.width as f32) as u32,
        (rng.f32() * cam.height as f32) as u32,
    );
    let ray = cam.generate_ray(x, y, rng.vec2(), rng.vec2());
    let mut verts = Vec::new();
    let cfg = Walk {
        mode: TransportMode::Radiance,
        max_vertices: max,
        roulette: false,
    };
    walk(
        scene,
        ray,
        Rgb::ONE,
        0.0,
        &cfg,
        rng,
        Some(&mut verts),
        |ev, _| match ev {
            Event::Vertex(v) if v.sh.is_some() && !v.delta => Step::Scatter,
            _ => Step::Stop,
        },
    );
    verts.retain(|v| v.sh.is_some());
    while verts.last().is_some_and(|v| v.delta) {
        verts.pop();
    }
    if verts.iter().any(|v| v.delta) {
        verts.clear();
    }
    (ray.o, verts)
}

/// The weights of every strategy of `mode` for the path (z_k … z_1 in `cam_verts`, z_0
/// from light sampling at z_1); None if the path is degenerate (no light sample).
fn weight_sum(
    scene: &Scene,
    p_lens: Vec3,
    cam_verts: &[PathVertex],
    mode: Mode,
    rng: &mut Rng,
) -> Option<(f32, usize)> {
    let k = cam_verts.len();
    let z = |j: usize| &cam_verts[k - j];
    let z1 = z(1).sh.as_ref().unwrap();
    let (li, pmf, _) = scene.light_distr.sample(rng.f32())?;
    let light = &scene.lights[li];
    let ls = light.sample_li(
        &z1.sp,
        rng.f32(),
        Vec2::new(rng.f32(), rng.f32()),
        &scene.bvh.prims,
    )?;
    let z0 = ls.p_light;
    let f = MisFactors::new(0.05, 1 << 16, mode.connects(), mode.merges());
    let object = scene
        .objects
        .iter()
        .position(|o| o.light == Some(li as u32))
        .unwrap_or(0) as u32;
    let dir = |a: Vec3, b: Vec3| (b - a).normalize();
    let v0 = PathVertex {
        hit: Intersection {
            sp: z0,
            t: 1.0,
            object,
            prim: 0,
            uv: Vec2::ZERO,
        },
        wo: dir(z0.p, z1.sp.p),
        sh: None,
        beta: Rgb::ONE,
        bounces: k as u32,
        pdf_fwd: 0.0,
        pdf_rev: 0.0,
        delta: false,
    };

    // Camera states at z_k … z_0.
    let cam = &scene.camera;
    let mut cam_st = vec![SubpathMis::default(); k + 1];
    let mut st = SubpathMis::camera(cam.pdf_dir(z(k).p() - p_lens));
    let mut prev = Prev::Start {
        p: p_lens,
        infinite: false,
    };
    for j in (1..=k).rev() {
        if !vcm::arrive(&mut st, &prev, z(j), TransportMode::Radiance, &f) {
            return None;
        }
        cam_st[j] = st;
        prev = Prev::Scattered {
            sh: z(j).sh.clone().unwrap(),
            delta: false,
        };
    }
    if !vcm::arrive(&mut st, &prev, &v0, TransportMode::Radiance, &f) {
        return None;
    }
    cam_st[0] = st;

    // Light states at z_1 … z_k, with each vertex shaded from the light's side.
    let mut light_sh: Vec<Option<Shading>> = vec![None; k + 1];
    let mut light_st = vec![SubpathMis::default(); k + 1];
    let e = vcm::emission(light, pmf, &z0, dir(z0.p, z1.sp.p));
    let mut st = SubpathMis::light(&e, &f);
    let mut prev = Prev::Start {
        p: z0.p,
        infinite: matches!(light, Light::Directional { .. }),
    };
    for j in 1..=k {
        let from = if j == 1 { z0.p } else { z(j - 1).p() };
        let sh = Shading::new(scene, &z(j).hit, dir(z(j).p(), from))?;
        if !vcm::arrive(&mut st, &prev, z(j), TransportMode::Importance, &f) {
            return None;
        }
        light_st[j] = st;
        light_sh[j] = Some(sh.clone());
        prev = Prev::Scattered { sh, delta: false };
    }

    let cam_sh = |j: usize| z(j).sh.as_ref().unwrap();
    let mut sum = 0.0f32;
    let mut n = 0;
    if mode.connects() {
        if e.hittable {
            sum += vcm::weight_emission(scene, &v0.hit, v0.wo, &cam_st[0]);
            n += 1;
        }
        sum += vcm::weight_direct(light, pmf, &ls, cam_sh(1), &cam_st[1], &f);
        n += 1;
        for s in 1..k {
            let lsh = light_sh[s].as_ref().unwrap();
            sum += vcm::weight_connect(cam_sh(s + 1), &cam_st[s + 1], lsh, &light_st[s], &f);
            n += 1;
        }
        sum += vcm::weight_camera(cam, light_sh[k].as_ref().unwrap(), p_lens, &light_st[k], &f);
        n += 1;
    }
    if mode.merges() {
        for j in 1..=k {
            let from = if j == 1 { z0.p } else { z(j - 1).p() };
            let wi = dir(z(j).p(), from);
            sum += vcm::weight_merge(cam_sh(j), &cam_st[j], wi, &light_st[j], &f);
            n += 1;
        }
    }
    Some((sum, n))
}

#[test]
fn weights_of_all_strategies_sum_to_one() {
    for (name, lens) in [
        ("cornell-box", 0.0),
        ("cornell-spheres", 0.0),
        ("glossy-floor", 0.0),
        ("thin-wall", 0.0),
        ("cornell-box", 0.2),
    ] {
        let mut desc = bundled(&format!("{name}.json"), 64);
        desc.camera.aperture_radius = lens;
        let s = scene(&desc);
        let mut rng = Rng::new(3, Domain::Test, 0, 0);
        let mut checked = [0usize; 5];
        let mut worst = 0.0f32;
        for _ in 0..400 {
            let (p_lens, verts) = camera_vertices(&s, &mut rng, 4);
            if verts.is_empty() {
                continue;
            }
            for mode in [Mode::Bpt, Mode::Bpm, Mode::Vcm] {
                let Some((sum, n)) = weight_sum(&s, p_lens, &verts, mode, &mut rng.clone()) else {
                    continue;
                };
                assert!(
                    (sum - 1.0).abs() < 1e-3,
                    "{name} {mode:?}: {n} strategies of a path with {} vertices sum to {sum}",
                    verts.len()
                );
                worst = worst.max((sum - 1.0).abs());
                checked[verts.len()] += 1;
            }
            rng.next_u64();
        }
        eprintln!("{name}: paths checked by length {checked:?}, worst |sum − 1| {worst:e}");
        assert!(
            checked[1] > 0 && checked[2] > 0 && checked[3] > 0,
            "{name}: {checked:?}"
        );
    }
}

/// Each strategy's weighted contribution rendered alone (the others computed but not kept, so
/// random numbers and weights are unchanged), added up, gives the full image: the integrator
/// adds every strategy once and nothing else. Strategies a mode does not run add nothing.
#[test]
fn strategies_rendered_alone_add_up_to_the_full_image() {
    use photonfarm_core::integrators::render_progressive;
    use photonfarm_core::integrators::vcm::Strategies;
    use photonfarm_core::scene::format::IntegratorDesc;
    for integrator in [
        IntegratorDesc::named("bpt").unwrap(),
        IntegratorDesc::named("bpm").unwrap(),
        IntegratorDesc::named("vcm").unwrap(),
    ] {
        let mut d = bundled("cornell-spheres.json", 24);
        d.render.integrator = integrator;
        d.render.spp = 2;
        let s = scene(&d);
        let base = settings(&d, &s);
        let render = |mask: Strategies| {
            let mut st = base.clone();
            assert!(st.update_integrator(|v: &mut VcmSettings| v.strategies = mask));
            render_progressive(&s, &st, &|done, _| done >= 2)
                .output
                .film
                .pixels()
        };
        let name = base.integrator.name();
        let full = render(Strategies::ALL);
        let mut sum = vec![Rgb::ZERO; full.len()];
        for strategy in Strategies::EACH {
            let img = render(strategy);
            let total: f32 = img.iter().map(|p| p.element_sum()).sum();
            let runs = match strategy {
                Strategies::MERGE => name != "bpt",
                Strategies::DIRECT | Strategies::CONNECT | Strategies::CAMERA => name != "bpm",
                _ => true,
            };
            assert_eq!(
                total > 0.0,
                runs,
                "{name}: strategy {strategy:?} adds {total}"
            );
            for (a, b) in sum.iter_mut().zip(&img) {
                *a += *b;
            }
        }
        for (i, (a, b)) in sum.iter().zip(&full).enumerate() {
            assert!(
                (*a - *b).abs().max_element() <= 1e-4 * b.max_element().max(1.0),
                "{name}: pixel {i}: strategies add to {a}, the full image has {b}"
            );
        }
    }
}
