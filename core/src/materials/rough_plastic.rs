//! Mitsuba 3's `roughplastic`: a diffuse base under a rough (GGX) dielectric coat
//! (src/bsdfs/roughplastic.cpp, after Weidlich and Wilkie 2007):
//!
//! f = s F(wi·h, η) D(h) G1(wo) G1(wi) / (4 cos θo cos θi)
//!   + ρ′ T(cos θo) T(cos θi) / (π η²),
//!
//! with ρ′ = ρ / (1 − R_int) (`nonlinear`: ρ / (1 − ρ R_int)). T(μ) is the coat's rough
//! transmittance from outside, the share of light at incidence μ that the microfacets refract
//! into the coat: E over visible normals m of (1 − F(wi·m)) G1(wt, m). R_int is its diffuse
//! reflectance from inside, 2 ∫ R(μ, 1/η) μ dμ with R(μ) the rough reflectance E[F G1(wr)].
//! Both are tabulated once as Mitsuba does — T at 64 cosines k/63 (linearly interpolated),
//! R_int as 2 × the mean of R μ over the same 64 cosines (Mitsuba's discretisation, which it
//! differs from the integral by ~1.5%; kept so that images agree) — by Gauss–Legendre
//! quadrature over the visible-normal sample square (32² nodes outside, 128² inside where
//! total internal reflection makes the integrand kink). G is Mitsuba's separable Smith term.
//! The coat lobe is chosen with probability (1 − T(θo)) w / ((1 − T(θo)) w + T(θo)(1 − w)),
//! w = mean(s) / (mean(ρ) + mean(s)). f is symmetric, so both transport modes share it.

use super::fresnel::{fresnel_dielectric, refract};
use super::microfacet::{Distribution, Microfacet};
use super::{reflect, sample_from, Bsdf, BsdfSample, TransportMode};
use crate::math::{cosine_hemisphere_pdf, sample_cosine_hemisphere, INV_PI};
use crate::Rgb;
use glam::{Vec2, Vec3};
use std::sync::Arc;

/// Cosines at which T is tabulated (Mitsuba's MI_ROUGH_TRANSMITTANCE_RES).
const TABLE: usize = 64;

#[derive(Clone, Debug, PartialEq)]
pub struct RoughPlastic {
    pub diffuse: Rgb,
    pub specular: Rgb,
    /// Interior over exterior index.
    pub eta: f32,
    pub alpha: f32,
    pub distribution: Distribution,
    pub nonlinear: bool,
    /// The coat's tables for (η, α): `CoatTables::new`.
    pub coat: Arc<CoatTables>,
}

/// T(μ) at μ = k/63 and R_int, for one coat.
#[derive(Clone, Debug, PartialEq)]
pub struct CoatTables {
    transmittance: [f32; TABLE],
    internal_reflectance: f32,
}

/// Gauss–Legendre nodes and weights on [0, 1] (Newton's iteration on Pₙ, Golub's bound).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            (0.5 * (x + 1.0), 0.5 * w)
        })
        .collect()
}

impl CoatTables {
    pub fn new(eta: f32, alpha: f32, distribution: Distribution) -> CoatTables {
        let ggx = Microfacet::new(distribution, alpha, alpha);
        // E over visible normals seen from wi of `g(wi, m)`, by quadrature on the square.
        let expect = |wi: Vec3, n: usize, g: &dyn Fn(Vec3, Vec3) -> f32| -> f32 {
            let nodes = gauss_legendre(n);
            let mut sum = 0.0f64;
            for &(x, wx) in &nodes {
                for &(y, wy) in &nodes {
                    let m = ggx.sample_wm(wi, Vec2::new(x as f32, y as f32));
                    sum += wx * wy * (g(wi, m) * ggx.visible_weight(wi, m)) as f64;
                }
            }
            sum as f32
        };
        let mu = |k: usize| (k as f32 / (TABLE - 1) as f32).max(1e-6);
        let dir = |c: f32| Vec3::new((1.0 - c * c).max(0.0).sqrt(), 0.0, c);
        let transmitted = |wi: Vec3, m: Vec3| match refract(wi, m, eta) {
            Some(wt) if wt.z < 0.0 => (1.0 - fresnel_dielectric(wi.dot(m), eta)) * ggx.g1(wt),
            _ => 0.0,
        };
        let reflected = |wi: Vec3, m: Vec3| {
            let wr = reflect(wi, m);
            if wr.z > 0.0 {
                fresnel_dielectric(wi.dot(m), 1.0 / eta) * ggx.g1(wr)
            } else {
                0.0
            }
        };
        let mut transmittance = [0.0; TABLE];
        let mut internal = 0.0;
        for (k, t) in transmittance.iter_mut().enumerate() {
            let wi = dir(mu(k));
            *t = expect(wi, if eta > 1.0 { 32 } else { 128 }, &transmitted);
            internal += expect(wi, if eta < 1.0 { 32 } else { 128 }, &reflected) * mu(k);
        }
        CoatTables {
            transmittance,
            internal_reflectance: 2.0 * internal / TABLE as f32,
        }
    }

