//! Lights with physical units: point and spot lights by intensity (W/sr),
//! diffuse area emitters by radiance (W m⁻² sr⁻¹), directional lights by
//! irradiance (W/m²). Each reports its power `phi` and samples emission
//! (`sample_le`) for the photon pass, and incident light (`sample_li`) for
//! direct lighting. Bidirectional methods also need the densities of an emitted
//! ray given after the fact (`pdf_le`) and of a point on an area light
//! (`AreaLight::pdf_point`).
//!
//! Emission densities are split as pbrt's: `pdf_pos` per unit area on the light
//! and `pdf_dir` per unit solid angle. A delta in position (point, spot) has
//! `pdf_pos = 1`, a delta in direction (directional) `pdf_dir = 1`; the flags in
//! `EmissionSample` say which.

use crate::envmap::EnvMap;
use crate::geometry::{sphere_point, triangle_point, Primitive, Ray, Shape, SurfacePoint};
use crate::math::{
    sample_cosine_hemisphere, sample_uniform_cone, sample_uniform_disk_concentric,
    sample_uniform_sphere, sample_uniform_triangle, smoothstep, Distribution1D, Frame, INV_PI,
};
use crate::rng::Rng;
use crate::Rgb;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Debug)]
pub struct AreaLight {
    pub radiance: Rgb,
    pub two_sided: bool,
    /// Indices into the BVH's primitive array.
    pub prims: Vec<u32>,
    pub distr: Distribution1D,
    pub area: f32,
    /// An image whose texel multiplies `radiance` at each point (glTF's emissive texture).
    pub texture: Option<std::sync::Arc<EmissionTexture>>,
}

/// A textured emitter's image. Points are still sampled uniformly over the area (the
/// densities every integrator's MIS uses stay those of an untextured light); the texel
/// weights each sample, so photons from one light carry unequal flux where the image varies.
#[derive(Clone, Debug)]
pub struct EmissionTexture {
    pub image: crate::texture::Texture,
    pub transform: Option<[[f32; 3]; 2]>,
    /// Texture coordinates of the corners of each entry of `AreaLight::prims`.
    pub uvs: Vec<[Vec2; 3]>,
    /// The texel's mean over the light's surface, by area: Φ = radiance × mean × π A.
    pub mean: Rgb,
}

impl EmissionTexture {
    pub fn texel(&self, uv: Vec2) -> Rgb {
        self.image
            .lookup(crate::texture::transform_uv(self.transform, uv))
    }
}

#[derive(Clone, Debug)]
pub enum Light {
    Point {
        p: Vec3,
        intensity: Rgb,
    },
    Spot {
        p: Vec3,
        frame: Frame,
        intensity: Rgb,
        cos_total: f32,
        cos_falloff_start: f32,
        falloff: crate::scene::format::SpotFalloff,
    },
    Area(AreaLight),
    /// A pinhole projecting an image (Mitsuba's `projector`; `light/projector.rs`).
    Projector(Box<Projector>),
    /// `w` is the direction light travels; the scene's bounding sphere sizes the emitting disk.
    Directional {
        w: Vec3,
        irradiance: Rgb,
        center: Vec3,
        radius: f32,
    },
    /// Light from infinitely far away in every direction; emission leaves a disk of the scene's
    /// bounding sphere's radius facing the sampled direction, as for `Directional`.
    Environment {
        map: std::sync::Arc<EnvMap>,
        center: Vec3,
        radius: f32,
    },
}

/// Incident light at a reference point from one light sample.
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    pub wi: Vec3,
    pub li: Rgb,
    /// Solid-angle pdf (1 for delta lights).
    pub pdf: f32,
    /// Where the shadow ray ends.
    pub p_light: SurfacePoint,
    pub delta: bool,
}

/// A photon's start: its ray, the surface normal there, and its flux.
#[derive(Clone, Copy, Debug)]
pub struct EmissionSample {
    pub ray: Ray,
    pub p: SurfacePoint,
    /// Texture coordinates of the origin on a textured area light ((0, 0) otherwise).
    pub uv: Vec2,
    /// Le |cos| / (pdf_pos pdf_dir): the flux of one photon times the number shot from this light.
    pub beta: Rgb,
    /// Area density of the ray's origin (1 for a delta position).
    pub pdf_pos: f32,
    /// Solid-angle density of its direction (1 for a delta direction).
    pub pdf_dir: f32,
    pub delta_pos: bool,
    pub delta_dir: bool,
}

