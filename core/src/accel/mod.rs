//! The scene's one acceleration structure over triangles and analytic spheres, from obvhs's
//! PLOC build with reinsertion: a BVH2 for small scenes, where it is 4× faster, and the
//! compressed wide BVH (CWBVH: 8-wide nodes with quantised child boxes) from
//! [`CWBVH_FROM`] primitives on, where it is 2.2× faster (docs/PERFORMANCE.md). Primitives are
//! reordered once by the builder's index mapping so leaves index the primitive array directly.
//! The BVH2 is traversed as 4-wide nodes ([`bvh4`]) with its leaves' triangles in packs of eight
//! ([`tri8`]); the CWBVH and the instances' tree by obvhs's own traversal.
//!
//! obvhs's CWBVH node test clamps a child's entry distance to an absolute 1e-4, which culls
//! geometry closer than that along a ray (photons escaped through the corners of a scene
//! scaled by 1e-4, tests/hard_cases.rs). The traversal here hands obvhs rays whose parameter
//! is scaled by 2^40: the node test's arithmetic is the same up to that exact power-of-two
//! factor, so the clamp acts at 1e-4 · 2^-40 ≈ 9e-17 of a unit direction, below the f32
//! spacing of any coordinate ≥ 1e-9. Primitive tests run on the unscaled ray.

mod bvh4;
mod tri8;

use crate::geometry::{intersect_triangle_with, HitRecord, Primitive, Ray, Shape, TriangleRay};
use bvh4::{BoxRay, Bvh4};
use glam::{Vec3, Vec3A};
use obvhs::{aabb::Aabb, bvh2::Bvh2, cwbvh::CwBvh, Boundable, BvhBuildParams};
use std::time::Duration;
use tri8::Tri8;

struct PrimBounds(Aabb);

impl Boundable for PrimBounds {
    fn aabb(&self) -> Aabb {
        self.0
    }
}

/// 2^40: obvhs's ray parameter per unit of ours.
const T_SCALE: f32 = (1u64 << 40) as f32;

/// Most primitives in a BVH2 leaf (one pack of eight triangles).
const BVH2_LEAF: u32 = 8;

/// Scenes with at least this many primitives get the CWBVH.
pub const CWBVH_FROM: usize = 100_000;

/// Which tree a [`Bvh`] holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TreeKind {
    Bvh2,
    Cwbvh,
}

/// A tree over boxes whose leaves index the caller's array (primitives, or instances).
pub(crate) enum Tree {
    Bvh2(Bvh2),
    Cwbvh(CwBvh),
}

impl Tree {
    /// A tree over `bounds` (padded as `build_kind` pads them) and the leaf order it chose.
    pub(crate) fn build(bounds: &[(glam::Vec3, glam::Vec3)], kind: TreeKind) -> (Tree, Vec<u32>) {
        let bounds: Vec<PrimBounds> = bounds
            .iter()
            .map(|&(lo, hi)| {
                let pad = (lo.abs().max(hi.abs()) + (hi - lo)) * (4.0 * f32::EPSILON);
                PrimBounds(Aabb::new(Vec3A::from(lo - pad), Vec3A::from(hi + pad)))
            })
            .collect();
        let mut t = Duration::default();
        let params = BvhBuildParams::medium_build();
        match kind {
            TreeKind::Bvh2 => {
                // Leaves of up to 8, tested as one pack of triangles (`tri8`): with one
                // triangle at a time, leaves of 2 were faster (docs/PERFORMANCE.md).
                let params = BvhBuildParams {
                    max_prims_per_leaf: BVH2_LEAF,
                    ..params
                };
                let b = obvhs::bvh2::builder::build_bvh2(&bounds, params, &mut t);
                let order = b.primitive_indices.clone();
                (Tree::Bvh2(b), order)
            }
            TreeKind::Cwbvh => {
                let b = obvhs::cwbvh::builder::build_cwbvh(&bounds, params, &mut t);
                let order = b.primitive_indices.clone();
                (Tree::Cwbvh(b), order)
            }
        }
    }

    fn scale(&self) -> f32 {
        match self {
            Tree::Bvh2(_) => 1.0,
            Tree::Cwbvh(_) => T_SCALE,
        }
    }

