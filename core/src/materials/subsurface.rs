//! A translucent material: a smooth dielectric boundary over a homogeneous scattering medium,
//! rendered by the dipole diffusion approximation (Jensen et al. 2001).
//!
//! The BSSRDF's multiple-scattering term is
//!   S(xi, wi; xo, wo) = Ft(wo) · Rd(|xo − xi|) · Ft(wi) / (π (1 − F̄)),
//! with Rd the dipole's radial diffuse reflectance and F̄ the boundary's hemispherical mean
//! Fresnel reflectance from outside (so that ∫ Ft(wi) cos/(π(1 − F̄)) dω = 1: what enters is
//! what the profile redistributes). Outgoing radiance is
//!   Lo(xo, wo) = Ft(wo) / (π (1 − F̄)) · Mo(xo),   Mo(xo) = ∫ Rd(r) E_t(xi) dA(xi),
//! where E_t is the irradiance transmitted into the surface. On a flat half-space under
//! uniform light L this gives Lo = Fr L + Ft Rd_total L: with no absorption (Rd_total = 1,
//! exactly, for the dipole) all light returns.
//!
//! `pm` evaluates Mo from a point cloud of E_t samples through a hierarchy
//! (`photon/subsurface.rs`). As a BSDF — for photons and for the integrators that have no
//! point cloud — the material is the BSSRDF's local limit: the specular reflection delta
//! lobe, and a diffuse lobe f = Ft(wo) Ft(wi) Rd_total / (π (1 − F̄)) that re-emits at the
//! entry point what the profile would spread around it.

use super::fresnel::fresnel_dielectric;
use super::{Bsdf, BsdfSample, TransportMode};
use crate::math::{cosine_hemisphere_pdf, sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};

/// The dipole of one medium (per RGB channel), in inverse scene units.
#[derive(Clone, Debug, PartialEq)]
pub struct Dipole {
    /// Reduced albedo α' = σs' / σt'.
    pub alpha: Rgb,
    /// Effective transport coefficient σtr = √(3 σa σt').
    pub sigma_tr: Rgb,
    /// Depths of the real and the virtual source.
    pub zr: Rgb,
    pub zv: Rgb,
}

/// Internal diffuse Fresnel reflectance of a boundary of relative index η (inside over
/// outside), Jensen et al. 2001's fit.
pub fn fdr_internal(eta: f32) -> f32 {
    -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta
}

impl Dipole {
    /// `sigma_a` and the reduced scattering `sigma_s_prime` = σs (1 − g).
    pub fn new(sigma_a: Rgb, sigma_s_prime: Rgb, eta: f32) -> Dipole {
        let fdr = fdr_internal(eta);
        let a = (1.0 + fdr) / (1.0 - fdr);
        let sigma_t = sigma_a + sigma_s_prime;
        let alpha = sigma_s_prime / sigma_t;
        let sigma_tr = (3.0 * sigma_a * sigma_t).powf(0.5);
        let zr = Rgb::ONE / sigma_t;
        let zv = zr * (1.0 + 4.0 / 3.0 * a);
        Dipole {
            alpha,
            sigma_tr,
            zr,
            zv,
        }
    }

    /// Rd(r): exitance at distance r per unit flux entering (per area unit²).
    pub fn rd(&self, r2: f32) -> Rgb {
        let term = |z: Rgb| {
            let d = (Rgb::splat(r2) + z * z).powf(0.5);
            let s = self.sigma_tr * d;
            z * (Rgb::ONE + s) * exp(-s) / (d * d * d)
        };
        self.alpha * (0.25 * INV_PI) * (term(self.zr) + term(self.zv))
    }

    /// ∫ Rd(r) 2πr dr = (α'/2) (e^(−σtr zr) + e^(−σtr zv)).
    pub fn rd_total(&self) -> Rgb {
        0.5 * self.alpha * (exp(-self.sigma_tr * self.zr) + exp(-self.sigma_tr * self.zv))
    }

    /// ∫₀^ρ Rd(r) 2πr dr = (α'/2) Σ_z (e^(−σtr z) − z e^(−σtr d) / d), d = √(ρ² + z²):
    /// what a disk of radius ρ (`rho2` = ρ²) around the exit point sends out per unit
    /// irradiance. `rd_total` is its limit.
    pub fn rd_disk(&self, rho2: f32) -> Rgb {
        let term = |z: Rgb| {
            let d = (Rgb::splat(rho2) + z * z).powf(0.5);
            exp(-self.sigma_tr * z) - z * exp(-self.sigma_tr * d) / d
        };
        0.5 * self.alpha * (term(self.zr) + term(self.zv))
    }
}

fn exp(v: Rgb) -> Rgb {
    Rgb::new(v.x.exp(), v.y.exp(), v.z.exp())
}