impl AreaLight {
    /// A point uniform over the light's area (pdf 1 / area), and its texture coordinates
    /// when the light is textured ((0, 0) otherwise).
    pub(crate) fn sample_point(
        &self,
        prims: &[Primitive],
        u_prim: f32,
        u: Vec2,
    ) -> Option<(SurfacePoint, Vec2)> {
        let i = self.distr.sample_index(u_prim)?;
        let prim = &prims[self.prims[i] as usize];
        Some(match prim.shape {
            Shape::Triangle { p, n } => {
                let b = sample_uniform_triangle(u);
                let uv = match &self.texture {
                    Some(t) => {
                        let c = t.uvs[i];
                        c[0] * b[0] + c[1] * b[1] + c[2] * b[2]
                    }
                    None => Vec2::ZERO,
                };
                (triangle_point(p, n, b, 6), uv)
            }
            Shape::Sphere { center, radius } => (
                sphere_point(center, radius, sample_uniform_sphere(u)),
                Vec2::ZERO,
            ),
        })
    }

    /// Area density of `sample_point`: points are uniform over the light's surface.
    pub fn pdf_point(&self) -> f32 {
        if self.area > 0.0 {
            1.0 / self.area
        } else {
            0.0
        }
    }

    /// Solid-angle density of emitting toward `w` from a point with geometric normal `n`:
    /// cosine-weighted about the side picked (each side with probability ½ if two-sided).
    pub fn pdf_dir(&self, n: Vec3, w: Vec3) -> f32 {
        let cos = n.dot(w);
        if self.two_sided {
            0.5 * cos.abs() * INV_PI
        } else if cos > 0.0 {
            cos * INV_PI
        } else {
            0.0
        }
    }

    /// Emitted radiance leaving a point with geometric normal `n` and texture coordinates
    /// `uv` toward `w`.
    pub fn le(&self, n: Vec3, w: Vec3, uv: Vec2) -> Rgb {
        if self.two_sided || n.dot(w) > 0.0 {
            match &self.texture {
                Some(t) => self.radiance * t.texel(uv),
                None => self.radiance,
            }
        } else {
            Rgb::ZERO
        }
    }

    /// The mean radiance over the surface (what the light's power follows).
    pub fn mean_radiance(&self) -> Rgb {
        match &self.texture {
            Some(t) => self.radiance * t.mean,
            None => self.radiance,
        }
    }
}

/// Where a shadow ray toward an infinitely distant light (direction `wi` from `r`) ends:
/// beyond the scene's bounding sphere of `radius`, facing back along `wi`.
fn far_point(r: &SurfacePoint, wi: Vec3, radius: f32) -> SurfacePoint {
    SurfacePoint {
        p: r.p + wi * (2.0 * radius + r.p.abs().max_element()),
        p_err: Vec3::ZERO,
        ng: -wi,
        ns: -wi,
    }
}

impl Light {
    pub fn is_delta(&self) -> bool {
        !matches!(self, Light::Area(_) | Light::Environment { .. })
    }

    /// Infinitely far away (directional, environment): light paths start on a disk, and a
    /// path's first segment has no distance to convert densities by.
    pub fn is_infinite(&self) -> bool {
        matches!(self, Light::Directional { .. } | Light::Environment { .. })
    }

    /// Total emitted power Φ in watts, per channel.
    pub fn phi(&self) -> Rgb {
        match self {
            Light::Point { intensity, .. } => *intensity * (4.0 * PI),
            Light::Spot {
                intensity,
                cos_total,
                cos_falloff_start,
                falloff,
                ..
            } => *intensity * spot_solid_angle(*falloff, *cos_total, *cos_falloff_start),
            Light::Area(a) => {
                a.mean_radiance() * (PI * a.area * if a.two_sided { 2.0 } else { 1.0 })
            }
            Light::Projector(pr) => pr.phi(),
            Light::Directional {
                irradiance, radius, ..
            } => *irradiance * (PI * radius * radius),
            // Each direction's radiance through the disk facing it: π R² ∫ Le dω.
            Light::Environment { map, radius, .. } => map.integral() * (PI * radius * radius),
        }
    }

