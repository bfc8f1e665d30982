//! The compressed photon: 20 bytes, `#[repr(C)]`, Pod, sent over the wire as is.
//!
//! | bytes | field |
//! |---|---|
//! | 0..12 | position, 3 × f32; the two low mantissa bits of each carry the path depth |
//! | 12..16 | flux, RGBE shared exponent (Ward) |
//! | 16..18 | incoming direction (toward where the photon came from), octahedral 2 × 8 bit |
//! | 18..20 | flags: bits 0–1 kD-tree split axis, bits 2–15 surface normal, octahedral 2 × 7 bit |
//!
//! The normal rides in the flag bits because Christensen's precomputed radiance and the
//! other-side rejection both need it; 7 bits per axis bound its error to ~1.7°.
//!
//! The depth (segments from the light to the photon, 1 = direct, saturating at 63) lets a
//! lookup keep only photons whose path fits in `max_depth` together with the camera path's.
//! It takes 2 bits of each coordinate's 23-bit mantissa: the position moves by at most
//! 3 ulp, a relative 3.6e-7, far below any search radius.

use bytemuck::{Pod, Zeroable};
use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Photon {
    pub pos: [f32; 3],
    pub rgbe: [u8; 4],
    pub dir: u16,
    pub flags: u16,
}

const _: () = assert!(std::mem::size_of::<Photon>() == 20);

/// Depths at and beyond this read as this (6 bits).
pub const MAX_STORED_DEPTH: u32 = 63;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhotonError {
    #[error("photon flux {0} is not finite and non-negative")]
    BadFlux(Vec3),
    #[error("photon position {0} is not finite")]
    BadPosition(Vec3),
    #[error("photon direction {0} is not a finite non-zero vector")]
    BadDirection(Vec3),
}

/// Ward's RGBE: a shared exponent byte and three 8-bit mantissas. Zero encodes as all zeros.
pub fn rgbe_encode(c: Vec3) -> Result<[u8; 4], PhotonError> {
    if !c.is_finite() || c.min_element() < 0.0 {
        return Err(PhotonError::BadFlux(c));
    }
    let v = c.max_element();
    if v < 1e-38 {
        return Ok([0; 4]);
    }
    // v = m · 2^e with m in [0.5, 1).
    let e = v.log2().floor() as i32 + 1;
    let mut e = e.clamp(-127, 128);
    let mut scale = 256.0 / 2f32.powi(e);
    // log2 rounding can leave v·scale at 256; step the exponent up.
    if v * scale >= 256.0 {
        e += 1;
        scale *= 0.5;
    }
    let q = |x: f32| ((x * scale) as u32).min(255) as u8;
    Ok([q(c.x), q(c.y), q(c.z), (e + 128) as u8])
}

pub fn rgbe_decode(b: [u8; 4]) -> Vec3 {
    if b[3] == 0 {
        return Vec3::ZERO;
    }
    // Reconstruct at the middle of each mantissa bucket.
    let f = 2f32.powi(b[3] as i32 - 128 - 8);
    Vec3::new(b[0] as f32 + 0.5, b[1] as f32 + 0.5, b[2] as f32 + 0.5) * f
}

fn oct_wrap(v: Vec2) -> Vec2 {
    Vec2::new(
        (1.0 - v.y.abs()) * v.x.signum(),
        (1.0 - v.x.abs()) * v.y.signum(),
    )
}

/// Octahedral map of a unit vector to [-1,1]² (Cigolle et al. 2014).
fn oct_project(n: Vec3) -> Vec2 {
    let n = n / (n.x.abs() + n.y.abs() + n.z.abs());
    let p = Vec2::new(n.x, n.y);
    if n.z >= 0.0 {
        p
    } else {
        oct_wrap(p)
    }
}

fn oct_unproject(p: Vec2) -> Vec3 {
    let z = 1.0 - p.x.abs() - p.y.abs();
    let xy = if z >= 0.0 { p } else { oct_wrap(p) };
    Vec3::new(xy.x, xy.y, z).normalize()
}

/// Octahedral code with `bits` per axis, rounded to nearest.
pub fn oct_encode(n: Vec3, bits: u32) -> u16 {
    let p = oct_project(n);
    let max = ((1u32 << bits) - 1) as f32;
    let q = |x: f32| ((x * 0.5 + 0.5) * max).round().clamp(0.0, max) as u16;
    q(p.x) | (q(p.y) << bits)
}

