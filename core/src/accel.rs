//! The scene's one acceleration structure: an obvhs BVH2 (PLOC build with
//! reinsertion) over triangles and analytic spheres. Primitives are reordered
//! once by the builder's index mapping so leaves index the primitive array directly.
//!
//! Not obvhs's CWBVH: its node test clamps the entry distance to an absolute
//! 1e-4, which culls geometry closer than that along a ray — photons escaped
//! through the corners of a scene scaled by 1e-4 (tests/hard_cases.rs). The
//! BVH2's slab test has no absolute epsilon. docs/PERFORMANCE.md has both speeds.

use crate::geometry::{HitRecord, Primitive, Ray};
use glam::Vec3A;
use obvhs::{aabb::Aabb, bvh2::Bvh2, Boundable, BvhBuildParams};
use std::time::Duration;

struct PrimBounds(Aabb);

impl Boundable for PrimBounds {
    fn aabb(&self) -> Aabb {
        self.0
    }
}

pub struct Bvh {
    bvh: Option<Bvh2>,
    /// Primitives in BVH leaf order.
    pub prims: Vec<Primitive>,
}

#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub prim: u32,
    pub rec: HitRecord,
}

impl Bvh {
    pub fn build(prims: Vec<Primitive>) -> Bvh {
        if prims.is_empty() {
            return Bvh { bvh: None, prims };
        }
        let bounds: Vec<PrimBounds> = prims
            .iter()
            .map(|p| {
                let (lo, hi) = p.shape.bounds();
                // Pad by a few ulps of the coordinates so the unpadded slab test stays conservative.
                let pad = (lo.abs().max(hi.abs()) + (hi - lo)) * (4.0 * f32::EPSILON);
                PrimBounds(Aabb::new(Vec3A::from(lo - pad), Vec3A::from(hi + pad)))
            })
            .collect();
        let mut t = Duration::default();
        let bvh = obvhs::bvh2::builder::build_bvh2(&bounds, BvhBuildParams::medium_build(), &mut t);
        let reordered: Vec<Primitive> = bvh
            .primitive_indices
            .iter()
            .map(|&i| prims[i as usize])
            .collect();
        Bvh {
            bvh: Some(bvh),
            prims: reordered,
        }
    }

    /// The ray with a unit direction (t rescaled) and its direction's length. obvhs clamps
    /// direction components below f32::EPSILON when inverting them, which loses hits for the
    /// short unnormalised shadow rays of small scenes; unit directions keep that clamp harmless.
    fn unit(ray: &Ray) -> Option<(Ray, f32)> {
        let len = ray.d.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        Some((
            Ray {
                o: ray.o,
                d: ray.d / len,
                t_max: ray.t_max * len,
            },
            len,
        ))
    }

    fn obvhs_ray(ray: &Ray) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(Vec3A::from(ray.o), Vec3A::from(ray.d), 0.0, ray.t_max)
    }

    /// Closest hit along the ray, if any; `rec.t` is in the caller's ray parameter.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let (unit, len) = Self::unit(ray)?;
        let mut best: Option<Hit> = None;
        let mut hit = obvhs::ray::RayHit::none();
        let prims = &self.prims;
        bvh.ray_traverse(Self::obvhs_ray(&unit), &mut hit, |r, id| {
            let local = Ray {
                t_max: r.tmax,
                ..unit
            };
            match prims[id].shape.intersect(&local) {
                Some(rec) if rec.t < r.tmax => {
                    best = Some(Hit {
                        prim: id as u32,
                        rec,
                    });
                    rec.t
                }
                _ => f32::INFINITY,
            }
        });
        best.map(|mut h| {
            h.rec.t /= len;
            h
        })
    }

    /// True when something blocks the ray before `ray.t_max`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let Some((unit, _)) = Self::unit(ray) else {
            return false;
        };
        let prims = &self.prims;
        !bvh.ray_traverse_miss(Self::obvhs_ray(&unit), |_, id| {
            match prims[id].shape.intersect(&unit) {
                Some(rec) => rec.t,
                None => f32::INFINITY,
            }
        })
    }
}
