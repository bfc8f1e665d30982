//! `pm`'s estimate along a camera path: emission and specular bounces to the first
//! non-specular hit, then direct light, caustics from the caustic map, indirect light by
//! final gathering (`gather`) and, at translucent surfaces, the subsurface clouds.

use super::gather::final_gather;
use super::Terms;
use crate::film::TileStats;
use crate::geometry::Ray;
use crate::integrators::subsurface::single_scattering;
use crate::materials::diffusion::Single;
use crate::materials::{Material, TransportMode};
use crate::path::{walk, Event, Step, Walk};
use crate::photon::PhotonMaps;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::shading::{direct_lighting, emitted, Shading};
use crate::Rgb;
use std::time::Instant;

/// Photon-map estimates at a non-specular camera hit; `NoPhotons` renders direct light only.
pub trait SurfaceEstimates: Sync {
    /// Caustic radiance toward `wo` (light → specular+ → here). `memo` carries the pixel's
    /// last estimate, which nearby samples of the same pixel may reuse. `bounces` scatterings
    /// happened before this hit.
    fn caustic(
        &self,
        scene: &Scene,
        sh: &Shading,
        bounces: u32,
        memo: &mut CausticMemo,
        stats: &mut TileStats,
    ) -> Rgb;
    /// Indirect radiance toward `wo`: light that reached a non-specular surface before this
    /// one. `bounces` scatterings happened before this hit.
    fn indirect(
        &self,
        scene: &Scene,
        sh: &Shading,
        bounces: u32,
        rng: &mut Rng,
        stats: &mut TileStats,
    ) -> Rgb;
    /// At a translucent surface with a point cloud: the light that scattered under the
    /// surface and leaves toward `wo` (Ft(wo)/(π(1 − F̄)) Mo); None without a cloud.
    fn subsurface(&self, _sh: &Shading) -> Option<Rgb> {
        None
    }
}

pub struct NoPhotons;

/// A pixel's last caustic estimate. The k-nearest estimate is deterministic given the map: a
/// blur of radius r over the photons. Samples of one pixel that hit the same object within
/// δ = r/2 of the last estimate's point, with the same normal, on a Lambertian surface (whose
/// estimate does not depend on wo), reuse it: in effect a second blur of radius ≤ r/2 (a kernel
/// ≈ √(1 + 1/4) ≈ 1.12× as wide). Where photons are sparse r is large and most samples reuse;
/// in a bright caustic r shrinks below the pixel's footprint and every sample estimates
/// afresh. Measured (cornell-spheres, 128², 16 spp, caustic term alone): lookups 242k → 96k,
/// RMSE against Mitsuba's caustic term 0.008520 → 0.008530.
#[derive(Default)]
pub struct CausticMemo {
    /// (object, point, normal, r², photon depth limit, estimate).
    last: Option<(u32, glam::Vec3, glam::Vec3, f32, u32, Rgb)>,
}

/// Reuse within this fraction of the estimate's radius.
const MEMO_REUSE: f32 = 0.5;

impl CausticMemo {
    fn reuse(&self, sh: &Shading, limit: u32) -> Option<Rgb> {
        let (object, p, n, r2, l, v) = self.last?;
        let near = object == sh.object
            && l == limit
            && (sh.sp.p - p).length_squared() <= MEMO_REUSE * MEMO_REUSE * r2
            && n.dot(sh.sp.ng) > 0.999;
        near.then_some(v)
    }
    fn store(&mut self, sh: &Shading, limit: u32, v: Rgb, r2: f32) {
        self.last = sh
            .material
            .is_lambertian()
            .then_some((sh.object, sh.sp.p, sh.sp.ng, r2, limit, v));
    }
}

impl SurfaceEstimates for NoPhotons {
    fn caustic(
        &self,
        _: &Scene,
        _: &Shading,
        _: u32,
        _: &mut CausticMemo,
        _: &mut TileStats,
    ) -> Rgb {
        Rgb::ZERO
    }
    fn indirect(&self, _: &Scene, _: &Shading, _: u32, _: &mut Rng, _: &mut TileStats) -> Rgb {
        Rgb::ZERO
    }
}

impl SurfaceEstimates for PhotonMaps {
    fn subsurface(&self, sh: &Shading) -> Option<Rgb> {
        let Material::Subsurface(m) = &*sh.material else {
            return None;
        };
        let cloud = self.subsurface.iter().find(|c| c.object == sh.object)?;
        let mo = cloud.mo(m, sh.sp.p, self.settings.subsurface_error);
        Some(m.exit_weight(sh.wo_local.z) * mo)
    }

    fn caustic(
        &self,
        _: &Scene,
        sh: &Shading,
        bounces: u32,
        memo: &mut CausticMemo,
        stats: &mut TileStats,
    ) -> Rgb {
        // Camera segments so far: bounces + 1; the whole path has at most max_depth + 1.
        let limit = self.max_depth.saturating_sub(bounces);
        if self.caustic.is_empty() || limit == 0 {
            return Rgb::ZERO;
        }
        if let Some(v) = memo.reuse(sh, limit) {
            return v;
        }
        stats.photon_lookups += 1;
        let s = &self.settings;
        let (l, r2) = self.radiance_estimate(
            &self.caustic,
            s.caustic_k,
            s.caustic_radius,
            sh,
            true,
            limit,
        );
        memo.store(sh, limit, l, r2);
        l
    }