    /// Where a light with a delta position (point, spot, projector) sits.
    pub fn position(&self) -> Option<Vec3> {
        match self {
            Light::Point { p, .. } | Light::Spot { p, .. } => Some(*p),
            Light::Projector(pr) => Some(pr.p),
            _ => None,
        }
    }

    /// Radiant intensity toward world direction `w`, for point, spot and projector lights.
    pub fn intensity(&self, w: Vec3) -> Rgb {
        match self {
            Light::Point { intensity, .. } => *intensity,
            Light::Projector(pr) => pr.intensity(w),
            Light::Spot {
                frame,
                intensity,
                cos_total,
                cos_falloff_start,
                falloff,
                ..
            } => {
                *intensity * spot_falloff(*falloff, *cos_total, *cos_falloff_start, frame.z.dot(w))
            }
            _ => Rgb::ZERO,
        }
    }

    /// Samples incident light at `r`.
    pub fn sample_li(
        &self,
        r: &SurfacePoint,
        u_prim: f32,
        u: Vec2,
        prims: &[Primitive],
    ) -> Option<LightSample> {
        match self {
            Light::Point { .. } | Light::Spot { .. } | Light::Projector(_) => {
                let p = &self.position()?;
                let d = *p - r.p;
                let d2 = d.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let wi = d / d2.sqrt();
                let li = self.intensity(-wi) / d2;
                if li == Rgb::ZERO {
                    return None;
                }
                let p_light = SurfacePoint {
                    p: *p,
                    p_err: Vec3::ZERO,
                    ng: -wi,
                    ns: -wi,
                };
                Some(LightSample {
                    wi,
                    li,
                    pdf: 1.0,
                    p_light,
                    delta: true,
                })
            }
            Light::Area(a) => {
                let (ps, uv) = a.sample_point(prims, u_prim, u)?;
                let d = ps.p - r.p;
                let d2 = d.length_squared();
                if d2 <= 0.0 {
                    return None;
                }
                let wi = d / d2.sqrt();
                let cos_l = ps.ng.dot(-wi).abs();
                let li = a.le(ps.ng, -wi, uv);
                if li == Rgb::ZERO || cos_l <= 0.0 {
                    return None;
                }
                let pdf = d2 / (cos_l * a.area);
                if !pdf.is_finite() {
                    return None;
                }
                Some(LightSample {
                    wi,
                    li,
                    pdf,
                    p_light: ps,
                    delta: false,
                })
            }
            Light::Directional {
                w,
                irradiance,
                radius,
                ..
            } => {
                let wi = -*w;
                let p_light = far_point(r, wi, *radius);
                Some(LightSample {
                    wi,
                    li: *irradiance,
                    pdf: 1.0,
                    p_light,
                    delta: true,
                })
            }
            Light::Environment { map, radius, .. } => {
                let (wi, pdf) = map.sample(u)?;
                let li = map.le(wi);
                if li == Rgb::ZERO {
                    return None;
                }
                let p_light = far_point(r, wi, *radius);
                Some(LightSample {
                    wi,
                    li,
                    pdf,
                    p_light,
                    delta: false,
                })
            }
        }
    }

    /// The environment's radiance arriving from direction `w` and the solid-angle density
    /// with which `sample_li` picks that direction; zero for every other light.
    pub fn environment(&self, w: Vec3) -> (Rgb, f32) {
        match self {
            Light::Environment { map, .. } => (map.le(w), map.pdf(w)),
            _ => (Rgb::ZERO, 0.0),
        }
    }