    /// Closest-hit traversal of a unit-direction ray: `leaf(id, t_max)` tests leaf `id`
    /// against the ray cut at `t_max` (our parameter) and returns the hit's t, if any.
    pub(crate) fn closest(&self, unit: &Ray, mut leaf: impl FnMut(usize, f32) -> Option<f32>) {
        let scale = self.scale();
        let mut hit = obvhs::ray::RayHit::none();
        let test = |r: &obvhs::ray::Ray, id: usize| {
            leaf(id, r.tmax / scale).map_or(f32::INFINITY, |t| t * scale)
        };
        let ray = Bvh::obvhs_ray(unit, scale);
        match self {
            Tree::Bvh2(b) => b.ray_traverse(ray, &mut hit, test),
            Tree::Cwbvh(b) => b.ray_traverse(ray, &mut hit, test),
        };
    }

    /// Any-hit traversal: true as soon as `leaf(id)` returns a hit's t.
    pub(crate) fn any(&self, unit: &Ray, mut leaf: impl FnMut(usize) -> Option<f32>) -> bool {
        let scale = self.scale();
        let test = |_: &obvhs::ray::Ray, id: usize| leaf(id).map_or(f32::INFINITY, |t| t * scale);
        let ray = Bvh::obvhs_ray(unit, scale);
        !match self {
            Tree::Bvh2(b) => b.ray_traverse_miss(ray, test),
            Tree::Cwbvh(b) => b.ray_traverse_miss(ray, test),
        }
    }
}

/// A BVH2's leaves as packs of eight triangles ([`Tri8`]) and the rest (spheres).
#[derive(Default)]
struct Leaves {
    /// By a leaf's first primitive: where its packs and its other primitives are.
    entry: Vec<LeafEntry>,
    packs: Vec<Tri8>,
    others: Vec<u32>,
}

#[derive(Clone, Copy, Default)]
struct LeafEntry {
    packs: u32,
    others: u32,
    n_packs: u16,
    n_others: u16,
}

impl Leaves {
    fn build(tree: &Tree, prims: &[Primitive]) -> Option<Leaves> {
        let Tree::Bvh2(b) = tree else {
            return None;
        };
        let mut l = Leaves {
            entry: vec![LeafEntry::default(); prims.len()],
            ..Default::default()
        };
        for node in b.nodes.iter().filter(|n| n.is_leaf()) {
            let first = node.first_index as usize;
            let range = first..first + node.prim_count as usize;
            let mut tris = Vec::new();
            let others = l.others.len();
            for id in range {
                match prims[id].shape {
                    Shape::Triangle { p, .. } => tris.push((p, id as u32)),
                    Shape::Sphere { .. } => l.others.push(id as u32),
                }
            }
            let packs = l.packs.len();
            l.packs.extend(tris.chunks(tri8::LANES).map(Tri8::new));
            l.entry[first] = LeafEntry {
                packs: packs as u32,
                others: others as u32,
                n_packs: (l.packs.len() - packs) as u16,
                n_others: (l.others.len() - others) as u16,
            };
        }
        Some(l)
    }

    fn of(&self, first: usize) -> (&[Tri8], &[u32]) {
        let e = self.entry[first];
        (
            &self.packs[e.packs as usize..e.packs as usize + e.n_packs as usize],
            &self.others[e.others as usize..e.others as usize + e.n_others as usize],
        )
    }
}

/// A BVH over primitives (in BVH leaf order).
pub struct Bvh {
    bvh: Option<Tree>,
    /// Primitives in BVH leaf order.
    pub prims: Vec<Primitive>,
    /// The BVH2 collapsed to 4-wide nodes and its leaves in packs, for tests of four boxes
    /// and eight triangles at once; None for a CWBVH, or a BVH2 too deep to collapse.
    wide: Option<(Bvh4, Leaves)>,
    /// The CWBVH's primitives as bare vertices in leaf order (36 bytes; a `Primitive` is 88),
    /// so that its leaf tests, one primitive at a time, read less memory; a sphere's slot is
    /// [`NOT_A_TRIANGLE`]. Empty for a BVH2.
    vertices: Vec<[Vec3; 3]>,
}

/// `Bvh::vertices` of a primitive that is no triangle.
const NOT_A_TRIANGLE: [Vec3; 3] = [Vec3::NAN; 3];

/// `Hit::instance` of a hit on the scene's own primitives.
pub const NO_INSTANCE: u32 = u32::MAX;

