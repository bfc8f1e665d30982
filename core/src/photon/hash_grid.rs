//! A hashed uniform grid for fixed-radius queries (vertex merging at one radius per
//! iteration). Cells are 2r wide, so a query's ball of radius r overlaps 2 cells per axis (3
//! where rounding lands on a cell's edge): 8 cells, looked up by a spatial hash into buckets
//! that a counting sort lays out contiguously. Build is O(n) with two passes; a query visits
//! the 8 buckets as 4 ranges (merged where they overlap, so a hash collision among them never
//! counts a point twice) and checks distances. Points come out of a bucket in index order, so
//! sums over a query are deterministic.
//!
//! The grid keeps its own copy of the points in bucket order (a "slot" is a position in that
//! order), so a query's distance tests read contiguous memory: indexing the caller's array
//! through a permutation made every candidate a cache miss (35% of vcm's time on cornell-box).
//! Callers that need more than the position per hit lay their records out in slot order too
//! ([`HashGrid::order`]).

use glam::Vec3;

pub struct HashGrid {
    radius: f32,
    inv_cell: f32,
    min: Vec3,
    mask: u32,
    /// Bucket b holds slots `starts[b]..starts[b + 1]`.
    starts: Vec<u32>,
    /// The caller's index of the point in each slot.
    order: Vec<u32>,
    /// The point in each slot.
    points: Vec<Vec3>,
}

impl HashGrid {
    /// Grids `points` for queries of radius `radius` (> 0).
    pub fn build(points: &[Vec3], radius: f32) -> HashGrid {
        let min = points
            .iter()
            .fold(Vec3::splat(f32::INFINITY), |m, p| m.min(*p));
        let buckets = points.len().max(1).next_power_of_two() as u32;
        let mut grid = HashGrid {
            radius,
            inv_cell: 1.0 / (2.0 * radius),
            min: if min.is_finite() { min } else { Vec3::ZERO },
            mask: buckets - 1,
            starts: vec![0; buckets as usize + 1],
            order: vec![0; points.len()],
            points: Vec::new(),
        };
        let keys: Vec<u32> = points.iter().map(|p| grid.bucket_of(*p)).collect();
        for &k in &keys {
            grid.starts[k as usize + 1] += 1;
        }
        for b in 0..buckets as usize {
            grid.starts[b + 1] += grid.starts[b];
        }
        let mut fill = grid.starts.clone();
        for (i, &k) in keys.iter().enumerate() {
            grid.order[fill[k as usize] as usize] = i as u32;
            fill[k as usize] += 1;
        }
        grid.points = grid.order.iter().map(|&i| points[i as usize]).collect();
        grid
    }

    pub fn radius(&self) -> f32 {
        self.radius
    }

    /// The caller's index of the point in each slot: records laid out as
    /// `order.iter().map(|&i| records[i])` are indexed by the slots `query` reports.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    fn cell_of(&self, p: Vec3) -> [i32; 3] {
        let c = (p - self.min) * self.inv_cell;
        [floor_i32(c.x), floor_i32(c.y), floor_i32(c.z)]
    }

    /// Linear in z: the cells (x, y, z) and (x, y, z + 1) of a query are neighbouring
    /// buckets, whose slots are one contiguous range (4 random reads a query instead of 8).
    fn hash(&self, c: [i32; 3]) -> u32 {
        let h = ((c[0] as u32).wrapping_mul(73_856_093) ^ (c[1] as u32).wrapping_mul(19_349_663))
            .wrapping_add(c[2] as u32);
        h & self.mask
    }

    fn bucket_of(&self, p: Vec3) -> u32 {
        self.hash(self.cell_of(p))
    }

    /// Calls `visit(slot)` for every point within the radius of `p`, bucket by bucket (the
    /// point's index in the slice the grid was built from is `order()[slot]`).
    pub fn query(&self, p: Vec3, mut visit: impl FnMut(u32)) {
        self.query_chunks(p, &[(); 0], |slots| slots.iter().for_each(|&s| visit(s)));
    }

    /// `query`'s slots, in its order, handed over in chunks of at most [`CHUNK`], with the
    /// caller's `records` (laid out in slot order) prefetched as each slot is found: a merge's
    /// first record is a cache miss, which then overlaps the rest of the scan (the load of
    /// the record was half of vcm's merge time on cornell-box).
    pub fn query_chunks<T>(&self, p: Vec3, records: &[T], mut visit: impl FnMut(&[u32])) {
        let r2 = self.radius * self.radius;
        let lo = self.cell_of(p - Vec3::splat(self.radius));
        let hi = self.cell_of(p + Vec3::splat(self.radius));
        // 2 cells per axis, 3 where rounding puts p ± r on a cell's edge. Each (x, y) column's
        // cells are consecutive buckets (two ranges where the mask wraps).
        let nz = (hi[2] - lo[2] + 1) as u32;
        let mut ranges = [(0u32, 0u32); 18];
        let mut n = 0;
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                let b = self.hash([x, y, lo[2]]);
                if b + nz - 1 <= self.mask {
                    ranges[n] = (b, b + nz);
                    n += 1;
                } else {
                    ranges[n] = (b, self.mask + 1);
                    ranges[n + 1] = (0, b + nz - (self.mask + 1));
                    n += 2;
                }
            }
        }
        // Columns whose hashes collide overlap: sorted and merged, no bucket is read twice.
        let ranges = &mut ranges[..n];
        for i in 1..ranges.len() {
            let mut j = i;
            while j > 0 && ranges[j - 1].0 > ranges[j].0 {
                ranges.swap(j - 1, j);
                j -= 1;
            }
        }
        // The merged ranges as slot ranges, every one's first points prefetched before any
        // is scanned (each is a random read).
        let mut slot_ranges = [(0u32, 0u32); 18];
        let (mut k, mut m) = (0, 0);
        while k < n {
            let (first, mut end) = ranges[k];
            while k + 1 < n && ranges[k + 1].0 <= end {
                end = end.max(ranges[k + 1].1);
                k += 1;
            }
            k += 1;
            let (a, z) = (self.starts[first as usize], self.starts[end as usize]);
            if a < z {
                prefetch(&self.points[a as usize]);
                slot_ranges[m] = (a, z);
                m += 1;
            }
        }
        let mut hits = [0u32; CHUNK];
        let mut h = 0;
        for &(a, z) in &slot_ranges[..m] {
            for (slot, q) in (a..z).zip(&self.points[a as usize..z as usize]) {
                if q.distance_squared(p) <= r2 {
                    if let Some(r) = records.get(slot as usize) {
                        prefetch(r);
                    }
                    hits[h] = slot;
                    h += 1;
                    if h == CHUNK {
                        visit(&hits);
                        h = 0;
                    }
                }
            }
        }
        if h > 0 {
            visit(&hits[..h]);
        }
    }
}

