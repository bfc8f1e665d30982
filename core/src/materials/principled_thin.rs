//! Mitsuba 3's `principledthin`: Burley's 2015 thin-surface BSDF (a sheet with no interior:
//! leaves, paper, cloth), its f exactly as src/bsdfs/principledthin.cpp writes it
//! (isotropic). Seen from either side alike: directions are mirrored to the side wo is on.
//! With wr = wi mirrored to wo's side and h = normalize(wo + wr):
//!
//! - specular reflection spec_trans × lerp(F(η), Schlick(tint R0), spec_tint) D G / (4 cos θo cos θi);
//! - specular transmission spec_trans × base × (1 − F) D′ G′ / (4 cos θo |cos θi|): the
//!   reflection lobe turned to the other side, its roughness scaled by 0.65 η − 0.35
//!   (Burley 2015, figure 15);
//! - diffuse reflection (1 − spec_trans)(1 − diff_trans) × Burley's diffuse and sheen;
//!   diffuse transmission (1 − spec_trans) diff_trans base / π (`diff_trans` ∈ [0, 2] halved).
//!
//! No refraction bends the light, so both transport modes share f. One change makes f
//! reciprocal: Mitsuba asks the turned (transmitted) direction itself to see the facet from
//! below and masks it by its own G1, which swapping wo and wi does not preserve; here its
//! reflected twin decides both (the same at every probe below, and in the image). Sampling picks a lobe with
//! Mitsuba's probabilities (spec_trans / 2 each, then the diffuse pair) and `pdf` is its
//! exact density.

use super::microfacet::Microfacet;
use super::principled::{burley_diffuse, dist_params, luminance, schlick, sheen, smith_g1};
use super::{reflect, Bsdf, BsdfSample, TransportMode};
use crate::materials::fresnel::fresnel_dielectric;
use crate::math::{sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug, PartialEq)]
pub struct PrincipledThin {
    pub base: Rgb,
    pub roughness: f32,
    pub spec_trans: f32,
    /// Mitsuba's `diff_trans` / 2, in [0, 1].
    pub diff_trans: f32,
    /// The sheet's index (Mitsuba's `eta`).
    pub eta: f32,
    pub spec_tint: f32,
    pub sheen: f32,
    pub sheen_tint: f32,
    pub flatness: f32,
    /// Stretches both specular lobes along the tangent, in [0, 1].
    pub anisotropic: f32,
}

impl PrincipledThin {
    fn reflection(&self) -> Microfacet {
        dist_params(self.roughness, self.anisotropic)
    }
    fn transmission(&self) -> Microfacet {
        dist_params((0.65 * self.eta - 0.35) * self.roughness, self.anisotropic)
    }
    /// (wo, wi) mirrored to wo's side, the reflected wi and the half vector.
    fn frame(wo: Vec3, wi: Vec3) -> Option<(Vec3, Vec3, Vec3)> {
        if wo.z == 0.0 || wi.z == 0.0 {
            return None;
        }
        let s = wo.z.signum();
        let (wo, wi) = (wo * s, wi * s);
        let wr = Vec3::new(wi.x, wi.y, wi.z.abs());
        let wh = (wo + wr).normalize_or_zero();
        (wh != Vec3::ZERO).then_some((wo, wi, wh))
    }
    /// Whether both directions see the facet h from their side. For transmission Mitsuba
    /// also asks the turned direction to see −h, which is not reciprocal (swapping wo and wi
    /// turns the other one): here the reflected twin of wi, whose test is symmetric, decides.
    fn compatible(wo: Vec3, wi: Vec3, wh: Vec3) -> bool {
        let wr = Vec3::new(wi.x, wi.y, wi.z.abs());
        wo.dot(wh) > 0.0 && wr.dot(wh) > 0.0
    }
    /// Probabilities of specular reflection, specular transmission, diffuse reflection and
    /// diffuse transmission.
    fn lobes(&self) -> [f32; 4] {
        let (st, dt) = (self.spec_trans, self.diff_trans);
        let p = [st / 2.0, st / 2.0, (1.0 - st) * (1.0 - dt), (1.0 - st) * dt];
        let total: f32 = p.iter().sum();
        p.map(|x| x / total)
    }
}