/// A ray's closest hit: the primitive (of `Bvh::prims`, or of the instance's group), and the
/// instance it was found in (`NO_INSTANCE` for none).
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub instance: u32,
    pub prim: u32,
    pub rec: HitRecord,
}

impl Bvh {
    /// Builds the tree that suits the primitive count (see [`CWBVH_FROM`]).
    pub fn build(prims: Vec<Primitive>) -> Bvh {
        let kind = if prims.len() >= CWBVH_FROM {
            TreeKind::Cwbvh
        } else {
            TreeKind::Bvh2
        };
        Self::build_kind(prims, kind)
    }

    /// Builds the given tree kind; primitive boxes are padded by a few ulps so that a ray
    /// grazing a box face is not culled by the box test's rounding.
    pub fn build_kind(prims: Vec<Primitive>, kind: TreeKind) -> Bvh {
        if prims.is_empty() {
            return Bvh {
                bvh: None,
                prims,
                wide: None,
                vertices: Vec::new(),
            };
        }
        let bounds: Vec<_> = prims.iter().map(|p| p.shape.bounds()).collect();
        let (tree, order) = Tree::build(&bounds, kind);
        let reordered: Vec<Primitive> = order.iter().map(|&i| prims[i as usize]).collect();
        let vertices = match tree {
            Tree::Cwbvh(_) => reordered
                .iter()
                .map(|p| match p.shape {
                    Shape::Triangle { p, .. } => p,
                    Shape::Sphere { .. } => NOT_A_TRIANGLE,
                })
                .collect(),
            Tree::Bvh2(_) => Vec::new(),
        };
        let wide = match &tree {
            Tree::Bvh2(b) => Bvh4::from_bvh2(b).zip(Leaves::build(&tree, &reordered)),
            Tree::Cwbvh(_) => None,
        };
        Bvh {
            wide,
            bvh: Some(tree),
            prims: reordered,
            vertices,
        }
    }

    /// The box around every primitive; None when there are none.
    pub fn bounds(&self) -> Option<(glam::Vec3, glam::Vec3)> {
        self.prims
            .iter()
            .map(|p| p.shape.bounds())
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
    }

    /// The ray with a unit direction (t_max rescaled) and the original direction's length.
    pub(crate) fn unit(ray: &Ray) -> Option<(Ray, f32)> {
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

    /// An obvhs ray whose parameter is ours times `scale`.
    fn obvhs_ray(ray: &Ray, scale: f32) -> obvhs::ray::Ray {
        let mut r = obvhs::ray::Ray::new(Vec3A::from(ray.o), Vec3A::from(ray.d), 0.0, ray.t_max);
        r.inv_direction *= scale;
        r.tmax = ray.t_max * scale;
        r
    }

    /// Primitive `id` against the unit ray cut at `t_max`: from the bare vertices where the
    /// CWBVH keeps them, else from the primitive.
    #[inline]
    fn test_one(&self, id: usize, unit: &Ray, tri: &TriangleRay, t_max: f32) -> Option<HitRecord> {
        match self.vertices.get(id) {
            Some(p) if !p[0].x.is_nan() => intersect_triangle_with(tri, t_max, *p),
            _ => self.prims[id]
                .shape
                .intersect_with(&Ray { t_max, ..*unit }, tri),
        }
    }

    /// Closest hit along the ray within `ray.t_max` (t in the ray's own parameter).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.intersect_filtered(ray, |_, _| true)
    }