/// `x.floor() as i32`, without the call to libm's `floorf` that x86-64's baseline (no SSE4.1
/// rounding) makes of `floor` (1% of vcm's time): the same value for every f32, NaN included.
#[inline(always)]
fn floor_i32(x: f32) -> i32 {
    let i = x as i32;
    i.saturating_sub((x < i as f32) as i32)
}

/// Most slots [`HashGrid::query_chunks`] hands over at once.
const CHUNK: usize = 32;

/// Asks the CPU to start loading `r`'s cache line (no effect on other targets).
#[inline(always)]
fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: a prefetch reads nothing and faults on no address; SSE is in every
        // x86_64 target.
        unsafe { _mm_prefetch::<_MM_HINT_T0>((r as *const T).cast::<i8>()) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Domain, Rng};

    #[test]
    fn floor_i32_is_floor_then_cast() {
        let mut xs = vec![0.0f32, -0.0, 0.5, -0.5, 1.0, -1.0, 2.5e9, -2.5e9, f32::NAN];
        xs.extend([
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            -2147483648.0,
        ]);
        xs.extend([
            8388607.5,
            -8388607.5,
            1e-40,
            -1e-40,
            2147483520.0,
            -2147483904.0,
        ]);
        let mut rng = Rng::new(3, Domain::Test, 0, 0);
        xs.extend((0..10_000).map(|_| (rng.f32() - 0.5) * 1e4));
        for x in xs {
            assert_eq!(floor_i32(x), x.floor() as i32, "x = {x}");
        }
    }

    /// Every query returns exactly the points a brute-force scan finds, each once.
    #[test]
    fn queries_match_brute_force() {
        let mut rng = Rng::new(7, Domain::Test, 0, 0);
        for (n, radius) in [
            (0usize, 0.1f32),
            (1, 0.5),
            (500, 0.05),
            (5000, 0.02),
            (300, 3.0),
        ] {
            let points: Vec<Vec3> = (0..n)
                .map(|_| Vec3::new(rng.f32(), rng.f32(), rng.f32() * 0.1))
                .collect();
            let grid = HashGrid::build(&points, radius);
            for _ in 0..200 {
                let q = Vec3::new(rng.f32() * 1.2 - 0.1, rng.f32(), rng.f32() * 0.1);
                let mut got = Vec::new();
                grid.query(q, |s| got.push(grid.order()[s as usize]));
                got.sort_unstable();
                let want: Vec<u32> = (0..n as u32)
                    .filter(|&i| points[i as usize].distance_squared(q) <= radius * radius)
                    .collect();
                assert_eq!(got, want, "n {n} radius {radius} query {q}");
            }
        }
        // A lattice at multiples of r: p ± r lands on cell edges, where rounding spans 3 cells.
        let points: Vec<Vec3> = (0..512)
            .map(|i| Vec3::new((i % 8) as f32, ((i / 8) % 8) as f32, (i / 64) as f32) * 0.1)
            .collect();
        let grid = HashGrid::build(&points, 0.1);
        for q in &points {
            let mut got = Vec::new();
            grid.query(*q, |s| got.push(grid.order()[s as usize]));
            got.sort_unstable();
            let want: Vec<u32> = (0..512u32)
                .filter(|&i| points[i as usize].distance_squared(*q) <= 0.1 * 0.1)
                .collect();
            assert_eq!(got, want, "lattice query {q}");
        }
    }
}
