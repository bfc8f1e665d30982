//! Primitives (triangles and analytic spheres), robust ray intersection and
//! surface interactions with floating-point error bounds.

use crate::math::{gamma, offset_ray_origin};
use glam::{Vec2, Vec3};

#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub o: Vec3,
    pub d: Vec3,
    pub t_max: f32,
}

impl Ray {
    pub fn new(o: Vec3, d: Vec3) -> Self {
        Ray {
            o,
            d,
            t_max: f32::INFINITY,
        }
    }
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// One primitive of the scene, in world space.
#[derive(Clone, Copy, Debug)]
pub enum Shape {
    Triangle { p: [Vec3; 3], n: Option<[Vec3; 3]> },
    Sphere { center: Vec3, radius: f32 },
}

/// A primitive and the object (material, emission, sidedness) it belongs to.
#[derive(Clone, Copy, Debug)]
pub struct Primitive {
    pub shape: Shape,
    pub object: u32,
    /// A triangle's texture coordinates: an index into `Scene::uvs`; a sphere's axes for its
    /// texture coordinates: an index into `Scene::sphere_axes`; or `NO_UV` (world axes).
    pub uv: u32,
}

/// `Primitive::uv` of a primitive without stored texture coordinates.
pub const NO_UV: u32 = u32::MAX;

/// Result of a ray–primitive test that has not yet been turned into an interaction.
#[derive(Clone, Copy, Debug, Default)]
pub struct HitRecord {
    pub t: f32,
    /// Barycentrics (b1, b2) for triangles; unused for spheres.
    pub b: Vec2,
}

impl Shape {
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match *self {
            Shape::Triangle { p, .. } => (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2])),
            Shape::Sphere { center, radius } => {
                // Pad by the rounding of center ± radius so the box surely contains the surface.
                let r = Vec3::splat(radius) * (1.0 + 2.0 * gamma(3)) + center.abs() * gamma(3);
                (center - r, center + r)
            }
        }
    }

    pub fn area(&self) -> f32 {
        match *self {
            Shape::Triangle { p, .. } => 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length(),
            Shape::Sphere { radius, .. } => 4.0 * std::f32::consts::PI * radius * radius,
        }
    }

    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<HitRecord> {
        self.intersect_with(ray, &TriangleRay::new(ray))
    }

    /// `intersect` with the ray's triangle set-up done once (`tri` is `TriangleRay::new(ray)`,
    /// whose `t_max` is ignored for `ray.t_max`): traversals test many primitives per ray.
    #[inline]
    pub fn intersect_with(&self, ray: &Ray, tri: &TriangleRay) -> Option<HitRecord> {
        match *self {
            Shape::Triangle { p, .. } => intersect_triangle_with(tri, ray.t_max, p),
            Shape::Sphere { center, radius } => intersect_sphere(ray, center, radius),
        }
    }
}

/// The per-ray part of the watertight triangle test: the axis permutation that makes the
/// direction's largest component z, and the shear that maps the direction to +z.
#[derive(Clone, Copy, Debug)]
pub struct TriangleRay {
    o: Vec3,
    /// The permutation, by the index of the direction's largest component (kz).
    kz: u8,
    sx: f32,
    sy: f32,
    sz: f32,
}