    /// Closest hit among the candidates `accept` keeps (it sees the primitive index and the
    /// record with t in the ray's own parameter): alpha-cutout surfaces are filtered here.
    pub fn intersect_filtered(
        &self,
        ray: &Ray,
        accept: impl Fn(u32, &HitRecord) -> bool,
    ) -> Option<Hit> {
        let tree = self.bvh.as_ref()?;
        let (unit, len) = Self::unit(ray)?;
        let mut best: Option<Hit> = None;
        let tri = TriangleRay::new(&unit);
        // A candidate `rec` on primitive `id`, kept if closer than `t_max` and accepted.
        let mut take = |id: usize, rec: HitRecord, t_max: f32| {
            let seen = HitRecord {
                t: rec.t / len,
                ..rec
            };
            (rec.t < t_max && accept(id as u32, &seen)).then(|| {
                best = Some(Hit {
                    instance: NO_INSTANCE,
                    prim: id as u32,
                    rec,
                });
                rec.t
            })
        };
        let scalar = |id: usize, t_max: f32| self.test_one(id, &unit, &tri, t_max);
        if let Some((wide, leaves)) = &self.wide {
            wide.closest(&BoxRay::new(unit.o, unit.d), unit.t_max, |first, t_max| {
                let (packs, others) = leaves.of(first);
                let mut t_best = t_max;
                let mut found = None;
                for pack in packs {
                    let h = pack.intersect(&tri, t_best);
                    for (id, rec) in h.candidates(pack) {
                        let rec = rec.or_else(|| scalar(id, t_best));
                        if let Some(t) = rec.and_then(|rec| take(id, rec, t_best)) {
                            t_best = t;
                            found = Some(t);
                        }
                    }
                }
                for &id in others {
                    if let Some(t) =
                        scalar(id as usize, t_best).and_then(|r| take(id as usize, r, t_best))
                    {
                        t_best = t;
                        found = Some(t);
                    }
                }
                found
            });
        } else {
            tree.closest(&unit, |id, t_max| {
                scalar(id, t_max).and_then(|rec| take(id, rec, t_max))
            });
        }
        best.map(|mut h| {
            h.rec.t /= len;
            h
        })
    }

