//! A 4-wide BVH collapsed from obvhs's BVH2, with a node's four child boxes tested against a
//! ray at once in 4-wide SSE vectors (glam's `Vec4`).
//!
//! Why: obvhs's BVH2 traversal tests one box at a time, and in the bundled scenes a ray
//! leaving a wall enters the boxes of most of the scene; the box tests and the stack were a
//! third of bpt's traversal time.
//!
//! The box test is obvhs's (`Aabb::intersect_ray`) lane by lane: with the direction's safe
//! inverse (never 0, never infinite) and finite boxes nothing is NaN, so `min(t1, t2)` is the
//! near plane's t chosen by the direction's sign, and a child is entered under the same
//! condition (far ≥ near, far ≥ 0, near < t_max). The same leaves are reached; a closest-hit
//! traversal meets them in another order, which can only change which of two hits at exactly
//! the same t is kept. Empty lanes hold an inverted box (lo = +∞, hi = −∞), whose far t is
//! below its near t for either sign of the direction.

use glam::{Vec3, Vec4};
use obvhs::bvh2::Bvh2;

/// A child code's flag: the child is a leaf, the rest is its first primitive.
const LEAF: u32 = 1 << 31;

/// Deepest stack a traversal may need; deeper trees are not collapsed (the caller keeps
/// obvhs's traversal for them).
const STACK: usize = 192;

#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Node4 {
    /// `lo[axis]`: the four children's box minimum on `axis`, lane by lane.
    lo: [Vec4; 3],
    hi: [Vec4; 3],
    /// A child node's index, or [`LEAF`] | the leaf's first primitive; `u32::MAX` for none.
    child: [u32; 4],
}

const EMPTY: Node4 = Node4 {
    lo: [Vec4::INFINITY; 3],
    hi: [Vec4::NEG_INFINITY; 3],
    child: [u32::MAX; 4],
};

/// A ray set up for the box tests: origin and safe inverse direction splatted, and the sign
/// of each inverse (which of a box's planes is near).
pub(crate) struct BoxRay {
    o: [Vec4; 3],
    inv: [Vec4; 3],
    neg: [bool; 3],
}

impl BoxRay {
    pub fn new(o: Vec3, d: Vec3) -> BoxRay {
        let inv = d.to_array().map(obvhs::ray::safe_inverse);
        BoxRay {
            o: o.to_array().map(Vec4::splat),
            inv: inv.map(Vec4::splat),
            neg: inv.map(|i| i < 0.0),
        }
    }
}

impl Node4 {
    /// The children the ray enters before `t_max` (bit per lane) and their entry t.
    #[inline(always)]
    fn test(&self, r: &BoxRay, t_max: f32) -> (u32, Vec4) {
        let slab = |axis: usize| {
            let (near, far) = if r.neg[axis] {
                (self.hi[axis], self.lo[axis])
            } else {
                (self.lo[axis], self.hi[axis])
            };
            (
                (near - r.o[axis]) * r.inv[axis],
                (far - r.o[axis]) * r.inv[axis],
            )
        };
        let (nx, fx) = slab(0);
        let (ny, fy) = slab(1);
        let (nz, fz) = slab(2);
        let near = nx.max(ny).max(nz);
        let far = fx.min(fy).min(fz);
        let enter = far.cmpge(near) & far.cmpge(Vec4::ZERO) & near.cmplt(Vec4::splat(t_max));
        (enter.bitmask(), near)
    }
}

/// The tree: node 0 is the root.
pub(crate) struct Bvh4 {
    nodes: Vec<Node4>,
}

impl Bvh4 {
    /// The BVH2 with every node's grandchildren pulled up (largest surface area first) until
    /// it has four children. None for an empty tree or one too deep for [`STACK`].
    pub fn from_bvh2(b: &Bvh2) -> Option<Bvh4> {
        if b.nodes.is_empty() {
            return None;
        }
        let mut nodes = vec![EMPTY];
        // (BVH2 node, its slot in `nodes`, its depth), still to fill.
        let mut work = vec![(0usize, 0usize, 1usize)];
        while let Some((at, slot, depth)) = work.pop() {
            // A traversal's stack grows by at most 3 a level.
            if 3 * depth + 1 > STACK {
                return None;
            }
            let mut kids = vec![at];
            // Open the inner child of largest area until there are four, or only leaves.
            loop {
                let open = kids
                    .iter()
                    .enumerate()
                    .filter(|(_, &i)| !b.nodes[i].is_leaf())
                    .max_by(|x, y| {
                        let area = |i: usize| b.nodes[i].aabb().half_area();
                        area(*x.1).total_cmp(&area(*y.1))
                    })
                    .map(|(k, _)| k);
                match open {
                    Some(k) if kids.len() < 4 => {
                        let first = b.nodes[kids[k]].first_index as usize;
                        kids[k] = first;
                        kids.insert(k + 1, first + 1);
                    }
                    _ => break,
                }
            }
            let mut node = EMPTY;
            for (lane, &i) in kids.iter().enumerate() {
                let n = &b.nodes[i];
                let (lo, hi) = (n.aabb().min, n.aabb().max);
                for axis in 0..3 {
                    node.lo[axis][lane] = lo[axis];
                    node.hi[axis][lane] = hi[axis];
                }
                node.child[lane] = if n.is_leaf() {
                    LEAF | n.first_index
                } else {
                    nodes.push(EMPTY);
                    work.push((i, nodes.len() - 1, depth + 1));
                    (nodes.len() - 1) as u32
                };
            }
            nodes[slot] = node;
        }
        Some(Bvh4 { nodes })
    }

