//! Mitsuba 3's `plastic`: a diffuse base under a smooth dielectric coat, with the light
//! that the coat reflects back inside accounted for (src/bsdfs/plastic.cpp, after Weidlich
//! and Wilkie 2007):
//!
//! - the coat: a perfect mirror lobe of weight F(θo) × specular;
//! - the base, seen through the coat twice: f = ρ′ (1 − F(θo)) (1 − F(θi)) / (π η²), where
//!   ρ′ = ρ / (1 − F_dr) (`nonlinear`: ρ / (1 − ρ F_dr)) and F_dr is the coat's diffuse
//!   reflectance seen from inside, 2 ∫ F(μ, 1/η) μ dμ (computed once, by quadrature).
//!
//! The mirror lobe is chosen with Mitsuba's probability F(θo) w / (F(θo) w + (1 − F(θo))(1 − w)),
//! w = mean(specular) / (mean(diffuse) + mean(specular)), the same for the reverse choice
//! (θi = θo on a mirror bounce). f is symmetric in wo and wi, so both transport modes share it.

use super::fresnel::fresnel_dielectric;
use super::{sample_from, Bsdf, BsdfSample, TransportMode};
use crate::math::{sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct SmoothPlastic {
    pub diffuse: Rgb,
    pub specular: Rgb,
    /// Interior over exterior index.
    pub eta: f32,
    pub nonlinear: bool,
    /// F_dr from inside: `internal_diffuse_reflectance(eta)`.
    pub fdr_int: f32,
}

/// 2 ∫₀¹ F(μ, 1/η) μ dμ: the share of diffuse light inside a coat of relative index η that
/// the coat reflects back (Simpson's rule; total internal reflection makes the integrand
/// 1 below the critical angle, so the kink is resolved by 4096 intervals).
pub fn internal_diffuse_reflectance(eta: f32) -> f32 {
    let n = 4096;
    let h = 1.0 / n as f64;
    let g = |mu: f64| fresnel_dielectric(mu as f32, 1.0 / eta) as f64 * mu;
    let mut s = g(0.0) + g(1.0);
    for k in 1..n {
        s += g(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    (2.0 * s * h / 3.0) as f32
}

impl SmoothPlastic {
    /// Probability of the mirror lobe at incidence cosine `cos`.
    fn specular_probability(&self, cos: f32) -> f32 {
        let (d, s) = (self.diffuse.element_sum(), self.specular.element_sum());
        if d + s <= 0.0 {
            return 0.0;
        }
        let w = s / (d + s);
        let f = fresnel_dielectric(cos, self.eta);
        let (ps, pd) = (f * w, (1.0 - f) * (1.0 - w));
        if ps + pd > 0.0 {
            ps / (ps + pd)
        } else {
            0.0
        }
    }

    /// ρ′: the base's albedo with the light the coat returns to it.
    fn base(&self) -> Rgb {
        let k = if self.nonlinear {
            self.diffuse * self.fdr_int
        } else {
            Rgb::splat(self.fdr_int)
        };
        self.diffuse / (Rgb::ONE - k)
    }
}

impl Bsdf for SmoothPlastic {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let t =
            (1.0 - fresnel_dielectric(wo.z, self.eta)) * (1.0 - fresnel_dielectric(wi.z, self.eta));
        self.base() * (t * INV_PI / (self.eta * self.eta))
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        (1.0 - self.specular_probability(wo.z)) * wi.z * INV_PI
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let ps = self.specular_probability(wo.z);
        if u_lobe < ps {
            let wi = Vec3::new(-wo.x, -wo.y, wo.z);
            let f = self.specular * (fresnel_dielectric(wo.z, self.eta) / wo.z);
            return Some(BsdfSample {
                f,
                wi,
                pdf: ps,
                delta: true,
                eta: 1.0,
            });
        }
        sample_from(self, wo, sample_cosine_hemisphere(u), mode)
    }
    fn has_delta_lobe(&self) -> bool {
        true
    }
    fn albedo(&self) -> Rgb {
        // Normal-incidence coat reflectance over the base's share of what enters.
        let f0 = fresnel_dielectric(1.0, self.eta);
        (self.specular * f0 + self.base() * ((1.0 - f0) * (1.0 - f0) / (self.eta * self.eta)))
            .min(Rgb::ONE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Domain, Rng};

    /// Sampling against the closed form: the mirror lobe is picked with its probability and
    /// carries F(θo) × specular; the diffuse samples' densities are `pdf`; the expected
    /// weight is F(θo) specular + ∫ f cos dω (midpoint quadrature in (cos² θ, φ)), and no
    /// energy is made, for both models (linear and nonlinear).
    #[test]
    fn sampling_matches_the_lobes_and_conserves_energy() {
        for nonlinear in [false, true] {
            let m = SmoothPlastic {
                diffuse: Rgb::new(0.9, 0.5, 0.1),
                specular: Rgb::new(1.0, 0.8, 0.8),
                eta: 1.5,
                nonlinear,
                fdr_int: internal_diffuse_reflectance(1.5),
            };
            for wo in [Vec3::new(0.3, 0.1, 0.9), Vec3::new(0.8, 0.0, 0.2)].map(Vec3::normalize) {
                let k = 400;
                let mut diffuse_albedo = Rgb::ZERO;
                for i in 0..k {
                    for j in 0..k {
                        let c2 = (i as f32 + 0.5) / k as f32;
                        let phi = 2.0 * std::f32::consts::PI * (j as f32 + 0.5) / k as f32;
                        let s = (1.0 - c2).sqrt();
                        let wi = Vec3::new(s * phi.cos(), s * phi.sin(), c2.sqrt());
                        // dω cos θ = π d(cos²θ) dφ / 2π.
                        diffuse_albedo += m.eval(wo, wi, TransportMode::Radiance)
                            * (std::f32::consts::PI / (k * k) as f32);
                    }
                }
                let f = fresnel_dielectric(wo.z, 1.5);
                let want = m.specular * f + diffuse_albedo;
                assert!(want.max_element() <= 1.0, "{m:?} gains energy: {want}");
                let n = 200_000;
                let mut rng = Rng::new(3, Domain::Test, 7, 0);
                let (mut sum, mut deltas) = (Rgb::ZERO.as_dvec3(), 0u32);
                for _ in 0..n {
                    let s = m
                        .sample(wo, rng.f32(), rng.vec2(), TransportMode::Radiance)
                        .unwrap();
                    if s.delta {
                        deltas += 1;
                        assert!((s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
                        assert_eq!(s.pdf, m.specular_probability(wo.z));
                    } else {
                        let pdf = m.pdf(wo, s.wi, TransportMode::Radiance);
                        assert!((pdf - s.pdf).abs() <= 1e-6 * pdf);
                    }
                    sum += s.weight().as_dvec3();
                }
                let p = m.specular_probability(wo.z) as f64;
                let frac = deltas as f64 / n as f64;
                assert!((frac - p).abs() < 4.0 * (p * (1.0 - p) / n as f64).sqrt() + 1e-9);
                let mean = (sum / n as f64).as_vec3();
                assert!(
                    (mean - want).abs().max_element() < 0.01 * want.max_element(),
                    "{m:?} wo {wo}: sampled {mean} vs {want}"
                );
            }
        }
    }

    /// F_dr from inside against Mitsuba 3.9.1's own (its `plastic` prints `fdr_int`, from the
    /// fits of Egan–Hilgeman and d'Eon–Irving, accurate to ~0.1%).
    #[test]
    fn internal_diffuse_reflectance_matches_mitsuba() {
        for (eta, mitsuba) in [(1.48959f32, 0.590479f32), (1.69953, 0.695383)] {
            let f = internal_diffuse_reflectance(eta);
            assert!(
                (f - mitsuba).abs() < 2e-3 * mitsuba,
                "η {eta}: {f} vs {mitsuba}"
            );
        }
    }
}