    /// T at incidence cosine `cos` (linear between the tabulated cosines).
    fn t(&self, cos: f32) -> f32 {
        let x = cos.clamp(0.0, 1.0) * (TABLE - 1) as f32;
        let i = (x as usize).min(TABLE - 2);
        let w = x - i as f32;
        self.transmittance[i] * (1.0 - w) + self.transmittance[i + 1] * w
    }
}

impl RoughPlastic {
    fn microfacet(&self) -> Microfacet {
        Microfacet::new(self.distribution, self.alpha, self.alpha)
    }

    /// Probability of the coat lobe at incidence cosine `cos`.
    fn specular_probability(&self, cos: f32) -> f32 {
        let (d, s) = (self.diffuse.element_sum(), self.specular.element_sum());
        if d + s <= 0.0 {
            return 0.0;
        }
        let w = s / (d + s);
        let t = self.coat.t(cos);
        let (ps, pd) = ((1.0 - t) * w, t * (1.0 - w));
        if ps + pd > 0.0 {
            ps / (ps + pd)
        } else {
            0.0
        }
    }

    /// ρ′: the base's albedo with the light the coat returns to it.
    fn base(&self) -> Rgb {
        let r = self.coat.internal_reflectance;
        let k = if self.nonlinear {
            self.diffuse * r
        } else {
            Rgb::splat(r)
        };
        self.diffuse / (Rgb::ONE - k)
    }
}