    /// Whether anything blocks the ray before `ray.t_max`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.occluded_filtered(ray, |_, _| true)
    }

    /// `occluded` counting only the candidates `accept` keeps.
    pub fn occluded_filtered(&self, ray: &Ray, accept: impl Fn(u32, &HitRecord) -> bool) -> bool {
        let Some(tree) = self.bvh.as_ref() else {
            return false;
        };
        let Some((unit, len)) = Self::unit(ray) else {
            return false;
        };
        let tri = TriangleRay::new(&unit);
        let blocks = |id: usize, rec: Option<HitRecord>| {
            rec.is_some_and(|rec| {
                accept(
                    id as u32,
                    &HitRecord {
                        t: rec.t / len,
                        ..rec
                    },
                )
            })
        };
        let scalar = |id: usize| self.test_one(id, &unit, &tri, unit.t_max);
        if let Some((wide, leaves)) = &self.wide {
            return wide.any(&BoxRay::new(unit.o, unit.d), unit.t_max, |first| {
                let (packs, others) = leaves.of(first);
                packs.iter().any(|pack| {
                    let h = pack.intersect(&tri, unit.t_max);
                    let blocked = h
                        .candidates(pack)
                        .any(|(id, rec)| blocks(id, rec.or_else(|| scalar(id))));
                    blocked
                }) || others
                    .iter()
                    .any(|&id| blocks(id as usize, scalar(id as usize)))
            });
        }
        tree.any(&unit, |id| {
            let rec = scalar(id)?;
            blocks(id, Some(rec)).then_some(rec.t)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;
    use crate::rng::{Domain, Rng};

    /// A closed box of 12 triangles and a few spheres, at `scale`.
    fn room(scale: f32) -> Vec<Primitive> {
        let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * scale;
        let quads = [
            [
                c(-1., -1., -1.),
                c(1., -1., -1.),
                c(1., -1., 1.),
                c(-1., -1., 1.),
            ],
            [
                c(-1., 1., -1.),
                c(-1., 1., 1.),
                c(1., 1., 1.),
                c(1., 1., -1.),
            ],
            [
                c(-1., -1., -1.),
                c(-1., 1., -1.),
                c(1., 1., -1.),
                c(1., -1., -1.),
            ],
            [
                c(-1., -1., 1.),
                c(1., -1., 1.),
                c(1., 1., 1.),
                c(-1., 1., 1.),
            ],
            [
                c(-1., -1., -1.),
                c(-1., -1., 1.),
                c(-1., 1., 1.),
                c(-1., 1., -1.),
            ],
            [
                c(1., -1., -1.),
                c(1., 1., -1.),
                c(1., 1., 1.),
                c(1., -1., 1.),
            ],
        ];
        let mut out = Vec::new();
        for (i, q) in quads.iter().enumerate() {
            for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
                out.push(Primitive {
                    shape: Shape::Triangle { p: t, n: None },
                    object: i as u32,
                    uv: crate::geometry::NO_UV,
                });
            }
        }
        for (k, s) in [(-0.5f32, 0.3f32), (0.4, 0.2), (0.0, 0.05)]
            .iter()
            .enumerate()
        {
            out.push(Primitive {
                shape: Shape::Sphere {
                    center: c(s.0, -1.0 + s.1, 0.2 * k as f32),
                    radius: s.1 * scale,
                },
                object: 6 + k as u32,
                uv: crate::geometry::NO_UV,
            });
        }
        out
    }

    fn brute(prims: &[Primitive], ray: &Ray) -> Option<f32> {
        prims
            .iter()
            .filter_map(|p| p.shape.intersect(ray).map(|r| r.t))
            .filter(|&t| t < ray.t_max)
            .min_by(f32::total_cmp)
    }

    /// A tree of one leaf (the 4-wide root holds it in one lane, the other three empty):
    /// rays at the triangle hit it, rays beside it or pointing away miss.
    #[test]
    fn a_single_triangle_is_hit_and_missed_as_it_should() {
        let tri = Primitive {
            shape: Shape::Triangle {
                p: [Vec3::ZERO, Vec3::X, Vec3::Y],
                n: None,
            },
            object: 0,
            uv: crate::geometry::NO_UV,
        };
        let bvh = Bvh::build_kind(vec![tri], TreeKind::Bvh2);
        assert!(bvh.wide.is_some());
        let at = |x: f32, y: f32, dz: f32| Ray::new(Vec3::new(x, y, 1.0), Vec3::new(0.0, 0.0, dz));
        let hit = bvh.intersect(&at(0.25, 0.25, -1.0)).map(|h| h.rec.t);
        assert!(hit.is_some_and(|t| (t - 1.0).abs() < 1e-6), "{hit:?}");
        assert!(bvh.occluded(&at(0.25, 0.25, -1.0)));
        for ray in [
            at(0.75, 0.75, -1.0),
            at(0.25, 0.25, 1.0),
            at(-0.1, 0.5, -1.0),
        ] {
            assert!(bvh.intersect(&ray).is_none(), "{ray:?}");
            assert!(!bvh.occluded(&ray), "{ray:?}");
        }
        let mut short = at(0.25, 0.25, -1.0);
        short.t_max = 0.5;
        assert!(bvh.intersect(&short).is_none() && !bvh.occluded(&short));
    }

    /// Both trees give the brute-force closest hit and occlusion, at scale 1 and at 1e-4 where
    /// obvhs's own CWBVH node test (absolute 1e-4 entry clamp) loses hits near the origin of
    /// rays that start on a wall.
    #[test]
    fn both_trees_match_brute_force_at_any_scale() {
        for scale in [1.0f32, 1e-4, 1e4] {
            let prims = room(scale);
            for kind in [TreeKind::Bvh2, TreeKind::Cwbvh] {
                let bvh = Bvh::build_kind(prims.clone(), kind);
                let mut rng = Rng::new(3, Domain::Test, 0, 0);
                let mut n_hits = 0;
                for i in 0..4000 {
                    // From inside the room, or from a point on the floor (a bounce ray).
                    let o = if i % 2 == 0 {
                        (Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 1.8 - 0.9) * scale
                    } else {
                        Vec3::new(rng.f32() * 1.8 - 0.9, -1.0, rng.f32() * 1.8 - 0.9) * scale
                    };
                    let d = crate::math::sample_uniform_sphere(rng.vec2());
                    let d = if i % 2 == 1 {
                        Vec3::new(d.x, d.y.abs(), d.z)
                    } else {
                        d
                    };
                    let mut ray = Ray::new(o, d);
                    if i % 2 == 1 {
                        ray.o += Vec3::Y * (scale * 1e-5);
                    }
                    let want = brute(&bvh.prims, &ray);
                    let got = bvh.intersect(&ray).map(|h| h.rec.t);
                    // The trees see the ray with a unit direction: t agrees to rounding.
                    let same = match (got, want) {
                        (Some(a), Some(b)) => (a - b).abs() <= 1e-5 * b,
                        (a, b) => a == b,
                    };
                    assert!(
                        same,
                        "{kind:?} at scale {scale}, ray {i}: {got:?} vs {want:?}, {ray:?}"
                    );
                    n_hits += want.is_some() as usize;
                    let mut shadow = ray;
                    shadow.t_max = want.map_or(1.0, |t| t * 1.001);
                    assert_eq!(
                        bvh.occluded(&shadow),
                        want.is_some(),
                        "{kind:?} occlusion, ray {i}"
                    );
                }
                assert!(n_hits > 3900, "{kind:?}: {n_hits}");
            }
        }
    }
}
