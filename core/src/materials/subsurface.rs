//! A translucent material: a smooth or rough dielectric boundary over a homogeneous scattering
//! medium, rendered through a radial diffusion profile Rd(r) (`diffusion.rs`: photon beam
//! diffusion by default, or the classical dipole of Jensen et al. 2001) plus single
//! scattering (toward the lights at `pm`'s camera hits by default, or the profile's own term).
//!
//! The BSSRDF is
//!   S(xi, wi; xo, wo) = Ft(wo) · Rd(|xo − xi|) · Ft(wi) / (π (1 − F̄)),
//! with F̄ the boundary's hemispherical mean Fresnel reflectance from outside (so that
//! ∫ Ft(wi) cos/(π(1 − F̄)) dω = 1: what enters is what the profile redistributes). Outgoing
//! radiance is
//!   Lo(xo, wo) = Ft(wo) / (π (1 − F̄)) · Mo(xo),   Mo(xo) = ∫ Rd(r) E_t(xi) dA(xi),
//! where E_t is the irradiance transmitted into the surface. On a flat half-space under
//! uniform light L this gives Lo = Fr L + Ft Rd_total L: with no absorption the dipole's
//! Rd_total is 1, exactly, and all light returns.
//!
//! `pm` evaluates Mo from a point cloud of E_t samples through a hierarchy
//! (`photon/subsurface.rs`). As a BSDF — for photons and for the integrators that have no
//! point cloud — the material is the BSSRDF's local limit: the specular reflection delta
//! lobe, and a diffuse lobe f = Ft(wo) Ft(wi) Rd_total / (π (1 − F̄)) that re-emits at the
//! entry point what the profile would spread around it.

use super::diffusion::{Medium, Model, Profile, Single};
use super::fresnel::fresnel_dielectric;
use super::microfacet::Microfacet;
use super::{reflect, sample_from, Bsdf, BsdfSample, TransportMode};
use crate::math::{cosine_hemisphere_pdf, sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};

/// Cosines at which a rough boundary's reflectance is tabulated (midpoints in μ).
const REFLECTANCE_POINTS: usize = 32;

#[derive(Clone, Debug, PartialEq)]
pub struct Subsurface {
    pub ior: f32,
    /// GGX α of the boundary; 0 for a smooth one (a mirror delta lobe).
    pub alpha: f32,
    /// Absorption, scattering and reduced scattering σs' = σs (1 − g), in inverse scene units;
    /// g the phase function's mean cosine.
    pub sigma_a: Rgb,
    pub sigma_s: Rgb,
    pub sigma_s_prime: Rgb,
    pub g: f32,
    /// The radial profile Rd(r) the point cloud is summed with (multiple scattering by
    /// `Model`, with single scattering when `single` is `Profile`).
    pub profile: Profile,
    pub single: Single,
    /// The boundary's mean reflectance from outside, F̄ = 2 ∫ R(μ) μ dμ.
    pub fr_mean: f32,
    /// The local lobe's reflectance (Rd_total + single scattering's) / (1 − F̄).
    rho: Rgb,
    /// A rough boundary's directional reflectance R(μ) at the midpoints (empty when smooth).
    reflectance: Vec<f32>,
}