impl Bsdf for RoughPlastic {
    fn eval(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        let mut f =
            self.base() * (self.coat.t(wo.z) * self.coat.t(wi.z) * INV_PI / (self.eta * self.eta));
        let h = (wo + wi).normalize_or_zero();
        if h != Vec3::ZERO {
            let ggx = self.microfacet();
            let g = ggx.g1(wo) * ggx.g1(wi);
            let fr = fresnel_dielectric(wo.dot(h), self.eta);
            f += self.specular * (fr * ggx.d(h) * g / (4.0 * wo.z * wi.z));
        }
        f
    }
    fn pdf(&self, wo: Vec3, wi: Vec3, _: TransportMode) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let ps = self.specular_probability(wo.z);
        let spec = self
            .microfacet()
            .reflection(wo, wi)
            .map_or(0.0, |(_, pdf, _)| pdf);
        ps * spec + (1.0 - ps) * cosine_hemisphere_pdf(wi.z)
    }
    fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = if u_lobe < self.specular_probability(wo.z) {
            reflect(wo, self.microfacet().sample_wm(wo, u))
        } else {
            sample_cosine_hemisphere(u)
        };
        sample_from(self, wo, wi, mode)
    }
    fn albedo(&self) -> Rgb {
        let t = self.coat.t(1.0);
        (self.specular * (1.0 - t) + self.base() * (t * t / (self.eta * self.eta))).min(Rgb::ONE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let q = gauss_legendre(8);
        let total: f64 = q.iter().map(|&(_, w)| w).sum();
        assert!((total - 1.0).abs() < 1e-12);
        // ∫₀¹ x¹⁵ dx = 1/16: degree 2n − 1 is exact.
        let x15: f64 = q.iter().map(|&(x, w)| w * x.powi(15)).sum();
        assert!((x15 - 1.0 / 16.0).abs() < 1e-12, "{x15}");
    }

    #[test]
    fn a_smooth_coat_transmits_one_minus_fresnel() {
        // α → 0: every visible normal is the macro normal, G1 → 1.
        let c = CoatTables::new(1.5, 1e-3, Default::default());
        for k in [8, 32, 63] {
            let mu = k as f32 / 63.0;
            let want = 1.0 - fresnel_dielectric(mu, 1.5);
            assert!(
                (c.t(mu) - want).abs() < 2e-3,
                "μ {mu}: {} vs {want}",
                c.t(mu)
            );
        }
        // The smooth coat's internal reflectance (≈ 0.596 for η = 1.5) through Mitsuba's rule
        // of the mean over 64 cosines, against the same rule applied to the exact Fresnel.
        let mean: f32 = (0..64)
            .map(|k| {
                let mu = (k as f32 / 63.0).max(1e-6);
                fresnel_dielectric(mu, 1.0 / 1.5) * mu
            })
            .sum::<f32>()
            * 2.0
            / 64.0;
        assert!(
            (c.internal_reflectance - mean).abs() < 3e-3,
            "{} vs {mean}",
            c.internal_reflectance
        );
    }

    #[test]
    fn a_rough_coat_reflects_more_at_grazing_angles_than_it_transmits() {
        let c = CoatTables::new(1.5, 0.3, Default::default());
        assert!(c.t(1.0) > 0.9 && c.t(1.0) < 0.97, "{}", c.t(1.0));
        assert!(c.t(0.05) < c.t(0.5));
        // Energy: T plus the rough reflectance (integrated independently, by a midpoint rule
        // over the hemisphere) stays ≤ 1 and, at α 0.3, within a few percent of 1 at normal
        // incidence (what is lost is G's multiple scattering).
        let wo = Vec3::Z;
        let ggx = Microfacet::ggx(0.3);
        let n = 256;
        let mut r = 0.0f64;
        for i in 0..n {
            for j in 0..4 * n {
                let ct = (i as f64 + 0.5) / n as f64;
                let phi = (j as f64 + 0.5) / (4 * n) as f64 * std::f64::consts::TAU;
                let st = (1.0 - ct * ct).sqrt();
                let wi = Vec3::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, ct as f32);
                let h = (wo + wi).normalize();
                let f = fresnel_dielectric(wo.dot(h), 1.5) * ggx.d(h) * ggx.g1(wo) * ggx.g1(wi)
                    / (4.0 * wo.z * wi.z);
                r += f as f64 * ct / n as f64 * std::f64::consts::TAU / (4 * n) as f64;
            }
        }
        let sum = r as f32 + c.t(1.0);
        assert!(sum <= 1.001 && sum > 0.97, "R {r} + T {} = {sum}", c.t(1.0));
    }
}

#[cfg(test)]
mod mitsuba_values {
    use super::*;
    use crate::materials::dir;

    /// f (without the cosine) and pdf against Mitsuba 3.9.1's `roughplastic` (scalar_rgb,
    /// GGX α 0.4, int_ior 1.7, nonlinear, diffuse (0.2, 0.5, 0.9), specular (1, 0.8, 0.5)),
    /// probed from Python by `BSDF.eval` / `BSDF.pdf` at three pairs of directions.
    #[test]
    fn eval_and_pdf_match_mitsuba() {
        let m = RoughPlastic {
            diffuse: Rgb::new(0.2, 0.5, 0.9),
            specular: Rgb::new(1.0, 0.8, 0.5),
            eta: 1.7,
            alpha: 0.4,
            distribution: Default::default(),
            nonlinear: true,
            coat: Arc::new(CoatTables::new(1.7, 0.4, Default::default())),
        };
        let cases = [
            (
                (0.3, 0.0),
                (0.5, std::f32::consts::PI),
                [0.055859, 0.087476, 0.154895],
                0.301277,
            ),
            (
                (1.2, 0.0),
                (0.2, 2.0),
                [0.030419, 0.062013, 0.127010],
                0.275254,
            ),
            (
                (0.1, 0.0),
                (1.4, 1.0),
                [0.026782, 0.055147, 0.113453],
                0.053067,
            ),
        ];
        for ((to, po), (ti, pi), f_want, pdf_want) in cases {
            let (wo, wi) = (dir(to, po), dir(ti, pi));
            let f = m.eval(wo, wi, TransportMode::Radiance);
            let pdf = m.pdf(wo, wi, TransportMode::Radiance);
            for c in 0..3 {
                assert!((f[c] / f_want[c] - 1.0).abs() < 3e-3, "{f:?} vs {f_want:?}");
            }
            assert!((pdf / pdf_want - 1.0).abs() < 3e-3, "{pdf} vs {pdf_want}");
        }
    }
}