    /// Solid-angle density with which `sample_li` at `r_p` would pick the point `hit` of this area light.
    pub fn pdf_li(&self, r_p: Vec3, hit: &SurfacePoint) -> f32 {
        match self {
            Light::Area(a) => {
                let d = hit.p - r_p;
                let d2 = d.length_squared();
                let cos_l = hit.ng.dot(d).abs() / d2.sqrt();
                if cos_l <= 0.0 || a.area <= 0.0 {
                    return 0.0;
                }
                d2 / (cos_l * a.area)
            }
            _ => 0.0,
        }
    }

    /// Densities `(pdf_pos, pdf_dir)` with which `sample_le` emits `ray`, leaving a point with
    /// geometric normal `n` (area lights; ignored by the others).
    pub fn pdf_le(&self, ray: &Ray, n: Vec3) -> (f32, f32) {
        match self {
            Light::Point { .. } => (1.0, 1.0 / (4.0 * PI)),
            Light::Spot { .. } => {
                // Rejection sampling makes the direction density I(ω) / Φ.
                let phi = self.phi().max_element();
                let i = self.intensity(ray.d.normalize()).max_element();
                (1.0, if phi > 0.0 { i / phi } else { 0.0 })
            }
            Light::Area(a) => (a.pdf_point(), a.pdf_dir(n, ray.d.normalize())),
            Light::Projector(pr) => (1.0, pr.pdf_dir(ray.d.normalize())),
            Light::Directional { radius, .. } => (1.0 / (PI * radius * radius), 1.0),
            Light::Environment { map, radius, .. } => {
                (1.0 / (PI * radius * radius), map.pdf(-ray.d.normalize()))
            }
        }
    }

    /// Samples an emitted ray with the emission distribution. Spot falloff is sampled by
    /// rejection so that every photon of a spot carries the same flux.
    pub fn sample_le(&self, rng: &mut Rng, prims: &[Primitive]) -> Option<EmissionSample> {
        let phi = self.phi();
        match self {
            Light::Point { p, .. } => {
                let w = sample_uniform_sphere(rng.vec2());
                Some(EmissionSample::from_point(*p, w, phi, 1.0, 1.0 / (4.0 * PI)).delta_pos())
            }
            Light::Spot {
                p,
                frame,
                cos_total,
                cos_falloff_start,
                falloff,
                ..
            } => {
                for _ in 0..64 {
                    let wl = sample_uniform_cone(rng.vec2(), *cos_total);
                    let accept = spot_falloff(*falloff, *cos_total, *cos_falloff_start, wl.z);
                    if rng.f32() < accept {
                        let w = frame.to_world(wl);
                        let pdf_dir = self.intensity(w).max_element() / phi.max_element();
                        return Some(
                            EmissionSample::from_point(*p, w, phi, 1.0, pdf_dir).delta_pos(),
                        );
                    }
                }
                // Acceptance is ≥ 1/2 on average; 64 rejections in a row do not happen in practice.
                None
            }
            Light::Projector(pr) => {
                let u = rng.vec2();
                let (w, beta, pdf_dir) = pr.sample_dir(u, rng)?;
                Some(EmissionSample::from_point(pr.p, w, beta, 1.0, pdf_dir).delta_pos())
            }
            Light::Area(a) => {
                let (ps, uv) = a.sample_point(prims, rng.f32(), rng.vec2())?;
                let mut n = ps.ng;
                if a.two_sided && rng.f32() < 0.5 {
                    n = -n;
                }
                let w = Frame::from_z(n).to_world(sample_cosine_hemisphere(rng.vec2()));
                let beta = match &a.texture {
                    // Le |cos| / (pdf_pos pdf_dir) = Φ × texel / mean.
                    Some(t) => {
                        let mean = t.mean.max(Rgb::splat(1e-30));
                        phi * t.texel(uv) / mean
                    }
                    None => phi,
                };
                Some(EmissionSample {
                    ray: ps.spawn_ray(w),
                    p: ps,
                    uv,
                    beta,
                    pdf_pos: a.pdf_point(),
                    pdf_dir: a.pdf_dir(ps.ng, w),
                    delta_pos: false,
                    delta_dir: false,
                })
            }
            Light::Directional {
                w, center, radius, ..
            } => {
                let o = disk_origin(*center, *w, *radius, rng.vec2());
                let pdf_pos = 1.0 / (PI * radius * radius);
                let mut e = EmissionSample::from_point(o, *w, phi, pdf_pos, 1.0);
                e.delta_dir = true;
                Some(e)
            }
            Light::Environment {
                map,
                center,
                radius,
            } => {
                // Direction first (the environment's density), then a point on the disk
                // facing it, outside the bounding sphere.
                let (wi, pdf_dir) = map.sample(rng.vec2())?;
                let w = -wi;
                let o = disk_origin(*center, w, *radius, rng.vec2());
                let pdf_pos = 1.0 / (PI * radius * radius);
                let beta = map.le(wi) / (pdf_pos * pdf_dir);
                Some(EmissionSample::from_point(o, w, beta, pdf_pos, pdf_dir))
            }
        }
    }
}