    /// Closest-hit traversal, nearest child first: `leaf(first, t_max)` tests the leaf whose
    /// first primitive is `first` against the ray cut at `t_max` and returns the closer
    /// hit's t, if any.
    #[inline]
    pub fn closest(
        &self,
        r: &BoxRay,
        mut t_max: f32,
        mut leaf: impl FnMut(usize, f32) -> Option<f32>,
    ) {
        let mut stack = Stack::<(u32, f32)>::new((0, 0.0));
        while let Some((code, t_enter)) = stack.pop() {
            if t_enter >= t_max {
                continue;
            }
            if code & LEAF != 0 {
                if let Some(t) = leaf((code & !LEAF) as usize, t_max) {
                    t_max = t;
                }
                continue;
            }
            let node = &self.nodes[code as usize];
            let (mut enter, near) = node.test(r, t_max);
            // Push the entered children farthest first, so the nearest is popped next.
            let first = stack.len();
            while enter != 0 {
                let lane = enter.trailing_zeros() as usize;
                enter &= enter - 1;
                stack.push((node.child[lane], near[lane]));
                stack.sink(first, |a, b| a.1 < b.1);
            }
        }
    }

    /// Any-hit traversal: true at the first leaf for which `leaf(first)` is true.
    #[inline]
    pub fn any(&self, r: &BoxRay, t_max: f32, mut leaf: impl FnMut(usize) -> bool) -> bool {
        let mut stack = Stack::new(0u32);
        while let Some(code) = stack.pop() {
            if code & LEAF != 0 {
                if leaf((code & !LEAF) as usize) {
                    return true;
                }
                continue;
            }
            let node = &self.nodes[code as usize];
            let (mut enter, _) = node.test(r, t_max);
            while enter != 0 {
                let lane = enter.trailing_zeros() as usize;
                enter &= enter - 1;
                stack.push(node.child[lane]);
            }
        }
        false
    }
}

/// A traversal stack of at most [`STACK`] entries, left uninitialised: zeroing 1.5 KB per ray
/// was 8% of a bounce ray's time.
struct Stack<T: Copy> {
    items: [std::mem::MaybeUninit<T>; STACK],
    len: usize,
}

impl<T: Copy> Stack<T> {
    #[inline(always)]
    fn new(first: T) -> Stack<T> {
        let mut s = Stack {
            items: [const { std::mem::MaybeUninit::uninit() }; STACK],
            len: 0,
        };
        s.push(first);
        s
    }

    #[inline(always)]
    fn len(&self) -> usize {
        self.len
    }

    /// Panics past [`STACK`], which `Bvh4::from_bvh2` rules out by the tree's depth.
    #[inline(always)]
    fn push(&mut self, item: T) {
        self.items[self.len] = std::mem::MaybeUninit::new(item);
        self.len += 1;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<T> {
        self.len = self.len.checked_sub(1)?;
        // SAFETY: every slot below the old `len` was written by `push` or `sink`.
        Some(unsafe { self.items[self.len].assume_init() })
    }

    /// Moves the top entry down past the entries above `floor` that `before(entry, it)`
    /// (insertion sort of the entries pushed since `floor`).
    #[inline(always)]
    fn sink(&mut self, floor: usize, before: impl Fn(&T, &T) -> bool) {
        let mut k = self.len - 1;
        // SAFETY: slots floor..len were written by `push`.
        let item = unsafe { self.items[k].assume_init() };
        while k > floor && before(unsafe { self.items[k - 1].assume_init_ref() }, &item) {
            self.items[k] = self.items[k - 1];
            k -= 1;
        }
        self.items[k] = std::mem::MaybeUninit::new(item);
    }
}
