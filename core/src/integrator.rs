//! Camera-path integrator. At each hit: emission (when reached directly or
//! through perfect specular bounces), perfect specular reflection/refraction by
//! continuing the path, and at the first non-specular hit direct lighting by
//! light sampling and BSDF sampling combined by MIS. Photon-map terms
//! (caustics, final gathering) plug in at that same non-specular hit.

use crate::bsdf::{Material, TransportMode};
use crate::film::TileStats;
use crate::geometry::{Ray, SurfacePoint};
use crate::light::Light;
use crate::math::{power_heuristic, Frame};
use crate::rng::Rng;
use crate::scene::{Intersection, Scene};
use crate::Rgb;
use glam::Vec3;

/// A hit prepared for shading: oriented normals, local frame, outgoing direction.
pub struct Shading<'a> {
    pub sp: SurfacePoint,
    pub frame: Frame,
    pub wo: Vec3,
    pub wo_local: Vec3,
    pub material: &'a Material,
}

impl<'a> Shading<'a> {
    /// Orients the hit toward `wo`. Returns None when a one-sided reflector is seen from behind (black).
    pub fn new(scene: &'a Scene, hit: &Intersection, wo: Vec3) -> Option<Shading<'a>> {
        let material = scene.material(hit.object);
        let two_sided = scene.objects[hit.object as usize].two_sided;
        let mut sp = hit.sp;
        if !material.is_transmissive() && sp.ng.dot(wo) < 0.0 {
            if !two_sided {
                return None;
            }
            sp.ng = -sp.ng;
            sp.ns = -sp.ns;
        }
        let frame = Frame::from_z(sp.ns);
        let wo_local = frame.to_local(wo);
        Some(Shading {
            sp,
            frame,
            wo,
            wo_local,
            material,
        })
    }

    /// f(wo, wi) |cos θi| for a world-space wi, zero for reflectors when wi is below the geometric surface.
    pub fn f_cos(&self, wi: Vec3) -> Rgb {
        if !self.material.is_transmissive() && wi.dot(self.sp.ng) <= 0.0 {
            return Rgb::ZERO;
        }
        let wi_l = self.frame.to_local(wi);
        self.material.eval(self.wo_local, wi_l) * wi_l.z.abs()
    }
}

/// Emitted radiance toward `wo` at a hit, if its object is an area light.
pub fn emitted(scene: &Scene, hit: &Intersection, wo: Vec3) -> Rgb {
    match scene.objects[hit.object as usize].light {
        Some(li) => match &scene.lights[li as usize] {
            Light::Area(a) => a.le(hit.sp.ng, wo),
            _ => Rgb::ZERO,
        },
        None => Rgb::ZERO,
    }
}

/// Direct lighting at a non-specular hit: one light sample and one BSDF sample, MIS-weighted.
pub fn direct_lighting(scene: &Scene, sh: &Shading, rng: &mut Rng, stats: &mut TileStats) -> Rgb {
    let mut l = Rgb::ZERO;
    let (u_sel, u_prim, u_light) = (rng.f32(), rng.f32(), rng.vec2());
    let (u_lobe, u_bsdf) = (rng.f32(), rng.vec2());
    let Some((li, pmf, _)) = scene.light_distr.sample(u_sel) else {
        return l;
    };
    let light = &scene.lights[li];
    let prims = &scene.bvh.prims;
    if let Some(ls) = light.sample_li(&sh.sp, u_prim, u_light, prims) {
        let f = sh.f_cos(ls.wi);
        if f != Rgb::ZERO {
            stats.shadow_rays += 1;
            if !scene.occluded(&sh.sp.spawn_ray_to(&ls.p_light)) {
                if ls.delta {
                    l += f * ls.li / pmf;
                } else {
                    let pdf_light = pmf * ls.pdf;
                    let pdf_bsdf = sh.material.pdf(sh.wo_local, sh.frame.to_local(ls.wi));
                    l += f * ls.li * (power_heuristic(pdf_light, pdf_bsdf) / pdf_light);
                }
            }
        }
    }
    // BSDF sampling finds area lights the light sample would reach only with low density.
    if light.is_delta() && scene.lights.iter().all(Light::is_delta) {
        return l;
    }
    let Some(bs) = sh
        .material
        .sample(sh.wo_local, u_lobe, u_bsdf, TransportMode::Radiance)
    else {
        return l;
    };
    if bs.delta {
        return l;
    }
    let wi = sh.frame.to_world(bs.wi);
    let f = sh.f_cos(wi);
    if f == Rgb::ZERO {
        return l;
    }
    stats.bounce_rays += 1;
    let ray = sh.sp.spawn_ray(wi);
    if let Some(hit) = scene.intersect(&ray) {
        if let Some(k) = scene.objects[hit.object as usize].light {
            let le = emitted(scene, &hit, -wi);
            if le != Rgb::ZERO {
                let pdf_light = scene.light_distr.pmf(k as usize)
                    * scene.lights[k as usize].pdf_li(sh.sp.p, &hit.sp);
                l += f * le * (power_heuristic(bs.pdf, pdf_light) / bs.pdf);
            }
        }
    }
    l
}

/// Hooks for estimates that need more than the scene (photon maps); the
/// renderer-core integrator uses `NoPhotons`.
pub trait SurfaceEstimates: Sync {
    /// Caustic radiance toward `wo` at a non-specular camera-path hit (light → specular+ → here).
    fn caustic(&self, scene: &Scene, sh: &Shading, stats: &mut TileStats) -> Rgb;
    /// Indirect radiance toward `wo` at a non-specular camera-path hit: light that reached a
    /// non-specular surface before this one. `bounces` scatterings happened before this hit.
    fn indirect(
        &self,
        scene: &Scene,
        sh: &Shading,
        bounces: u32,
        rng: &mut Rng,
        stats: &mut TileStats,
    ) -> Rgb;
}

pub struct NoPhotons;

impl SurfaceEstimates for NoPhotons {
    fn caustic(&self, _: &Scene, _: &Shading, _: &mut TileStats) -> Rgb {
        Rgb::ZERO
    }
    fn indirect(&self, _: &Scene, _: &Shading, _: u32, _: &mut Rng, _: &mut TileStats) -> Rgb {
        Rgb::ZERO
    }
}

/// Which terms of the estimate at the first non-specular hit a render adds up. A full render
/// uses all; the sweep renders terms alone to measure each one's error against a reference
/// split the same way (tools/reference/).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Terms {
    /// Emission seen through specular chains and direct lighting.
    pub direct: bool,
    pub caustic: bool,
    pub indirect: bool,
}

