//! `vcm`'s camera pass: a camera path's vertices light-sampled, connected to their light path
//! and merged with the light vertices near them, each weighted by MIS.

use super::*;

/// Light sampling at a camera vertex, MIS-weighted against the other strategies.
fn direct(
    scene: &Scene,
    sh: &Shading,
    cam: &SubpathMis,
    f: &MisFactors,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    rng.begin_event();
    let (u_sel, u_prim, u) = (rng.f32(), rng.f32(), rng.vec2());
    let Some((li, pmf)) = scene.light_distr.sample_pmf(u_sel) else {
        return Rgb::ZERO;
    };
    let light = &scene.lights[li];
    let Some(ls) = light.sample_li(&sh.sp, u_prim, u, &scene.bvh.prims) else {
        return Rgb::ZERO;
    };
    let fc = sh.f_cos(ls.wi);
    if fc == Rgb::ZERO {
        return Rgb::ZERO;
    }
    let w = weight_direct(light, pmf, &ls, sh, cam, f);
    let pdf_light = (!ls.delta).then_some(pmf * ls.pdf);
    stats.shadow_rays += 1;
    if scene.occluded(&sh.sp.spawn_ray_to(&ls.p_light)) {
        return Rgb::ZERO;
    }
    fc * ls.li * (w / pdf_light.unwrap_or(pmf))
}

/// Connections of a camera vertex (after `bounces` camera bounces) to a light path's vertices.
#[allow(clippy::too_many_arguments)]
fn connect(
    scene: &Scene,
    sh: &Shading,
    cam: &SubpathMis,
    bounces: u32,
    light_path: &[LightVertex],
    max_depth: u32,
    f: &MisFactors,
    stats: &mut TileStats,
) -> Rgb {
    let mut sum = Rgb::ZERO;
    for lv in light_path {
        if bounces + lv.bounces + 2 > max_depth || lv.object as usize >= scene.objects.len() {
            continue;
        }
        let lsh = lv.shading(scene);
        let d = lsh.sp.p - sh.sp.p;
        let d2 = d.length_squared();
        if d2.is_nan() || d2 <= 0.0 {
            continue;
        }
        let dir = d / d2.sqrt();
        let f_cam = sh.f_cos(dir);
        if f_cam == Rgb::ZERO {
            continue;
        }
        let f_light = lsh.f_cos_mode(-dir, TransportMode::Importance);
        if f_light == Rgb::ZERO {
            continue;
        }
        let w = weight_connect(sh, cam, &lsh, &lv.mis(), f);
        stats.shadow_rays += 1;
        if scene.occluded(&sh.sp.spawn_ray_to(&lsh.sp)) {
            continue;
        }
        sum += f_cam * f_light * Rgb::from(lv.beta) * (w / d2);
    }
    sum
}

/// Minimum cosine between a camera vertex's normal and a light vertex's for a merge, as for
/// photons (keeps light from leaking through thin walls and around corners).
const NORMAL_COMPAT: f32 = 0.7;

/// Merges at a camera vertex (after `bounces` camera bounces): Σ w f β / (π r² N).
#[allow(clippy::too_many_arguments)]
fn merge(
    scene: &Scene,
    data: &VcmData,
    (grid, slots): &(HashGrid, Vec<MergeVertex>),
    sh: &Shading,
    cam: &SubpathMis,
    bounces: u32,
    max_depth: u32,
    stats: &mut TileStats,
) -> Rgb {
    stats.photon_lookups += 1;
    let mut sum = Rgb::ZERO;
    let f = &data.factors;
    grid.query_chunks(sh.sp.p, slots, |chunk| {
        for &slot in chunk {
            let lv = &slots[slot as usize];
            if bounces + lv.bounces + 1 > max_depth || lv.object as usize >= scene.objects.len() {
                continue;
            }
            let wi = lv.wo;
            if lv.ng.dot(sh.sp.ng) < NORMAL_COMPAT || !sh.arrives_on_shaded_side(wi) {
                continue;
            }
            let wi_l = sh.frame.to_local(wi);
            let fv = sh.material.eval(sh.wo_local, wi_l, TransportMode::Radiance)
                * sh.bump_shadowing(wi);
            if fv == Rgb::ZERO {
                continue;
            }
            let w = weight_merge(sh, cam, wi, &lv.mis(), f);
            sum += fv * lv.beta * w;
        }
    });
    let r = data.radius;
    sum / (PI * r * r * data.light_paths as f32)
}