impl Bsdf for PrincipledThin {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        let Some((wo, wi, wh)) = Self::frame(wo, wi) else {
            return Rgb::ZERO;
        };
        let reflected = wi.z > 0.0;
        let (co, ci) = (wo.z, wi.z.abs());
        let compatible = Self::compatible(wo, wi, wh);
        let mut f = Rgb::ZERO;
        if self.spec_trans > 0.0 && compatible {
            let fd = fresnel_dielectric(wo.dot(wh), self.eta);
            if reflected {
                let ggx = self.reflection();
                let lum = luminance(self.base);
                let tint = if lum > 0.0 { self.base / lum } else { Rgb::ONE };
                let r0 = ((self.eta - 1.0) / (self.eta + 1.0)).powi(2);
                let tinted = schlick(tint * r0, wo.dot(wh), self.eta);
                let fr = Rgb::splat(fd) * (1.0 - self.spec_tint) + tinted * self.spec_tint;
                let g = smith_g1(wo, wh, ggx) * smith_g1(wi, wh, ggx);
                f += fr * (self.spec_trans * ggx.d(wh) * g / (4.0 * co * ci));
            } else {
                let ggx = self.transmission();
                // The turned direction's masking is its reflected twin's (reciprocal).
                let wr = Vec3::new(wi.x, wi.y, -wi.z);
                let g = smith_g1(wo, wh, ggx) * smith_g1(wr, wh, ggx);
                f += self.base * (self.spec_trans * (1.0 - fd) * ggx.d(wh) * g / (4.0 * co * ci));
            }
        }
        let diffuse = 1.0 - self.spec_trans;
        if reflected && diffuse > 0.0 && self.diff_trans < 1.0 {
            let mut d = burley_diffuse(self.base, self.roughness, self.flatness, wo, wi, wh);
            if self.sheen > 0.0 {
                d += sheen(self.base, self.sheen_tint, wh.dot(wi)) * self.sheen;
            }
            f += d * (diffuse * (1.0 - self.diff_trans));
        }
        if !reflected && diffuse > 0.0 && self.diff_trans > 0.0 {
            f += self.base * (diffuse * self.diff_trans * INV_PI);
        }
        f
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        let Some((wo, wi, wh)) = Self::frame(wo, wi) else {
            return 0.0;
        };
        let [psr, pst, pdr, pdt] = self.lobes();
        let reflected = wi.z > 0.0;
        let compatible = Self::compatible(wo, wi, wh);
        let jacobian = 1.0 / (4.0 * wo.dot(wh).abs());
        let mut pdf = 0.0;
        if compatible {
            pdf += if reflected {
                psr * self.reflection().pdf_wm(wo, wh)
            } else {
                pst * self.transmission().pdf_wm(wo, wh)
            } * jacobian;
        }
        pdf + if reflected { pdr } else { pdt } * wi.z.abs() * INV_PI
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let s = wo.z.signum();
        let wo_front = wo * s;
        let [psr, pst, pdr, _] = self.lobes();
        let wi_front = if u_lobe < psr {
            let wi = reflect(wo_front, self.reflection().sample_wm(wo_front, u));
            if wi.z <= 0.0 {
                return None;
            }
            wi
        } else if u_lobe < psr + pst {
            let wm = self.transmission().sample_wm(wo_front, u);
            let r = reflect(wo_front, wm);
            let wi = Vec3::new(r.x, r.y, -r.z);
            if r.z <= 0.0 {
                return None;
            }
            wi
        } else if u_lobe < psr + pst + pdr {
            sample_cosine_hemisphere(u)
        } else {
            -sample_cosine_hemisphere(u)
        };
        let wi = wi_front * s;
        let pdf = self.pdf(wo, wi, mode);
        (pdf > 0.0).then(|| BsdfSample {
            f: self.eval(wo, wi, mode),
            wi,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }
    fn albedo(&self) -> Rgb {
        (self.base * (1.0 - self.spec_trans) + Rgb::splat(self.spec_trans)).min(Rgb::ONE)
    }
    fn is_transmissive(&self) -> bool {
        self.spec_trans > 0.0 || self.diff_trans > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::materials::dir;

    /// f and pdf against Mitsuba 3.9.1's `principledthin` (scalar_rgb; base (0.8, 0.3, 0.2),
    /// roughness 0.4, spec_trans 0.5, diff_trans 0.6, eta 1.4, spec_tint 0.4, sheen 0.5,
    /// sheen_tint 0.3, flatness 0.2), probed as `BSDF.eval / |cos θ|` and `BSDF.pdf` from
    /// both sides, reflected and transmitted.
    #[test]
    fn eval_matches_mitsuba() {
        let m = PrincipledThin {
            base: Rgb::new(0.8, 0.3, 0.2),
            roughness: 0.4,
            spec_trans: 0.5,
            diff_trans: 0.3,
            eta: 1.4,
            spec_tint: 0.4,
            sheen: 0.5,
            sheen_tint: 0.3,
            flatness: 0.2,
            anisotropic: 0.0,
        };
        let pi = std::f32::consts::PI;
        let cases = [
            (
                (0.3, 0.0),
                (0.5, pi),
                [0.121533, 0.055843, 0.042705],
                0.525052,
            ),
            (
                (1.2, 0.0),
                (0.2, 2.0),
                [0.088784, 0.033649, 0.022622],
                0.122969,
            ),
            (
                (0.4, 0.0),
                (2.6, pi),
                [1.787047, 0.670143, 0.446762],
                1.005287,
            ),
            (
                (0.3, 0.0),
                (2.9, 0.3),
                [0.054208, 0.020328, 0.013552],
                0.056354,
            ),
            (
                (2.8, 0.0),
                (0.5, 2.5),
                [0.16359, 0.061346, 0.040897],
                0.112685,
            ),
            (
                (2.5, 0.0),
                (2.3, 1.0),
                [0.086981, 0.032736, 0.021887],
                0.078017,
            ),
        ];
        for (k, ((to, po), (ti, pi_), f_want, pdf_want)) in cases.into_iter().enumerate() {
            let (wo, wi) = (dir(to, po), dir(ti, pi_));
            let f = m.eval(wo, wi, TransportMode::Radiance);
            let want = Rgb::from(f_want);
            assert!(
                ((f - want) / want).abs().max_element() < 2e-3,
                "pair {k}: {f:?} vs {want:?}"
            );
            let pdf = m.pdf(wo, wi, TransportMode::Radiance);
            assert!(
                (pdf / pdf_want - 1.0).abs() < 2e-3,
                "pair {k}: pdf {pdf} vs {pdf_want}"
            );
        }
    }
}
