//! Photon pass and kD-tree, against kiddo's ImmutableKdTree on the same photons
//! and queries: `cargo bench -p photonfarm-core --bench photons`.

use divan::counter::ItemsCount;
use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use photonfarm_core::photon::kdtree::KdTree;
use photonfarm_core::photon::record::Photon;
use photonfarm_core::photon::shoot::{shoot, Emission, MapKind};
use photonfarm_core::rng::{Domain, Rng};
use photonfarm_core::scene::Scene;
use std::num::NonZero;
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

/// One million photons from a real photon pass on the Cornell box (surface-distributed, as in use).
fn photons() -> &'static Vec<Photon> {
    static P: OnceLock<Vec<Photon>> = OnceLock::new();
    P.get_or_init(|| {
        shoot(
            cornell(),
            MapKind::Global,
            Emission::Full,
            1_000_000,
            7,
            u32::MAX,
        )
        .0
    })
}

fn queries() -> Vec<Vec3> {
    // Query at (jittered) photon positions, as gather lookups do.
    let ps = photons();
    let mut rng = Rng::new(3, Domain::Test, 0, 0);
    (0..10_000)
        .map(|_| {
            ps[(rng.next_u64() % ps.len() as u64) as usize].position()
                + (rng.vec2().extend(rng.f32()) - 0.5) * 0.01
        })
        .collect()
}

#[divan::bench(sample_count = 5)]
fn shoot_cornell_200k_stored(bencher: divan::Bencher) {
    let s = cornell();
    bencher
        .counter(ItemsCount::new(200_000usize))
        .bench(|| shoot(s, MapKind::Global, Emission::Full, 200_000, 1, u32::MAX));
}

#[divan::bench(sample_count = 5)]
fn build_1m_ours(bencher: divan::Bencher) {
    let ps = photons().clone();
    bencher.bench(|| KdTree::build(ps.clone()));
}

#[divan::bench(sample_count = 5)]
fn build_1m_kiddo(bencher: divan::Bencher) {
    let pts: Vec<[f32; 3]> = photons().iter().map(|p| p.pos).collect();
    bencher.bench(|| ImmutableKdTree::<f32, 3>::new_from_slice(&pts));
}

#[divan::bench(args = [50, 200], sample_count = 5)]
fn knn_ours(bencher: divan::Bencher, k: usize) {
    let tree = KdTree::build(photons().clone());
    let qs = queries();
    let mut out = Vec::new();
    bencher.counter(ItemsCount::new(qs.len())).bench_local(|| {
        let mut acc = 0.0f32;
        for q in &qs {
            acc += tree.knn(*q, k, f32::INFINITY, &mut out);
        }
        acc
    });
}

#[divan::bench(args = [50, 200], sample_count = 5)]
fn knn_kiddo(bencher: divan::Bencher, k: usize) {
    let pts: Vec<[f32; 3]> = photons().iter().map(|p| p.pos).collect();
    let tree = ImmutableKdTree::<f32, 3>::new_from_slice(&pts);
    let qs = queries();
    bencher.counter(ItemsCount::new(qs.len())).bench_local(|| {
        let mut acc = 0.0f32;
        for q in &qs {
            let r = tree.nearest_n::<SquaredEuclidean>(&q.to_array(), NonZero::new(k).unwrap());
            acc += r.last().map_or(0.0, |n| n.distance);
        }
        acc
    });
}

/// The light vertices of one `vcm` iteration on the Cornell box (256², 1 spp: 65,536 light
/// paths) and camera-side query points near them, with vcm's default merge radius.
fn light_vertices() -> &'static (Vec<Vec3>, Vec<Vec3>, f32) {
    use photonfarm_core::integrators::vcm::{self, Mode, VcmSettings};
    static V: OnceLock<(Vec<Vec3>, Vec<Vec3>, f32)> = OnceLock::new();
    V.get_or_init(|| {
        let s = cornell();
        let settings = VcmSettings::from_desc(Mode::Vcm, &Default::default(), s);
        let (data, _) = vcm::prepare(s, &settings, 1, 64, 7, 0);
        let points: Vec<Vec3> = data.vertices.iter().map(|v| Vec3::from(v.p)).collect();
        let mut rng = Rng::new(5, Domain::Test, 0, 0);
        let queries = (0..100_000)
            .map(|_| {
                points[(rng.next_u64() % points.len() as u64) as usize]
                    + (rng.vec2().extend(rng.f32()) - 0.5) * settings.radius
            })
            .collect();
        (points, queries, settings.radius)
    })
}

/// The merge structure is rebuilt every iteration: build plus one iteration's worth of
/// fixed-radius queries, hashed grid against the kD-tree (`within`).
#[divan::bench(sample_count = 5)]
fn merge_iteration_grid(bencher: divan::Bencher) {
    use photonfarm_core::photon::hash_grid::HashGrid;
    let (points, queries, r) = light_vertices();
    bencher.bench(|| {
        let grid = HashGrid::build(points, *r);
        let mut n = 0usize;
        for q in queries {
            grid.query(*q, |_| n += 1);
        }
        n
    });
}

#[divan::bench(sample_count = 5)]
fn merge_iteration_kdtree(bencher: divan::Bencher) {
    let (points, queries, r) = light_vertices();
    let photons: Vec<Photon> = points
        .iter()
        .map(|p| Photon::new(*p, Vec3::Z, Vec3::ONE, Vec3::Z).unwrap())
        .collect();
    let mut out = Vec::new();
    bencher.bench_local(|| {
        let tree = KdTree::build(photons.clone());
        let mut n = 0usize;
        for q in queries {
            tree.within(*q, *r, &mut out);
            n += out.len();
        }
        n
    });
}
