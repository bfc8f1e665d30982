//! A rough dielectric interface (frosted glass): GGX microfacets that reflect and refract
//! (Walter et al. 2007, "Microfacet models for refraction through rough surfaces"), as
//! Mitsuba 3's `roughdielectric` writes it. For directions on opposite sides, with η the
//! index of `wi`'s side over `wo`'s and the generalised half vector m ∝ −(wo + η wi):
//!
//! f_t = |wo·m| |wi·m| η² (1 − F(wo·m)) D(m) G(wo, wi) / (|cos θo| |cos θi| (wo·m + η wi·m)²),
//!
//! which is the BSDF for importance; radiance crossing into the denser side is compressed
//! into its smaller solid angle, f_t / η² (Veach 1997, §5.2; Mitsuba's `inv_eta²`). The
//! reflection lobe is the conductor's with the dielectric F. A lobe is picked by F at the
//! sampled visible normal, so pdf = D_wo(m) (F |∂m/∂wi| or (1 − F) |∂m/∂wi|) with
//! |∂m/∂wi| = 1/(4 |wi·m|) for reflection and η² |wi·m| / (wo·m + η wi·m)² for refraction.
//! G is the height-correlated Smith term (Mitsuba's is separable, G1 G1).

use super::fresnel::{fresnel_dielectric, refract};
use super::microfacet::{Distribution, Microfacet};
use super::{reflect, Bsdf, BsdfSample, TransportMode};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct RoughDielectric {
    /// Interior over exterior index (the side the normal points to is the exterior).
    pub ior: f32,
    /// GGX α along the shading frame's x (the tangent) and along its y.
    pub alpha: f32,
    pub alpha_v: f32,
    pub distribution: Distribution,
    /// Tints of the reflected and of the transmitted light (Mitsuba's
    /// `specular_reflectance`, `specular_transmittance`).
    pub reflect_tint: Rgb,
    pub transmit_tint: Rgb,
}

/// A pair of directions resolved against the interface.
struct Pair {
    /// The microfacet normal, on the exterior side (m.z > 0).
    wm: Vec3,
    /// Index of `wi`'s side over `wo`'s (1 for reflection).
    eta: f32,
    reflection: bool,
}

impl RoughDielectric {
    fn microfacet(&self) -> Microfacet {
        Microfacet::new(self.distribution, self.alpha, self.alpha_v)
    }

    /// The generalised half vector of (wo, wi), or None where no microfacet joins them
    /// (grazing directions, or a facet that one of them would see from behind).
    fn pair(&self, wo: Vec3, wi: Vec3) -> Option<Pair> {
        if wo.z == 0.0 || wi.z == 0.0 {
            return None;
        }
        let reflection = wo.z * wi.z > 0.0;
        let eta = match (reflection, wo.z > 0.0) {
            (true, _) => 1.0,
            (false, true) => self.ior,
            (false, false) => 1.0 / self.ior,
        };
        let mut wm = (wo + wi * eta).normalize_or_zero();
        if wm == Vec3::ZERO {
            return None;
        }
        if wm.z < 0.0 {
            wm = -wm;
        }
        // Each direction must see the facet from its own side of the surface.
        if wo.dot(wm) * wo.z <= 0.0 || wi.dot(wm) * wi.z <= 0.0 {
            return None;
        }
        Some(Pair {
            wm,
            eta,
            reflection,
        })
    }

    /// f and pdf of the pair in `mode`.
    fn eval_pdf(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Option<(Rgb, f32)> {
        let Pair {
            wm,
            eta,
            reflection,
        } = self.pair(wo, wi)?;
        let ggx = self.microfacet();
        let d = ggx.d(wm);
        let g = ggx.g(wo, wi);
        let fr = fresnel_dielectric(wo.dot(wm), self.ior);
        // Visible normals are sampled from wo's side, mirrored to the exterior.
        let pdf_m = ggx.pdf_wm(wo * wo.z.signum(), wm);
        let (cos_o, cos_i) = (wo.z.abs(), wi.z.abs());
        if reflection {
            let f = self.reflect_tint * (fr * d * g / (4.0 * cos_o * cos_i));
            let pdf = pdf_m * fr / (4.0 * wi.dot(wm).abs());
            return Some((f, pdf));
        }
        let (om, im) = (wo.dot(wm), wi.dot(wm));
        let denom = om + eta * im;
        let denom2 = denom * denom;
        if denom2 <= 0.0 {
            return None;
        }
        let mut ft = ((1.0 - fr) * d * g * eta * eta * om * im / (cos_o * cos_i * denom2)).abs();
        if mode == TransportMode::Radiance {
            ft /= eta * eta;
        }
        let pdf = pdf_m * (1.0 - fr) * eta * eta * im.abs() / denom2;
        Some((self.transmit_tint * ft, pdf))
    }
}

impl Bsdf for RoughDielectric {
    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        self.eval_pdf(wo, wi, mode).map_or(Rgb::ZERO, |(f, _)| f)
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> f32 {
        self.eval_pdf(wo, wi, mode).map_or(0.0, |(_, p)| p)
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let side = wo.z.signum();
        let wm = self.microfacet().sample_wm(wo * side, u);
        let fr = fresnel_dielectric(wo.dot(wm), self.ior);
        let reflected = u_lobe < fr;
        let (wi, eta) = if reflected {
            (reflect(wo, wm), 1.0)
        } else {
            let eta = if side > 0.0 { self.ior } else { 1.0 / self.ior };
            (refract(wo, wm * side, eta)?, eta)
        };
        // A sample on the wrong side for its lobe has no density in `pdf`: a failure.
        if (wi.z * wo.z > 0.0) != reflected {
            return None;
        }
        let (f, pdf) = self.eval_pdf(wo, wi, mode)?;
        (pdf > 0.0).then_some(BsdfSample {
            f,
            wi,
            pdf,
            delta: false,
            eta,
        })
    }
    fn albedo(&self) -> Rgb {
        self.transmit_tint.max(self.reflect_tint)
    }
    fn is_transmissive(&self) -> bool {
        true
    }
}