impl TriangleRay {
    #[inline]
    pub fn new(ray: &Ray) -> TriangleRay {
        let ad = ray.d.abs();
        let kz = if ad.x > ad.y {
            if ad.x > ad.z {
                0
            } else {
                2
            }
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let mut t = TriangleRay {
            o: ray.o,
            kz,
            sx: 0.0,
            sy: 0.0,
            sz: 0.0,
        };
        let d = t.perm(ray.d);
        t.sx = -d.x / d.z;
        t.sy = -d.y / d.z;
        t.sz = 1.0 / d.z;
        t
    }

    /// The permutation's axes (kx, ky, kz), for tests of several triangles at once.
    #[inline]
    pub fn axes(&self) -> (usize, usize, usize) {
        match self.kz {
            0 => (1, 2, 0),
            1 => (2, 0, 1),
            _ => (0, 1, 2),
        }
    }

    #[inline]
    pub fn origin(&self) -> Vec3 {
        self.o
    }

    /// The shear (sx, sy) and the scale sz of the permuted direction.
    #[inline]
    pub fn sx(&self) -> f32 {
        self.sx
    }
    #[inline]
    pub fn sy(&self) -> f32 {
        self.sy
    }
    #[inline]
    pub fn sz(&self) -> f32 {
        self.sz
    }

    /// (v[kx], v[ky], v[kz]) with kx = kz + 1, ky = kx + 1 (mod 3).
    #[inline]
    fn perm(&self, v: Vec3) -> Vec3 {
        match self.kz {
            0 => Vec3::new(v.y, v.z, v.x),
            1 => Vec3::new(v.z, v.x, v.y),
            _ => v,
        }
    }
}

/// Watertight ray–triangle intersection (Woop, Benthin, Wald 2013, as in pbrt-v4):
/// rays through a shared edge or vertex hit at least one of the triangles.
#[inline]
pub fn intersect_triangle(ray: &Ray, p: [Vec3; 3]) -> Option<HitRecord> {
    intersect_triangle_with(&TriangleRay::new(ray), ray.t_max, p)
}

/// `intersect_triangle` with the ray's set-up done (`TriangleRay::new`).
#[inline]
pub fn intersect_triangle_with(tri: &TriangleRay, t_max: f32, p: [Vec3; 3]) -> Option<HitRecord> {
    let mut p0t = tri.perm(p[0] - tri.o);
    let mut p1t = tri.perm(p[1] - tri.o);
    let mut p2t = tri.perm(p[2] - tri.o);
    let (sx, sy, sz) = (tri.sx, tri.sy, tri.sz);
    p0t.x += sx * p0t.z;
    p0t.y += sy * p0t.z;
    p1t.x += sx * p1t.z;
    p1t.y += sy * p1t.z;
    p2t.x += sx * p2t.z;
    p2t.y += sy * p2t.z;

    let mut e0 = p1t.x * p2t.y - p1t.y * p2t.x;
    let mut e1 = p2t.x * p0t.y - p2t.y * p0t.x;
    let mut e2 = p0t.x * p1t.y - p0t.y * p1t.x;
    if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
        // Fall back to double precision on edges exactly through the ray.
        let f = |ax: f32, ay: f32, bx: f32, by: f32| {
            (ax as f64 * by as f64 - ay as f64 * bx as f64) as f32
        };
        e0 = f(p1t.x, p1t.y, p2t.x, p2t.y);
        e1 = f(p2t.x, p2t.y, p0t.x, p0t.y);
        e2 = f(p0t.x, p0t.y, p1t.x, p1t.y);
    }
    if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
        return None;
    }
    let det = e0 + e1 + e2;
    if det == 0.0 {
        return None;
    }
    p0t.z *= sz;
    p1t.z *= sz;
    p2t.z *= sz;
    let t_scaled = e0 * p0t.z + e1 * p1t.z + e2 * p2t.z;
    if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
        return None;
    }
    if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
        return None;
    }
    let inv_det = 1.0 / det;
    let b1 = e1 * inv_det;
    let b2 = e2 * inv_det;
    let t = t_scaled * inv_det;
    if !t.is_finite() {
        return None;
    }

    // Conservative bound on t's error: reject hits too close to be sure t > 0.
    let max_zt = Vec3::new(p0t.z, p1t.z, p2t.z).abs().max_element();
    let delta_z = gamma(3) * max_zt;
    let max_xt = Vec3::new(p0t.x, p1t.x, p2t.x).abs().max_element();
    let max_yt = Vec3::new(p0t.y, p1t.y, p2t.y).abs().max_element();
    let delta_x = gamma(5) * (max_xt + max_zt);
    let delta_y = gamma(5) * (max_yt + max_zt);
    let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
    let max_e = Vec3::new(e0, e1, e2).abs().max_element();
    let delta_t =
        3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
    if t <= delta_t {
        return None;
    }
    Some(HitRecord {
        t,
        b: Vec2::new(b1, b2),
    })
}

/// Ray–sphere intersection with the discriminant computed as in Ray Tracing Gems ch. 7,
/// which stays accurate for small spheres far from the ray origin.
#[inline]
pub fn intersect_sphere(ray: &Ray, center: Vec3, radius: f32) -> Option<HitRecord> {
    let f = ray.o - center;
    let a = ray.d.length_squared();
    let b_half = -f.dot(ray.d);
    let l = f + (b_half / a) * ray.d;
    let disc = a * (radius * radius - l.length_squared());
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let q = if b_half > 0.0 {
        b_half + sq
    } else {
        b_half - sq
    };
    let c = f.length_squared() - radius * radius;
    let (mut t0, mut t1) = (q / a, c / q);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    // Reject hits within the error of t (a ray leaving the surface).
    let eps = gamma(7) * (f.abs().max_element() + radius) / ray.d.length();
    let t = if t0 > eps {
        t0
    } else if t1 > eps {
        t1
    } else {
        return None;
    };
    if t >= ray.t_max || !t.is_finite() {
        return None;
    }
    Some(HitRecord { t, b: Vec2::ZERO })
}

