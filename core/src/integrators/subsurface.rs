//! Single scattering of translucent (`subsurface`) surfaces toward the lights, added at
//! `pm`'s camera hits beside the point cloud's multiple scattering (Jensen et al. 2001, §4).
//!
//! The camera ray refracts into the medium; a point x on it at a distance s drawn from
//! σt e^(−σt s) (one channel's σt, the density the channels' mean) is lit by one light sample
//! along the straight line from x to the light, which leaves the object at xi. Refraction at
//! xi is taken into account as Jensen et al. do: the phase function sees the refracted
//! direction, and the path inside is bent to s′ = s cos θi / cos θt. Radiance enters ×η² into
//! a solid angle ×cos θi / (η² cos θt) and leaves ×1/η², so per light sample
//!   L = Ft(wo) Ft(wi) (cos θi / (η² cos θt)) σs p(cos) e^(−σt (s + s′)) Li / (pdf(s) pdf(light)).
//! Checked against Mitsuba's volpath limited to one scattering (core/tests/subsurface.rs).
//! Only light from emitters is single-scattered here; light that reached the object by a
//! bounce enters through the point cloud's multiple scattering alone.

use crate::geometry::{Ray, SurfacePoint};
use crate::materials::diffusion::hg;
use crate::materials::Subsurface;
use crate::math::exp_rgb;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::shading::Shading;
use crate::Rgb;
use glam::Vec3;

use crate::film::TileStats;

/// Single scattering toward the lights at a camera hit on a translucent surface (Jensen et al.
/// 2001): a point along the refracted camera ray at an exponential distance, lit by one light
/// sample through the boundary where the straight line to the light leaves the object, its
/// length inside bent as refraction would (s′ = s cos θi / cos θt).
pub fn single_scattering(
    scene: &Scene,
    sh: &Shading,
    m: &Subsurface,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    rng.begin_event();
    let (u_ch, u_s) = (rng.f32(), rng.f32());
    let (u_sel, u_prim, u_light) = (rng.f32(), rng.f32(), rng.vec2());
    let wo = sh.wo_local;
    if wo.z <= 0.0 {
        return Rgb::ZERO;
    }
    let eta = m.ior;
    let cos_t = (1.0 - (1.0 - wo.z * wo.z) / (eta * eta)).max(0.0).sqrt();
    let w_in = sh
        .frame
        .to_world(Vec3::new(-wo.x / eta, -wo.y / eta, -cos_t))
        .normalize();
    let sigma_t = m.sigma_a + m.sigma_s;
    // Distance by one channel's σt, density the channels' mean (one-sample MIS).
    let c = ((u_ch * 3.0) as usize).min(2);
    let s = -(1.0 - u_s).ln() / sigma_t[c];
    let pdf_s = (0..3)
        .map(|k| sigma_t[k] * (-sigma_t[k] * s).exp())
        .sum::<f32>()
        / 3.0;
    // Inside the object: the refracted camera ray must not leave it before s.
    stats.bounce_rays += 1;
    let inward = sh.sp.spawn_ray(w_in);
    match scene.intersect(&inward) {
        Some(h) if h.object == sh.object && h.t > s => {}
        _ => return Rgb::ZERO,
    }
    let x = inward.at(s);
    let Some((li, pmf)) = scene.light_distr.sample_pmf(u_sel) else {
        return Rgb::ZERO;
    };
    let at = SurfacePoint {
        p: x,
        p_err: Vec3::ZERO,
        ng: -w_in,
        ns: -w_in,
    };
    let Some(ls) = scene.lights[li].sample_li(&at, u_prim, u_light, &scene.bvh.prims) else {
        return Rgb::ZERO;
    };
    if ls.pdf <= 0.0 || ls.li == Rgb::ZERO {
        return Rgb::ZERO;
    }
    // Where the line to the light leaves the object.
    stats.bounce_rays += 1;
    let Some(exit) = scene.intersect(&Ray::new(x, ls.wi)) else {
        return Rgb::ZERO;
    };
    if exit.object != sh.object {
        return Rgb::ZERO;
    }
    let n_i = if exit.sp.ns.dot(ls.wi) >= 0.0 {
        exit.sp.ns
    } else {
        -exit.sp.ns
    };
    let cos_i = n_i.dot(ls.wi).clamp(0.0, 1.0);
    stats.shadow_rays += 1;
    if scene.occluded(&exit.sp.spawn_ray_to(&ls.p_light)) {
        return Rgb::ZERO;
    }
    let cos_ti = (1.0 - (1.0 - cos_i * cos_i) / (eta * eta)).max(1e-4).sqrt();
    let si = exit.t * cos_i / cos_ti;
    // Travel direction after refraction at the entry, and toward the camera's exit point.
    let dir_in = (-(ls.wi - cos_i * n_i) / eta - cos_ti * n_i).normalize();
    let cos_scatter = dir_in.dot(-w_in);
    let phase = hg(cos_scatter as f64, m.g as f64) as f32;
    // Radiance enters ×η² into a solid angle ×cos θi/(η² cos θt): per outside solid angle
    // the light inside is Ft L cos θi / cos θt. It leaves ×Ft/η².
    let ft =
        (1.0 - m.reflectance(wo.z)) * (1.0 - m.reflectance(cos_i)) * cos_i / (cos_ti * eta * eta);
    let tr = exp_rgb(-sigma_t * (s + si));
    let light_pdf = if ls.delta { pmf } else { pmf * ls.pdf };
    m.sigma_s * tr * ls.li * (ft * phase / (pdf_s * light_pdf))
}
