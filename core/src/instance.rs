//! Instancing: groups of primitives built once in their own space, each group's `Bvh` shared
//! by every instance that places it (Mitsuba's `shapegroup` + `instance`). The instances are
//! the leaves of a second BVH over their render-space boxes; a ray that reaches one is carried
//! into the group's space by the instance's inverse transform (its direction not
//! renormalised, so t means the same on both sides) and traced through the group's tree.
//!
//! A hit is reported as (instance, primitive of the group). Everything after the hit — the
//! surface point and its error bounds, texture coordinates, normal maps, tangents — works on
//! the primitive moved to render space (`world_primitive`): barycentric interpolation
//! commutes with affine maps, so the point is the same, and its error bound is computed from
//! the render-space vertices as for any other triangle.

use crate::accel::{Bvh, Hit, Tree, TreeKind};
use crate::geometry::{HitRecord, Primitive, Ray, Shape};
use glam::{Affine3A, Mat3, Vec3};

/// One placement of a group.
#[derive(Clone, Copy, Debug)]
pub struct Instance {
    pub group: u32,
    /// Group space → render space, and back.
    pub to_world: Affine3A,
    pub to_local: Affine3A,
}

/// The scene's instances (in the tree's leaf order) and the groups they place.
#[derive(Default)]
pub struct Instances {
    tree: Option<Tree>,
    pub groups: Vec<Bvh>,
    pub list: Vec<Instance>,
    /// The box around every instance, in render space (None without instances).
    bounds: Option<(Vec3, Vec3)>,
}

impl Instance {
    /// The render-space box of a group-space box: its eight corners moved.
    fn bounds(&self, (lo, hi): (Vec3, Vec3)) -> (Vec3, Vec3) {
        (0..8).fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(a, b), k| {
                let c = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                let w = self.to_world.transform_point3(c);
                (a.min(w), b.max(w))
            },
        )
    }

    /// The ray in the group's space, with the same parameter.
    fn local_ray(&self, unit: &Ray, t_max: f32) -> Ray {
        Ray {
            o: self.to_local.transform_point3(unit.o),
            d: self.to_local.transform_vector3(unit.d),
            t_max,
        }
    }
}

/// The group's candidate filter for instance `k`: `accept` with t in the caller's ray
/// parameter (the group sees the unit ray, whose direction the caller's had length `len`).
fn in_ray(
    accept: &impl Fn(u32, u32, &HitRecord) -> bool,
    k: usize,
    len: f32,
) -> impl Fn(u32, &HitRecord) -> bool + '_ {
    move |id, rec| {
        let seen = HitRecord {
            t: rec.t / len,
            ..*rec
        };
        accept(k as u32, id, &seen)
    }
}

