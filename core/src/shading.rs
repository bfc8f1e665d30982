//! What every integrator does at a hit: orient it for shading (`Shading`), read an area
//! light's emission, and estimate direct lighting by light sampling and BSDF sampling
//! combined by MIS.

use crate::film::TileStats;
use crate::geometry::SurfacePoint;
use crate::light::Light;
use crate::materials::{Material, TransportMode};
use crate::math::{power_heuristic, Frame};
use crate::rng::Rng;
use crate::scene::{Intersection, Scene};
use crate::Rgb;
use glam::Vec3;

/// A hit prepared for shading: oriented normals, local frame, outgoing direction.
#[derive(Clone)]
pub struct Shading<'a> {
    pub sp: SurfacePoint,
    pub frame: Frame,
    pub wo: Vec3,
    pub wo_local: Vec3,
    /// The object's material at this point (a textured albedo looked up).
    pub material: std::borrow::Cow<'a, Material>,
    /// The scene object hit.
    pub object: u32,
    /// Texture coordinates of the point.
    pub uv: glam::Vec2,
    /// Its vertex colour (1 where the mesh has none).
    pub colour: Rgb,
    /// The bump-terminator shadowing's α² where a normal or bump map set the shading normal
    /// (`bump_shadowing`), 0 elsewhere.
    pub bump_alpha2: f32,
    /// The frame's turn about the normal (`Frame::from_z_turned`): toward the tangent for
    /// an anisotropic material, 0 otherwise.
    pub turn: f32,
}

/// α² = tan²θd / 8 of Conty Estevez et al. 2019 ("A Microfacet-Based Shadowing Function to
/// Solve the Bump Terminator Problem", Ray Tracing Gems ch. 12), θd between the geometric
/// and the mapped normal, where `object`'s material maps its normals Mitsuba's way
/// (`NormalMap::shadows`); 0 elsewhere.
pub fn bump_alpha2(scene: &Scene, object: u32, ng: Vec3, ns: Vec3) -> f32 {
    let m = scene.objects[object as usize].material as usize;
    if !scene.material_maps[m].normal.is_some_and(|n| n.shadows()) {
        return 0.0;
    }
    let cos_d = ng.dot(ns).abs().min(1.0);
    if cos_d <= 0.0 {
        return 1.0;
    }
    (0.125 * (1.0 - cos_d * cos_d) / (cos_d * cos_d)).clamp(0.0, 1.0)
}