impl Subsurface {
    /// `sigma_s` unreduced, `g` the phase function's mean cosine, `alpha` the boundary's GGX α
    /// (0: smooth).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        ior: f32,
        alpha: f32,
        sigma_a: Rgb,
        sigma_s: Rgb,
        g: f32,
        model: Model,
        single: Single,
    ) -> Subsurface {
        let medium = |c: usize| Medium {
            sigma_a: sigma_a[c] as f64,
            sigma_s: sigma_s[c] as f64,
            g: g as f64,
            eta: ior as f64,
        };
        let profile = Profile::new([0, 1, 2].map(medium), model, single == Single::Profile);
        let sigma_s_prime = sigma_s * (1.0 - g);
        let reflectance = if alpha > 0.0 {
            rough_reflectance(ior, alpha)
        } else {
            Vec::new()
        };
        let mut m = Subsurface {
            ior,
            alpha,
            sigma_a,
            sigma_s,
            sigma_s_prime,
            g,
            profile,
            single,
            fr_mean: 0.0,
            rho: Rgb::ZERO,
            reflectance,
        };
        // Midpoint rule in μ: R is smooth, 256 points are exact to ~1e-6.
        let n = 256;
        m.fr_mean = (0..n)
            .map(|i| {
                let mu = (i as f32 + 0.5) / n as f32;
                2.0 * m.reflectance(mu) * mu / n as f32
            })
            .sum::<f32>();
        // The local limit returns all the profile does, single scattering included however
        // `pm` adds it.
        let single_total = match single {
            Single::Lights => m.profile.single_total(),
            Single::Profile | Single::None => Rgb::ZERO,
        };
        m.rho = (m.profile.rd_total() + single_total) / (1.0 - m.fr_mean);
        m
    }

    /// The boundary's directional reflectance from outside at `cos`: Fresnel when smooth,
    /// the GGX lobe's albedo when rough. What is not reflected enters.
    pub fn reflectance(&self, cos: f32) -> f32 {
        let cos = cos.abs().min(1.0);
        if self.reflectance.is_empty() {
            return fresnel_dielectric(cos, self.ior);
        }
        let u = (cos * REFLECTANCE_POINTS as f32 - 0.5).clamp(0.0, (REFLECTANCE_POINTS - 1) as f32);
        let k = (u as usize).min(REFLECTANCE_POINTS - 2);
        let t = u - k as f32;
        self.reflectance[k] + t * (self.reflectance[k + 1] - self.reflectance[k])
    }

    /// T(wo) / (π (1 − F̄)), T = 1 − R: outgoing radiance per unit Mo toward `cos_o`.
    pub fn exit_weight(&self, cos_o: f32) -> f32 {
        (1.0 - self.reflectance(cos_o)) * INV_PI / (1.0 - self.fr_mean)
    }

    /// Fraction of irradiance arriving along `cos_i` that enters: T(cos θi).
    pub fn enter_weight(&self, cos_i: f32) -> f32 {
        1.0 - self.reflectance(cos_i)
    }

    /// The boundary's reflection lobe alone, sampled: (wi, f cos / pdf). The mirror
    /// direction with weight Fr when smooth; a GGX visible normal when rough.
    pub fn sample_reflection(&self, wo: Vec3, u: Vec2) -> Option<(Vec3, f32)> {
        if wo.z <= 0.0 {
            return None;
        }
        if self.alpha <= 0.0 {
            return Some((
                Vec3::new(-wo.x, -wo.y, wo.z),
                fresnel_dielectric(wo.z, self.ior),
            ));
        }
        let ggx = Microfacet::ggx(self.alpha);
        let wi = reflect(wo, ggx.sample_wm(wo, u));
        let (f, pdf, wm) = ggx.reflection(wo, wi)?;
        (pdf > 0.0).then(|| {
            (
                wi,
                fresnel_dielectric(wo.dot(wm), self.ior) * f * wi.z / pdf,
            )
        })
    }

    /// The rough reflection lobe's f (no cosine), 0 when smooth.
    fn rough_f(&self, wo: Vec3, wi: Vec3) -> f32 {
        if self.alpha <= 0.0 {
            return 0.0;
        }
        (Microfacet::ggx(self.alpha))
            .reflection(wo, wi)
            .map_or(0.0, |(f, _, wm)| {
                fresnel_dielectric(wo.dot(wm), self.ior) * f
            })
    }

    /// Probability of sampling the rough reflection lobe.
    fn reflection_prob(&self, cos_o: f32) -> f32 {
        self.reflectance(cos_o).clamp(0.05, 0.95)
    }
}