impl Instances {
    /// The instances' tree over their render-space boxes (instances of empty groups dropped).
    pub fn build(groups: Vec<Bvh>, list: Vec<Instance>) -> Instances {
        // Each group's box once, however many instances place it.
        let group_bounds: Vec<_> = groups.iter().map(Bvh::bounds).collect();
        let (list, boxes): (Vec<Instance>, Vec<_>) = list
            .into_iter()
            .filter_map(|i| Some((i, i.bounds(group_bounds[i.group as usize]?))))
            .unzip();
        let bounds = boxes
            .iter()
            .copied()
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)));
        if list.is_empty() {
            return Instances {
                tree: None,
                groups,
                list,
                bounds,
            };
        }
        let (tree, order) = Tree::build(&boxes, TreeKind::Bvh2);
        let list = order.iter().map(|&k| list[k as usize]).collect();
        Instances {
            tree: Some(tree),
            groups,
            list,
            bounds,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// The render-space box of every instance; None without instances.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        self.bounds
    }

    /// Whether instance `k` mirrors its group (a negative determinant). Its triangles'
    /// geometric normals, crossed from the moved vertices, then face the other way than the
    /// group's: the caller turns them back, as Mitsuba's instances transform normals by the
    /// inverse transpose and keep each face's front.
    pub fn mirrors(&self, k: u32) -> bool {
        self.list[k as usize].to_world.matrix3.determinant() < 0.0
    }

    /// The render-space area of every instance's primitives.
    pub fn area(&self) -> f32 {
        let mut area = 0.0;
        for (k, inst) in self.list.iter().enumerate() {
            for prim in 0..self.groups[inst.group as usize].prims.len() {
                area += self.world_primitive(k as u32, prim as u32).shape.area();
            }
        }
        area
    }

    /// Closest hit in any instance (see `Bvh::intersect_filtered`; `accept` also sees the
    /// instance).
    pub fn intersect_filtered(
        &self,
        ray: &Ray,
        accept: impl Fn(u32, u32, &HitRecord) -> bool,
    ) -> Option<Hit> {
        let tree = self.tree.as_ref()?;
        let (unit, len) = Bvh::unit(ray)?;
        let mut best: Option<Hit> = None;
        tree.closest(&unit, |k, t_max| {
            let inst = &self.list[k];
            let group = &self.groups[inst.group as usize];
            let local = inst.local_ray(&unit, t_max);
            let h = group.intersect_filtered(&local, in_ray(&accept, k, len))?;
            best = Some(Hit {
                instance: k as u32,
                ..h
            });
            Some(h.rec.t)
        });
        best.map(|mut h| {
            h.rec.t /= len;
            h
        })
    }

    /// Whether any instance blocks the ray (see `Bvh::occluded_filtered`).
    pub fn occluded_filtered(
        &self,
        ray: &Ray,
        accept: impl Fn(u32, u32, &HitRecord) -> bool,
    ) -> bool {
        let Some(tree) = self.tree.as_ref() else {
            return false;
        };
        let Some((unit, len)) = Bvh::unit(ray) else {
            return false;
        };
        tree.any(&unit, |k| {
            let inst = &self.list[k];
            let group = &self.groups[inst.group as usize];
            let local = inst.local_ray(&unit, unit.t_max);
            group
                .occluded_filtered(&local, in_ray(&accept, k, len))
                .then_some(0.0)
        })
    }

    /// Primitive `prim` of instance `k`'s group, moved to render space: vertices by the
    /// transform, shading normals by its inverse transpose, a sphere's centre and radius (the
    /// builder admits spheres only under similarity transforms).
    pub fn world_primitive(&self, k: u32, prim: u32) -> Primitive {
        let inst = &self.list[k as usize];
        let mut p = self.groups[inst.group as usize].prims[prim as usize];
        let m = inst.to_world;
        p.shape = match p.shape {
            Shape::Triangle { p: v, n } => {
                let normal = Mat3::from(inst.to_local.matrix3).transpose();
                Shape::Triangle {
                    p: v.map(|x| m.transform_point3(x)),
                    n: n.map(|n| n.map(|x| (normal * x).normalize_or(x))),
                }
            }
            Shape::Sphere { center, radius } => Shape::Sphere {
                center: m.transform_point3(center),
                radius: radius * m.matrix3.determinant().abs().cbrt(),
            },
        };
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Domain, Rng};
    use glam::Quat;

    /// Closest hits and occlusion through three instances (rotated, stretched, mirrored) of
    /// groups of random triangles (and a sphere, where the transform is a similarity), against every moved primitive tested by
    /// brute force.
    #[test]
    fn instanced_hits_match_brute_force_over_moved_primitives() {
        let mut rng = Rng::new(7, Domain::Test, 0, 0);
        let mut v = |s: f32| (Vec3::new(rng.f32(), rng.f32(), rng.f32()) - 0.5) * s;
        let mut prims: Vec<Primitive> = (0..60)
            .map(|i| {
                let c = v(2.0);
                Primitive {
                    shape: Shape::Triangle {
                        p: [c + v(0.6), c + v(0.6), c + v(0.6)],
                        n: None,
                    },
                    object: i,
                    uv: crate::geometry::NO_UV,
                }
            })
            .collect();
        let triangles = prims.clone();
        prims.push(Primitive {
            shape: Shape::Sphere {
                center: Vec3::new(0.2, 0.1, -0.3),
                radius: 0.4,
            },
            object: 60,
            uv: crate::geometry::NO_UV,
        });
        let place = |m: Affine3A| Instance {
            // A sphere is placed by similarities only (the builder's rule).
            group: u32::from((m.matrix3.x_axis.length() - m.matrix3.y_axis.length()).abs() > 1e-3),
            to_world: m,
            to_local: m.inverse(),
        };
        let list = vec![
            place(Affine3A::from_rotation_translation(
                Quat::from_rotation_y(0.7),
                Vec3::new(-2.0, 0.0, 0.0),
            )),
            place(Affine3A::from_scale_rotation_translation(
                Vec3::new(1.5, 0.5, 1.0),
                Quat::IDENTITY,
                Vec3::new(1.5, 0.3, 0.5),
            )),
            place(Affine3A::from_scale_rotation_translation(
                Vec3::new(-0.8, 0.8, 0.8),
                Quat::from_rotation_x(0.3),
                Vec3::new(0.0, 1.8, -0.5),
            )),
        ];
        let inst = Instances::build(vec![Bvh::build(prims), Bvh::build(triangles)], list);
        let moved: Vec<(u32, u32, Primitive)> = (0..3u32)
            .flat_map(|k| {
                let n = inst.groups[inst.list[k as usize].group as usize]
                    .prims
                    .len() as u32;
                (0..n).map(move |id| (k, id))
            })
            .map(|(k, id)| (k, id, inst.world_primitive(k, id)))
            .collect();
        let (mut hits, mut rng) = (0, Rng::new(8, Domain::Test, 0, 0));
        for _ in 0..3000 {
            let o = (Vec3::new(rng.f32(), rng.f32(), rng.f32()) - 0.5) * 8.0;
            let target = (Vec3::new(rng.f32(), rng.f32(), rng.f32()) - 0.5) * 3.0;
            let ray = Ray {
                o,
                d: (target - o) * (0.5 + rng.f32()),
                t_max: f32::INFINITY,
            };
            let brute = moved
                .iter()
                .filter_map(|(k, id, p)| p.shape.intersect(&ray).map(|r| (*k, *id, r.t)))
                .min_by(|a, b| a.2.total_cmp(&b.2));
            let got = inst.intersect_filtered(&ray, |_, _, _| true);
            match (got, brute) {
                (None, None) => {}
                (Some(h), Some((k, id, t))) => {
                    hits += 1;
                    // Ties between triangles of one instance within rounding may pick either.
                    assert!(
                        (h.rec.t - t).abs() <= 1e-4 * t.max(1.0),
                        "t {} vs {t} (instance {}/{k}, prim {}/{id})",
                        h.rec.t,
                        h.instance,
                        h.prim
                    );
                    let short = Ray {
                        t_max: t * 0.999,
                        ..ray
                    };
                    assert!(!inst.occluded_filtered(&short, |_, _, _| true));
                    let long = Ray {
                        t_max: t * 1.001,
                        ..ray
                    };
                    assert!(inst.occluded_filtered(&long, |_, _, _| true));
                }
                (g, b) => panic!("instanced {g:?} vs brute force {b:?}"),
            }
        }
        assert!(hits > 500, "only {hits} of 3000 rays hit");
    }
}