impl<'a> Shading<'a> {
    /// Orients the hit toward `wo`. Returns None when a one-sided reflector is seen from behind (black).
    pub fn new(scene: &'a Scene, hit: &Intersection, wo: Vec3) -> Option<Shading<'a>> {
        let mut material = scene.material_at(hit.object, hit.uv, hit.colour);
        let object = &scene.objects[hit.object as usize];
        let mut hit = *hit;
        let back = !material.is_transmissive() && hit.sp.ng.dot(wo) < 0.0;
        if back {
            if !object.two_sided {
                return None;
            }
            if let Some(b) = object.back {
                // The back side's own material (and its maps), as its own object.
                hit.object = b;
                material = scene.material_at(b, hit.uv, hit.colour);
            }
        }
        let mut sp = hit.sp;
        // A mapped normal the viewer is below shades black, as in pbrt. Mitsuba 3 mirrors it
        // about the unperturbed normal instead, a rule that depends on the viewing side:
        // the BSDF would stop being reciprocal, and light paths (lt, bpt, vcm, photons) would
        // see another surface than camera paths.
        if let Some(n) = scene.mapped_normal(&hit) {
            sp.ns = n;
        }
        if back {
            sp.ng = -sp.ng;
            sp.ns = -sp.ns;
        }
        let turn = if material.is_anisotropic() {
            scene
                .tangent(&hit)
                .map_or(0.0, |t| Frame::turn_toward(sp.ns, t))
        } else {
            0.0
        };
        let frame = Frame::from_z_turned(sp.ns, turn);
        let wo_local = frame.to_local(wo);
        let bump_alpha2 = bump_alpha2(scene, hit.object, sp.ng, sp.ns);
        Some(Shading {
            sp,
            frame,
            wo,
            wo_local,
            material,
            object: hit.object,
            uv: hit.uv,
            colour: hit.colour,
            bump_alpha2,
            turn,
        })
    }

    /// The shadowing of light arriving from `w_light` on a surface whose mapped normal
    /// tilts away from the geometric one: 2 / (1 + √(1 + α² tan²θi)), θi from the geometric
    /// normal (Conty Estevez et al. 2019), as Mitsuba 3's `normalmap` and `bumpmap` weigh
    /// the light side. 1 without a map. It multiplies f on the light's side in both transport
    /// modes, so light and camera paths see one BSDF.
    pub fn bump_shadowing(&self, w_light: Vec3) -> f32 {
        if self.bump_alpha2 <= 0.0 {
            return 1.0;
        }
        let cos_i = w_light.dot(self.sp.ng).abs().max(1e-6);
        let tan2_i = (1.0 - cos_i * cos_i).max(0.0) / (cos_i * cos_i);
        2.0 / (1.0 + (1.0 + self.bump_alpha2 * tan2_i).sqrt())
    }

    /// `bump_shadowing` of the light's side of the pair (`wo`, `wi`) in `mode`.
    pub fn bump_shadowing_mode(&self, wi: Vec3, mode: TransportMode) -> f32 {
        match mode {
            TransportMode::Radiance => self.bump_shadowing(wi),
            TransportMode::Importance => self.bump_shadowing(self.wo),
        }
    }

    /// f(wo, wi) |cos θi| for a world-space wi, zero for reflectors when wi is below the geometric surface.
    pub fn f_cos(&self, wi: Vec3) -> Rgb {
        self.f_cos_mode(wi, TransportMode::Radiance)
    }

    /// `f_cos` for light (`Radiance`) or importance (`Importance`: `wo` toward the light
    /// side, `wi` toward the camera) flowing through the hit.
    pub fn f_cos_mode(&self, wi: Vec3, mode: TransportMode) -> Rgb {
        if !self.arrives_on_shaded_side(wi) {
            return Rgb::ZERO;
        }
        let wi_l = self.frame.to_local(wi);
        let f = self.material.eval(self.wo_local, wi_l, mode) * self.bump_shadowing_mode(wi, mode);
        if mode == TransportMode::Importance && self.sp.ns != self.sp.ng {
            // The adjoint BSDF with shading normals (Veach 1997, §5.3): importance scatters
            // with |wo·ns| |wi·ng| / |wo·ng| where radiance has |wi·ns|.
            return f * self.shading_normal_correction(wi) * wi_l.z.abs();
        }
        f * wi_l.z.abs()
    }

    /// Whether light arriving from `wi` (toward the light) can scatter toward `wo`: from
    /// the side the geometric normal faces, or either side of a transmissive material.
    pub fn arrives_on_shaded_side(&self, wi: Vec3) -> bool {
        self.material.is_transmissive() || wi.dot(self.sp.ng) > 0.0
    }

    /// |wo·ns| |wi·ng| / (|wo·ng| |wi·ns|): what importance (light paths, photons) carries
    /// through this point beyond f |wi·ns| when its shading normal is not the surface's
    /// (Veach 1997, eq. 5.19); 1 where they agree.
    pub fn shading_normal_correction(&self, wi: Vec3) -> f32 {
        let (ns, ng) = (self.sp.ns, self.sp.ng);
        let den = self.wo.dot(ng).abs() * wi.dot(ns).abs();
        if den <= 0.0 {
            return 0.0;
        }
        self.wo.dot(ns).abs() * wi.dot(ng).abs() / den
    }
}

/// Emitted radiance toward `wo` at a hit, if its object is an area light.
pub fn emitted(scene: &Scene, hit: &Intersection, wo: Vec3) -> Rgb {
    match scene.objects[hit.object as usize].light {
        Some(li) => match &scene.lights[li as usize] {
            Light::Area(a) => a.le(hit.sp.ng, wo, hit.uv),
            _ => Rgb::ZERO,
        },
        None => Rgb::ZERO,
    }
}

/// The light-sampling half of direct lighting: one light picked by power, one point on it,
/// a shadow ray, weighted by the power heuristic against BSDF sampling of the same direction
/// (delta lights take weight 1). Returns the estimate and the light picked.
pub fn light_sample_mis(
    scene: &Scene,
    sh: &Shading,
    (u_sel, u_prim, u_light): (f32, f32, glam::Vec2),
    stats: &mut TileStats,
) -> (Rgb, Option<usize>) {
    let mut l = Rgb::ZERO;
    let Some((li, pmf)) = scene.light_distr.sample_pmf(u_sel) else {
        return (l, None);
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
                    let pdf_bsdf = sh.material.pdf(
                        sh.wo_local,
                        sh.frame.to_local(ls.wi),
                        TransportMode::Radiance,
                    );
                    l += f * ls.li * (power_heuristic(pdf_light, pdf_bsdf) / pdf_light);
                }
            }
        }
    }
    (l, Some(li))
}

/// The density with which light sampling at `from` picks the point `hit` of an area light
/// (0 for hits on anything else): the MIS partner of a BSDF-sampled ray that found a light.
pub fn light_pdf(scene: &Scene, from: Vec3, hit: &Intersection) -> f32 {
    match scene.objects[hit.object as usize].light {
        Some(k) => {
            scene.light_distr.pmf(k as usize) * scene.lights[k as usize].pdf_li(from, &hit.sp)
        }
        None => 0.0,
    }
}

/// Direct lighting at a non-specular hit: one light sample and one BSDF sample, MIS-weighted.
pub fn direct_lighting(scene: &Scene, sh: &Shading, rng: &mut Rng, stats: &mut TileStats) -> Rgb {
    rng.begin_event();
    let u = (rng.f32(), rng.f32(), rng.vec2());
    rng.begin_event();
    let (u_lobe, u_bsdf) = (rng.f32(), rng.vec2());
    let (l, picked) = light_sample_mis(scene, sh, u, stats);
    let Some(li) = picked else {
        return l;
    };
    let light = &scene.lights[li];
    // BSDF sampling finds area lights the light sample would reach only with low density.
    let mut l = l;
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
    let ray = sh.sp.spawn_ray(wi);
    if !scene.may_hit_emitter(&ray) {
        return l;
    }
    stats.bounce_rays += 1;
    if let Some(hit) = scene.intersect(&ray) {
        let le = emitted(scene, &hit, -wi);
        if le != Rgb::ZERO {
            let pdf_light = light_pdf(scene, sh.sp.p, &hit);
            l += f * le * (power_heuristic(bs.pdf, pdf_light) / bs.pdf);
        }
    } else {
        let (le, pdf_light) = scene.escaped(wi);
        if le != Rgb::ZERO {
            l += f * le * (power_heuristic(bs.pdf, pdf_light) / bs.pdf);
        }
    }
    l
}
