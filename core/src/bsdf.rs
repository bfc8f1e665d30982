//! Materials as BSDFs in the local shading frame (z = shading normal).
//! Every non-delta lobe has consistent `eval`, `sample` and `pdf`; `f` excludes
//! the cosine term. Reflection-only materials expect `wo.z > 0` (the caller
//! orients the frame and enforces sidedness); the dielectric takes either side.

use crate::math::{cosine_hemisphere_pdf, luminance, sample_cosine_hemisphere, Frame, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Whether a path carries radiance (camera paths) or importance/flux (photons).
/// Refraction scales radiance by 1/η² but leaves photon flux unchanged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransportMode {
    Radiance,
    Importance,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    Diffuse {
        albedo: Rgb,
    },
    Mirror {
        reflectance: Rgb,
    },
    Dielectric {
        ior: f32,
        tint: Rgb,
    },
    /// GGX microfacet conductor with Schlick Fresnel from the normal-incidence colour.
    Conductor {
        f0: Rgb,
        alpha: f32,
    },
    /// Diffuse base under a GGX dielectric coat.
    Plastic {
        diffuse: Rgb,
        specular: Rgb,
        ior: f32,
        alpha: f32,
    },
    /// Normalised modified Phong (Lafortune–Willems): kd/π + ks (n+2)/(2π) cos^n α.
    Phong {
        kd: Rgb,
        ks: Rgb,
        exponent: f32,
    },
}

#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub f: Rgb,
    pub wi: Vec3,
    pub pdf: f32,
    pub delta: bool,
    /// Relative index of refraction crossed (1 for reflection).
    pub eta: f32,
}

impl BsdfSample {
    /// f |cos θi| / pdf: the throughput weight of this sample.
    pub fn weight(&self) -> Rgb {
        if self.pdf > 0.0 {
            self.f * self.wi.z.abs() / self.pdf
        } else {
            Rgb::ZERO
        }
    }
}

#[inline]
fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    -wo + 2.0 * wo.dot(n) * n
}

/// Unpolarised Fresnel reflectance of a dielectric interface; cos_i may be negative (inside).
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let mut cos_i = cos_i.clamp(-1.0, 1.0);
    let mut eta = eta;
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
    }
    let sin2_i = 1.0 - cos_i * cos_i;
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

/// Refracts `wi` about `n` (same side as wi) with relative IOR `eta`; None on total internal reflection.
fn refract(wi: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = n.dot(wi);
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((-wi / eta + (cos_i / eta - cos_t) * n).normalize())
}

fn schlick(f0: Rgb, cos: f32) -> Rgb {
    let m = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
    f0 + (Rgb::ONE - f0) * m
}

/// Smallest GGX α used; rougher lobes are fine, α → 0 would overflow D.
pub const MIN_ALPHA: f32 = 1e-3;

/// Trowbridge–Reitz (GGX) distribution with visible-normal sampling (Heitz 2018).
#[derive(Clone, Copy, Debug)]
struct Ggx {
    alpha: f32,
}

