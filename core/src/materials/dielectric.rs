//! A smooth dielectric interface (glass, water): a reflection and a refraction delta lobe,
//! chosen in proportion to Fresnel reflectance R and transmittance 1 − R.

use super::fresnel::{fresnel_dielectric, refract};
use super::{Bsdf, BsdfSample, TransportMode};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Dielectric {
    pub ior: f32,
    /// Multiplies the transmitted light (Mitsuba's `specular_transmittance`).
    pub tint: Rgb,
    /// Multiplies the reflected light (Mitsuba's `specular_reflectance`).
    pub reflect_tint: Rgb,
}

impl Bsdf for Dielectric {
    fn eval(&self, _: Vec3, _: Vec3, _: TransportMode) -> Rgb {
        Rgb::ZERO
    }
    fn pdf(&self, _: Vec3, _: Vec3, _: TransportMode) -> f32 {
        0.0
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, _: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let ior = self.ior;
        let r = fresnel_dielectric(wo.z, ior);
        let t = 1.0 - r;
        if u_lobe < r / (r + t) {
            let wi = Vec3::new(-wo.x, -wo.y, wo.z);
            if wi.z == 0.0 {
                return None;
            }
            let pdf = r / (r + t);
            Some(BsdfSample {
                f: self.reflect_tint * (r / wi.z.abs()),
                wi,
                pdf,
                delta: true,
                eta: 1.0,
            })
        } else {
            let n = if wo.z > 0.0 { Vec3::Z } else { -Vec3::Z };
            let eta = if wo.z > 0.0 { ior } else { 1.0 / ior };
            let wi = refract(wo, n, eta)?;
            if wi.z == 0.0 {
                return None;
            }
            let mut ft = t / wi.z.abs();
            // Radiance is compressed into the smaller solid angle of the denser side.
            if mode == TransportMode::Radiance {
                ft /= eta * eta;
            }
            let pdf = t / (r + t);
            Some(BsdfSample {
                f: self.tint * ft,
                wi,
                pdf,
                delta: true,
                eta,
            })
        }
    }
    fn albedo(&self) -> Rgb {
        self.tint
    }
    fn is_delta(&self) -> bool {
        true
    }
    fn is_transmissive(&self) -> bool {
        true
    }
}
