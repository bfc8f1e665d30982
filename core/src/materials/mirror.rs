//! A perfect mirror: one delta lobe, chosen with probability 1; its reflectance constant, or a
//! conductor's Fresnel of a complex index times it (Mitsuba's smooth `conductor`).

use super::{Bsdf, BsdfSample, TransportMode};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Mirror {
    pub reflectance: Rgb,
    /// The complex index (η, k) per channel; None: `reflectance` at every angle.
    pub eta_k: Option<(Rgb, Rgb)>,
}

impl Mirror {
    fn reflectance_at(&self, cos: f32) -> Rgb {
        match self.eta_k {
            Some((eta, k)) => super::fresnel::fresnel_conductor(cos, eta, k) * self.reflectance,
            None => self.reflectance,
        }
    }
}

impl Bsdf for Mirror {
    fn eval(&self, _: Vec3, _: Vec3, _: TransportMode) -> Rgb {
        Rgb::ZERO
    }
    fn pdf(&self, _: Vec3, _: Vec3, _: TransportMode) -> f32 {
        0.0
    }
    fn sample(&self, wo: Vec3, _: f32, _: Vec2, _: TransportMode) -> Option<BsdfSample> {
        let wi = Vec3::new(-wo.x, -wo.y, wo.z);
        if wi.z == 0.0 {
            return None;
        }
        Some(BsdfSample {
            f: self.reflectance_at(wo.z.abs()) / wi.z.abs(),
            wi,
            pdf: 1.0,
            delta: true,
            eta: 1.0,
        })
    }
    fn albedo(&self) -> Rgb {
        self.reflectance_at(1.0)
    }
    fn is_delta(&self) -> bool {
        true
    }
}
