//! A diffuse base under a GGX dielectric coat: the coat reflects F(wo·wm) specularly and
//! the base is seen through both Fresnel transmittances.

use super::fresnel::fresnel_dielectric;
use super::microfacet::Microfacet;
use super::{reflect, sample_from, Bsdf, BsdfSample, TransportMode};
use crate::math::{cosine_hemisphere_pdf, luminance, sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Plastic {
    pub diffuse: Rgb,
    pub specular: Rgb,
    pub ior: f32,
    pub alpha: f32,
}

impl Plastic {
    /// Probability of sampling the coat: its Fresnel share, kept away from 0 and 1.
    fn spec_prob(&self, cos_o: f32) -> f32 {
        let fr = fresnel_dielectric(cos_o, self.ior);
        let d = luminance(self.diffuse) * (1.0 - fr);
        let p = fr / (fr + d).max(1e-8);
        p.clamp(0.05, 0.95)
    }
}

impl Bsdf for Plastic {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let ior = self.ior;
        let mut f = self.diffuse
            * (INV_PI
                * (1.0 - fresnel_dielectric(wo.z, ior))
                * (1.0 - fresnel_dielectric(wi.z, ior)));
        if let Some((fs, _, wm)) = (Microfacet::ggx(self.alpha)).reflection(wo, wi) {
            f += self.specular * (fresnel_dielectric(wo.dot(wm), ior) * fs);
        }
        f
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let ps = self.spec_prob(wo.z);
        let spec = (Microfacet::ggx(self.alpha))
            .reflection(wo, wi)
            .map_or(0.0, |(_, pdf, _)| pdf);
        ps * spec + (1.0 - ps) * cosine_hemisphere_pdf(wi.z)
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = if u_lobe < self.spec_prob(wo.z) {
            reflect(wo, (Microfacet::ggx(self.alpha)).sample_wm(wo, u))
        } else {
            sample_cosine_hemisphere(u)
        };
        sample_from(self, wo, wi, mode)
    }
    fn albedo(&self) -> Rgb {
        (self.diffuse + self.specular * 0.04).min(Rgb::ONE)
    }
}
