//! Mitsuba 3's `principled` BSDF (Burley 2012 and 2015, "Physically Based Shading at
//! Disney" and "Extending the Disney BRDF to a BSDF with Integrated Subsurface Scattering"),
//! its f exactly as src/bsdfs/principled.cpp and principledhelpers.h write it:
//!
//! - weights: brdf = (1 − metallic)(1 − spec_trans), bsdf = (1 − metallic) spec_trans;
//! - main specular (GGX, α = max(10⁻³, roughness²), stretched by `anisotropic` as
//!   `dist_params` says; separable Smith G):
//!   reflection F_p D G / (4 |cos θo| |cos θi|), with F_p on the front side
//!   (1 − m)(1 − spec_tint) F(wo·h, η) + m Schlick(base) + (1 − m) spec_tint Schlick(tint R0),
//!   on the back side bsdf F; transmission √base × bsdf × Walter et al.'s refraction term;
//! - clearcoat (front, reflection): ¼ clearcoat × Schlick(0.04) × GTR1(lerp(0.1, 0.001,
//!   gloss)) × G1(0.25) G1(0.25) — without the microfacet 1/(4 cos cos), as Mitsuba has it;
//! - diffuse (front): brdf × base / π × lerp((1 − ½Fi)(1 − ½Fo) + retro, fake subsurface,
//!   flatness); sheen: sheen (1 − m) × Schlick weight of θd × lerp(1, base / lum, sheen_tint).
//!
//! η is `eta`, or from `specular` s as 2 / (1 − √(0.08 s)) − 1. Sampling is photonfarm's own
//! (a lobe by weights that depend only on wo: the main reflection 1 − bsdf (1 − F(θo)), the
//! transmission bsdf (1 − F(θo)), the clearcoat ¼ clearcoat, the diffuse brdf; from inside,
//! F and 1 − F; F kept within [0.05, 0.95]), so `pdf` is the exact density of `sample`. Radiance crossing into the denser
//! side is divided by η², as for the rough dielectric.

