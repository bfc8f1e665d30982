//! Two materials mixed by a weight w ∈ [0, 1] (Mitsuba 3's `blendbsdf`):
//! f = (1 − w) f₀ + w f₁.
//!
//! A material is chosen with probability 1 − w or w and sampled; a non-delta sample gets the
//! mixture's f and pdf (so MIS sees one density, whichever material drew it), a delta sample
//! keeps its own lobe's throughput with f and the discrete probability both scaled by the
//! chosen weight — exactly Mitsuba's estimator. Delta lobes of the two that coincide (a
//! mirror blended with a smooth plastic) are each sampled with their own probability, which
//! is unbiased as each material is drawn with its weight.

use super::{Bsdf, BsdfSample, Material, TransportMode};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Blend {
    /// w: the second material's share.
    pub weight: f32,
    pub materials: [Material; 2],
}

impl Blend {
    fn weights(&self) -> [f32; 2] {
        [1.0 - self.weight, self.weight]
    }
}

impl Bsdf for Blend {
    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        let [w0, w1] = self.weights();
        let [m0, m1] = &self.materials;
        m0.eval(wo, wi, mode) * w0 + m1.eval(wo, wi, mode) * w1
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32 {
        let [w0, w1] = self.weights();
        let [m0, m1] = &self.materials;
        w0 * m0.pdf(wo, wi, mode) + w1 * m1.pdf(wo, wi, mode)
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let w = self.weight;
        let (i, u_lobe) = if u_lobe < w {
            (1, u_lobe / w)
        } else {
            (0, (u_lobe - w) / (1.0 - w))
        };
        let chosen = self.weights()[i];
        let mut s = self.materials[i].sample(wo, u_lobe.min(0.999_999_94), u, mode)?;
        if s.delta {
            s.f *= chosen;
            s.pdf *= chosen;
        } else {
            s.f = self.eval(wo, s.wi, mode);
            s.pdf = self.pdf(wo, s.wi, mode);
        }
        (s.pdf > 0.0).then_some(s)
    }
    fn albedo(&self) -> Rgb {
        let [w0, w1] = self.weights();
        self.materials[0].albedo() * w0 + self.materials[1].albedo() * w1
    }
    fn lambertian(&self) -> Rgb {
        let [w0, w1] = self.weights();
        self.materials[0].lambertian() * w0 + self.materials[1].lambertian() * w1
    }
    fn is_lambertian(&self) -> bool {
        self.materials.iter().all(Material::is_lambertian)
    }
    fn is_delta(&self) -> bool {
        self.materials.iter().all(Material::is_delta)
    }
    fn has_delta_lobe(&self) -> bool {
        self.materials.iter().any(Material::has_delta_lobe)
    }
    fn is_transmissive(&self) -> bool {
        self.materials.iter().any(Material::is_transmissive)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::materials::{Diffuse, Mirror};
    use crate::math::sample_cosine_hemisphere;
    use crate::rng::{Domain, Rng};

    /// A blend of a diffuse (ρ) and a mirror (R) reflects (1 − w) ρ + w R: the mean of its
    /// sample weights, delta and non-delta, converges to it. (Mitsuba 3.9.1's blendbsdf, probed
    /// from Python with a rough plastic and smooth gold at w = 0.35, θ = 0.5: its sample
    /// weights average to 0.676 in red where its own eval and the gold's Fresnel give 0.757.)
    #[test]
    fn a_blend_with_a_delta_lobe_reflects_the_weighted_albedos() {
        let (rho, r, w) = (Rgb::new(0.8, 0.4, 0.1), Rgb::new(0.9, 0.6, 0.3), 0.35);
        let blend = Blend {
            weight: w,
            materials: [
                Material::Diffuse(Diffuse { albedo: rho }),
                Material::Mirror(Mirror {
                    reflectance: r,
                    eta_k: None,
                }),
            ],
        };
        let mut rng = Rng::new(5, Domain::Test, 0, 0);
        let wo = sample_cosine_hemisphere(Vec2::new(0.3, 0.6));
        let n = 200_000;
        let mut sum = Rgb::ZERO;
        for _ in 0..n {
            if let Some(s) = blend.sample(wo, rng.f32(), rng.vec2(), TransportMode::Radiance) {
                sum += s.weight();
            }
        }
        let mean = sum / n as f32;
        let want = rho * (1.0 - w) + r * w;
        assert!(
            (mean - want).abs().max_element() < 5e-3,
            "{mean:?} vs {want:?}"
        );
    }
}
