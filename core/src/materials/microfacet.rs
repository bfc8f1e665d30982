//! Trowbridge–Reitz (GGX) microfacet distribution with visible-normal sampling (Heitz 2018),
//! anisotropic with α_x along the shading frame's x (the tangent ∂p/∂u, as Mitsuba's
//! `alpha_u`) and α_y along its y. The isotropic case keeps its own (better conditioned)
//! forms, so isotropic materials render as before to the bit.

use crate::math::Frame;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Smallest GGX α used; rougher lobes are fine, α → 0 would overflow D.
pub const MIN_ALPHA: f32 = 1e-3;

#[derive(Clone, Copy, Debug)]
pub(crate) struct Ggx {
    pub ax: f32,
    pub ay: f32,
}

impl Ggx {
    pub fn new(alpha: f32) -> Ggx {
        Ggx {
            ax: alpha,
            ay: alpha,
        }
    }
    pub fn anisotropic(ax: f32, ay: f32) -> Ggx {
        Ggx { ax, ay }
    }
    pub fn d(&self, wm: Vec3) -> f32 {
        let cos2 = wm.z * wm.z;
        if cos2 <= 0.0 {
            return 0.0;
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
    /// Density of visible normals seen from w.
    pub fn pdf_visible(&self, w: Vec3, wm: Vec3) -> f32 {
        if w.z <= 0.0 {
            return 0.0;
        }
        self.g1(w) / w.z * self.d(wm) * w.dot(wm).max(0.0)
    }
    pub fn sample_wm(&self, w: Vec3, u: Vec2) -> Vec3 {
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
        let pdf = self.pdf_visible(wo, wm) / (4.0 * wo.dot(wm).abs());
        Some((f, pdf, wm))
    }
}