pub fn oct_decode(code: u16, bits: u32) -> Vec3 {
    let mask = (1u16 << bits) - 1;
    let max = mask as f32;
    let d = |q: u16| (q as f32 / max) * 2.0 - 1.0;
    oct_unproject(Vec2::new(d(code & mask), d((code >> bits) & mask)))
}

/// Jensen's direction code: θ and φ in one byte each (decoded by table lookup in his book).
pub fn spherical_encode(w: Vec3) -> u16 {
    let theta = w.z.clamp(-1.0, 1.0).acos();
    let phi = w.y.atan2(w.x);
    let t = ((theta * (256.0 / std::f32::consts::PI)) as i32).clamp(0, 255) as u16;
    let p =
        (((phi * (256.0 / (2.0 * std::f32::consts::PI))).floor() as i32).rem_euclid(256)) as u16;
    t | (p << 8)
}

pub fn spherical_decode(code: u16) -> Vec3 {
    let theta = ((code & 0xff) as f32 + 0.5) * (std::f32::consts::PI / 256.0);
    let phi = ((code >> 8) as f32 + 0.5) * (2.0 * std::f32::consts::PI / 256.0);
    Vec3::new(
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    )
}

impl Photon {
    /// Compresses a photon; rejects non-finite input before it is stored.
    pub fn new(pos: Vec3, wi: Vec3, flux: Vec3, normal: Vec3) -> Result<Photon, PhotonError> {
        if !pos.is_finite() {
            return Err(PhotonError::BadPosition(pos));
        }
        let rgbe = rgbe_encode(flux)?;
        let w = wi.normalize_or_zero();
        if w == Vec3::ZERO || !w.is_finite() {
            return Err(PhotonError::BadDirection(wi));
        }
        let n = normal.normalize_or_zero();
        if n == Vec3::ZERO || !n.is_finite() {
            return Err(PhotonError::BadDirection(normal));
        }
        Ok(Photon {
            pos: pos.to_array(),
            rgbe,
            dir: oct_encode(w, 8),
            flags: oct_encode(n, 7) << 2,
        }
        .with_depth(1))
    }
    /// Stores the path depth (segments from the light), saturating at [`MAX_STORED_DEPTH`].
    pub fn with_depth(mut self, depth: u32) -> Photon {
        let d = depth.min(MAX_STORED_DEPTH);
        for (axis, c) in self.pos.iter_mut().enumerate() {
            let bits = (d >> (2 * axis)) & 3;
            *c = f32::from_bits((c.to_bits() & !3) | bits);
        }
        self
    }
    /// Segments from the light to this photon (1 = direct), saturated at [`MAX_STORED_DEPTH`].
    #[inline]
    pub fn depth(&self) -> u32 {
        let b = |axis: usize| (self.pos[axis].to_bits() & 3) << (2 * axis);
        b(0) | b(1) | b(2)
    }
    #[inline]
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.pos)
    }
    pub fn flux(&self) -> Vec3 {
        rgbe_decode(self.rgbe)
    }
    /// Unit direction toward where the photon came from.
    pub fn wi(&self) -> Vec3 {
        oct_decode(self.dir, 8)
    }
    pub fn normal(&self) -> Vec3 {
        oct_decode(self.flags >> 2, 7)
    }
    #[inline]
    pub fn axis(&self) -> usize {
        (self.flags & 3) as usize
    }
    pub fn set_axis(&mut self, a: usize) {
        self.flags = (self.flags & !3) | a as u16;
    }
}

/// A photon array as bytes (the wire format), without copying.
pub fn as_bytes(p: &[Photon]) -> &[u8] {
    bytemuck::cast_slice(p)
}

