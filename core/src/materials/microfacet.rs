//! Microfacet distributions: Trowbridge–Reitz (GGX) with visible-normal sampling (Heitz
//! 2018), and Beckmann, Mitsuba's default for its rough BSDFs, sampled from D(m) cos θm
//! (Walter et al. 2007, eq. 28–29; pbrt-v3's anisotropic inversion). Both are anisotropic
//! with α_x along the shading frame's x (the tangent ∂p/∂u, as Mitsuba's `alpha_u`) and α_y
//! along its y. The isotropic GGX keeps its own (better conditioned) forms, so isotropic
//! materials render as before to the bit.

use crate::math::Frame;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

/// Smallest α used; rougher lobes are fine, α → 0 would overflow D.
pub const MIN_ALPHA: f32 = 1e-3;

/// Which normal distribution a rough material's facets follow.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Distribution {
    #[default]
    Ggx,
    Beckmann,
}

impl Distribution {
    pub fn is_ggx(&self) -> bool {
        *self == Distribution::Ggx
    }
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Microfacet {
    pub ax: f32,
    pub ay: f32,
    pub distribution: Distribution,
}

impl Microfacet {
    /// An isotropic GGX lobe.
    pub fn ggx(alpha: f32) -> Microfacet {
        Microfacet::new(Distribution::Ggx, alpha, alpha)
    }
    pub fn new(distribution: Distribution, ax: f32, ay: f32) -> Microfacet {
        Microfacet {
            ax,
            ay,
            distribution,
        }
    }
    pub fn d(&self, wm: Vec3) -> f32 {
        let cos2 = wm.z * wm.z;
        if cos2 <= 0.0 {
            return 0.0;
        }
        if self.distribution == Distribution::Beckmann {
            // exp(−(x²/αx² + y²/αy²) / z²) / (π αx αy z⁴) (Mitsuba's microfacet.h).
            let e = ((wm.x / self.ax).powi(2) + (wm.y / self.ay).powi(2)) / cos2;
            let d = (-e).exp() / (PI * self.ax * self.ay * cos2 * cos2);
            return if d * wm.z.abs() > 1e-20 { d } else { 0.0 };
        }
        if self.ax != self.ay {
            // 1 / (π αx αy (x²/αx² + y²/αy² + z²)²) (Walter et al. 2007, eq. 33 made
            // anisotropic as in Heitz 2014, eq. 85).
            let s = (wm.x / self.ax).powi(2) + (wm.y / self.ay).powi(2) + cos2;
            return 1.0 / (PI * self.ax * self.ay * s * s);
        }
        let a2 = self.ax * self.ax;
        // cos²θ (α² − 1) + 1 written as cos²θ α² + sin²θ, with sin²θ from x and y: the first
        // form cancels catastrophically in f32 near the lobe's peak when α is small (at
        // α = 1e-3, 1 − cos²θ carries ~6% error relative to α²).
        let t = cos2 * a2 + (wm.x * wm.x + wm.y * wm.y);
        a2 / (PI * t * t)
    }
    pub fn lambda(&self, w: Vec3) -> f32 {
        let cos2 = w.z * w.z;
        if cos2 <= 0.0 {
            return 0.0;
        }
        if self.distribution == Distribution::Beckmann {
            // Walter et al. 2007, eq. 27's rational fit in a = 1 / (α tan θ), as Mitsuba's
            // smith_g1 (G1 = 1 / (1 + Λ) is its (3.535a + 2.181a²) / (1 + 2.276a + 2.577a²)).
            let a2_tan2 = ((self.ax * w.x).powi(2) + (self.ay * w.y).powi(2)) / cos2;
            if a2_tan2 <= 0.0 {
                return 0.0;
            }
            let a = 1.0 / a2_tan2.sqrt();
            if a >= 1.6 {
                return 0.0;
            }
            return (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a);
        }
        if self.ax != self.ay {
            // α² tan²θ with α along w's azimuth: (αx² x² + αy² y²) / z².
            let a2_tan2 = ((self.ax * w.x).powi(2) + (self.ay * w.y).powi(2)) / cos2;
            return ((1.0 + a2_tan2).sqrt() - 1.0) * 0.5;
        }
        let tan2 = (1.0 - cos2).max(0.0) / cos2;
        ((1.0 + self.ax * self.ax * tan2).sqrt() - 1.0) * 0.5
    }
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }
    /// Height-correlated masking-shadowing (Heitz 2014), for either side of the surface.
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }
    /// Density of the normals `sample_wm` draws seen from w: GGX's visible normals
    /// G1(w) max(0, w·m) D(m) / cos θ, Beckmann's D(m) cos θm.
    pub fn pdf_wm(&self, w: Vec3, wm: Vec3) -> f32 {
        if self.distribution == Distribution::Beckmann {
            return self.d(wm) * wm.z.max(0.0);
        }
        if w.z <= 0.0 {
            return 0.0;
        }
        self.g1(w) / w.z * self.d(wm) * w.dot(wm).max(0.0)
    }
    /// The weight that turns an expectation over `sample_wm`'s normals into one over the
    /// normals visible from w: 1 for GGX (it samples them), D_w(m) / (D(m) cos θm) for Beckmann.
    pub fn visible_weight(&self, w: Vec3, wm: Vec3) -> f32 {
        if self.distribution == Distribution::Ggx {
            return 1.0;
        }
        if w.z <= 0.0 || wm.z <= 0.0 {
            return 0.0;
        }
        self.g1(w) * w.dot(wm).max(0.0) / (w.z * wm.z)
    }
    pub fn sample_wm(&self, w: Vec3, u: Vec2) -> Vec3 {
        if self.distribution == Distribution::Beckmann {
            return self.sample_beckmann(u);
        }
        let wh = Vec3::new(self.ax * w.x, self.ay * w.y, w.z).normalize();
        // T1 must be horizontal: the warp of t2 below assumes it (Heitz 2018).
        let len2 = wh.x * wh.x + wh.y * wh.y;
        let t1v = if len2 > 0.0 {
            Vec3::new(-wh.y, wh.x, 0.0) / len2.sqrt()
        } else {
            Vec3::X
        };
        let frame = Frame {
            x: t1v,
            y: wh.cross(t1v),
            z: wh,
        };
        let r = u.x.sqrt();
        let phi = 2.0 * PI * u.y;
        let (t1, mut t2) = (r * phi.cos(), r * phi.sin());
        let h = (1.0 - t1 * t1).max(0.0).sqrt();
        let s = 0.5 * (1.0 + wh.z);
        t2 = (1.0 - s) * h + s * t2;
        let pz = (1.0 - t1 * t1 - t2 * t2).max(0.0).sqrt();
        let nh = frame.to_world(Vec3::new(t1, t2, pz));
        Vec3::new(self.ax * nh.x, self.ay * nh.y, nh.z.max(1e-6)).normalize()
    }
    /// m from D(m) cos θm: tan²θ = −ln(1 − u) / (cos²φ/αx² + sin²φ/αy²), φ from
    /// tan φ = (αy/αx) tan(2π u + π/2) (Walter et al. 2007; pbrt-v3's Beckmann Sample_wh).
    fn sample_beckmann(&self, u: Vec2) -> Vec3 {
        let log = (1.0 - u.x).max(f32::MIN_POSITIVE).ln();
        let (tan2, phi) = if self.ax == self.ay {
            (-self.ax * self.ax * log, 2.0 * PI * u.y)
        } else {
            let mut phi = (self.ay / self.ax * (2.0 * PI * u.y + 0.5 * PI).tan()).atan();
            if u.y > 0.5 {
                phi += PI;
            }
            let (s, c) = phi.sin_cos();
            let t = -log / (c * c / (self.ax * self.ax) + s * s / (self.ay * self.ay));
            (t, phi)
        };
        let cos = 1.0 / (1.0 + tan2).sqrt();
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        Vec3::new(sin * phi.cos(), sin * phi.sin(), cos.max(1e-6))
    }
    /// Microfacet reflection f (without Fresnel), its pdf and the half vector, for the pair.
    pub fn reflection(&self, wo: Vec3, wi: Vec3) -> Option<(f32, f32, Vec3)> {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return None;
        }
        let wm = (wo + wi).normalize_or_zero();
        if wm == Vec3::ZERO {
            return None;
        }
        let f = self.d(wm) * self.g(wo, wi) / (4.0 * wo.z * wi.z);
        let pdf = self.pdf_wm(wo, wm) / (4.0 * wo.dot(wm).abs());
        Some((f, pdf, wm))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::materials::rough_plastic::CoatTables;
    use crate::materials::{dir, Bsdf, Conductor, RoughDielectric, RoughPlastic, TransportMode};
    use crate::Rgb;

    /// Beckmann lobes against Mitsuba 3.9.1 (scalar_rgb, `distribution` left at its default,
    /// beckmann), probed from Python as `BSDF.eval / |cos θ|` with the identity frame:
    /// roughconductor (material none, alpha_u 0.3, alpha_v 0.08), roughdielectric (α 0.3,
    /// int_ior 1.5, reflection), roughplastic (α 0.3, int_ior 1.6, diffuse (0.2, 0.5, 0.9)).
    /// Mitsuba's G is G1 G1 where photonfarm's conductor and dielectric use the
    /// height-correlated form, so their f is compared with each side's G divided out (the
    /// plastic uses Mitsuba's separable G and is compared directly). The pdfs differ by design:
    /// photonfarm samples Beckmann normals from D cos θm, Mitsuba its visible normals.
    #[test]
    fn beckmann_lobes_match_mitsuba() {
        let beckmann = Distribution::Beckmann;
        let m = Microfacet::new(beckmann, 0.3, 0.08);
        let conductor = Conductor {
            f0: Rgb::ONE,
            alpha: 0.3,
            alpha_v: 0.08,
            eta_k: Some((Rgb::ZERO, Rgb::ONE)),
            distribution: beckmann,
        };
        let iso = Microfacet::new(beckmann, 0.3, 0.3);
        let glass = RoughDielectric {
            ior: 1.5,
            alpha: 0.3,
            alpha_v: 0.3,
            distribution: beckmann,
            reflect_tint: Rgb::ONE,
            transmit_tint: Rgb::ONE,
        };
        let plastic = RoughPlastic {
            diffuse: Rgb::new(0.2, 0.5, 0.9),
            specular: Rgb::ONE,
            eta: 1.6,
            alpha: 0.3,
            distribution: beckmann,
            nonlinear: false,
            coat: std::sync::Arc::new(CoatTables::new(1.6, 0.3, beckmann)),
        };
        let r = TransportMode::Radiance;
        let pairs = [((0.5, 0.2), (0.6, 3.0)), ((1.3, 1.6), (1.2, -1.4))];
        let want_conductor = [0.876_723_2, 10.639_653];
        let want_glass = [0.0451028, 1.0610323];
        let want_plastic = [
            [0.1129152, 0.1928198, 0.2993592],
            [1.1979939, 1.2583707, 1.3388731],
        ];
        let close = |a: f32, b: f32| (a / b - 1.0).abs() < 2e-3;
        for (k, ((to, po), (ti, pi))) in pairs.into_iter().enumerate() {
            let (wo, wi) = (dir(to, po), dir(ti, pi));
            let f = conductor.eval(wo, wi, r).x / m.g(wo, wi);
            let want = want_conductor[k] / (m.g1(wo) * m.g1(wi));
            assert!(close(f, want), "conductor {k}: {f} vs {want}");
            let f = glass.eval(wo, wi, r).x / iso.g(wo, wi);
            let want = want_glass[k] / (iso.g1(wo) * iso.g1(wi));
            assert!(close(f, want), "dielectric {k}: {f} vs {want}");
            let f = plastic.eval(wo, wi, r);
            for c in 0..3 {
                assert!(close(f[c], want_plastic[k][c]), "plastic {k}: {f:?}");
            }
        }
    }
}
