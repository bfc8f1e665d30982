//! Sampling routines, orthonormal frames and floating-point error helpers.

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, PI};

pub const INV_PI: f32 = FRAC_1_PI;
pub const INV_2PI: f32 = 0.5 * FRAC_1_PI;
pub const INV_4PI: f32 = 0.25 * FRAC_1_PI;

/// Bound on the relative rounding error of n floating-point operations (pbrt's γn).
#[inline]
pub fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5;
    (n as f32 * e) / (1.0 - n as f32 * e)
}

#[inline]
pub fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    f32::from_bits(bits)
}

#[inline]
pub fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    f32::from_bits(bits)
}

/// Offsets a point `p` with absolute error bound `p_err` along the normal `n` to
/// the side of `w`, far enough that a ray leaving it cannot re-hit the surface it
/// lies on (pbrt-v4's OffsetRayOrigin). Scale-invariant: the offset follows the
/// error bound, not a fixed epsilon.
#[inline]
pub fn offset_ray_origin(p: Vec3, p_err: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(p_err);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}

/// An orthonormal frame whose z axis is `n` (Duff et al. 2017, branchless).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub x: Vec3,
    pub y: Vec3,
    pub z: Vec3,
}

impl Frame {
    pub fn from_z(n: Vec3) -> Self {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let x = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let y = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { x, y, z: n }
    }
    /// `from_z(n)` turned about n by φ (x toward y): a frame whose x follows a surface's
    /// tangent, rebuilt bit for bit from (n, φ). φ = 0 is `from_z(n)` itself.
    pub fn from_z_turned(n: Vec3, phi: f32) -> Self {
        let f = Frame::from_z(n);
        if phi == 0.0 {
            return f;
        }
        let (s, c) = phi.sin_cos();
        Frame {
            x: f.x * c + f.y * s,
            y: f.y * c - f.x * s,
            z: n,
        }
    }
    /// The angle φ of `from_z_turned` whose x is `tangent` made perpendicular to n; 0 where
    /// the tangent is (nearly) parallel to n.
    pub fn turn_toward(n: Vec3, tangent: Vec3) -> f32 {
        let f = Frame::from_z(n);
        let t = tangent - n * n.dot(tangent);
        if t.length_squared() <= 1e-12 * tangent.length_squared() {
            return 0.0;
        }
        t.dot(f.y).atan2(t.dot(f.x))
    }
    #[inline]
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.x), v.dot(self.y), v.dot(self.z))
    }
    #[inline]
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.x * v.x + self.y * v.y + self.z * v.z
    }
}

/// Concentric mapping of the unit square to the unit disk (Shirley–Chiu).
pub fn sample_uniform_disk_concentric(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, PI / 4.0 * (o.y / o.x))
    } else {
        (o.y, PI / 2.0 - PI / 4.0 * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// Cosine-weighted direction on the hemisphere around +z; pdf = cosθ/π.
pub fn sample_cosine_hemisphere(u: Vec2) -> Vec3 {
    let d = sample_uniform_disk_concentric(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3::new(d.x, d.y, z)
}

pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) * INV_PI
}

/// Uniform direction on the unit sphere; pdf = 1/(4π).
pub fn sample_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// Uniform direction in the cone around +z with half-angle acos(cos_max); pdf = 1/(2π(1-cos_max)).
pub fn sample_uniform_cone(u: Vec2, cos_max: f32) -> Vec3 {
    let cos_theta = (1.0 - u.x) + u.x * cos_max;
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta)
}

pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * (1.0 - cos_max))
}

/// Uniform barycentrics on a triangle (Heitz's low-distortion map); returns (b0, b1, b2).
pub fn sample_uniform_triangle(u: Vec2) -> [f32; 3] {
    let (b0, b1);
    if u.x < u.y {
        b0 = u.x / 2.0;
        b1 = u.y - b0;
    } else {
        b1 = u.y / 2.0;
        b0 = u.x - b1;
    }
    [b0, b1, 1.0 - b0 - b1]
}

/// Power heuristic with β = 2 (Veach).
#[inline]
pub fn power_heuristic(f_pdf: f32, g_pdf: f32) -> f32 {
    let f = f_pdf * f_pdf;
    let g = g_pdf * g_pdf;
    if f.is_infinite() {
        return 1.0;
    }
    if f + g == 0.0 {
        return 0.0;
    }
    f / (f + g)
}

/// e^v per channel (Beer–Lambert transmittance of an optical depth −v).
#[inline]
pub fn exp_rgb(v: Vec3) -> Vec3 {
    Vec3::new(v.x.exp(), v.y.exp(), v.z.exp())
}

#[inline]
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