/// Radiance along camera ray `ray` of sample `sample` of pixel `pixel`.
#[allow(clippy::too_many_arguments)]
pub fn li(
    scene: &Scene,
    data: &VcmData,
    ray: Ray,
    pixel: u64,
    sample: u32,
    spp: u32,
    max_depth: u32,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    let mode = data.settings.mode;
    let keep = |s: Strategies| data.settings.strategies.keep(s);
    let f = &data.factors;
    let light_path = data.path(pixel * spp as u64 + sample as u64);
    let mut l = Rgb::ZERO;
    let mut state = data.camera_start(scene, spp, ray.d);
    let mut prev = Prev::Start {
        p: ray.o,
        infinite: false,
    };
    let mut specular_path = true;
    let cfg = Walk {
        mode: TransportMode::Radiance,
        max_vertices: max_depth.saturating_add(1),
        roulette: true,
        roulette_from: 0,
    };
    walk(scene, ray, Rgb::ONE, 0.0, &cfg, rng, None, |ev, rng| {
        let v = match ev {
            Event::Escaped {
                ray,
                beta,
                bounces,
                delta,
                ..
            } => {
                stats.bounce_rays += (bounces > 0) as u64;
                let specular_path = specular_path && (bounces == 0 || delta);
                // The background is no light: only camera paths find it.
                l += beta * scene.background * keep(Strategies::EMISSION);
                let (le, _) = scene.escaped(ray.d);
                if le != Rgb::ZERO {
                    let w = if bounces == 0 || (!mode.connects() && specular_path) {
                        1.0
                    } else if !mode.connects() {
                        0.0
                    } else {
                        weight_escape(scene, &prev, ray.d.normalize(), &state, f, delta)
                    };
                    l += beta * le * (w * keep(Strategies::EMISSION));
                }
                return Step::Stop;
            }
            Event::Vertex(v) => v,
        };
        stats.bounce_rays += (v.bounces > 0) as u64;
        if v.bounces > 0 {
            specular_path &= v.delta_in;
        }
        if !arrive(&mut state, &prev, v, TransportMode::Radiance, f) {
            return Step::Stop;
        }
        let le = emitted(scene, &v.hit, v.wo);
        if le != Rgb::ZERO {
            let w = if v.bounces == 0 || (!mode.connects() && specular_path) {
                1.0
            } else if !mode.connects() {
                0.0
            } else {
                weight_emission(scene, &v.hit, v.wo, &state)
            };
            l += v.beta * le * (w * keep(Strategies::EMISSION));
        }
        let Some(sh) = &v.sh else {
            return Step::Stop;
        };
        if v.bounces >= max_depth {
            return Step::Stop;
        }
        if !v.delta {
            if mode.connects() {
                l += v.beta * direct(scene, sh, &state, f, rng, stats) * keep(Strategies::DIRECT);
                l += v.beta
                    * keep(Strategies::CONNECT)
                    * connect(
                        scene, sh, &state, v.bounces, light_path, max_depth, f, stats,
                    );
            }
            if let Some(grid) = &data.grid {
                l += v.beta
                    * keep(Strategies::MERGE)
                    * merge(scene, data, grid, sh, &state, v.bounces, max_depth, stats);
            }
        }
        prev = Prev::Scattered { sh: sh.clone() };
        Step::Scatter
    });
    l
}
