//! BVH build and ray casting: `cargo bench -p photonfarm-core --bench trace`.
//! Figures go to docs/PERFORMANCE.md.

use divan::counter::ItemsCount;
use glam::Vec3;
use photonfarm_core::accel::{Bvh, TreeKind};
use photonfarm_core::geometry::{Primitive, Ray, Shape, SurfacePoint};
use photonfarm_core::math::sample_uniform_sphere;
use photonfarm_core::rng::{Domain, Rng};
use photonfarm_core::scene::Scene;
use std::path::Path;
use std::sync::OnceLock;

fn main() {
    divan::main();
}

fn cornell() -> &'static Scene {
    static S: OnceLock<Scene> = OnceLock::new();
    S.get_or_init(|| {
        Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/cornell-box.json"))
            .unwrap()
    })
}

/// A procedural terrain of 2·n² triangles (n = 710 → 1.0M).
fn terrain(n: usize) -> Vec<Primitive> {
    let h = |i: usize, j: usize| {
        let (x, z) = (i as f32 / n as f32 * 8.0, j as f32 / n as f32 * 8.0);
        0.3 * (x * 1.7).sin() * (z * 1.3).cos() + 0.1 * (x * 5.1 + z * 3.3).sin()
    };
    let p = |i: usize, j: usize| {
        Vec3::new(
            i as f32 / n as f32 * 2.0 - 1.0,
            h(i, j),
            j as f32 / n as f32 * 2.0 - 1.0,
        )
    };
    let mut prims = Vec::with_capacity(2 * n * n);
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            prims.push(Primitive {
                shape: Shape::Triangle {
                    p: [a, c, b],
                    n: None,
                },
                object: 0,
                uv: photonfarm_core::geometry::NO_UV,
            });
            prims.push(Primitive {
                shape: Shape::Triangle {
                    p: [a, d, c],
                    n: None,
                },
                object: 0,
                uv: photonfarm_core::geometry::NO_UV,
            });
        }
    }
    prims
}

fn terrain_bvh(kind: TreeKind) -> &'static Bvh {
    static B: OnceLock<Bvh> = OnceLock::new();
    static C: OnceLock<Bvh> = OnceLock::new();
    match kind {
        TreeKind::Bvh2 => B.get_or_init(|| Bvh::build_kind(terrain(710), kind)),
        TreeKind::Cwbvh => C.get_or_init(|| Bvh::build_kind(terrain(710), kind)),
    }
}

const KINDS: [TreeKind; 2] = [TreeKind::Bvh2, TreeKind::Cwbvh];

const RAYS: usize = 100_000;

/// Rays from random points inside the box in uniform random directions (incoherent, like bounces).
fn box_rays() -> Vec<Ray> {
    let mut rng = Rng::new(1, Domain::Test, 0, 0);
    (0..RAYS)
        .map(|_| {
            let o = Vec3::new(
                rng.f32() * 1.8 - 0.9,
                rng.f32() * 1.8 - 0.9,
                rng.f32() * 1.8 - 0.9,
            );
            Ray::new(o, sample_uniform_sphere(rng.vec2()))
        })
        .collect()
}

fn terrain_rays() -> Vec<Ray> {
    let mut rng = Rng::new(2, Domain::Test, 0, 0);
    (0..RAYS)
        .map(|_| {
            let o = Vec3::new(rng.f32() * 2.0 - 1.0, 1.0, rng.f32() * 2.0 - 1.0);
            let mut d = sample_uniform_sphere(rng.vec2());
            d.y = -d.y.abs();
            Ray::new(o, d)
        })
        .collect()
}

#[divan::bench]
fn build_cornell(bencher: divan::Bencher) {
    let prims = cornell().bvh.prims.clone();
    bencher.bench(|| Bvh::build(prims.clone()));
}

#[divan::bench(sample_count = 3)]
fn build_terrain_1m(bencher: divan::Bencher) {
    let prims = terrain(710);
    bencher
        .counter(ItemsCount::new(prims.len()))
        .bench(|| Bvh::build(prims.clone()));
}

#[divan::bench]
fn closest_hit_cornell(bencher: divan::Bencher) {
    let s = cornell();
    let rays = box_rays();
    bencher
        .counter(ItemsCount::new(RAYS))
        .bench(|| rays.iter().filter(|r| s.intersect(r).is_some()).count());
}

#[divan::bench]
fn shadow_cornell(bencher: divan::Bencher) {
    let s = cornell();
    let rays: Vec<Ray> = box_rays()
        .into_iter()
        .map(|mut r| {
            r.t_max = 1.0;
            r
        })
        .collect();
    bencher
        .counter(ItemsCount::new(RAYS))
        .bench(|| rays.iter().filter(|r| s.occluded(r)).count());
}

/// The Cornell box's primitives in each kind of tree (the renderer picks BVH2 at this size).
#[divan::bench(args = KINDS)]
fn closest_hit_cornell_tree(bencher: divan::Bencher, kind: TreeKind) {
    let b = Bvh::build_kind(cornell().bvh.prims.clone(), kind);
    let rays = box_rays();
    bencher
        .counter(ItemsCount::new(RAYS))
        .bench(|| rays.iter().filter(|r| b.intersect(r).is_some()).count());
}