impl Ggx {
    fn d(&self, wm: Vec3) -> f32 {
        let cos2 = wm.z * wm.z;
        if cos2 <= 0.0 {
            return 0.0;
        }
        let a2 = self.alpha * self.alpha;
        // cos²θ (α² − 1) + 1 written as cos²θ α² + sin²θ, with sin²θ from x and y: the first
        // form cancels catastrophically in f32 near the lobe's peak when α is small (at
        // α = 1e-3, 1 − cos²θ carries ~6% error relative to α²).
        let t = cos2 * a2 + (wm.x * wm.x + wm.y * wm.y);
        a2 / (PI * t * t)
    }
    fn lambda(&self, w: Vec3) -> f32 {
        let cos2 = w.z * w.z;
        if cos2 <= 0.0 {
            return 0.0;
        }
        let tan2 = (1.0 - cos2).max(0.0) / cos2;
        ((1.0 + self.alpha * self.alpha * tan2).sqrt() - 1.0) * 0.5
    }
    fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }
    fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }
    /// Density of visible normals seen from w.
    fn pdf_visible(&self, w: Vec3, wm: Vec3) -> f32 {
        if w.z <= 0.0 {
            return 0.0;
        }
        self.g1(w) / w.z * self.d(wm) * w.dot(wm).max(0.0)
    }
    fn sample_wm(&self, w: Vec3, u: Vec2) -> Vec3 {
        let wh = Vec3::new(self.alpha * w.x, self.alpha * w.y, w.z).normalize();
        // T1 must be horizontal: the warp of t2 below assumes it (Heitz 2018).
        let len2 = wh.x * wh.x + wh.y * wh.y;
        let t1v = if len2 > 0.0 {
            Vec3::new(-wh.y, wh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let frame = Frame {
            x: t1v,
            y: wh.cross(t1v),
            z: wh,
        };
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let (t1, mut t2) = (r * phi.cos(), r * phi.sin());
        let h = (1.0 - t1 * t1).max(0.0).sqrt();
        let s = 0.5 * (1.0 + wh.z);
        t2 = (1.0 - s) * h + s * t2;
        let pz = (1.0 - t1 * t1 - t2 * t2).max(0.0).sqrt();
        let nh = frame.to_world(Vec3::new(t1, t2, pz));
        Vec3::new(self.alpha * nh.x, self.alpha * nh.y, nh.z.max(1e-6)).normalize()
    }
    /// Microfacet reflection f (without Fresnel) and pdf for the pair.
    fn reflection(&self, wo: Vec3, wi: Vec3) -> Option<(f32, f32, Vec3)> {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return None;
        }
        let wm = (wo + wi).normalize_or_zero();
        if wm == Vec3::ZERO {
            return None;
        }
        let f = self.d(wm) * self.g(wo, wi) / (4.0 * wo.z * wi.z);
        let pdf = self.pdf_visible(wo, wm) / (4.0 * wo.dot(wm).abs());
        Some((f, pdf, wm))
    }
}

impl Material {
    /// True if every lobe is a Dirac delta (no light sampling, no photon storage).
    pub fn is_delta(&self) -> bool {
        matches!(self, Material::Mirror { .. } | Material::Dielectric { .. })
    }

    /// True if the material transmits (has no "back side" notion).
    pub fn is_transmissive(&self) -> bool {
        matches!(self, Material::Dielectric { .. })
    }

    /// Whether photons are stored and radiance estimates are made here.
    pub fn has_diffuse_component(&self) -> bool {
        !self.is_delta()
    }