/// The origin of a ray along `w` from the disk of `radius` facing `w` behind the bounding
/// sphere (`center`, `radius`), at the disk's point for `u`.
fn disk_origin(center: Vec3, w: Vec3, radius: f32, u: glam::Vec2) -> Vec3 {
    let d = sample_uniform_disk_concentric(u) * radius;
    let f = Frame::from_z(w);
    center - w * radius + f.x * d.x + f.y * d.y
}

impl EmissionSample {
    /// A ray from `o` along `w` whose surface point faces `w` (point-like and distant lights).
    fn from_point(o: Vec3, w: Vec3, beta: Rgb, pdf_pos: f32, pdf_dir: f32) -> Self {
        EmissionSample {
            ray: Ray::new(o, w),
            p: SurfacePoint {
                p: o,
                p_err: Vec3::ZERO,
                ng: w,
                ns: w,
            },
            uv: Vec2::ZERO,
            beta,
            pdf_pos,
            pdf_dir,
            delta_pos: false,
            delta_dir: false,
        }
    }
    fn delta_pos(mut self) -> Self {
        self.delta_pos = true;
        self
    }
}

mod projector;
pub use projector::{Profile, Projector};

#[cfg(test)]
mod tests;

/// A spot's falloff at cos θ, between the cone (cos θc = `cos_total`) and the beam's start
/// (cos θb): pbrt-v4's smoothstep in cos θ, or Mitsuba's linear ramp in θ,
/// (θc − θ) / (θc − θb), zero at and beyond the cone (src/emitters/spot.cpp).
pub fn spot_falloff(
    kind: crate::scene::format::SpotFalloff,
    cos_total: f32,
    cos_falloff_start: f32,
    cos: f32,
) -> f32 {
    use crate::scene::format::SpotFalloff;
    match kind {
        SpotFalloff::Smoothstep => smoothstep(cos_total, cos_falloff_start, cos),
        SpotFalloff::Linear => {
            if cos <= cos_total {
                0.0
            } else if cos >= cos_falloff_start {
                1.0
            } else {
                let (tc, tb) = (cos_total.acos(), cos_falloff_start.acos());
                ((tc - cos.clamp(-1.0, 1.0).acos()) / (tc - tb)).clamp(0.0, 1.0)
            }
        }
    }
}

/// ∫ falloff dω over the cone, in closed form: smoothstep (pbrt-v4)
/// 2π [(1 − cos θb) + (cos θb − cos θc) / 2]; linear in θ, by parts,
/// 2π [1 − (sin θc − sin θb) / (θc − θb)].
fn spot_solid_angle(
    kind: crate::scene::format::SpotFalloff,
    cos_total: f32,
    cos_falloff_start: f32,
) -> f32 {
    use crate::scene::format::SpotFalloff;
    let (ct, cb) = (cos_total as f64, cos_falloff_start as f64);
    let s = match kind {
        SpotFalloff::Smoothstep => (1.0 - cb) + (cb - ct) / 2.0,
        SpotFalloff::Linear => {
            let (tc, tb) = (ct.acos(), cb.acos());
            if tc - tb < 1e-6 {
                1.0 - ct
            } else {
                1.0 - (tc.sin() - tb.sin()) / (tc - tb)
            }
        }
    };
    (2.0 * std::f64::consts::PI * s) as f32
}