    fn indirect(
        &self,
        scene: &Scene,
        sh: &Shading,
        bounces: u32,
        rng: &mut Rng,
        stats: &mut TileStats,
    ) -> Rgb {
        if self.global.is_empty() || self.settings.gather_rays == 0 || bounces + 1 >= self.max_depth
        {
            return Rgb::ZERO;
        }
        // Segments at a gather hit: bounces + 2 (+ the gather's specular bounces).
        let limit = self.max_depth.saturating_sub(bounces + 1);
        // Records were gathered for hits seen directly; through specular bounces they hold
        // while the depth limit still admits every photon.
        if let Some(cache) = &self.cache {
            if sh.material.is_lambertian() && (bounces == 0 || limit >= self.global_max_depth) {
                // Not timed: two clock reads cost more than most interpolations.
                if let Some(e) = cache.interpolate(sh.sp.p, sh.frame.z) {
                    return sh.material.lambertian() * crate::math::INV_PI * e;
                }
                stats.ic_misses += 1;
            }
        }
        let t0 = Instant::now();
        let l = final_gather(self, scene, sh, limit, rng, stats);
        stats.gather_seconds += t0.elapsed().as_secs_f64();
        l
    }
}

/// Radiance along a camera ray: emission reached directly or through perfect specular
/// bounces (no MIS partner), then at the first non-specular hit direct light, caustics and
/// indirect light. `max_depth` bounds the number of scattering events.
#[allow(clippy::too_many_arguments)]
pub fn li(
    scene: &Scene,
    estimates: &dyn SurfaceEstimates,
    ray: Ray,
    max_depth: u32,
    terms: Terms,
    rng: &mut Rng,
    memo: &mut CausticMemo,
    stats: &mut TileStats,
) -> Rgb {
    let mut l = Rgb::ZERO;
    // The last scattering was at a traced material (not a delta one), whose direct lighting
    // already counted what this ray finds on lights, by MIS.
    let mut after_traced = false;
    let cfg = Walk::without_roulette(TransportMode::Radiance, u32::MAX);
    walk(
        scene,
        ray,
        Rgb::ONE,
        0.0,
        &cfg,
        rng,
        None,
        |ev, rng| match ev {
            Event::Escaped {
                ray, beta, bounces, ..
            } => {
                stats.bounce_rays += (bounces > 0) as u64;
                // Only the eye and specular bounces come before: the environment in full.
                if terms.direct && !after_traced {
                    l += beta * (scene.background + scene.escaped(ray.d).0);
                }
                Step::Stop
            }
            Event::Vertex(v) => {
                stats.bounce_rays += (v.bounces > 0) as u64;
                if terms.direct && !after_traced {
                    l += v.beta * emitted(scene, &v.hit, v.wo);
                }
                // Whatever scatters on from here (a delta or a mixed material's mirror lobe)
                // reaches emission no light sample here counted, unless set again below.
                after_traced = false;
                if v.bounces >= max_depth {
                    return Step::Stop;
                }
                let Some(sh) = &v.sh else {
                    return Step::Stop;
                };
                if v.delta {
                    return Step::Scatter;
                }
                if sh.material.is_traced() {
                    if terms.direct {
                        l += v.beta * direct_lighting(scene, sh, rng, stats);
                    }
                    after_traced = true;
                    return Step::Scatter;
                }
                if let (Some(ss), Material::Subsurface(m)) =
                    (estimates.subsurface(sh), &*sh.material)
                {
                    let sub = Subsurface { ss, m };
                    let rest = max_depth - v.bounces;
                    sub.add(
                        &mut l,
                        v.beta,
                        (scene, estimates, sh),
                        rest,
                        terms,
                        rng,
                        memo,
                        stats,
                    );
                    return Step::Stop;
                }
                if terms.direct {
                    l += v.beta * direct_lighting(scene, sh, rng, stats);
                }
                if terms.caustic {
                    l += v.beta * estimates.caustic(scene, sh, v.bounces, memo, stats);
                }
                if terms.indirect {
                    l += v.beta * estimates.indirect(scene, sh, v.bounces, rng, stats);
                }
                // A mixed material's mirror lobe, traced on like a perfect specular bounce.
                if sh.material.is_mixed() {
                    Step::ScatterDelta
                } else {
                    Step::Stop
                }
            }
        },
    );
    l
}

/// A camera hit on a translucent object with its point cloud's estimate `ss`.
struct Subsurface<'m> {
    ss: Rgb,
    m: &'m crate::materials::Subsurface,
}

impl Subsurface<'_> {
    /// Adds to `l`, times `beta`: the BSSRDF's diffusion term (all light entering nearby),
    /// and the boundary's reflection (a mirror, or one sample of a rough lobe), traced on with
    /// `rest` scattering events left.
    #[allow(clippy::too_many_arguments)]
    fn add(
        &self,
        l: &mut Rgb,
        beta: Rgb,
        (scene, estimates, sh): (&Scene, &dyn SurfaceEstimates, &crate::shading::Shading),
        rest: u32,
        terms: Terms,
        rng: &mut Rng,
        memo: &mut CausticMemo,
        stats: &mut TileStats,
    ) {
        let m = self.m;
        if terms.direct {
            *l += beta * self.ss;
            if m.single == Single::Lights {
                *l += beta * single_scattering(scene, sh, m, rng, stats);
            }
        }
        let u = if m.alpha > 0.0 {
            glam::Vec2::new(rng.f32(), rng.f32())
        } else {
            glam::Vec2::ZERO
        };
        if let (Some((wl, weight)), true) = (m.sample_reflection(sh.wo_local, u), rest > 1) {
            let wi = sh.frame.to_world(wl);
            let ray = sh.sp.spawn_ray(wi);
            *l += beta * weight * li(scene, estimates, ray, rest - 1, terms, rng, memo, stats);
        }
    }
}
