//! A rough conductor: GGX microfacet reflection, sampled by visible normals, with the exact
//! conductor Fresnel of a complex index (times `f0` as a tint) or Schlick's from the
//! normal-incidence colour `f0`.

use super::fresnel::{fresnel_conductor, schlick};
use super::microfacet::{Distribution, Microfacet};
use super::{reflect, Bsdf, BsdfSample, TransportMode};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Conductor {
    pub f0: Rgb,
    /// GGX α along the shading frame's x (the tangent) and along its y.
    pub alpha: f32,
    pub alpha_v: f32,
    pub distribution: Distribution,
    /// The complex index (η, k) per channel; None: Schlick from `f0`.
    pub eta_k: Option<(Rgb, Rgb)>,
}

impl Conductor {
    fn microfacet(&self) -> Microfacet {
        Microfacet::new(self.distribution, self.alpha, self.alpha_v)
    }
    fn fresnel(&self, cos: f32) -> Rgb {
        match self.eta_k {
            Some((eta, k)) => fresnel_conductor(cos, eta, k) * self.f0,
            None => schlick(self.f0, cos),
        }
    }
}

impl Bsdf for Conductor {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        match self.microfacet().reflection(wo, wi) {
            Some((f, _, wm)) => self.fresnel(wo.dot(wm)) * f,
            None => Rgb::ZERO,
        }
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        self.microfacet()
            .reflection(wo, wi)
            .map_or(0.0, |(_, pdf, _)| pdf)
    }
    fn sample(&self, wo: Vec3, _: f32, u: Vec2, _: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let ggx = self.microfacet();
        let wm = ggx.sample_wm(wo, u);
        let wi = reflect(wo, wm);
        let (f, pdf, wm) = ggx.reflection(wo, wi)?;
        (pdf > 0.0).then(|| BsdfSample {
            f: self.fresnel(wo.dot(wm)) * f,
            wi,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }
    fn albedo(&self) -> Rgb {
        self.fresnel(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::materials::dir;

    /// An anisotropic GGX conductor against Mitsuba 3.9.1's `roughconductor` (scalar_rgb,
    /// `material` none so F = 1, alpha_u 0.3, alpha_v 0.08), probed from Python as
    /// `BSDF.eval / |cos θ|` and `BSDF.pdf` with the identity frame: α_u acts along x. Mitsuba's
    /// G is separable (G1 G1) where photonfarm's is height-correlated, so f is compared
    /// after dividing each side's G out; the pdfs (visible normals, no G2) agree directly.
    #[test]
    fn anisotropic_lobe_matches_mitsuba() {
        let m = Conductor {
            f0: Rgb::ONE,
            alpha: 0.3,
            alpha_v: 0.08,
            distribution: Default::default(),
            eta_k: Some((Rgb::ZERO, Rgb::ONE)),
        };
        let pi = std::f32::consts::PI;
        let cases = [
            ((0.4, 0.0), (0.4, pi), 3.8773, 3.58554),
            ((0.4, pi / 2.0), (0.4, -pi / 2.0), 3.90619, 3.59887),
            ((0.9, 0.3), (0.5, 2.5), 0.0196926, 0.017359),
            ((0.2, 1.0), (1.1, 4.0), 0.023065, 0.0108715),
        ];
        let ggx = m.microfacet();
        for (k, ((to, po), (ti, pi_), f_mitsuba, pdf_mitsuba)) in cases.into_iter().enumerate() {
            let (wo, wi) = (dir(to, po), dir(ti, pi_));
            let f = m.eval(wo, wi, TransportMode::Radiance).x / ggx.g(wo, wi);
            let want = f_mitsuba / (ggx.g1(wo) * ggx.g1(wi));
            assert!((f / want - 1.0).abs() < 2e-3, "pair {k}: f {f} vs {want}");
            let pdf = m.pdf(wo, wi, TransportMode::Radiance);
            assert!(
                (pdf / pdf_mitsuba - 1.0).abs() < 2e-3,
                "pair {k}: pdf {pdf} vs {pdf_mitsuba}"
            );
        }
    }
}
