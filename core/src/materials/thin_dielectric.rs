//! A thin dielectric sheet (a window pane, a soap film): both faces of a slab too thin to
//! offset the ray. Light is reflected about the normal or passes straight through (the two
//! refractions cancel, so there is no η² rescaling and no bending). With one interface's
//! Fresnel reflectance R and T = 1 − R, the light bouncing between the faces sums to
//! R' = R + T² R / (1 − R²) reflected and 1 − R' transmitted (Mitsuba's `thindielectric`).

use super::fresnel::fresnel_dielectric;
use super::{Bsdf, BsdfSample, TransportMode};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct ThinDielectric {
    pub ior: f32,
    /// Multiplies the transmitted light (Mitsuba's `specular_transmittance`).
    pub tint: Rgb,
    /// Multiplies the reflected light (Mitsuba's `specular_reflectance`).
    pub reflect_tint: Rgb,
}

impl ThinDielectric {
    /// R' at |cos θ| = `cos`: the sheet's total reflectance.
    pub fn reflectance(&self, cos: f32) -> f32 {
        let r = fresnel_dielectric(cos.abs(), self.ior);
        if r >= 1.0 {
            return 1.0;
        }
        let t = 1.0 - r;
        r + t * t * r / (1.0 - r * r)
    }
}

impl Bsdf for ThinDielectric {
    fn eval(&self, _: Vec3, _: Vec3, _: TransportMode) -> Rgb {
        Rgb::ZERO
    }
    fn pdf(&self, _: Vec3, _: Vec3, _: TransportMode) -> f32 {
        0.0
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, _: Vec2, _: TransportMode) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let r = self.reflectance(wo.z);
        let (wi, pdf, tint) = if u_lobe < r {
            (Vec3::new(-wo.x, -wo.y, wo.z), r, self.reflect_tint)
        } else {
            (-wo, 1.0 - r, self.tint)
        };
        (pdf > 0.0).then(|| BsdfSample {
            f: tint * (pdf / wi.z.abs()),
            wi,
            pdf,
            delta: true,
            eta: 1.0,
        })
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