#[derive(Clone, Debug, PartialEq)]
pub struct Subsurface {
    pub ior: f32,
    /// Absorption and reduced scattering σs' = σs (1 − g), in inverse scene units.
    pub sigma_a: Rgb,
    pub sigma_s_prime: Rgb,
    pub dipole: Dipole,
    /// The boundary's mean reflectance from outside, F̄ = 2 ∫ Fr(μ) μ dμ.
    pub fr_mean: f32,
    /// The local lobe's reflectance Rd_total / (1 − F̄).
    rho: Rgb,
}

impl Subsurface {
    pub fn new(ior: f32, sigma_a: Rgb, sigma_s_prime: Rgb) -> Subsurface {
        let dipole = Dipole::new(sigma_a, sigma_s_prime, ior);
        // Midpoint rule in μ: Fr is smooth, 256 points are exact to ~1e-6.
        let n = 256;
        let fr_mean = (0..n)
            .map(|i| {
                let mu = (i as f32 + 0.5) / n as f32;
                2.0 * fresnel_dielectric(mu, ior) * mu / n as f32
            })
            .sum::<f32>();
        let rho = dipole.rd_total() / (1.0 - fr_mean);
        Subsurface {
            ior,
            sigma_a,
            sigma_s_prime,
            dipole,
            fr_mean,
            rho,
        }
    }

    /// Ft(wo) / (π (1 − F̄)): outgoing radiance per unit Mo toward `cos_o`.
    pub fn exit_weight(&self, cos_o: f32) -> f32 {
        (1.0 - fresnel_dielectric(cos_o.abs(), self.ior)) * INV_PI / (1.0 - self.fr_mean)
    }

    /// Fraction of irradiance arriving along `cos_i` that enters: Ft(cos θi).
    pub fn enter_weight(&self, cos_i: f32) -> f32 {
        1.0 - fresnel_dielectric(cos_i.abs(), self.ior)
    }
}

impl Bsdf for Subsurface {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let t =
            (1.0 - fresnel_dielectric(wo.z, self.ior)) * (1.0 - fresnel_dielectric(wi.z, self.ior));
        self.rho * (t * INV_PI)
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        (1.0 - fresnel_dielectric(wo.z, self.ior)) * cosine_hemisphere_pdf(wi.z)
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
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
        self.dipole.rd_total().max(Rgb::splat(0.04))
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

    /// The profile's numeric integral ∫ Rd 2πr dr equals the closed form, for media from
    /// nearly transparent to nearly black.
    #[test]
    fn rd_integrates_to_its_total() {
        for (sa, ss) in [(0.0021, 2.19), (0.5, 0.5), (1e-4, 7.0), (1.45, 0.03)] {
            let d = Dipole::new(Rgb::splat(sa), Rgb::splat(ss), 1.3);
            // r = e^t, dr = r dt: the profile spans decades.
            // Out to where e^(−σtr r) has fallen by e^(−40), well past both sources' depths.
            let far = 40.0 / d.sigma_tr.x as f64 + 10.0 * d.zv.x as f64;
            let (t0, t1, n) = (-14.0f64, far.ln(), 200_000);
            let h = (t1 - t0) / n as f64;
            let sum: f64 = (0..n)
                .map(|i| {
                    let r = (t0 + (i as f64 + 0.5) * h).exp();
                    d.rd((r * r) as f32).x as f64 * 2.0 * std::f64::consts::PI * r * r * h
                })
                .sum();
            let want = d.rd_total().x as f64;
            // The disk integral at a radius inside the profile's width, numerically.
            let rho = 2.0 * d.zv.x as f64;
            let inner: f64 = (0..n)
                .map(|i| {
                    let r = (t0 + (i as f64 + 0.5) * h).exp();
                    if r > rho {
                        return 0.0;
                    }
                    d.rd((r * r) as f32).x as f64 * 2.0 * std::f64::consts::PI * r * r * h
                })
                .sum();
            let disk = d.rd_disk((rho * rho) as f32).x as f64;
            assert!(
                (inner - disk).abs() < 2e-3 * disk,
                "σa {sa} σs' {ss}: ∫ to ρ = {inner}, closed form {disk}"
            );
            assert!(
                (sum - want).abs() < 2e-3 * want,
                "σa {sa} σs' {ss}: ∫ = {sum}, closed form {want}"
            );
        }
    }

    /// No absorption: the dipole returns everything (Rd_total = 1), and the local lobe with
    /// the boundary's reflection conserves energy exactly: ∫ f cos + Fr = Fr + Ft Rd = 1.
    #[test]
    fn without_absorption_all_light_returns() {
        let m = Subsurface::new(1.3, Rgb::ZERO, Rgb::splat(1.0));
        assert!((m.dipole.rd_total().x - 1.0).abs() < 1e-6);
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
            let total = diffuse + fresnel_dielectric(cos_o, 1.3) as f64;
            assert!((total - 1.0).abs() < 2e-3, "cos θo {cos_o}: {total}");
        }
    }
}
