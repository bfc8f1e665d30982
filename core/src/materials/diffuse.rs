//! Lambertian reflection: f = ρ/π, cosine-weighted sampling.

use super::{Bsdf, BsdfSample, TransportMode};
use crate::math::{cosine_hemisphere_pdf, sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Diffuse {
    pub albedo: Rgb,
}

impl Bsdf for Diffuse {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        if wo.z > 0.0 && wi.z > 0.0 {
            self.albedo * INV_PI
        } else {
            Rgb::ZERO
        }
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        if wo.z > 0.0 {
            cosine_hemisphere_pdf(wi.z)
        } else {
            0.0
        }
    }
    fn sample(&self, wo: Vec3, _: f32, u: Vec2, _: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = sample_cosine_hemisphere(u);
        let pdf = cosine_hemisphere_pdf(wi.z);
        (pdf > 0.0).then(|| BsdfSample {
            f: self.albedo * INV_PI,
            wi,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }
    fn albedo(&self) -> Rgb {
        self.albedo
    }
    fn lambertian(&self) -> Rgb {
        self.albedo
    }
    fn is_lambertian(&self) -> bool {
        true
    }
}