#[divan::bench(sample_count = 10, args = KINDS)]
fn closest_hit_terrain_1m(bencher: divan::Bencher, kind: TreeKind) {
    let b = terrain_bvh(kind);
    let rays = terrain_rays();
    bencher
        .counter(ItemsCount::new(RAYS))
        .bench(|| rays.iter().filter(|r| b.intersect(r).is_some()).count());
}

/// Points on the Cornell box's surfaces, as bidirectional paths have them: the hits of
/// `box_rays`.
fn box_surface_points() -> Vec<SurfacePoint> {
    let s = cornell();
    box_rays()
        .iter()
        .filter_map(|r| s.intersect(r).map(|h| h.sp))
        .collect()
}

/// Bounce rays: from surface points into the hemisphere of their normal (cosine-weighted),
/// as every bounce of a camera or light path leaves.
fn bounce_rays() -> Vec<Ray> {
    bounces_from(&box_surface_points(), 3, |sp| sp.ng)
}

/// A cosine-weighted ray from each point about `normal(point)`, seeded by `seed`.
fn bounces_from(
    pts: &[SurfacePoint],
    seed: u64,
    normal: impl Fn(&SurfacePoint) -> Vec3,
) -> Vec<Ray> {
    let mut rng = Rng::new(seed, Domain::Test, 0, 0);
    pts.iter()
        .map(|sp| {
            let local = photonfarm_core::math::sample_cosine_hemisphere(rng.vec2());
            let w = photonfarm_core::math::Frame::from_z(normal(sp)).to_world(local);
            sp.spawn_ray(w)
        })
        .collect()
}

/// Connection rays: between surface points, as bpt's and vcm's shadow rays run.
fn connection_rays() -> Vec<Ray> {
    connections_between(&box_surface_points())
}

/// A shadow ray from each point to another, picked by a fixed stride.
fn connections_between(pts: &[SurfacePoint]) -> Vec<Ray> {
    let n = pts.len();
    (0..n)
        .map(|i| pts[i].spawn_ray_to(&pts[(i * 7919 + 13) % n]))
        .collect()
}

#[divan::bench]
fn bounce_cornell(bencher: divan::Bencher) {
    let s = cornell();
    let rays = bounce_rays();
    bencher
        .counter(ItemsCount::new(rays.len()))
        .bench(|| rays.iter().filter(|r| s.intersect(r).is_some()).count());
}

#[divan::bench]
fn connection_cornell(bencher: divan::Bencher) {
    let s = cornell();
    let rays = connection_rays();
    bencher
        .counter(ItemsCount::new(rays.len()))
        .bench(|| rays.iter().filter(|r| s.occluded(r)).count());
}

/// Every primitive tested, no tree: what the tree saves on a scene this small.
#[divan::bench]
fn bounce_cornell_brute(bencher: divan::Bencher) {
    let s = cornell();
    let rays = bounce_rays();
    bencher.counter(ItemsCount::new(rays.len())).bench(|| {
        rays.iter()
            .filter(|r| {
                let tri = photonfarm_core::geometry::TriangleRay::new(r);
                s.bvh
                    .prims
                    .iter()
                    .filter_map(|p| p.shape.intersect_with(r, &tri))
                    .any(|h| h.t < r.t_max)
            })
            .count()
    });
}

/// Points on the 1M-triangle terrain: the hits of `terrain_rays` (the tree kind does not
/// change them).
fn terrain_surface_points() -> Vec<SurfacePoint> {
    let b = terrain_bvh(TreeKind::Cwbvh);
    terrain_rays()
        .iter()
        .filter_map(|r| {
            let h = b.intersect(r)?;
            Some(photonfarm_core::geometry::surface_point(
                &b.prims[h.prim as usize].shape,
                r,
                &h.rec,
            ))
        })
        .collect()
}

/// Bounce rays leaving the terrain (cosine-weighted about the normal facing up).
fn terrain_bounce_rays() -> Vec<Ray> {
    let up = |sp: &SurfacePoint| if sp.ng.y < 0.0 { -sp.ng } else { sp.ng };
    bounces_from(&terrain_surface_points(), 4, up)
}

/// Connections between terrain points (hills in between block some).
fn terrain_connection_rays() -> Vec<Ray> {
    connections_between(&terrain_surface_points())
}

#[divan::bench(sample_count = 10, args = KINDS)]
fn bounce_terrain_1m(bencher: divan::Bencher, kind: TreeKind) {
    let b = terrain_bvh(kind);
    let rays = terrain_bounce_rays();
    bencher
        .counter(ItemsCount::new(rays.len()))
        .bench(|| rays.iter().filter(|r| b.intersect(r).is_some()).count());
}

#[divan::bench(sample_count = 10, args = KINDS)]
fn connection_terrain_1m(bencher: divan::Bencher, kind: TreeKind) {
    let b = terrain_bvh(kind);
    let rays = terrain_connection_rays();
    bencher
        .counter(ItemsCount::new(rays.len()))
        .bench(|| rays.iter().filter(|r| b.occluded(r)).count());
}
