//! The scene's one acceleration structure: an obvhs CWBVH (8-wide compressed BVH)
//! over triangles and analytic spheres. Primitives are reordered once by the
//! builder's index mapping so leaves index the primitive array directly.

use crate::geometry::{HitRecord, Primitive, Ray};
use glam::Vec3A;
use obvhs::{aabb::Aabb, cwbvh::CwBvh, Boundable, BvhBuildParams};
use std::time::Duration;

struct PrimBounds(Aabb);

impl Boundable for PrimBounds {
    fn aabb(&self) -> Aabb {
        self.0
    }
}

pub struct Bvh {
    bvh: Option<CwBvh>,
    /// Primitives in BVH leaf order.
    pub prims: Vec<Primitive>,
    /// For each reordered primitive, its index in the input order.
    pub original_index: Vec<u32>,
}

#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub prim: u32,
    pub rec: HitRecord,
}

impl Bvh {
    pub fn build(prims: Vec<Primitive>) -> Bvh {
        if prims.is_empty() {
            return Bvh {
                bvh: None,
                prims,
                original_index: Vec::new(),
            };
        }
        let bounds: Vec<PrimBounds> = prims
            .iter()
            .map(|p| {
                let (lo, hi) = p.shape.bounds();
                PrimBounds(Aabb::new(Vec3A::from(lo), Vec3A::from(hi)))
            })
            .collect();
        let mut t = Duration::default();
        let bvh =
            obvhs::cwbvh::builder::build_cwbvh(&bounds, BvhBuildParams::medium_build(), &mut t);
        let reordered: Vec<Primitive> = bvh
            .primitive_indices
            .iter()
            .map(|&i| prims[i as usize])
            .collect();
        let original_index = bvh.primitive_indices.clone();
        Bvh {
            bvh: Some(bvh),
            prims: reordered,
            original_index,
        }
    }

    fn obvhs_ray(ray: &Ray) -> obvhs::ray::Ray {
        obvhs::ray::Ray::new(Vec3A::from(ray.o), Vec3A::from(ray.d), 0.0, ray.t_max)
    }

    /// Closest hit along the ray, if any.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let bvh = self.bvh.as_ref()?;
        let mut best: Option<Hit> = None;
        let mut hit = obvhs::ray::RayHit::none();
        let prims = &self.prims;
        bvh.ray_traverse(Self::obvhs_ray(ray), &mut hit, |r, id| {
            let local = Ray {
                o: ray.o,
                d: ray.d,
                t_max: r.tmax,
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
        best
    }

    /// True when something blocks the ray before `ray.t_max`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let Some(bvh) = self.bvh.as_ref() else {
            return false;
        };
        let prims = &self.prims;
        !bvh.ray_traverse_miss(Self::obvhs_ray(ray), |_, id| {
            match prims[id].shape.intersect(ray) {
                Some(rec) => rec.t,
                None => f32::INFINITY,
            }
        })
    }
}
