//! Eight triangles tested against one ray at once: the watertight test of
//! `geometry::intersect_triangle_with` with its arithmetic repeated lane by lane in 8-wide
//! vectors (`wide::f32x8`: one AVX register on x86-64-v3, two SSE registers without AVX).
//! Every lane performs the scalar test's operations in the same order on the same f32 values
//! (IEEE-754 arithmetic is the same in a vector lane; Rust does not contract a·b + c into a
//! fused multiply-add), so a lane's hit, t and barycentrics are bit for bit the scalar test's.
//! The one branch the scalar test takes per triangle, the f64 fallback where an edge function
//! is exactly 0, is left to the scalar test: such lanes are reported as `scalar` for the
//! caller to test alone.
//!
//! Why: in the bundled scenes (tens of primitives, large walls whose boxes every ray enters)
//! a bounce ray tests most of the scene's triangles; one at a time, the tests were a quarter
//! of bpt's time on cornell-box. A BVH2 leaf (up to 8 triangles) is one pack: with AVX one
//! test costs what a 4-wide one did, and a leaf of 5 to 8 triangles needs one instead of two.

use crate::geometry::{HitRecord, TriangleRay};
use crate::math::gamma;
use glam::{Vec2, Vec3};
use wide::f32x8;

/// Lanes per pack.
pub(crate) const LANES: usize = 8;

/// Up to eight triangles in SoA: `p[k][axis]` holds vertex k's coordinate on `axis` for each
/// lane. Empty lanes are degenerate (all vertices at 0) and masked off by `lanes`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tri8 {
    p: [[f32x8; 3]; 3],
    /// Bit i set: lane i holds a triangle.
    lanes: u32,
    /// The primitive index of each lane.
    pub prim: [u32; LANES],
}

/// What one ray made of a pack.
pub(crate) struct Tri8Hits {
    /// Bit i: lane i hits within t_max.
    pub hits: u32,
    /// Bit i: lane i must be tested by the scalar test (an edge function exactly 0).
    pub scalar: u32,
    pub t: f32x8,
    pub b1: f32x8,
    pub b2: f32x8,
}

impl Tri8Hits {
    pub fn record(&self, lane: usize) -> HitRecord {
        HitRecord {
            t: self.t.as_array()[lane],
            b: Vec2::new(self.b1.as_array()[lane], self.b2.as_array()[lane]),
        }
    }

    /// In lane order, each lane of `pack` that hit or that the scalar test must decide: its
    /// primitive and its record (None: test it alone).
    pub fn candidates<'a>(
        &'a self,
        pack: &'a Tri8,
    ) -> impl Iterator<Item = (usize, Option<HitRecord>)> + 'a {
        let mut lanes = self.hits | self.scalar;
        std::iter::from_fn(move || {
            (lanes != 0).then(|| {
                let lane = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                let rec = (self.scalar >> lane & 1 == 0).then(|| self.record(lane));
                (pack.prim[lane] as usize, rec)
            })
        })
    }
}

fn mask_bits(m: f32x8) -> u32 {
    m.to_bitmask()
}

fn abs_max3(a: f32x8, b: f32x8, c: f32x8) -> f32x8 {
    // Vec3::max_element's order: max(max(x, y), z); `fast_max` is MAXPS, as glam's was.
    a.abs().fast_max(b.abs()).fast_max(c.abs())
}

impl Tri8 {
    /// A pack of `tris` (at most [`LANES`]), with their primitive indices.
    pub fn new(tris: &[([Vec3; 3], u32)]) -> Tri8 {
        assert!(tris.len() <= LANES);
        let mut p = [[[0.0f32; LANES]; 3]; 3];
        let mut prim = [u32::MAX; LANES];
        for (lane, (v, id)) in tris.iter().enumerate() {
            for k in 0..3 {
                for axis in 0..3 {
                    p[k][axis][lane] = v[k][axis];
                }
            }
            prim[lane] = *id;
        }
        Tri8 {
            p: p.map(|v| v.map(f32x8::from_array)),
            lanes: (1u32 << tris.len()) - 1,
            prim,
        }
    }

