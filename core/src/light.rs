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
        let slot = crate::texture::TexSlot {
            texture: 0,
            transform: self.transform,
        };
        self.image.lookup(slot.uv(uv))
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
    },
    Area(AreaLight),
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
        let (i, _, _) = self.distr.sample(u_prim)?;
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
                ..
            } => {
                // ∫ smoothstep falloff over the cone, in closed form (pbrt-v4).
                *intensity
                    * (2.0
                        * PI
                        * ((1.0 - cos_falloff_start) + (cos_falloff_start - cos_total) / 2.0))
            }
            Light::Area(a) => {
                a.mean_radiance() * (PI * a.area * if a.two_sided { 2.0 } else { 1.0 })
            }
            Light::Directional {
                irradiance, radius, ..
            } => *irradiance * (PI * radius * radius),
            // Each direction's radiance through the disk facing it: π R² ∫ Le dω.
            Light::Environment { map, radius, .. } => map.integral() * (PI * radius * radius),
        }
    }

    /// Radiant intensity toward world direction `w`, for point and spot lights.
    pub fn intensity(&self, w: Vec3) -> Rgb {
        match self {
            Light::Point { intensity, .. } => *intensity,
            Light::Spot {
                frame,
                intensity,
                cos_total,
                cos_falloff_start,
                ..
            } => *intensity * smoothstep(*cos_total, *cos_falloff_start, frame.z.dot(w)),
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
            Light::Point { p, .. } | Light::Spot { p, .. } => {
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
                ..
            } => {
                for _ in 0..64 {
                    let wl = sample_uniform_cone(rng.vec2(), *cos_total);
                    let accept = smoothstep(*cos_total, *cos_falloff_start, wl.z);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::luminance;
    use crate::rng::Domain;

    /// ∫ I(ω) dω over the sphere by midpoint quadrature in (cos θ, φ).
    fn integrate_intensity(light: &Light) -> Rgb {
        let (nt, np) = (2000, 64);
        let mut sum = Rgb::ZERO.as_dvec3();
        for i in 0..nt {
            let z = -1.0 + 2.0 * (i as f32 + 0.5) / nt as f32;
            for j in 0..np {
                let phi = 2.0 * PI * (j as f32 + 0.5) / np as f32;
                let r = (1.0 - z * z).sqrt();
                let w = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                sum += light.intensity(w).as_dvec3();
            }
        }
        (sum * (4.0 * PI as f64 / (nt * np) as f64)).as_vec3()
    }

    fn close(a: Rgb, b: Rgb, rel: f32) -> bool {
        (a - b).abs().max_element() <= rel * b.abs().max_element()
    }

    #[test]
    fn point_and_spot_phi_match_numeric_integral() {
        let point = Light::Point {
            p: Vec3::ZERO,
            intensity: Rgb::new(1.0, 2.0, 3.0),
        };
        assert!(close(point.phi(), integrate_intensity(&point), 1e-4));
        let spot = Light::Spot {
            p: Vec3::ZERO,
            frame: Frame::from_z(Vec3::new(0.3, 0.2, 0.9).normalize()),
            intensity: Rgb::splat(5.0),
            cos_total: 40f32.to_radians().cos(),
            cos_falloff_start: 25f32.to_radians().cos(),
        };
        let num = integrate_intensity(&spot);
        assert!(
            close(spot.phi(), num, 2e-3),
            "spot phi {} vs numeric {}",
            spot.phi(),
            num
        );
    }

    #[test]
    fn area_phi_matches_numeric_integral() {
        // Unit square emitter: ∫_A ∫_H L cosθ dω dA by quadrature over θ.
        let prims = [Primitive {
            shape: Shape::Triangle {
                p: [Vec3::ZERO, Vec3::X, Vec3::Y],
                n: None,
            },
            object: 0,
            uv: crate::geometry::NO_UV,
        }];
        for two_sided in [false, true] {
            let light = Light::Area(AreaLight {
                texture: None,
                radiance: Rgb::new(2.0, 1.0, 0.5),
                two_sided,
                prims: vec![0],
                distr: Distribution1D::new(&[0.5]),
                area: 0.5,
            });
            let Light::Area(a) = &light else {
                unreachable!()
            };
            let n = 4000;
            let mut sum = Rgb::ZERO;
            for i in 0..n {
                let theta = PI * (i as f32 + 0.5) / n as f32; // over the full sphere of directions
                let w = Vec3::new(theta.sin(), 0.0, theta.cos());
                let band = 2.0 * PI * theta.sin() * (PI / n as f32);
                sum += a.le(Vec3::Z, w, Vec2::ZERO) * theta.cos().abs() * band;
            }
            let num = sum * a.area;
            assert!(
                close(light.phi(), num, 1e-3),
                "two_sided={two_sided}: {} vs {}",
                light.phi(),
                num
            );
            // Emission leaves the front side only, unless two-sided.
            let mut rng = Rng::new(0, Domain::Test, 0, 0);
            for _ in 0..100 {
                let e = light.sample_le(&mut rng, &prims).unwrap();
                assert!(two_sided || e.ray.d.z > 0.0);
            }
        }
    }

    fn lights() -> (Vec<Light>, Vec<Primitive>) {
        let tri = |p: [Vec3; 3]| Primitive {
            shape: Shape::Triangle { p, n: None },
            object: 0,
            uv: crate::geometry::NO_UV,
        };
        // Two triangles of areas 0.5 and 2, so that picking by area matters.
        let prims = vec![
            tri([Vec3::ZERO, Vec3::X, Vec3::Y]),
            tri([
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(2.0, 0.0, 1.0),
                Vec3::new(0.0, 2.0, 1.0),
            ]),
        ];
        let area = |two_sided| {
            Light::Area(AreaLight {
                texture: None,
                radiance: Rgb::new(2.0, 1.0, 0.5),
                two_sided,
                prims: vec![0, 1],
                distr: Distribution1D::new(&[0.5, 2.0]),
                area: 2.5,
            })
        };
        let lights = vec![
            Light::Point {
                p: Vec3::new(0.1, 0.2, 0.3),
                intensity: Rgb::new(1.0, 2.0, 3.0),
            },
            Light::Spot {
                p: Vec3::ZERO,
                frame: Frame::from_z(Vec3::new(0.3, 0.2, 0.9).normalize()),
                intensity: Rgb::splat(5.0),
                cos_total: 40f32.to_radians().cos(),
                cos_falloff_start: 25f32.to_radians().cos(),
            },
            area(false),
            area(true),
            Light::Directional {
                w: Vec3::new(0.0, -0.6, -0.8),
                irradiance: Rgb::splat(3.0),
                center: Vec3::ZERO,
                radius: 2.0,
            },
            Light::Environment {
                map: std::sync::Arc::new(test_env()),
                center: Vec3::new(0.5, 0.0, 0.0),
                radius: 2.0,
            },
        ];
        (lights, prims)
    }

    /// A 12 × 6 sky: a gradient and a black band, its zenith turned onto +z, where the
    /// quadrature of `emission_densities_match_quadrature_and_sampling` has its pole (a
    /// latitude-longitude density grows as 1 / sin θ toward the map's poles, which a grid
    /// misaligned with them integrates with a 0.4% error; envmap.rs tests rotated maps).
    fn test_env() -> EnvMap {
        let (w, h) = (12, 6);
        let texels = (0..w * h)
            .map(|k| match (k % w, k / w) {
                (_, 5) => Rgb::ZERO,
                (i, j) => Rgb::new(0.3 + 0.1 * i as f32, 0.6, 1.0 - 0.15 * j as f32),
            })
            .collect();
        let rot = glam::Mat3::from_rotation_z(0.4) * glam::Mat3::from_rotation_x(PI / 2.0);
        EnvMap::image(w, h, texels, Rgb::splat(0.8), rot)
    }

    /// An environment's power is the mean flux its emitted rays carry: each ray's beta
    /// (Le / (pdf_pos pdf_dir)) averages to π R² ∫ Le dω, what `phi` says.
    #[test]
    fn environment_phi_is_the_mean_photon_flux() {
        let (lights, prims) = lights();
        let l = lights.last().unwrap();
        let mut rng = Rng::new(0, Domain::Test, 8, 0);
        let n = 400_000;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let x = luminance(l.sample_le(&mut rng, &prims).unwrap().beta) as f64;
            sum += x;
            sum2 += x * x;
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
        let phi = luminance(l.phi()) as f64;
        assert!((mean - phi).abs() <= 4.0 * se, "{mean} ± {se} vs phi {phi}");
    }

    /// The emitted radiance (or intensity, or irradiance) of a sampled ray, computed from
    /// the light's parameters, not from `sample_le`.
    fn emitted(l: &Light, e: &EmissionSample) -> Rgb {
        match l {
            Light::Point { .. } | Light::Spot { .. } => l.intensity(e.ray.d),
            Light::Area(a) => a.le(e.p.ng, e.ray.d, e.uv) * e.p.ng.dot(e.ray.d).abs(),
            Light::Directional { irradiance, .. } => *irradiance,
            Light::Environment { map, .. } => map.le(-e.ray.d),
        }
    }

    /// `pdf_le` against quadrature and against what `sample_le` does:
    /// - ∫ pdf_dir dω = 1 over the sphere, by midpoint quadrature in (cos θ, φ): each kink
    ///   (the cosine at the horizon, the cone's edge) costs at most one band, h = 5e-4 in cos θ;
    /// - the densities reported with each sample equal `pdf_le` of the sampled ray;
    /// - sampled directions follow pdf_dir: the mean of g/pdf_dir over samples estimates
    ///   ∫ g dω over pdf_dir's support (a smooth g), within 4σ of the samples' spread;
    /// - beta = Le |cos| / (pdf_pos pdf_dir), with Le from the light's parameters.
    #[test]
    fn emission_densities_match_quadrature_and_sampling() {
        let (lights, prims) = lights();
        let axis = Vec3::new(0.2, -0.5, 0.8).normalize();
        let g = |w: Vec3| (1.0 + w.dot(axis)).powi(2) as f64;
        let (nt, np) = (4000, 128);
        for l in &lights {
            let n_area = Vec3::Z; // every area-light triangle faces +z
            let dir_pdf = |w: Vec3| l.pdf_le(&Ray::new(Vec3::ZERO, w), n_area).1;
            let (mut pdf_int, mut g_int) = (0.0f64, 0.0f64);
            for i in 0..nt {
                let z = -1.0 + 2.0 * (i as f64 + 0.5) / nt as f64;
                for j in 0..np {
                    let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / np as f64;
                    let r = (1.0 - z * z).sqrt();
                    let w = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                    let d = dir_pdf(w) as f64;
                    pdf_int += d;
                    g_int += if d > 0.0 { g(w) } else { 0.0 };
                }
            }
            let dw = 4.0 * std::f64::consts::PI / (nt * np) as f64;
            let (pdf_int, g_int) = (pdf_int * dw, g_int * dw);
            let delta_dir = matches!(l, Light::Directional { .. });
            if !delta_dir {
                assert!((pdf_int - 1.0).abs() < 2e-3, "{l:?}: ∫pdf_dir = {pdf_int}");
            }
            let mut rng = Rng::new(0, Domain::Test, 4, 0);
            let n = 200_000;
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let e = l.sample_le(&mut rng, &prims).unwrap();
                let (pos, dir) = l.pdf_le(&e.ray, e.p.ng);
                // 1e-4: pdf_le renormalises the ray's direction, and near the cone's edge the
                // falloff's slope (~1/(cos_falloff − cos_total) ≈ 7) amplifies that rounding.
                assert!(
                    (pos - e.pdf_pos).abs() <= 1e-4 * pos && (dir - e.pdf_dir).abs() <= 1e-4 * dir,
                    "{l:?}: pdf_le ({pos}, {dir}) vs sampled ({}, {})",
                    e.pdf_pos,
                    e.pdf_dir
                );
                assert_eq!(
                    (e.delta_pos, e.delta_dir),
                    (l.is_delta() && !delta_dir, delta_dir)
                );
                let beta = emitted(l, &e) / (e.pdf_pos * e.pdf_dir);
                assert!(
                    (beta - e.beta).abs().max_element() <= 1e-4 * beta.max_element(),
                    "{l:?}"
                );
                let x = g(e.ray.d) / e.pdf_dir as f64;
                sum += x;
                sum2 += x * x;
            }
            if !delta_dir {
                let mean = sum / n as f64;
                let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
                assert!(
                    (mean - g_int).abs() <= 4.0 * se + 1e-3 * g_int,
                    "{l:?}: {mean} ± {se} vs {g_int}"
                );
            }
        }
    }

    /// Points on an area light are uniform by area across its triangles: the mean of
    /// h(p) / pdf_point over samples estimates ∫ h dA, which for a linear h is Σ A_i h(centroid_i).
    #[test]
    fn area_light_points_follow_pdf_point() {
        let (lights, prims) = lights();
        let Light::Area(a) = &lights[2] else {
            unreachable!()
        };
        let h = |p: Vec3| 1.0 + p.x as f64 + 2.0 * p.y as f64 + 3.0 * p.z as f64;
        let exact =
            0.5 * h(Vec3::new(1.0, 1.0, 0.0) / 3.0) + 2.0 * h(Vec3::new(2.0, 2.0, 3.0) / 3.0);
        let mut rng = Rng::new(0, Domain::Test, 5, 0);
        let n = 200_000;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let p = a.sample_point(&prims, rng.f32(), rng.vec2()).unwrap().0;
            let x = h(p.p) / a.pdf_point() as f64;
            sum += x;
            sum2 += x * x;
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
        assert!((mean - exact).abs() <= 4.0 * se, "{mean} ± {se} vs {exact}");
    }

    #[test]
    fn directional_phi_is_irradiance_times_disk() {
        let l = Light::Directional {
            w: -Vec3::Y,
            irradiance: Rgb::splat(3.0),
            center: Vec3::ZERO,
            radius: 2.0,
        };
        // Numeric: the emitting disk's area by quadrature, times E.
        let n = 1000;
        let mut inside = 0usize;
        for i in 0..n {
            for j in 0..n {
                let x = -2.0 + 4.0 * (i as f32 + 0.5) / n as f32;
                let y = -2.0 + 4.0 * (j as f32 + 0.5) / n as f32;
                inside += (x * x + y * y <= 4.0) as usize;
            }
        }
        let area = 16.0 * inside as f32 / (n * n) as f32;
        assert!(close(l.phi(), Rgb::splat(3.0 * area), 1e-3));
        // Sampled origins lie on the disk behind the scene.
        let mut rng = Rng::new(0, Domain::Test, 1, 0);
        for _ in 0..100 {
            let e = l.sample_le(&mut rng, &[]).unwrap();
            assert!((e.ray.o.y - 2.0).abs() < 1e-5 && e.ray.o.x.hypot(e.ray.o.z) <= 2.0 + 1e-5);
        }
    }

    #[test]
    fn spot_emission_follows_falloff() {
        let spot = Light::Spot {
            p: Vec3::ZERO,
            frame: Frame::from_z(Vec3::Z),
            intensity: Rgb::ONE,
            cos_total: 30f32.to_radians().cos(),
            cos_falloff_start: 10f32.to_radians().cos(),
        };
        // The fraction of photons inside the falloff-free core equals its share of phi.
        let mut rng = Rng::new(0, Domain::Test, 2, 0);
        let n = 200_000;
        let core = (0..n)
            .filter(|_| spot.sample_le(&mut rng, &[]).unwrap().ray.d.z >= 10f32.to_radians().cos())
            .count();
        let share = 2.0 * PI * (1.0 - 10f32.to_radians().cos()) / spot.phi().x;
        assert!((core as f32 / n as f32 - share).abs() < 0.01);
    }
}