/// A point on a surface with its frame and error bound.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub p: Vec3,
    /// Absolute error bound of `p`, per component.
    pub p_err: Vec3,
    /// Geometric normal, the shape's orientation (outward for spheres, right-handed winding for triangles).
    pub ng: Vec3,
    /// Shading normal, on the same side as `ng`.
    pub ns: Vec3,
}

impl SurfacePoint {
    /// A ray from this point in direction `w` that cannot re-hit this surface.
    pub fn spawn_ray(&self, w: Vec3) -> Ray {
        Ray::new(offset_ray_origin(self.p, self.p_err, self.ng, w), w)
    }

    /// A shadow ray from this point to `to`, which ends just short of `to`.
    pub fn spawn_ray_to(&self, to: &SurfacePoint) -> Ray {
        let o = offset_ray_origin(self.p, self.p_err, self.ng, to.p - self.p);
        let pt = offset_ray_origin(to.p, to.p_err, to.ng, o - to.p);
        // Both ends are already offset off their surfaces, so the ray may run (almost) all the way:
        // a relative shadow epsilon would skip occluders near the light at small scales.
        Ray {
            o,
            d: pt - o,
            t_max: 1.0 - 4.0 * f32::EPSILON,
        }
    }
}

/// Point and frame at a ray's hit.
pub fn surface_point(shape: &Shape, ray: &Ray, hit: &HitRecord) -> SurfacePoint {
    match *shape {
        Shape::Triangle { p, n } => {
            let (b1, b2) = (hit.b.x, hit.b.y);
            let b0 = 1.0 - b1 - b2;
            triangle_point(p, n, [b0, b1, b2], 7)
        }
        Shape::Sphere { center, radius } => {
            let ng = (ray.at(hit.t) - center).normalize();
            sphere_point(center, radius, ng)
        }
    }
}

pub fn triangle_point(
    p: [Vec3; 3],
    n: Option<[Vec3; 3]>,
    b: [f32; 3],
    err_ops: i32,
) -> SurfacePoint {
    let pos = b[0] * p[0] + b[1] * p[1] + b[2] * p[2];
    let p_err = gamma(err_ops) * ((b[0] * p[0]).abs() + (b[1] * p[1]).abs() + (b[2] * p[2]).abs());
    let ng = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
    let ns = match n {
        Some(n) => {
            let s = (b[0] * n[0] + b[1] * n[1] + b[2] * n[2]).normalize_or_zero();
            if s == Vec3::ZERO {
                ng
            } else if s.dot(ng) < 0.0 {
                -s
            } else {
                s
            }
        }
        None => ng,
    };
    SurfacePoint {
        p: pos,
        p_err,
        ng,
        ns,
    }
}

pub fn sphere_point(center: Vec3, radius: f32, ng: Vec3) -> SurfacePoint {
    // Reprojecting onto the surface bounds the error by a few ulps of |p|.
    let p = center + radius * ng;
    let p_err = gamma(5) * (center.abs() + (radius * ng).abs());
    SurfacePoint {
        p,
        p_err,
        ng,
        ns: ng,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_hit_and_miss() {
        let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let r = Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z);
        let h = intersect_triangle(&r, tri).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((h.b - Vec2::new(0.25, 0.25)).length() < 1e-6);
        let r = Ray::new(Vec3::new(0.75, 0.75, 1.0), -Vec3::Z);
        assert!(intersect_triangle(&r, tri).is_none());
    }

    #[test]
    fn shared_edge_is_watertight() {
        // Two triangles sharing the diagonal x = y; rays along the diagonal must hit one.
        let a = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)];
        let b = [Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        for i in 1..1000 {
            let s = i as f32 / 1000.0;
            let r = Ray::new(Vec3::new(s, s, 2.0), Vec3::new(0.0, 0.0, -1.0));
            assert!(
                intersect_triangle(&r, a).is_some() || intersect_triangle(&r, b).is_some(),
                "slipped at {s}"
            );
        }
    }

    #[test]
    fn sphere_hits_from_outside_and_inside() {
        let r = Ray::new(Vec3::new(0.0, 0.0, 5.0), -Vec3::Z);
        let h = intersect_sphere(&r, Vec3::ZERO, 1.0).unwrap();
        assert!((h.t - 4.0).abs() < 1e-5);
        let r = Ray::new(Vec3::ZERO, Vec3::X);
        let h = intersect_sphere(&r, Vec3::ZERO, 1.0).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        // Tiny sphere far away.
        let r = Ray::new(Vec3::new(0.0, 0.0, 1e4), -Vec3::Z);
        let h = intersect_sphere(&r, Vec3::ZERO, 1e-3).unwrap();
        assert!((h.t - (1e4 - 1e-3)).abs() < 1e-2);
    }
}