/// Photons from bytes (length must be a multiple of 20); copies, so any alignment works.
pub fn from_bytes(b: &[u8]) -> Vec<Photon> {
    b.chunks_exact(std::mem::size_of::<Photon>())
        .map(bytemuck::pod_read_unaligned)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::sample_uniform_sphere;
    use crate::rng::{Domain, Rng};

    fn angle(a: Vec3, b: Vec3) -> f32 {
        a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// Measures both direction codes (figures in docs/PERFORMANCE.md).
    #[test]
    fn direction_codes_error_bounds() {
        let mut rng = Rng::new(5, Domain::Test, 0, 0);
        let (mut oct_max, mut oct_sum, mut sph_max, mut sph_sum, mut n7_max) =
            (0f32, 0f64, 0f32, 0f64, 0f32);
        let n = 200_000;
        for _ in 0..n {
            let w = sample_uniform_sphere(rng.vec2());
            let eo = angle(w, oct_decode(oct_encode(w, 8), 8));
            let es = angle(w, spherical_decode(spherical_encode(w)));
            oct_max = oct_max.max(eo);
            sph_max = sph_max.max(es);
            oct_sum += eo as f64;
            sph_sum += es as f64;
            n7_max = n7_max.max(angle(w, oct_decode(oct_encode(w, 7), 7)));
        }
        eprintln!(
            "octahedral 8+8: max {oct_max:.3}° mean {:.3}°; spherical θφ: max {sph_max:.3}° mean {:.3}°; normal 7+7: max {n7_max:.3}°",
            oct_sum / n as f64,
            sph_sum / n as f64
        );
        assert!(oct_max < 1.0, "{oct_max}");
        assert!(sph_max < 1.0, "{sph_max}");
        assert!(n7_max < 2.0, "{n7_max}");
        // Octahedral: lower mean error and no trigonometry or tables to decode; θφ: lower max error.
        assert!(oct_sum < sph_sum);
    }

    #[test]
    fn rgbe_round_trip_bounds() {
        let mut rng = Rng::new(6, Domain::Test, 0, 0);
        let mut worst = 0f32;
        for i in 0..100_000 {
            let mag = 10f32.powf(rng.f32() * 60.0 - 30.0);
            let c = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * mag;
            let d = rgbe_decode(rgbe_encode(c).unwrap());
            let m = c.max_element();
            // Each channel is within one mantissa step of the largest: 2^e/256 ≤ m/128.
            let err = (d - c).abs().max_element() / m;
            worst = worst.max(err);
            assert!(err <= 1.0 / 128.0 + 1e-6, "case {i}: {c} -> {d}");
        }
        eprintln!("RGBE worst error relative to the largest channel: {worst:.5}");
        assert_eq!(rgbe_decode(rgbe_encode(Vec3::ZERO).unwrap()), Vec3::ZERO);
        for v in [1e-30f32, 1e30] {
            let d = rgbe_decode(rgbe_encode(Vec3::splat(v)).unwrap());
            assert!(((d.x - v) / v).abs() < 1.0 / 128.0, "{v} -> {d}");
        }
        for bad in [
            Vec3::new(f32::NAN, 0.0, 0.0),
            Vec3::new(f32::INFINITY, 1.0, 1.0),
            Vec3::new(-1.0, 0.0, 0.0),
        ] {
            assert!(rgbe_encode(bad).is_err());
            assert!(Photon::new(Vec3::ZERO, Vec3::Z, bad, Vec3::Z).is_err());
        }
        assert!(Photon::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::Z, Vec3::ONE, Vec3::Z).is_err());
        assert!(Photon::new(Vec3::ZERO, Vec3::ZERO, Vec3::ONE, Vec3::Z).is_err());
    }

    #[test]
    fn photon_fields_survive_axis_updates() {
        let mut p = Photon::new(
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::Y,
            Vec3::new(0.5, 0.25, 1.0),
            Vec3::X,
        )
        .unwrap();
        p.set_axis(2);
        assert_eq!(p.axis(), 2);
        assert!(angle(p.normal(), Vec3::X) < 2.0);
        assert!(angle(p.wi(), Vec3::Y) < 1.0);
        assert_eq!(bytemuck::bytes_of(&p).len(), 20);
    }

    #[test]
    fn depth_round_trips_and_moves_the_position_by_at_most_3_ulp() {
        let mut rng = Rng::new(8, Domain::Test, 0, 0);
        for i in 0..10_000u32 {
            let p = (Vec3::new(rng.f32(), rng.f32(), rng.f32()) - 0.5)
                * 2f32.powi((i % 40) as i32 - 20);
            let depth = i % 70;
            let ph = Photon::new(p, Vec3::Z, Vec3::ONE, Vec3::Z)
                .unwrap()
                .with_depth(depth);
            assert_eq!(ph.depth(), depth.min(MAX_STORED_DEPTH));
            for (a, b) in ph.pos.iter().zip(p.to_array()) {
                let ulp = (a.to_bits() as i64 - b.to_bits() as i64).abs();
                assert!(ulp <= 3, "{a} vs {b}");
            }
        }
    }
}
