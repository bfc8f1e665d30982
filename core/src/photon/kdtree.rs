//! A balanced kD-tree over photons in one flat array, no per-node allocation:
//! the implicit median-split layout. For a range [lo, hi) the node is element
//! m = (lo + hi) / 2, its split axis sits in the photon's flag bits, the left
//! subtree is [lo, m) and the right one (m, hi). Built by nth-element
//! partitioning on the axis of largest extent, down to leaf buckets of at most
//! `LEAF` photons that queries scan linearly; subtrees build in parallel, and
//! the result does not depend on the thread count.

use super::record::Photon;
use glam::Vec3;
use std::cmp::Ordering;

/// Below this many photons a subtree builds on the current thread.
const PARALLEL_CUTOFF: usize = 16_384;
/// Ranges of at most this many photons are leaf buckets: not partitioned, scanned linearly
/// (contiguous in memory, so cheaper than descending further).
const LEAF: usize = 24;

pub struct KdTree {
    pub photons: Vec<Photon>,
}

/// One result of a query: squared distance and index into `KdTree::photons`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbor {
    pub d2: f32,
    pub index: u32,
}

fn build_range(p: &mut [Photon]) {
    if p.len() <= LEAF {
        for x in p.iter_mut() {
            x.set_axis(0);
        }
        return;
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for x in p.iter() {
        let v = x.position();
        lo = lo.min(v);
        hi = hi.max(v);
    }
    let e = hi - lo;
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let m = p.len() / 2;
    p.select_nth_unstable_by(m, |a, b| a.pos[axis].total_cmp(&b.pos[axis]));
    p[m].set_axis(axis);
    let (left, rest) = p.split_at_mut(m);
    let right = &mut rest[1..];
    if left.len() + right.len() > PARALLEL_CUTOFF {
        rayon::join(|| build_range(left), || build_range(right));
    } else {
        build_range(left);
        build_range(right);
    }
}

/// What a search keeps of the photons it visits; `push` may shrink the search radius.
trait Collect {
    fn push(&mut self, n: Neighbor, r2: &mut f32);
}

/// The nearest photon so far (k = 1 without a heap; the first of equally near ones wins, as
/// with a heap of one).
struct Nearest(Option<Neighbor>);

impl Collect for Nearest {
    #[inline]
    fn push(&mut self, n: Neighbor, r2: &mut f32) {
        if self.0.is_none_or(|b| n.d2 < b.d2) {
            *r2 = n.d2;
            self.0 = Some(n);
        }
    }
}

/// The k best neighbours so far, kept lazily: candidates collect unsorted up to 2k, then a
/// selection keeps the k nearest and shrinks the radius to the k-th distance. Ties at the
/// k-th distance keep the lower photon index.
struct KLazy<'a> {
    k: usize,
    buf: &'a mut Vec<Neighbor>,
}

impl KLazy<'_> {
    fn order(a: &Neighbor, b: &Neighbor) -> Ordering {
        a.d2.total_cmp(&b.d2).then(a.index.cmp(&b.index))
    }
    /// Keeps the k nearest; returns the k-th distance squared when there are k.
    fn shrink(&mut self) -> Option<f32> {
        let k = self.k;
        if self.buf.len() < k {
            return None;
        }
        if self.buf.len() > k {
            self.buf.select_nth_unstable_by(k - 1, Self::order);
            self.buf.truncate(k);
        }
        self.buf.iter().map(|n| n.d2).max_by(f32::total_cmp)
    }
}

impl Collect for KLazy<'_> {
    #[inline]
    fn push(&mut self, n: Neighbor, r2: &mut f32) {
        self.buf.push(n);
        if self.buf.len() >= 2 * self.k.max(8) {
            if let Some(d2) = self.shrink() {
                *r2 = d2;
            }
        }
    }
}

impl KdTree {
    pub fn build(mut photons: Vec<Photon>) -> KdTree {
        build_range(&mut photons);
        KdTree { photons }
    }

    pub fn len(&self) -> usize {
        self.photons.len()
    }

    pub fn is_empty(&self) -> bool {
        self.photons.is_empty()
    }

    /// The k nearest photons within `max_radius` of `p`, written to `out` (unordered; a max-heap).
    /// Returns the squared search radius: the k-th distance if k were found, else max_radius².
    pub fn knn(&self, p: Vec3, k: usize, max_radius: f32, out: &mut Vec<Neighbor>) -> f32 {
        self.knn_where(p, k, max_radius, |_| true, out)
    }