    /// Scalar reflectance estimate, used for Russian roulette and effect analysis.
    pub fn albedo(&self) -> Rgb {
        match self {
            Material::Diffuse { albedo } => *albedo,
            Material::Mirror { reflectance } => *reflectance,
            Material::Dielectric { tint, .. } => *tint,
            Material::Conductor { f0, .. } => *f0,
            Material::Plastic {
                diffuse, specular, ..
            } => (*diffuse + *specular * 0.04).min(Rgb::ONE),
            Material::Phong { kd, ks, .. } => *kd + *ks,
        }
    }

    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        match *self {
            Material::Diffuse { albedo } => {
                if wo.z > 0.0 && wi.z > 0.0 {
                    albedo * INV_PI
                } else {
                    Rgb::ZERO
                }
            }
            Material::Mirror { .. } | Material::Dielectric { .. } => Rgb::ZERO,
            Material::Conductor { f0, alpha } => match (Ggx { alpha }).reflection(wo, wi) {
                Some((f, _, wm)) => schlick(f0, wo.dot(wm)) * f,
                None => Rgb::ZERO,
            },
            Material::Plastic {
                diffuse,
                specular,
                ior,
                alpha,
            } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return Rgb::ZERO;
                }
                let mut f = diffuse
                    * (INV_PI
                        * (1.0 - fresnel_dielectric(wo.z, ior))
                        * (1.0 - fresnel_dielectric(wi.z, ior)));
                if let Some((fs, _, wm)) = (Ggx { alpha }).reflection(wo, wi) {
                    f += specular * (fresnel_dielectric(wo.dot(wm), ior) * fs);
                }
                f
            }
            Material::Phong { kd, ks, exponent } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return Rgb::ZERO;
                }
                let r = reflect(wo, Vec3::Z);
                let cos_a = r.dot(wi).max(0.0);
                kd * INV_PI + ks * ((exponent + 2.0) * 0.5 * INV_PI * cos_a.powf(exponent))
            }
        }
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        match *self {
            Material::Diffuse { .. } => {
                if wo.z > 0.0 {
                    cosine_hemisphere_pdf(wi.z)
                } else {
                    0.0
                }
            }
            Material::Mirror { .. } | Material::Dielectric { .. } => 0.0,
            Material::Conductor { alpha, .. } => (Ggx { alpha })
                .reflection(wo, wi)
                .map_or(0.0, |(_, pdf, _)| pdf),
            Material::Plastic {
                diffuse,
                ior,
                alpha,
                ..
            } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return 0.0;
                }
                let ps = self.plastic_spec_prob(wo.z, diffuse, ior);
                let spec = (Ggx { alpha })
                    .reflection(wo, wi)
                    .map_or(0.0, |(_, pdf, _)| pdf);
                ps * spec + (1.0 - ps) * cosine_hemisphere_pdf(wi.z)
            }
            Material::Phong { kd, ks, exponent } => {
                if wo.z <= 0.0 || wi.z <= 0.0 {
                    return 0.0;
                }
                let pd = phong_diffuse_prob(kd, ks);
                let r = reflect(wo, Vec3::Z);
                let cos_a = r.dot(wi).max(0.0);
                pd * cosine_hemisphere_pdf(wi.z)
                    + (1.0 - pd) * (exponent + 1.0) * 0.5 * INV_PI * cos_a.powf(exponent)
            }
        }
    }

    fn plastic_spec_prob(&self, cos_o: f32, diffuse: Rgb, ior: f32) -> f32 {
        let fr = fresnel_dielectric(cos_o, ior);
        let d = luminance(diffuse) * (1.0 - fr);
        let p = fr / (fr + d).max(1e-8);
        p.clamp(0.05, 0.95)
    }

    /// Samples wi given wo. `u_lobe` picks a lobe, `u` the direction.
    pub fn sample(
        &self,
        wo: Vec3,
        u_lobe: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        match *self {
            Material::Diffuse { albedo } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let wi = sample_cosine_hemisphere(u);
                let pdf = cosine_hemisphere_pdf(wi.z);
                (pdf > 0.0).then(|| BsdfSample {
                    f: albedo * INV_PI,
                    wi,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Material::Mirror { reflectance } => {
                let wi = Vec3::new(-wo.x, -wo.y, wo.z);
                if wi.z == 0.0 {
                    return None;
                }
                Some(BsdfSample {
                    f: reflectance / wi.z.abs(),
                    wi,
                    pdf: 1.0,
                    delta: true,
                    eta: 1.0,
                })
            }
            Material::Dielectric { ior, tint } => {
                let r = fresnel_dielectric(wo.z, ior);
                let t = 1.0 - r;
                if u_lobe < r / (r + t) {
                    let wi = Vec3::new(-wo.x, -wo.y, wo.z);
                    if wi.z == 0.0 {
                        return None;
                    }
                    let pdf = r / (r + t);
                    Some(BsdfSample {
                        f: tint * (r / wi.z.abs()),
                        wi,
                        pdf,
                        delta: true,
                        eta: 1.0,
                    })
                } else {
                    let n = if wo.z > 0.0 { Vec3::Z } else { -Vec3::Z };
                    let eta = if wo.z > 0.0 { ior } else { 1.0 / ior };
                    let wi = refract(wo, n, eta)?;
                    if wi.z == 0.0 {
                        return None;
                    }
                    let mut ft = t / wi.z.abs();
                    if mode == TransportMode::Radiance {
                        ft /= eta * eta;
                    }
                    let pdf = t / (r + t);
                    Some(BsdfSample {
                        f: tint * ft,
                        wi,
                        pdf,
                        delta: true,
                        eta,
                    })
                }
            }
            Material::Conductor { f0, alpha } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let ggx = Ggx { alpha };
                let wm = ggx.sample_wm(wo, u);
                let wi = reflect(wo, wm);
                let (f, pdf, wm) = ggx.reflection(wo, wi)?;
                (pdf > 0.0).then(|| BsdfSample {
                    f: schlick(f0, wo.dot(wm)) * f,
                    wi,
                    pdf,
                    delta: false,
                    eta: 1.0,
                })
            }
            Material::Plastic {
                diffuse,
                ior,
                alpha,
                ..
            } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let ps = self.plastic_spec_prob(wo.z, diffuse, ior);
                let wi = if u_lobe < ps {
                    reflect(wo, (Ggx { alpha }).sample_wm(wo, u))
                } else {
                    sample_cosine_hemisphere(u)
                };
                self.sample_from(wo, wi)
            }
            Material::Phong { kd, ks, exponent } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let pd = phong_diffuse_prob(kd, ks);
                let wi = if u_lobe < pd {
                    sample_cosine_hemisphere(u)
                } else {
                    let cos_a = u.x.powf(1.0 / (exponent + 1.0));
                    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
                    let phi = 2.0 * PI * u.y;
                    let r = reflect(wo, Vec3::Z);
                    Frame::from_z(r).to_world(Vec3::new(
                        sin_a * phi.cos(),
                        sin_a * phi.sin(),
                        cos_a,
                    ))
                };
                self.sample_from(wo, wi)
            }
        }
    }

    /// Completes a sample of a multi-lobe material from a chosen direction.
    fn sample_from(&self, wo: Vec3, wi: Vec3) -> Option<BsdfSample> {
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = self.pdf(wo, wi);
        let f = self.eval(wo, wi);
        (pdf > 0.0).then_some(BsdfSample {
            f,
            wi,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }
}

fn phong_diffuse_prob(kd: Rgb, ks: Rgb) -> f32 {
    let d = luminance(kd);
    let s = luminance(ks);
    if d + s <= 0.0 {
        return 1.0;
    }
    d / (d + s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::sample_uniform_sphere;
    use crate::rng::{Domain, Rng};

    fn materials() -> Vec<Material> {
        vec![
            Material::Diffuse {
                albedo: Rgb::new(0.8, 0.5, 0.2),
            },
            Material::Conductor {
                f0: Rgb::new(0.9, 0.6, 0.3),
                alpha: 0.3,
            },
            Material::Conductor {
                f0: Rgb::splat(0.9),
                alpha: 0.05,
            },
            Material::Plastic {
                diffuse: Rgb::splat(0.5),
                specular: Rgb::ONE,
                ior: 1.5,
                alpha: 0.2,
            },
            Material::Phong {
                kd: Rgb::splat(0.3),
                ks: Rgb::splat(0.6),
                exponent: 20.0,
            },
        ]
    }

    /// ∫ pdf dω = 1 over the hemisphere (checked by uniform-sphere Monte Carlo),
    /// and the sample weight's mean equals the directional albedo computed from eval.
    #[test]
    fn pdf_integrates_to_one_and_sampling_matches_eval() {
        for m in materials() {
            for wo in [
                Vec3::new(0.3, 0.1, 0.9).normalize(),
                Vec3::new(0.8, 0.0, 0.2).normalize(),
            ] {
                let mut rng = Rng::new(3, Domain::Test, 0, 0);
                // Jittered-stratified directions resolve narrow lobes that plain Monte Carlo misses.
                let k = 1000;
                let n = 400_000;
                let mut pdf_int = 0.0f64;
                let mut albedo_eval = Rgb::ZERO.as_dvec3();
                for i in 0..k {
                    for j in 0..k {
                        let u = Vec2::new(
                            (i as f32 + rng.f32()) / k as f32,
                            (j as f32 + rng.f32()) / k as f32,
                        );
                        let wi = sample_uniform_sphere(u);
                        pdf_int += m.pdf(wo, wi) as f64 * 4.0 * PI as f64;
                        albedo_eval += (m.eval(wo, wi) * wi.z.max(0.0) * 4.0 * PI).as_dvec3();
                    }
                }
                pdf_int /= (k * k) as f64;
                albedo_eval /= (k * k) as f64;
                let mut albedo_sampled = Rgb::ZERO.as_dvec3();
                for _ in 0..n {
                    if let Some(s) = m.sample(wo, rng.f32(), rng.vec2(), TransportMode::Radiance) {
                        assert!((s.wi.length() - 1.0).abs() < 1e-4);
                        assert!(s.pdf > 0.0);
                        let pdf = m.pdf(wo, s.wi);
                        assert!(
                            (pdf - s.pdf).abs() <= 1e-3 * pdf.max(1.0),
                            "{m:?} pdf {pdf} vs {}",
                            s.pdf
                        );
                        albedo_sampled += s.weight().as_dvec3();
                    }
                }
                albedo_sampled /= n as f64;
                // Lobes whose mass leaves the hemisphere integrate to < 1.
                assert!(pdf_int < 1.03 && pdf_int > 0.5, "{m:?}: ∫pdf = {pdf_int}");
                let diff = (albedo_eval - albedo_sampled).abs().max_element();
                assert!(
                    diff < 0.03,
                    "{m:?} wo {wo}: eval {albedo_eval} sampled {albedo_sampled}"
                );
                assert!(
                    albedo_eval.max_element() <= 1.02,
                    "{m:?} gains energy: {albedo_eval}"
                );
            }
        }
    }

    #[test]
    fn eval_is_reciprocal() {
        let mut rng = Rng::new(9, Domain::Test, 1, 0);
        for m in materials() {
            for _ in 0..1000 {
                let a = sample_cosine_hemisphere(rng.vec2());
                let b = sample_cosine_hemisphere(rng.vec2());
                let fab = m.eval(a, b);
                let fba = m.eval(b, a);
                assert!(
                    (fab - fba).abs().max_element() <= 1e-3 * fab.max_element().max(1.0),
                    "{m:?}"
                );
            }
        }
    }

    #[test]
    fn dielectric_conserves_energy_and_handles_tir() {
        let glass = Material::Dielectric {
            ior: 1.5,
            tint: Rgb::ONE,
        };
        let mut rng = Rng::new(1, Domain::Test, 2, 0);
        for wo in [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(0.6, 0.0, 0.8),
            Vec3::new(0.9, 0.0, -0.43589).normalize(),
        ] {
            let n = 100_000;
            let mut sum = 0.0;
            for _ in 0..n {
                let s = glass
                    .sample(wo, rng.f32(), rng.vec2(), TransportMode::Importance)
                    .unwrap();
                sum += s.weight().x as f64;
            }
            assert!(
                (sum / n as f64 - 1.0).abs() < 1e-3,
                "wo {wo}: {}",
                sum / n as f64
            );
        }
        // Beyond the critical angle inside glass everything reflects.
        assert_eq!(fresnel_dielectric(-0.3, 1.5), 1.0);
        // IOR 1 is invisible: no reflection.
        assert!(fresnel_dielectric(0.5, 1.0) < 1e-7);
    }
}