/// R(μ) of a GGX dielectric boundary: E[F(wo·wm) G2 / G1(wo)] over visible normals, on a
/// stratified 64 × 64 grid per cosine (deterministic, so every machine builds the same
/// material).
fn rough_reflectance(ior: f32, alpha: f32) -> Vec<f32> {
    let ggx = Microfacet::ggx(alpha);
    let k = 64;
    (0..REFLECTANCE_POINTS)
        .map(|p| {
            let mu = (p as f32 + 0.5) / REFLECTANCE_POINTS as f32;
            let wo = Vec3::new((1.0 - mu * mu).sqrt(), 0.0, mu);
            let mut sum = 0.0f64;
            for i in 0..k {
                for j in 0..k {
                    let u = Vec2::new((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                    let wi = reflect(wo, ggx.sample_wm(wo, u));
                    if let Some((f, pdf, wm)) = ggx.reflection(wo, wi) {
                        if pdf > 0.0 {
                            sum += (fresnel_dielectric(wo.dot(wm), ior) * f * wi.z / pdf) as f64;
                        }
                    }
                }
            }
            (sum / (k * k) as f64) as f32
        })
        .collect()
}

impl Bsdf for Subsurface {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let t = (1.0 - self.reflectance(wo.z)) * (1.0 - self.reflectance(wi.z));
        self.rho * (t * INV_PI) + Rgb::splat(self.rough_f(wo, wi))
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        if self.alpha <= 0.0 {
            // The diffuse lobe is chosen when the mirror is not.
            return (1.0 - fresnel_dielectric(wo.z, self.ior)) * cosine_hemisphere_pdf(wi.z);
        }
        let ps = self.reflection_prob(wo.z);
        let spec = (Microfacet::ggx(self.alpha))
            .reflection(wo, wi)
            .map_or(0.0, |(_, pdf, _)| pdf);
        ps * spec + (1.0 - ps) * cosine_hemisphere_pdf(wi.z)
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        if self.alpha > 0.0 {
            let wi = if u_lobe < self.reflection_prob(wo.z) {
                reflect(wo, (Microfacet::ggx(self.alpha)).sample_wm(wo, u))
            } else {
                sample_cosine_hemisphere(u)
            };
            return sample_from(self, wo, wi, mode);
        }
        let r = fresnel_dielectric(wo.z, self.ior);
        if u_lobe < r {
            let wi = Vec3::new(-wo.x, -wo.y, wo.z);
            return Some(BsdfSample {
                f: Rgb::splat(r / wi.z),
                wi,
                pdf: r,
                delta: true,
                eta: 1.0,
            });
        }
        let wi = sample_cosine_hemisphere(u);
        let pdf = self.pdf(wo, wi, mode);
        (pdf > 0.0).then(|| BsdfSample {
            f: self.eval(wo, wi, mode),
            wi,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }
    fn albedo(&self) -> Rgb {
        (self.rho * (1.0 - self.fr_mean)).max(Rgb::splat(0.04))
    }
}

/// Jensen et al. 2001's measured media: reduced scattering σs' and absorption σa in mm⁻¹
/// (their table; relative index 1.3).
pub fn measured(name: &str) -> Option<(Rgb, Rgb)> {
    let (s, a) = match name {
        "apple" => ([2.29, 2.39, 1.97], [0.0030, 0.0034, 0.046]),
        "chicken" | "chicken1" => ([0.15, 0.21, 0.38], [0.015, 0.077, 0.19]),
        "chicken2" => ([0.19, 0.25, 0.32], [0.018, 0.088, 0.20]),
        "cream" => ([7.38, 5.47, 3.15], [0.0002, 0.0028, 0.0163]),
        "ketchup" => ([0.18, 0.07, 0.03], [0.061, 0.97, 1.45]),
        "marble" => ([2.19, 2.62, 3.00], [0.0021, 0.0041, 0.0071]),
        "potato" => ([0.68, 0.70, 0.55], [0.0024, 0.0090, 0.12]),
        "skim_milk" | "skimmilk" => ([0.70, 1.22, 1.90], [0.0014, 0.0025, 0.0142]),
        "skin1" => ([0.74, 0.88, 1.01], [0.032, 0.17, 0.48]),
        "skin2" => ([1.09, 1.59, 1.79], [0.013, 0.070, 0.145]),
        "whole_milk" | "wholemilk" => ([2.55, 3.21, 3.77], [0.0011, 0.0024, 0.014]),
        _ => return None,
    };
    Some((Rgb::from(s), Rgb::from(a)))
}

/// The names `measured` knows, for messages.
pub const MEASURED: &[&str] = &[
    "apple",
    "chicken1",
    "chicken2",
    "cream",
    "ketchup",
    "marble",
    "potato",
    "skim_milk",
    "skin1",
    "skin2",
    "whole_milk",
];

#[cfg(test)]
mod tests {
    use super::*;

    /// A rough boundary: the lobes' integral by quadrature over the hemisphere (independent of
    /// the visible-normal sampling that tabulated R) is R(θo) + (1 − R(θo)) Rd_total — the
    /// boundary reflects R and the rest enters and comes back by the profile.
    #[test]
    fn a_rough_boundary_reflects_its_tabulated_share_and_passes_the_rest() {
        let m = Subsurface::new(
            1.3,
            0.25,
            Rgb::splat(0.3),
            Rgb::splat(3.0),
            0.0,
            Model::Beam,
            Single::Profile,
        );
        let rd = m.profile.rd_total().x as f64;
        for cos_o in [0.1f32, 0.4, 0.8, 1.0] {
            let wo = Vec3::new((1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o);
            // Uniform in (cos θ, φ): dω = dμ dφ.
            let (nm, nphi) = (1024, 512);
            let (mut total, mut lobe) = (0.0f64, 0.0f64);
            for i in 0..nm {
                let mu = (i as f32 + 0.5) / nm as f32;
                let sin = (1.0 - mu * mu).sqrt();
                for j in 0..nphi {
                    let phi = 2.0 * std::f32::consts::PI * (j as f32 + 0.5) / nphi as f32;
                    let wi = Vec3::new(sin * phi.cos(), sin * phi.sin(), mu);
                    let w = (mu as f64) * 2.0 * std::f64::consts::PI / (nm * nphi) as f64;
                    total += m.eval(wo, wi, TransportMode::Radiance).x as f64 * w;
                    lobe += m.rough_f(wo, wi) as f64 * w;
                }
            }
            let r = m.reflectance(cos_o) as f64;
            assert!(
                (lobe - r).abs() < 5e-3,
                "cos θo {cos_o}: lobe ∫ {lobe}, table {r}"
            );
            let want = r + (1.0 - r) * rd;
            assert!(
                (total - want).abs() < 5e-3,
                "cos θo {cos_o}: ∫ f cos {total}, want {want}"
            );
        }
    }

    /// No absorption: the dipole returns everything (Rd_total = 1, its closed form; the table
    /// reads it within 0.2%), and the local lobe with the boundary's reflection returns what
    /// the profile does: ∫ f cos + Fr = Fr + Ft Rd_total.
    #[test]
    fn without_absorption_all_light_returns() {
        let m = Subsurface::new(
            1.3,
            0.0,
            Rgb::ZERO,
            Rgb::splat(1.0),
            0.0,
            Model::Dipole,
            Single::None,
        );
        let rd = m.profile.rd_total().x as f64;
        assert!((rd - 1.0).abs() < 2e-3, "Rd_total {rd}");
        for cos_o in [0.05f32, 0.3, 0.7, 1.0] {
            let wo = Vec3::new((1.0 - cos_o * cos_o).sqrt(), 0.0, cos_o);
            let n = 512;
            let mut sum = 0.0f64;
            for i in 0..n {
                for j in 0..n {
                    let wi = sample_cosine_hemisphere(Vec2::new(
                        (i as f32 + 0.5) / n as f32,
                        (j as f32 + 0.5) / n as f32,
                    ));
                    // Cosine sampling: ∫ f cos dω = π · mean of f.
                    sum += m.eval(wo, wi, TransportMode::Radiance).x as f64;
                }
            }
            let diffuse = std::f64::consts::PI * sum / (n * n) as f64;
            let fr = fresnel_dielectric(cos_o, 1.3) as f64;
            let total = diffuse + fr;
            let want = fr + (1.0 - fr) * rd;
            assert!(
                (total - want).abs() < 2e-3,
                "cos θo {cos_o}: {total}, want {want}"
            );
        }
    }
}