#[inline]
pub fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    if a == b {
        return if x < a { 0.0 } else { 1.0 };
    }
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A discrete distribution over indices by weight, sampled by inverted CDF.
#[derive(Clone, Debug, Default)]
pub struct Distribution1D {
    cdf: Vec<f64>,
    weights: Vec<f32>,
    /// `pmf(i)`, computed once: it is asked for at every light sample and MIS weight.
    pmf: Vec<f32>,
    total: f64,
}

impl Distribution1D {
    pub fn new(weights: &[f32]) -> Self {
        let mut cdf = Vec::with_capacity(weights.len());
        let mut acc = 0.0f64;
        for &w in weights {
            acc += w.max(0.0) as f64;
            cdf.push(acc);
        }
        let pmf = weights
            .iter()
            .map(|&w| {
                if acc > 0.0 {
                    (w.max(0.0) as f64 / acc) as f32
                } else {
                    0.0
                }
            })
            .collect();
        Distribution1D {
            cdf,
            weights: weights.to_vec(),
            pmf,
            total: acc,
        }
    }
    pub fn total(&self) -> f64 {
        self.total
    }
    pub fn len(&self) -> usize {
        self.weights.len()
    }
    pub fn is_empty(&self) -> bool {
        self.total <= 0.0
    }
    /// Probability of index i.
    #[inline]
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf[i]
    }
    /// The bucket `target` (in [0, total)) falls in.
    #[inline]
    fn bucket(&self, target: f64) -> usize {
        let i = self
            .cdf
            .partition_point(|&c| c <= target)
            .min(self.cdf.len() - 1);
        // Skip zero-weight buckets that partition_point may land on at the end.
        (i..self.cdf.len())
            .find(|&j| self.weights[j] > 0.0)
            .unwrap_or(i)
    }
    /// Samples an index; returns (index, pmf, u remapped to [0,1) within the bucket).
    pub fn sample(&self, u: f32) -> Option<(usize, f32, f32)> {
        if self.total <= 0.0 {
            return None;
        }
        let target = u as f64 * self.total;
        let i = self.bucket(target);
        let lo = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let w = self.cdf[i] - lo;
        let u_rem = if w > 0.0 {
            ((target - lo) / w).clamp(0.0, 0.999_999_94) as f32
        } else {
            0.0
        };
        Some((i, self.pmf(i), u_rem))
    }
    /// The index `sample(u)` returns, without its pmf and remapped u.
    #[inline]
    pub fn sample_index(&self, u: f32) -> Option<usize> {
        (self.total > 0.0).then(|| self.bucket(u as f64 * self.total))
    }
    /// The index and pmf `sample(u)` returns, without the remapped u.
    #[inline]
    pub fn sample_pmf(&self, u: f32) -> Option<(usize, f32)> {
        let i = self.sample_index(u)?;
        Some((i, self.pmf[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            Vec3::Z,
            -Vec3::Z,
            Vec3::X,
            Vec3::new(0.3, -0.5, 0.81).normalize(),
        ] {
            let f = Frame::from_z(n);
            assert!((f.x.dot(f.y)).abs() < 1e-6 && (f.x.dot(f.z)).abs() < 1e-6);
            assert!((f.x.length() - 1.0).abs() < 1e-6 && (f.y.length() - 1.0).abs() < 1e-6);
            let v = Vec3::new(0.2, 0.4, -0.7);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-6);
        }
    }

    #[test]
    fn distribution_samples_by_weight() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]);
        assert_eq!(d.sample(0.1).unwrap().0, 0);
        assert_eq!(d.sample(0.3).unwrap().0, 2);
        assert_eq!(d.sample(0.999).unwrap().0, 2);
        assert!((d.pmf(2) - 0.75).abs() < 1e-6);
        assert!(Distribution1D::new(&[0.0]).sample(0.5).is_none());
        assert!(Distribution1D::new(&[0.0]).sample_pmf(0.5).is_none());
        // The shortcuts return what `sample` returns, at every bucket edge too.
        let d = Distribution1D::new(&[0.2, 0.0, 1.7, 0.0, 0.4, 0.0]);
        for k in 0..=1000 {
            let u = (k as f32 / 1000.0).min(0.999_999_94);
            let (i, pmf, _) = d.sample(u).unwrap();
            assert_eq!(d.sample_index(u), Some(i));
            assert_eq!(d.sample_pmf(u), Some((i, pmf)));
            assert!(d.pmf(i) > 0.0, "{u}");
        }
    }

    #[test]
    fn offset_moves_off_surface_at_any_scale() {
        for scale in [1e-4f32, 1.0, 1e4, 1e5] {
            let p = Vec3::new(0.3, 1.0, -0.7) * scale;
            let err = p.abs() * gamma(7);
            let po = offset_ray_origin(p, err, Vec3::Y, Vec3::Y);
            assert!(po.y > p.y);
            assert!((po - p).length() <= 1e-5 * scale.max(1e-30) * 10.0);
        }
    }
}
