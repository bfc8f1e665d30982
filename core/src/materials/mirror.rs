//! A perfect mirror: one delta lobe, chosen with probability 1.

use super::{Bsdf, BsdfSample, TransportMode};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Mirror {
    pub reflectance: Rgb,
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
            f: self.reflectance / wi.z.abs(),
            wi,
            pdf: 1.0,
            delta: true,
            eta: 1.0,
        })
    }
    fn albedo(&self) -> Rgb {
        self.reflectance
    }
    fn is_delta(&self) -> bool {
        true
    }
}
