//! A rough conductor: GGX microfacet reflection, sampled by visible normals, with the exact
//! conductor Fresnel of a complex index (times `f0` as a tint) or Schlick's from the
//! normal-incidence colour `f0`.

use super::fresnel::{fresnel_conductor, schlick};
use super::microfacet::Ggx;
use super::{reflect, Bsdf, BsdfSample, TransportMode};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Conductor {
    pub f0: Rgb,
    pub alpha: f32,
    /// The complex index (η, k) per channel; None: Schlick from `f0`.
    pub eta_k: Option<(Rgb, Rgb)>,
}

impl Conductor {
    fn fresnel(&self, cos: f32) -> Rgb {
        match self.eta_k {
            Some((eta, k)) => fresnel_conductor(cos, eta, k) * self.f0,
            None => schlick(self.f0, cos),
        }
    }
}

impl Bsdf for Conductor {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        match (Ggx { alpha: self.alpha }).reflection(wo, wi) {
            Some((f, _, wm)) => self.fresnel(wo.dot(wm)) * f,
            None => Rgb::ZERO,
        }
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        (Ggx { alpha: self.alpha })
            .reflection(wo, wi)
            .map_or(0.0, |(_, pdf, _)| pdf)
    }
    fn sample(&self, wo: Vec3, _: f32, u: Vec2, _: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let ggx = Ggx { alpha: self.alpha };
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