    /// The watertight test of every lane against the ray set up in `tri`, cut at `t_max`.
    #[inline]
    pub fn intersect(&self, tri: &TriangleRay, t_max: f32) -> Tri8Hits {
        let (kx, ky, kz) = tri.axes();
        let o = tri.origin();
        let (sx, sy, sz) = (
            f32x8::splat(tri.sx()),
            f32x8::splat(tri.sy()),
            f32x8::splat(tri.sz()),
        );
        // Vertex k translated to the ray's origin, permuted and sheared.
        let vertex = |k: usize| {
            let x = self.p[k][kx] - f32x8::splat(o[kx]);
            let y = self.p[k][ky] - f32x8::splat(o[ky]);
            let z = self.p[k][kz] - f32x8::splat(o[kz]);
            (x + sx * z, y + sy * z, z)
        };
        let (p0x, p0y, p0z) = vertex(0);
        let (p1x, p1y, p1z) = vertex(1);
        let (p2x, p2y, p2z) = vertex(2);
        let e0 = p1x * p2y - p1y * p2x;
        let e1 = p2x * p0y - p2y * p0x;
        let e2 = p0x * p1y - p0y * p1x;
        let zero = f32x8::ZERO;
        let scalar = mask_bits(e0.simd_eq(zero) | e1.simd_eq(zero) | e2.simd_eq(zero)) & self.lanes;
        let any_neg = e0.simd_lt(zero) | e1.simd_lt(zero) | e2.simd_lt(zero);
        let any_pos = e0.simd_gt(zero) | e1.simd_gt(zero) | e2.simd_gt(zero);
        let det = e0 + e1 + e2;
        let none = Tri8Hits {
            hits: 0,
            scalar,
            t: zero,
            b1: zero,
            b2: zero,
        };
        // Most packs a ray meets miss on the edge functions' signs: stop before the division
        // and the error bounds, which decide nothing then (every lane is a miss either way).
        let inside = !((any_neg & any_pos) | det.simd_eq(zero));
        if mask_bits(inside) & self.lanes & !scalar == 0 {
            return none;
        }
        let (p0z, p1z, p2z) = (p0z * sz, p1z * sz, p2z * sz);
        let t_scaled = e0 * p0z + e1 * p1z + e2 * p2z;
        let t_max_det = f32x8::splat(t_max) * det;
        let neg_bad = det.simd_lt(zero) & (t_scaled.simd_ge(zero) | t_scaled.simd_lt(t_max_det));
        let pos_bad = det.simd_gt(zero) & (t_scaled.simd_le(zero) | t_scaled.simd_gt(t_max_det));
        if mask_bits(inside & !(neg_bad | pos_bad)) & self.lanes & !scalar == 0 {
            return none;
        }
        let inv_det = f32x8::ONE / det;
        let b1 = e1 * inv_det;
        let b2 = e2 * inv_det;
        let t = t_scaled * inv_det;
        let finite = t.is_finite();
        // The scalar test's conservative bound on t's error.
        let max_zt = abs_max3(p0z, p1z, p2z);
        let delta_z = f32x8::splat(gamma(3)) * max_zt;
        let max_xt = abs_max3(p0x, p1x, p2x);
        let max_yt = abs_max3(p0y, p1y, p2y);
        let delta_x = f32x8::splat(gamma(5)) * (max_xt + max_zt);
        let delta_y = f32x8::splat(gamma(5)) * (max_yt + max_zt);
        let delta_e = f32x8::splat(2.0)
            * (f32x8::splat(gamma(2)) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = abs_max3(e0, e1, e2);
        let delta_t = f32x8::splat(3.0)
            * (f32x8::splat(gamma(3)) * max_e * max_zt + delta_e * max_zt + delta_z * max_e)
            * inv_det.abs();
        let miss = (any_neg & any_pos) | det.simd_eq(zero) | neg_bad | pos_bad | !finite;
        let hits = mask_bits(!miss & t.simd_gt(delta_t)) & self.lanes & !scalar;
        Tri8Hits {
            hits,
            scalar,
            t,
            b1,
            b2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{intersect_triangle_with, Ray};
    use crate::rng::{Domain, Rng};

    /// Every lane gives the scalar test's answer bit for bit (hit or not, t, barycentrics),
    /// over random triangles and rays at several scales, with rays aimed at vertices and
    /// edges (where the scalar test's f64 fallback acts, reported as `scalar`).
    #[test]
    fn lanes_repeat_the_scalar_test_bit_for_bit() {
        let mut rng = Rng::new(11, Domain::Test, 0, 0);
        let v3 = |rng: &mut Rng| Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 2.0 - 1.0;
        let (mut hits, mut fallbacks) = (0, 0);
        for scale in [1.0f32, 1e-4, 1e4] {
            for _ in 0..4000 {
                let tris: Vec<([Vec3; 3], u32)> = (0..1
                    + (rng.f32() * LANES as f32) as usize % LANES)
                    .map(|i| {
                        (
                            [
                                v3(&mut rng) * scale,
                                v3(&mut rng) * scale,
                                v3(&mut rng) * scale,
                            ],
                            i as u32,
                        )
                    })
                    .collect();
                let o = v3(&mut rng) * (3.0 * scale);
                // Aim at a random point of the first triangle, at one of its vertices, or
                // along the axis (an edge function exactly 0 is likelier then).
                let [a, b, c] = tris[0].0;
                let target = match (rng.f32() * 3.0) as u32 {
                    0 => a + (b - a) * rng.f32() * 0.5 + (c - a) * rng.f32() * 0.5,
                    1 => a,
                    _ => Vec3::new(o.x, o.y, a.z),
                };
                let mut ray = Ray::new(o, target - o);
                ray.t_max = if rng.f32() < 0.5 {
                    f32::INFINITY
                } else {
                    rng.f32() * 2.0
                };
                let tri = TriangleRay::new(&ray);
                let h = Tri8::new(&tris).intersect(&tri, ray.t_max);
                for (lane, (p, _)) in tris.iter().enumerate() {
                    let want = intersect_triangle_with(&tri, ray.t_max, *p);
                    if h.scalar >> lane & 1 == 1 {
                        fallbacks += 1;
                        continue;
                    }
                    let got = (h.hits >> lane & 1 == 1).then(|| h.record(lane));
                    match (got, want) {
                        (Some(g), Some(w)) => {
                            assert_eq!(g.t.to_bits(), w.t.to_bits(), "t, lane {lane}");
                            assert_eq!(g.b.x.to_bits(), w.b.x.to_bits());
                            assert_eq!(g.b.y.to_bits(), w.b.y.to_bits());
                            hits += 1;
                        }
                        (None, None) => {}
                        (g, w) => panic!("lane {lane} at scale {scale}: {g:?} vs {w:?}"),
                    }
                }
                // Empty lanes never report anything.
                assert_eq!((h.hits | h.scalar) >> tris.len(), 0);
            }
        }
        assert!(hits > 3000, "{hits} hits");
        assert!(fallbacks > 0, "no lane took the scalar fallback");
    }
}