    /// Like `knn`, counting only photons that `accept`: the k nearest accepted ones. (The
    /// density estimates keep `knn` and drop incompatible photons from the sum instead: a
    /// radius set by all photons keeps the estimate of the compatible ones' density unbiased
    /// where both sides of a thin wall are lit, and smaller at corners.)
    pub fn knn_where(
        &self,
        p: Vec3,
        k: usize,
        max_radius: f32,
        accept: impl Fn(&Photon) -> bool,
        out: &mut Vec<Neighbor>,
    ) -> f32 {
        out.clear();
        let mut r2 = max_radius * max_radius;
        if k == 0 || self.photons.is_empty() || r2.is_nan() || r2 < 0.0 {
            return r2;
        }
        let mut best = KLazy { k, buf: out };
        self.knn_range(
            0,
            self.photons.len(),
            p.to_array(),
            &accept,
            &mut best,
            &mut r2,
        );
        match best.shrink() {
            Some(d2) => d2,
            None => r2,
        }
    }

    /// The nearest photon within `max_radius` of `p` that `accept`s, and its squared
    /// distance: the same as `knn_where` with k = 1, without the heap.
    pub fn nearest_where(
        &self,
        p: Vec3,
        max_radius: f32,
        accept: impl Fn(&Photon) -> bool,
    ) -> Option<Neighbor> {
        let mut r2 = max_radius * max_radius;
        if self.photons.is_empty() || r2.is_nan() || r2 < 0.0 {
            return None;
        }
        let mut best = Nearest(None);
        self.knn_range(
            0,
            self.photons.len(),
            p.to_array(),
            &accept,
            &mut best,
            &mut r2,
        );
        best.0
    }

    fn knn_range(
        &self,
        lo: usize,
        hi: usize,
        p: [f32; 3],
        accept: &impl Fn(&Photon) -> bool,
        best: &mut impl Collect,
        r2: &mut f32,
    ) {
        if hi - lo <= LEAF {
            let q = Vec3::from_array(p);
            for (i, ph) in self.photons[lo..hi].iter().enumerate() {
                let d2 = (Vec3::from_array(ph.pos) - q).length_squared();
                if d2 <= *r2 && accept(ph) {
                    best.push(
                        Neighbor {
                            d2,
                            index: (lo + i) as u32,
                        },
                        r2,
                    );
                }
            }
            return;
        }
        let m = (lo + hi) / 2;
        let node = &self.photons[m];
        let axis = node.axis();
        let diff = p[axis] - node.pos[axis];
        let (near, far) = if diff < 0.0 {
            ((lo, m), (m + 1, hi))
        } else {
            ((m + 1, hi), (lo, m))
        };
        self.knn_range(near.0, near.1, p, accept, best, r2);
        let d = Vec3::from_array(node.pos) - Vec3::from_array(p);
        let d2 = d.length_squared();
        if d2 <= *r2 && accept(node) {
            best.push(
                Neighbor {
                    d2,
                    index: m as u32,
                },
                r2,
            );
        }
        if diff * diff <= *r2 {
            self.knn_range(far.0, far.1, p, accept, best, r2);
        }
    }

