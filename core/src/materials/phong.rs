//! Normalised modified Phong (Lafortune–Willems): kd/π + ks (n+2)/(2π) cos^n α, with α the
//! angle between wi and the mirror direction of wo.

use super::{reflect, sample_from, Bsdf, BsdfSample, TransportMode};
use crate::math::{cosine_hemisphere_pdf, luminance, sample_cosine_hemisphere, Frame, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct Phong {
    pub kd: Rgb,
    pub ks: Rgb,
    pub exponent: f32,
}

impl Phong {
    /// Probability of sampling the diffuse lobe: its share of the luminance.
    fn diffuse_prob(&self) -> f32 {
        let d = luminance(self.kd);
        let s = luminance(self.ks);
        if d + s <= 0.0 {
            return 1.0;
        }
        d / (d + s)
    }
}

impl Bsdf for Phong {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let r = reflect(wo, Vec3::Z);
        let cos_a = r.dot(wi).max(0.0);
        self.kd * INV_PI
            + self.ks * ((self.exponent + 2.0) * 0.5 * INV_PI * cos_a.powf(self.exponent))
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let pd = self.diffuse_prob();
        let r = reflect(wo, Vec3::Z);
        let cos_a = r.dot(wi).max(0.0);
        pd * cosine_hemisphere_pdf(wi.z)
            + (1.0 - pd) * (self.exponent + 1.0) * 0.5 * INV_PI * cos_a.powf(self.exponent)
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = if u_lobe < self.diffuse_prob() {
            sample_cosine_hemisphere(u)
        } else {
            let cos_a = u.x.powf(1.0 / (self.exponent + 1.0));
            let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
            let phi = 2.0 * PI * u.y;
            let r = reflect(wo, Vec3::Z);
            Frame::from_z(r).to_world(Vec3::new(sin_a * phi.cos(), sin_a * phi.sin(), cos_a))
        };
        sample_from(self, wo, wi, mode)
    }
    fn albedo(&self) -> Rgb {
        self.kd + self.ks
    }
    fn lambertian(&self) -> Rgb {
        self.kd
    }
}
