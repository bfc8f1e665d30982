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
//! remove exactly what it does not run. Summing to one is not enough (a density error shared
//! by both sides of the recurrence still sums to one), so each weight is also checked against
//! an oracle that builds every strategy's path density from the BSDFs', light's and camera's
//! densities directly and applies the power heuristic.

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
        roulette_from: 0,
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
/// from light sampling at z_1), as the integrator computes them and as the oracle does, in
/// the order of [`Oracle::weights`], with `share` light paths per camera sample; None if the
/// path is degenerate (no light sample).
fn weights(
    scene: &Scene,
    p_lens: Vec3,
    cam_verts: &[PathVertex],
    (mode, share): (Mode, f32),
    rng: &mut Rng,
) -> Option<(Vec<f32>, Vec<f64>)> {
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
            instance: photonfarm_core::accel::NO_INSTANCE,
            prim: 0,
            uv: Vec2::ZERO,
            colour: Rgb::ONE,
        },
        wo: dir(z0.p, z1.sp.p),
        sh: None,
        beta: Rgb::ONE,
        bounces: k as u32,
        pdf_fwd: 0.0,
        pdf_rev: 0.0,
        delta: false,
        delta_in: false,
    };

    // Camera states at z_k … z_0.
    let cam = &scene.camera;
    let mut cam_st = vec![SubpathMis::default(); k + 1];
    let mut st = SubpathMis::camera(cam.pdf_dir(z(k).p() - p_lens), share);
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
        prev = Prev::Scattered { sh };
    }

    let cam_sh = |j: usize| z(j).sh.as_ref().unwrap();
    let mut w = Vec::new();
    if mode.connects() {
        if e.hittable {
            w.push(vcm::weight_emission(scene, &v0.hit, v0.wo, &cam_st[0]));
        }
        w.push(vcm::weight_direct(
            light,
            pmf,
            &ls,
            cam_sh(1),
            &cam_st[1],
            &f,
        ));
        for s in 1..k {
            let lsh = light_sh[s].as_ref().unwrap();
            w.push(vcm::weight_connect(
                cam_sh(s + 1),
                &cam_st[s + 1],
                lsh,
                &light_st[s],
                &f,
            ));
        }
        w.push(vcm::weight_camera(
            cam,
            light_sh[k].as_ref().unwrap(),
            p_lens,
            &light_st[k],
            &f,
            share,
        ));
    }
    if mode.merges() {
        for j in 1..=k {
            let from = if j == 1 { z0.p } else { z(j - 1).p() };
            let wi = dir(z(j).p(), from);
            w.push(vcm::weight_merge(
                cam_sh(j),
                &cam_st[j],
                wi,
                &light_st[j],
                &f,
            ));
        }
    }
    let oracle = Oracle::new(scene, p_lens, cam_verts, light, pmf, &ls, &light_sh);
    Some((w, oracle.weights(mode, e.hittable, share as f64)))
}

/// The path's strategies' densities written out from their definitions (Veach's path
/// densities; Georgiev et al. for merging), with no MIS recurrence: each vertex x_i's area
/// density from the camera side (p→) and from the light side (p←) from the BSDFs', the
/// light's and the camera's own densities, a strategy's density their product, weights by
/// the power heuristic. In path order x_0 = z_0 (on the light) … x_k = z_k (first camera hit).
struct Oracle {
    /// p→(x_i): x_i sampled from x_{i+1} by the camera subpath.
    cam: Vec<f64>,
    /// p←(x_i): x_i sampled from x_{i−1} by the light subpath (x_0: the emitted point).
    light: Vec<f64>,
    /// x_0's density when light sampling at x_1 picks it.
    direct: f64,
    /// η = π r² N: merging's density factor against connecting.
    eta: f64,
}