impl Terms {
    pub const ALL: Terms = Terms {
        direct: true,
        caustic: true,
        indirect: true,
    };
    pub const DIRECT: Terms = Terms {
        direct: true,
        caustic: false,
        indirect: false,
    };
    pub const CAUSTIC: Terms = Terms {
        direct: false,
        caustic: true,
        indirect: false,
    };
    pub const INDIRECT: Terms = Terms {
        direct: false,
        caustic: false,
        indirect: true,
    };
}

/// Radiance along a camera ray. `max_depth` bounds the number of scattering events.
pub fn li(
    scene: &Scene,
    estimates: &dyn SurfaceEstimates,
    mut ray: Ray,
    max_depth: u32,
    terms: Terms,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    let mut bounces = 0u32;
    loop {
        let Some(hit) = scene.intersect(&ray) else {
            if terms.direct {
                l += beta * scene.background;
            }
            break;
        };
        let wo = -ray.d.normalize();
        // Reached directly or through perfect specular bounces only: no MIS partner.
        if terms.direct {
            l += beta * emitted(scene, &hit, wo);
        }
        if bounces >= max_depth {
            break;
        }
        let Some(sh) = Shading::new(scene, &hit, wo) else {
            break;
        };
        if sh.material.is_delta() {
            let Some(bs) =
                sh.material
                    .sample(sh.wo_local, rng.f32(), rng.vec2(), TransportMode::Radiance)
            else {
                break;
            };
            let wi = sh.frame.to_world(bs.wi);
            // Reflection must leave on the side it came from; refraction must cross.
            let reflected = bs.wi.z * sh.wo_local.z > 0.0;
            if (wi.dot(sh.sp.ng) > 0.0) != (wo.dot(sh.sp.ng) > 0.0) && reflected {
                break;
            }
            beta *= bs.weight();
            if beta == Rgb::ZERO {
                break;
            }
            bounces += 1;
            stats.bounce_rays += 1;
            ray = sh.sp.spawn_ray(wi);
            continue;
        }
        if terms.direct {
            l += beta * direct_lighting(scene, &sh, rng, stats);
        }
        if terms.caustic {
            l += beta * estimates.caustic(scene, &sh, stats);
        }
        if terms.indirect {
            l += beta * estimates.indirect(scene, &sh, bounces, rng, stats);
        }
        break;
    }
    l
}