    /// Every photon within `radius` of `p`.
    pub fn within(&self, p: Vec3, radius: f32, out: &mut Vec<Neighbor>) {
        out.clear();
        let r2 = radius * radius;
        if self.photons.is_empty() || r2.is_nan() || r2 < 0.0 {
            return;
        }
        let mut stack = vec![(0usize, self.photons.len())];
        while let Some((lo, hi)) = stack.pop() {
            if hi - lo <= LEAF {
                for (i, ph) in self.photons[lo..hi].iter().enumerate() {
                    let d2 = (ph.position() - p).length_squared();
                    if d2 <= r2 {
                        out.push(Neighbor {
                            d2,
                            index: (lo + i) as u32,
                        });
                    }
                }
                continue;
            }
            let m = (lo + hi) / 2;
            let node = &self.photons[m];
            let axis = node.axis();
            let diff = p[axis] - node.pos[axis];
            let d2 = (node.position() - p).length_squared();
            if d2 <= r2 {
                out.push(Neighbor {
                    d2,
                    index: m as u32,
                });
            }
            if diff <= 0.0 || diff * diff <= r2 {
                stack.push((lo, m));
            }
            if diff >= 0.0 || diff * diff <= r2 {
                stack.push((m + 1, hi));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Domain, Rng};

    fn cloud(n: usize, seed: u64, kind: u32) -> Vec<Photon> {
        let mut rng = Rng::new(seed, Domain::Test, kind as u64, 0);
        (0..n)
            .map(|i| {
                let p = match kind {
                    0 => Vec3::new(rng.f32(), rng.f32(), rng.f32()),
                    1 => Vec3::splat(0.5), // all at one point
                    2 => Vec3::new((i % 7) as f32, (i % 3) as f32, 0.0), // duplicates on a grid
                    _ => Vec3::new(rng.f32(), 0.25, 0.0) * Vec3::new(1.0, 1.0, 0.0), // a line: ties in y, z
                };
                Photon::new(p, Vec3::Z, Vec3::ONE, Vec3::Z).unwrap()
            })
            .collect()
    }

    fn brute(ps: &[Photon], q: Vec3, k: usize, r: f32) -> Vec<f32> {
        let mut d: Vec<f32> = ps
            .iter()
            .map(|p| (p.position() - q).length_squared())
            .filter(|&d2| d2 <= r * r)
            .collect();
        d.sort_by(f32::total_cmp);
        d.truncate(k);
        d
    }

    #[test]
    fn knn_and_within_match_brute_force() {
        for kind in 0..4 {
            for n in [0usize, 1, 2, 3, 10, 1000, 20_000] {
                let ps = cloud(n, 11, kind);
                let tree = KdTree::build(ps.clone());
                let mut rng = Rng::new(12, Domain::Test, n as u64, kind as u64);
                let mut out = Vec::new();
                for _ in 0..50 {
                    let q = Vec3::new(rng.f32() * 1.2 - 0.1, rng.f32(), rng.f32() * 0.5);
                    for (k, r) in [(1, 10.0), (8, 0.2), (50, 1.0), (n + 5, 0.3), (10, 0.0)] {
                        tree.knn(q, k, r, &mut out);
                        let mut got: Vec<f32> = out.iter().map(|x| x.d2).collect();
                        got.sort_by(f32::total_cmp);
                        assert_eq!(got, brute(&ps, q, k, r), "kind {kind} n {n} k {k} r {r}");
                        for nb in out.iter() {
                            assert_eq!(
                                (tree.photons[nb.index as usize].position() - q).length_squared(),
                                nb.d2
                            );
                        }
                        tree.within(q, r, &mut out);
                        let mut got: Vec<f32> = out.iter().map(|x| x.d2).collect();
                        got.sort_by(f32::total_cmp);
                        assert_eq!(
                            got,
                            brute(&ps, q, usize::MAX, r),
                            "within: kind {kind} n {n} r {r}"
                        );
                    }
                }
            }
        }
    }

    /// `nearest_where` returns the very photon `knn_where` with k = 1 keeps (ties included),
    /// at the brute-force distance, with a predicate that rejects half the photons.
    #[test]
    fn nearest_matches_knn_of_one_and_brute_force() {
        for kind in 0..4 {
            for n in [0usize, 1, 2, 10, 1000, 20_000] {
                let ps = cloud(n, 5, kind);
                let tree = KdTree::build(ps.clone());
                let accept = |p: &Photon| p.pos[0].to_bits().is_multiple_of(2);
                let mut rng = Rng::new(6, Domain::Test, n as u64, kind as u64);
                let mut out = Vec::new();
                for _ in 0..50 {
                    let q = Vec3::new(rng.f32() * 1.2 - 0.1, rng.f32(), rng.f32() * 0.5);
                    for r in [10.0, 0.2, 0.0] {
                        let got = tree.nearest_where(q, r, accept);
                        tree.knn_where(q, 1, r, accept, &mut out);
                        assert_eq!(got.map(|x| x.index), out.first().map(|x| x.index));
                        let kept: Vec<Photon> = ps.iter().copied().filter(accept).collect();
                        assert_eq!(
                            got.map(|x| x.d2).into_iter().collect::<Vec<_>>(),
                            brute(&kept, q, 1, r),
                            "kind {kind} n {n} r {r}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn build_is_independent_of_thread_count() {
        let ps = cloud(100_000, 3, 0);
        let a = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| KdTree::build(ps.clone()));
        let b = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap()
            .install(|| KdTree::build(ps.clone()));
        assert_eq!(a.photons, b.photons);
    }
}