impl Oracle {
    fn new(
        scene: &Scene,
        p_lens: Vec3,
        cam_verts: &[PathVertex],
        light: &Light,
        pmf: f32,
        ls: &photonfarm_core::light::LightSample,
        light_sh: &[Option<Shading>],
    ) -> Oracle {
        let k = cam_verts.len();
        let mut x: Vec<Vec3> = vec![ls.p_light.p];
        let mut ng: Vec<Vec3> = vec![ls.p_light.ng];
        for j in 1..=k {
            x.push(cam_verts[k - j].p());
            ng.push(cam_verts[k - j].hit.sp.ng);
        }
        let unit = |a: Vec3, b: Vec3| (b - a).normalize();
        // Solid-angle density at `from` toward `to`, as an area density at `to`.
        let to_area = |pdf_w: f32, from: usize, to: usize| {
            let d = x[to] - x[from];
            pdf_w as f64 * (ng[to].dot(d.normalize()).abs() / d.length_squared()) as f64
        };
        let bsdf_pdf = |sh: &Shading, wi: Vec3, mode: TransportMode| {
            sh.material.pdf(sh.wo_local, sh.frame.to_local(wi), mode)
        };
        let cam_sh = |i: usize| cam_verts[k - i].sh.as_ref().unwrap();
        let mut cam = vec![0.0f64; k + 1];
        let d = x[k] - p_lens;
        cam[k] = scene.camera.pdf_dir(d) as f64
            * (ng[k].dot(d.normalize()).abs() / d.length_squared()) as f64;
        for i in (0..k).rev() {
            let p = bsdf_pdf(cam_sh(i + 1), unit(x[i + 1], x[i]), TransportMode::Radiance);
            cam[i] = to_area(p, i + 1, i);
        }
        let (pos, dir) = light.pdf_le(
            &photonfarm_core::geometry::Ray::new(x[0], unit(x[0], x[1])),
            ng[0],
        );
        let mut lt = vec![0.0f64; k + 1];
        lt[0] = pmf as f64 * pos as f64;
        lt[1] = to_area(dir, 0, 1);
        for i in 2..=k {
            let sh = light_sh[i - 1].as_ref().unwrap();
            let p = bsdf_pdf(sh, unit(x[i - 1], x[i]), TransportMode::Importance);
            lt[i] = to_area(p, i - 1, i);
        }
        let direct = pmf as f64 * if ls.delta { 1.0 } else { to_area(ls.pdf, 1, 0) };
        Oracle {
            cam,
            light: lt,
            direct,
            eta: std::f64::consts::PI * 0.05f64.powi(2) * (1u64 << 16) as f64,
        }
    }

    /// The density of connecting with the first `n_light` vertices from the light.
    fn connect(&self, n_light: usize) -> f64 {
        let light: f64 = (0..n_light)
            .map(|i| {
                if i == 0 && n_light == 1 {
                    self.direct
                } else {
                    self.light[i]
                }
            })
            .product();
        light * self.cam[n_light..].iter().product::<f64>()
    }

    /// The density of merging at x_j: x_j reached from both sides, within the merge disk.
    fn merge(&self, j: usize) -> f64 {
        self.eta * self.light[..=j].iter().product::<f64>() * self.cam[j..].iter().product::<f64>()
    }

    /// The power heuristic's weights of `mode`'s strategies: hitting the light (if it can be
    /// hit), light sampling, connections with 2 … k light vertices, light tracing, then
    /// merges at x_1 … x_k. Light tracing runs `share` times per camera sample, every other
    /// strategy once (merging's η counts the light paths).
    fn weights(&self, mode: Mode, hittable: bool, share: f64) -> Vec<f64> {
        let k = self.cam.len() - 1;
        let mut p = Vec::new();
        if mode.connects() {
            let first = if hittable { 0 } else { 1 };
            let count = |n: usize| if n == k + 1 { share } else { 1.0 };
            p.extend((first..=k + 1).map(|n| count(n) * self.connect(n)));
        }
        if mode.merges() {
            p.extend((1..=k).map(|j| self.merge(j)));
        }
        let sum: f64 = p.iter().map(|p| p * p).sum();
        p.iter().map(|p| p * p / sum).collect()
    }
}

#[test]
fn weights_sum_to_one_and_match_the_power_heuristic_of_explicit_densities() {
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
        let mut worst_oracle = 0.0f64;
        for _ in 0..400 {
            let (p_lens, verts) = camera_vertices(&s, &mut rng, 4);
            if verts.is_empty() {
                continue;
            }
            for (mode, share) in [Mode::Bpt, Mode::Bpm, Mode::Vcm]
                .into_iter()
                .flat_map(|m| [(m, 1.0), (m, 0.25)])
            {
                let Some((w, oracle)) =
                    weights(&s, p_lens, &verts, (mode, share), &mut rng.clone())
                else {
                    continue;
                };
                let sum: f32 = w.iter().sum();
                assert!(
                    (sum - 1.0).abs() < 1e-3,
                    "{name} {mode:?} (share {share}): {} strategies of a path with {} vertices \
                     sum to {sum}",
                    w.len(),
                    verts.len()
                );
                assert_eq!(w.len(), oracle.len(), "{name} {mode:?}");
                for (i, (a, b)) in w.iter().zip(&oracle).enumerate() {
                    assert!(
                        (*a as f64 - b).abs() < 2e-3,
                        "{name} {mode:?} (share {share}), path of {} vertices: strategy {i} \
                         weighs {a}, the \
                         oracle's densities give {b} (all: {w:?} vs {oracle:?})",
                        verts.len()
                    );
                    worst_oracle = worst_oracle.max((*a as f64 - b).abs());
                }
                worst = worst.max((sum - 1.0).abs());
                checked[verts.len()] += 1;
            }
            rng.next_u64();
        }
        eprintln!(
            "{name}: paths checked by length {checked:?}, worst |sum − 1| {worst:e}, worst \
             |weight − oracle's| {worst_oracle:e}"
        );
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
