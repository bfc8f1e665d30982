//! Fresnel reflectance and refraction at a smooth interface.

use crate::Rgb;
use glam::Vec3;

/// Unpolarised Fresnel reflectance of a dielectric interface; cos_i may be negative (inside).
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let mut cos_i = cos_i.clamp(-1.0, 1.0);
    let mut eta = eta;
    if cos_i < 0.0 {
        eta = 1.0 / eta;
        cos_i = -cos_i;
    }
    let sin2_i = 1.0 - cos_i * cos_i;
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

/// Refracts `wi` about `n` (same side as wi) with relative IOR `eta`; None on total internal reflection.
pub(crate) fn refract(wi: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = n.dot(wi);
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((-wi / eta + (cos_i / eta - cos_t) * n).normalize())
}

/// Unpolarised Fresnel reflectance of a conductor of complex index η + ik, per channel, at
/// incidence cosine `cos_i` from a medium of index 1 (the exact formula; Moeller, Optics,
/// 1988, as Mitsuba 3's `fresnel_conductor` and pbrt-v3's `FrConductor` write it):
/// with a² + b² = √((η² − k² − sin²θ)² + 4η²k²), a = √((a² + b² + η² − k² − sin²θ) / 2),
/// Rs = (a² + b² + cos²θ − 2a cosθ) / (a² + b² + cos²θ + 2a cosθ),
/// Rp = Rs (cos²θ (a² + b²) + sin⁴θ − 2a cosθ sin²θ) / (… + 2a cosθ sin²θ), R = (Rs + Rp) / 2.
pub fn fresnel_conductor(cos_i: f32, eta: Rgb, k: Rgb) -> Rgb {
    let c = cos_i.clamp(0.0, 1.0);
    let (c2, s2) = (c * c, 1.0 - c * c);
    let channel = |eta: f32, k: f32| {
        let t = eta * eta - k * k - s2;
        let a2b2 = (t * t + 4.0 * eta * eta * k * k).sqrt();
        let a = (0.5 * (a2b2 + t)).max(0.0).sqrt();
        let (t1, t2) = (a2b2 + c2, 2.0 * c * a);
        let rs = (t1 - t2) / (t1 + t2);
        let (t3, t4) = (a2b2 * c2 + s2 * s2, t2 * s2);
        let rp = rs * (t3 - t4) / (t3 + t4);
        let r = 0.5 * (rs + rp);
        if r.is_finite() {
            r.clamp(0.0, 1.0)
        } else {
            1.0
        }
    };
    Rgb::new(
        channel(eta.x, k.x),
        channel(eta.y, k.y),
        channel(eta.z, k.z),
    )
}

/// Schlick's approximation from the normal-incidence colour.
pub(crate) fn schlick(f0: Rgb, cos: f32) -> Rgb {
    let m = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
    f0 + (Rgb::ONE - f0) * m
}
