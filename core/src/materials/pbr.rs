//! glTF 2.0's metallic-roughness material, as the specification's Appendix B defines it
//! (with KHR_materials_ior, _specular and _clearcoat folded in), so that a glTF file renders
//! what its author saw in a conforming viewer:
//!
//! ```text
//! F(c, f0, w) = f0 + (1 − f0)(1 − |c|)⁵            Schlick, c = wo·h
//! spec(α)     = D(h) G(wo, wi) / (4 |n·wo| |n·wi|)  GGX, height-correlated Smith, α = r²
//! dielectric  = (1 − w max F(c, f0d)) ρ/π + w F(c, f0d) spec(α)
//!               with f0d = min(((η − 1)/(η + 1))² specular_colour, 1), w = specular
//! metal       = F(c, ρ) spec(α)
//! base        = (1 − metallic) dielectric + metallic metal
//! f           = (1 − k Fc) base + k Fc spec(α_c),   Fc = F(c, 0.04), k = clearcoat
//! ```
//!
//! The diffuse term is weighted by the Fresnel of the *half vector* (not the two cosines), so
//! f is not exactly ρ/π plus a rest: `lambertian` is 0 and every estimate goes through f.
//! The model is reciprocal (c and h are symmetric in wo, wi) and conserves energy up to the
//! single-scattering microfacet loss the specification accepts.

use super::fresnel::schlick;
use super::microfacet::Microfacet;
use super::{reflect, sample_from, Bsdf, BsdfSample, TransportMode};
use crate::math::{cosine_hemisphere_pdf, luminance, sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct Pbr {
    /// Base colour ρ (texture × factor × vertex colour, looked up at the hit).
    pub base: Rgb,
    pub metallic: f32,
    /// GGX α of the base layer (perceptual roughness squared).
    pub alpha: f32,
    /// The dielectric's normal-incidence reflectance, already scaled by the specular colour
    /// and clamped to 1 (0.04 for η = 1.5).
    pub f0: Rgb,
    /// KHR_materials_specular's weight w of the dielectric's specular layer.
    pub specular: f32,
    /// KHR_materials_clearcoat's weight k and its layer's GGX α.
    pub clearcoat: f32,
    pub clearcoat_alpha: f32,
}

/// The clearcoat's normal-incidence reflectance (η = 1.5, fixed by the extension).
const COAT_F0: f32 = 0.04;

impl Pbr {
    /// Lobe selection weights (diffuse, base specular, clearcoat) at wo, from the Fresnel at
    /// normal incidence of the half vector wo itself: close to each lobe's share of energy.
    fn lobe_probs(&self, cos_o: f32) -> [f32; 3] {
        let m = self.metallic;
        let fd = schlick(self.f0, cos_o).max_element() * self.specular;
        let fm = luminance(schlick(self.base, cos_o));
        let fc = self.clearcoat * schlick(Rgb::splat(COAT_F0), cos_o).x;
        let diffuse = (1.0 - m) * (1.0 - fd) * luminance(self.base) * (1.0 - fc);
        let spec = ((1.0 - m) * fd + m * fm) * (1.0 - fc);
        let w = [diffuse, spec.max(0.02), fc];
        let sum: f32 = w.iter().sum();
        w.map(|x| x / sum)
    }
}

impl Bsdf for Pbr {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let Some(wm) = (wo + wi).try_normalize() else {
            return Rgb::ZERO;
        };
        let c = wo.dot(wm);
        let spec = (Microfacet::ggx(self.alpha))
            .reflection(wo, wi)
            .map_or(0.0, |(f, _, _)| f);
        let fd = schlick(self.f0, c);
        let dielectric = self.base * (INV_PI * (1.0 - self.specular * fd.max_element()))
            + fd * (self.specular * spec);
        let metal = schlick(self.base, c) * spec;
        let base = dielectric * (1.0 - self.metallic) + metal * self.metallic;
        if self.clearcoat <= 0.0 {
            return base;
        }
        let kc = self.clearcoat * schlick(Rgb::splat(COAT_F0), c).x;
        let coat = Microfacet::ggx(self.clearcoat_alpha)
            .reflection(wo, wi)
            .map_or(0.0, |(f, _, _)| f);
        base * (1.0 - kc) + Rgb::splat(kc * coat)
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let [pd, ps, pc] = self.lobe_probs(wo.z);
        let lobe = |alpha: f32| {
            (Microfacet::ggx(alpha))
                .reflection(wo, wi)
                .map_or(0.0, |(_, pdf, _)| pdf)
        };
        let mut pdf = pd * cosine_hemisphere_pdf(wi.z) + ps * lobe(self.alpha);
        if pc > 0.0 {
            pdf += pc * lobe(self.clearcoat_alpha);
        }
        pdf
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let [pd, ps, _] = self.lobe_probs(wo.z);
        let wi = if u_lobe < pd {
            sample_cosine_hemisphere(u)
        } else {
            let alpha = if u_lobe < pd + ps {
                self.alpha
            } else {
                self.clearcoat_alpha
            };
            reflect(wo, (Microfacet::ggx(alpha)).sample_wm(wo, u))
        };
        sample_from(self, wo, wi, mode)
    }
    fn albedo(&self) -> Rgb {
        let dielectric = self.base * (1.0 - self.f0.max_element()) + self.f0;
        (dielectric * (1.0 - self.metallic) + self.base * self.metallic).min(Rgb::ONE)
    }
}