use super::fresnel::{fresnel_dielectric, refract};
use super::microfacet::{Distribution, Microfacet};
use super::{reflect, Bsdf, BsdfSample, TransportMode};
use crate::math::{sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct Principled {
    pub base: Rgb,
    /// Burley's roughness: α = max(10⁻³, roughness²).
    pub roughness: f32,
    pub metallic: f32,
    pub spec_trans: f32,
    /// Interior over exterior index.
    pub eta: f32,
    pub spec_tint: f32,
    pub sheen: f32,
    pub sheen_tint: f32,
    pub flatness: f32,
    pub clearcoat: f32,
    pub clearcoat_gloss: f32,
    /// Stretches the main lobe along the tangent, in [0, 1].
    pub anisotropic: f32,
}

/// (1 − cos)⁵, clamped.
pub(super) fn schlick_weight(cos: f32) -> f32 {
    let m = (1.0 - cos).clamp(0.0, 1.0);
    m * m * m * m * m
}

/// Mitsuba's `calc_schlick`: Schlick's Fresnel from R0, at the transmitted angle when the
/// light leaves the denser side.
pub(super) fn schlick(r0: Rgb, cos_i: f32, eta: f32) -> Rgb {
    let eta_it = if cos_i >= 0.0 { eta } else { 1.0 / eta };
    let cos_t = (1.0 - (1.0 - cos_i * cos_i) / (eta_it * eta_it))
        .max(0.0)
        .sqrt();
    let w = schlick_weight(if eta_it > 1.0 { cos_i.abs() } else { cos_t });
    r0 + (Rgb::ONE - r0) * w
}

/// Smith's G1 for GGX, zero for a facet seen from behind (Mitsuba's `smith_g1`), with α
/// along v's azimuth when anisotropic.
pub(super) fn smith_g1(v: Vec3, wh: Vec3, ggx: Microfacet) -> f32 {
    if v.dot(wh) * v.z <= 0.0 {
        return 0.0;
    }
    if ggx.ax != ggx.ay {
        return ggx.g1(v);
    }
    // Mitsuba's form (the isotropic images stay what they were).
    let c2 = v.z * v.z;
    let tan2 = (1.0 - c2).max(0.0) / c2;
    2.0 / (1.0 + (1.0 + ggx.ax * ggx.ax * tan2).sqrt())
}

/// Mitsuba's `calc_dist_params` (Burley 2012): α = max(10⁻³, roughness²) stretched along
/// the tangent by 1 / aspect and shrunk across it by aspect, aspect = √(1 − 0.9 anisotropic).
pub(super) fn dist_params(roughness: f32, anisotropic: f32) -> Microfacet {
    let r2 = roughness * roughness;
    if anisotropic == 0.0 {
        return Microfacet::ggx(r2.max(1e-3));
    }
    let aspect = (1.0 - 0.9 * anisotropic).max(0.0).sqrt();
    Microfacet::new(
        Distribution::Ggx,
        (r2 / aspect).max(1e-3),
        (r2 * aspect).max(1e-3),
    )
}

/// Burley's GTR1 distribution of the clearcoat (normalised over projected area).
fn gtr1(cos: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = (a2 - 1.0) / (PI * a2.ln() * (1.0 + (a2 - 1.0) * cos * cos));
    if d * cos > 1e-20 {
        d
    } else {
        0.0
    }
}

fn sample_gtr1(u: Vec2, alpha: f32) -> Vec3 {
    let a2 = alpha * alpha;
    let phi = 2.0 * PI * u.x;
    let cos2 = ((1.0 - a2.powf(1.0 - u.y)) / (1.0 - a2)).clamp(0.0, 1.0);
    let sin = (1.0 - cos2).sqrt();
    Vec3::new(phi.cos() * sin, phi.sin() * sin, cos2.sqrt())
}

pub(super) fn luminance(c: Rgb) -> f32 {
    0.212671 * c.x + 0.715160 * c.y + 0.072169 * c.z
}

/// Burley's diffuse with retro-reflection, blended toward the Hanrahan–Krueger fake
/// subsurface by `flatness`: base / π × shape, for a reflected pair with half vector wh.
pub(super) fn burley_diffuse(
    base: Rgb,
    roughness: f32,
    flatness: f32,
    wo: Vec3,
    wi: Vec3,
    wh: Vec3,
) -> Rgb {
    let (fo, fi) = (schlick_weight(wi.z.abs()), schlick_weight(wo.z.abs()));
    let f_diff = (1.0 - 0.5 * fi) * (1.0 - 0.5 * fo);
    let cos_d = wh.dot(wi);
    let rr = 2.0 * roughness * cos_d * cos_d;
    let f_retro = rr * (fo + fi + fo * fi * (rr - 1.0));
    let fss90 = rr / 2.0;
    let fss = (1.0 + (fss90 - 1.0) * fo) * (1.0 + (fss90 - 1.0) * fi);
    let f_ss = 1.25 * (fss * (1.0 / (wi.z.abs() + wo.z.abs()) - 0.5) + 0.5);
    base * (INV_PI * (f_diff + f_retro + (f_ss - f_diff - f_retro) * flatness))
}

/// Burley's sheen at cos θd, tinted toward the base colour's hue by `tint`.
pub(super) fn sheen(base: Rgb, tint: f32, cos_d: f32) -> Rgb {
    let lum = luminance(base);
    let hue = if lum > 0.0 { base / lum } else { Rgb::ONE };
    (Rgb::ONE + (hue - Rgb::ONE) * tint) * schlick_weight(cos_d.abs())
}

/// The pair (wo, wi) resolved against the interface.
struct Pair {
    /// The (generalised) half vector, z ≥ 0.
    wh: Vec3,
    reflect: bool,
    /// Index of wi's side over wo's, for refraction.
    eta_path: f32,
    /// Whether both directions see the facet from their own sides.
    compatible: bool,
}

impl Principled {
    fn ggx(&self) -> Microfacet {
        dist_params(self.roughness, self.anisotropic)
    }
    fn brdf(&self) -> f32 {
        (1.0 - self.metallic) * (1.0 - self.spec_trans)
    }
    fn bsdf(&self) -> f32 {
        (1.0 - self.metallic) * self.spec_trans
    }
    fn clearcoat_alpha(&self) -> f32 {
        0.1 + (0.001 - 0.1) * self.clearcoat_gloss
    }

    fn pair(&self, wo: Vec3, wi: Vec3) -> Option<Pair> {
        if wo.z == 0.0 || wi.z == 0.0 {
            return None;
        }
        let reflect = wo.z * wi.z > 0.0;
        let eta_path = if wo.z > 0.0 { self.eta } else { 1.0 / self.eta };
        let mut wh = (wo + wi * if reflect { 1.0 } else { eta_path }).normalize_or_zero();
        if wh == Vec3::ZERO {
            return None;
        }
        if wh.z < 0.0 {
            wh = -wh;
        }
        let m = wh * wo.z.signum();
        let compatible = wo.dot(m) > 0.0 && wi.dot(if reflect { m } else { -m }) > 0.0;
        Some(Pair {
            wh,
            reflect,
            eta_path,
            compatible,
        })
    }

    /// The main specular Fresnel F_p at cosine `cos` (wo·h).
    fn fresnel(&self, f_dielectric: f32, cos: f32, front: bool) -> Rgb {
        if !front {
            return Rgb::splat(self.bsdf() * f_dielectric);
        }
        let m = self.metallic;
        let eta_it = if cos >= 0.0 { self.eta } else { 1.0 / self.eta };
        let lum = luminance(self.base);
        let tint = if lum > 0.0 { self.base / lum } else { Rgb::ONE };
        let r0 = ((eta_it - 1.0) / (eta_it + 1.0)).powi(2);
        schlick(self.base, cos, self.eta) * m
            + schlick(tint * r0, cos, self.eta) * ((1.0 - m) * self.spec_tint)
            + Rgb::splat((1.0 - m) * (1.0 - self.spec_tint) * f_dielectric)
    }

    /// The diffuse, retro-reflection, fake subsurface and sheen of a front-side pair.
    fn diffuse(&self, wo: Vec3, wi: Vec3, wh: Vec3) -> Rgb {
        let mut f =
            burley_diffuse(self.base, self.roughness, self.flatness, wo, wi, wh) * self.brdf();
        if self.sheen > 0.0 && self.metallic < 1.0 {
            f += sheen(self.base, self.sheen_tint, wh.dot(wi))
                * (self.sheen * (1.0 - self.metallic));
        }
        f
    }

    /// Lobe probabilities (main reflection, transmission, clearcoat, diffuse) given wo.
    fn lobes(&self, wo: Vec3) -> [f32; 4] {
        // F at the macro normal, kept from 0 and 1: tilted facets reflect and refract even
        // where the macro surface would not (total internal reflection at grazing angles).
        let f = fresnel_dielectric(wo.z, self.eta).clamp(0.05, 0.95);
        let bsdf = self.bsdf();
        let p = if wo.z > 0.0 {
            [
                1.0 - bsdf * (1.0 - f),
                bsdf * (1.0 - f),
                0.25 * self.clearcoat,
                self.brdf(),
            ]
        } else if bsdf > 0.0 {
            [f, 1.0 - f, 0.0, 0.0]
        } else {
            [0.0; 4]
        };
        let total: f32 = p.iter().sum();
        if total > 0.0 {
            p.map(|x| x / total)
        } else {
            p
        }
    }
}

impl Bsdf for Principled {
    fn eval(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        let Some(pair) = self.pair(wo, wi) else {
            return Rgb::ZERO;
        };
        let Pair {
            wh,
            reflect,
            eta_path,
            compatible,
        } = pair;
        let front = wo.z > 0.0;
        let (om, im) = (wo.dot(wh), wi.dot(wh));
        let fd = fresnel_dielectric(om, self.eta);
        let ggx = self.ggx();
        let d = ggx.d(wh);
        let g = smith_g1(wo, wh, ggx) * smith_g1(wi, wh, ggx);
        let (co, ci) = (wo.z.abs(), wi.z.abs());
        let mut f = Rgb::ZERO;
        if reflect && compatible && fd > 0.0 {
            f += self.fresnel(fd, om, front) * (d * g / (4.0 * co * ci));
        }
        if !reflect && compatible && self.bsdf() > 0.0 && fd < 1.0 {
            let scale = match mode {
                TransportMode::Radiance => 1.0 / (eta_path * eta_path),
                TransportMode::Importance => 1.0,
            };
            let denom = om + eta_path * im;
            let t = (scale * (1.0 - fd) * d * g * eta_path * eta_path * om * im
                / (co * denom * denom))
                .abs();
            f += self.base.max(Rgb::ZERO).powf(0.5) * (self.bsdf() * t / ci);
        }
        if reflect && front {
            if compatible && self.clearcoat > 0.0 {
                let fcc = schlick(Rgb::splat(0.04), om, self.eta).x;
                let dcc = gtr1(wh.z, self.clearcoat_alpha());
                let gcc = smith_g1(wo, wh, Microfacet::ggx(0.25))
                    * smith_g1(wi, wh, Microfacet::ggx(0.25));
                f += Rgb::splat(0.25 * self.clearcoat * fcc * dcc * gcc);
            }
            if self.brdf() > 0.0 || self.sheen > 0.0 {
                f += self.diffuse(wo, wi, wh);
            }
        }
        f
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        let Some(Pair {
            wh,
            reflect,
            eta_path,
            compatible,
        }) = self.pair(wo, wi)
        else {
            return 0.0;
        };
        let [pr, pt, pc, pd] = self.lobes(wo);
        let ggx = self.ggx();
        let visible = ggx.pdf_wm(wo * wo.z.signum(), wh);
        let om = wo.dot(wh).abs();
        let mut pdf = 0.0;
        if reflect {
            if compatible {
                pdf += pr * visible / (4.0 * om);
                pdf += pc * gtr1(wh.z, self.clearcoat_alpha()) * wh.z / (4.0 * om);
            }
            if wo.z > 0.0 {
                pdf += pd * wi.z * INV_PI;
            }
        } else if compatible {
            let denom = wo.dot(wh) + eta_path * wi.dot(wh);
            pdf += pt * visible * eta_path * eta_path * wi.dot(wh).abs() / (denom * denom);
        }
        pdf
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        let [pr, pt, pc, _] = self.lobes(wo);
        let side = wo.z.signum();
        let ggx = self.ggx();
        let refracted = (pr..pr + pt).contains(&u_lobe);
        let (wi, eta) = if u_lobe < pr {
            (reflect(wo, ggx.sample_wm(wo * side, u)), 1.0)
        } else if refracted {
            let eta = if side > 0.0 { self.eta } else { 1.0 / self.eta };
            let wm = ggx.sample_wm(wo * side, u);
            (refract(wo, wm * side, eta)?, eta)
        } else if u_lobe < pr + pt + pc {
            (reflect(wo, sample_gtr1(u, self.clearcoat_alpha())), 1.0)
        } else {
            (sample_cosine_hemisphere(u), 1.0)
        };
        // A lobe's sample on the other side has no density in `pdf` from that lobe.
        if (wi.z * wo.z < 0.0) != refracted {
            return None;
        }
        let pdf = self.pdf(wo, wi, mode);
        (pdf > 0.0).then(|| BsdfSample {
            f: self.eval(wo, wi, mode),
            wi,
            pdf,
            delta: false,
            eta,
        })
    }
    fn albedo(&self) -> Rgb {
        let f0 = ((self.eta - 1.0) / (self.eta + 1.0)).powi(2);
        (self.base * (self.brdf() + self.metallic)
            + Rgb::splat((1.0 - self.metallic) * f0)
            + self.base.max(Rgb::ZERO).powf(0.5) * self.bsdf())
        .min(Rgb::ONE)
    }
    fn is_transmissive(&self) -> bool {
        self.bsdf() > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::materials::dir;

    /// f against Mitsuba 3.9.1's `principled` (scalar_rgb; base (0.8, 0.3, 0.2), roughness
    /// 0.4, metallic 0.3, spec_trans 0.4, specular 0.6, spec_tint 0.4, sheen 0.5, sheen_tint
    /// 0.3, flatness 0.2, clearcoat 0.6, clearcoat_gloss 0.3), probed from Python as
    /// `BSDF.eval / |cos θ|` in both transport modes: reflection on the front, refraction
    /// both ways, reflection inside.
    #[test]
    fn eval_matches_mitsuba() {
        let m = Principled {
            base: Rgb::new(0.8, 0.3, 0.2),
            roughness: 0.4,
            metallic: 0.3,
            spec_trans: 0.4,
            eta: 2.0 / (1.0 - (0.08f32 * 0.6).sqrt()) - 1.0,
            spec_tint: 0.4,
            sheen: 0.5,
            sheen_tint: 0.3,
            flatness: 0.2,
            clearcoat: 0.6,
            clearcoat_gloss: 0.3,
            anisotropic: 0.0,
        };
        let pi = std::f32::consts::PI;
        let pairs = [
            ((0.3, 0.0), (0.5, pi)),
            ((1.2, 0.0), (0.2, 2.0)),
            ((0.1, 0.0), (1.4, 1.0)),
            ((0.4, 0.0), (2.6, pi)),
            ((2.8, 0.0), (0.5, 2.5)),
            ((2.5, 0.0), (2.3, 1.0)),
        ];
        let radiance = [
            [0.682584, 0.295687, 0.218308],
            [0.122568, 0.047479, 0.032462],
            [0.120095, 0.046161, 0.031375],
            [0.024397, 0.01494, 0.012199],
            [0.137673, 0.084307, 0.068837],
            [0.000316, 0.000316, 0.000316],
        ];
        let importance_refracted = [
            [0.059458, 0.03641, 0.029729],
            [0.056491, 0.034594, 0.028246],
        ];
        for (k, ((to, po), (ti, pi_))) in pairs.into_iter().enumerate() {
            let (wo, wi) = (dir(to, po), dir(ti, pi_));
            let f = m.eval(wo, wi, TransportMode::Radiance);
            let want = Rgb::from(radiance[k]);
            assert!(
                ((f - want) / want).abs().max_element() < 2e-3,
                "pair {k}: {f:?} vs {want:?}"
            );
            if k == 3 || k == 4 {
                let f = m.eval(wo, wi, TransportMode::Importance);
                let want = Rgb::from(importance_refracted[k - 3]);
                assert!(
                    ((f - want) / want).abs().max_element() < 2e-3,
                    "pair {k}: {f:?} vs {want:?}"
                );
            }
        }
    }

    /// Anisotropic: f against Mitsuba 3.9.1's `principled` (base (0.8, 0.3, 0.2), roughness
    /// 0.4, metallic 0.6, anisotropic 0.8, spec_tint 0.2, the rest default), probed with the
    /// identity frame as `BSDF.eval / |cos θ|`: the lobe stretched along x (the tangent).
    #[test]
    fn anisotropic_eval_matches_mitsuba() {
        let m = Principled {
            base: Rgb::new(0.8, 0.3, 0.2),
            roughness: 0.4,
            metallic: 0.6,
            spec_trans: 0.0,
            eta: 1.5,
            spec_tint: 0.2,
            sheen: 0.0,
            sheen_tint: 0.0,
            flatness: 0.0,
            clearcoat: 0.0,
            clearcoat_gloss: 0.0,
            anisotropic: 0.8,
        };
        let pi = std::f32::consts::PI;
        let cases = [
            ((0.4, 0.0), (0.4, pi), [1.91681, 0.748229, 0.514512]),
            (
                (0.4, pi / 2.0),
                (0.4, -pi / 2.0),
                [1.93044, 0.753561, 0.518185],
            ),
            ((0.9, 0.3), (0.5, 2.5), [0.113252, 0.0426684, 0.0285517]),
            ((0.2, 1.0), (1.1, 4.0), [0.115163, 0.0434234, 0.0290756]),
        ];
        for (k, ((to, po), (ti, pi_), want)) in cases.into_iter().enumerate() {
            let f = m.eval(dir(to, po), dir(ti, pi_), TransportMode::Radiance);
            let want = Rgb::from(want);
            assert!(
                ((f - want) / want).abs().max_element() < 2e-3,
                "pair {k}: {f:?} vs {want:?}"
            );
        }
    }
}
