//! Subsurface scattering the photon-mapping way (Jensen & Buhler 2002): a point cloud over
//! each translucent object's surface holds the irradiance that enters there (from the
//! global photon map, each photon weighted by the boundary's transmittance Ft(θi)), and a
//! hierarchy over the cloud evaluates Mo(x) = Σ Rd(|x − xi|) Et(xi) ΔAi.
//!
//! Correctness of the hierarchy: a node stands for its points when x lies outside its box
//! and its area subtends less than ε (ΔA / d² < ε, with d the distance to the node's
//! irradiance-weighted centre); Rd varies slowly over such a node, so its points' sum is
//! ≈ Rd(d) Σ Et ΔA. ε = 0 is the brute-force sum, which the tests compare against.
//!
//! The cloud travels as 20-byte photon records (position, Et ΔA as RGBE flux, the normal
//! in the flag bits), one array per translucent object, computed once where the light pass
//! ran. The tree is rebuilt from the array as shipped, by a deterministic median split, on
//! the coordinator as on every worker: the same tree, the same image.

use super::record::Photon;
use super::PhotonMaps;
use crate::geometry::{sphere_point, triangle_point, Shape};
use crate::materials::{Material, Subsurface};
use crate::math::{luminance, sample_uniform_sphere, sample_uniform_triangle};
use crate::rng::{Domain, Rng};
use crate::scene::Scene;
use crate::Rgb;
use glam::Vec3;
use rayon::prelude::*;

/// Points per leaf.
const LEAF: usize = 8;
/// Points expected in the disk around an exit point that is integrated in closed form.
pub const INNER_POINTS: f32 = 64.0;

#[derive(Clone, Debug)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// Irradiance-weighted centre and the node's Et ΔA and area.
    centre: Vec3,
    flux: Rgb,
    area: f32,
    /// Children (`left`, `left + 1`) or, for a leaf, points [start, start + count).
    left: u32,
    start: u32,
    count: u32,
}

impl Node {
    /// Points [start, start + count), to be split and summed.
    fn leaf(start: usize, count: usize) -> Node {
        Node {
            lo: Vec3::ZERO,
            hi: Vec3::ZERO,
            centre: Vec3::ZERO,
            flux: Rgb::ZERO,
            area: 0.0,
            left: 0,
            start: start as u32,
            count: count as u32,
        }
    }
}

/// One translucent object's point cloud and its hierarchy.
#[derive(Clone, Debug)]
pub struct Cloud {
    pub object: u32,
    /// In tree order.
    pub points: Vec<Photon>,
    flux: Vec<Rgb>,
    pos: Vec<Vec3>,
    nodes: Vec<Node>,
    point_area: f32,
}

/// Total surface area of `object` (its primitives in BVH order, so every machine sums alike).
pub fn object_area(scene: &Scene, object: u32) -> f32 {
    scene
        .bvh
        .prims
        .iter()
        .filter(|p| p.object == object)
        .map(|p| p.shape.area())
        .sum()
}

/// The translucent objects of a scene, in object order.
pub fn translucent_objects(scene: &Scene) -> Vec<u32> {
    (0..scene.objects.len() as u32)
        .filter(|&o| {
            matches!(
                scene.materials[scene.objects[o as usize].material as usize],
                Material::Subsurface(_)
            )
        })
        .collect()
}

impl Cloud {
    /// The hierarchy over `points` (reordered into tree order).
    pub fn build(object: u32, points: Vec<Photon>, point_area: f32) -> Cloud {
        let n = points.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let pos: Vec<Vec3> = points.iter().map(|p| p.position()).collect();
        let mut nodes = Vec::new();
        if n > 0 {
            nodes.push(Node::leaf(0, n));
            split(&mut nodes, 0, &mut order, &pos);
        }
        let points: Vec<Photon> = order.iter().map(|&i| points[i as usize]).collect();
        let pos: Vec<Vec3> = order.iter().map(|&i| pos[i as usize]).collect();
        let flux: Vec<Rgb> = points.iter().map(|p| p.flux()).collect();
        let mut c = Cloud {
            object,
            points,
            flux,
            pos,
            nodes,
            point_area,
        };
        if n > 0 {
            c.sum(0);
        }
        c
    }

    /// The surface area each point stands for.
    pub fn point_area(&self) -> f32 {
        self.point_area
    }

    /// Fills a node's box, flux, area and centre from its points or children.
    fn sum(&mut self, i: usize) {
        let Node {
            left, start, count, ..
        } = self.nodes[i];
        let (lo, hi, flux, area, centre) = if left == 0 {
            let r = start as usize..(start + count) as usize;
            let mut lo = Vec3::splat(f32::INFINITY);
            let mut hi = Vec3::splat(f32::NEG_INFINITY);
            let mut f = Rgb::ZERO;
            let mut wsum = 0.0f32;
            let mut c = Vec3::ZERO;
            for k in r.clone() {
                lo = lo.min(self.pos[k]);
                hi = hi.max(self.pos[k]);
                f += self.flux[k];
                let w = luminance(self.flux[k]).max(1e-30);
                c += w * self.pos[k];
                wsum += w;
            }
            (lo, hi, f, self.point_area * count as f32, c / wsum)
        } else {
            self.sum(left as usize);
            self.sum(left as usize + 1);
            let (a, b) = (&self.nodes[left as usize], &self.nodes[left as usize + 1]);
            let (wa, wb) = (luminance(a.flux).max(1e-30), luminance(b.flux).max(1e-30));
            (
                a.lo.min(b.lo),
                a.hi.max(b.hi),
                a.flux + b.flux,
                a.area + b.area,
                (wa * a.centre + wb * b.centre) / (wa + wb),
            )
        };
        let n = &mut self.nodes[i];
        (n.lo, n.hi, n.flux, n.area, n.centre) = (lo, hi, flux, area, centre);
    }

    /// Mo(x) = ∫ Rd(|x − xi|) Et dA over the cloud, nodes standing in for their points
    /// where ΔA / d² < `error`.
    ///
    /// Rd peaks within a mean free path of x, often closer than the points' spacing; a
    /// plain sum there is at the mercy of the nearest one or two points. The disk of radius
    /// ρ around x (where `INNER_POINTS` are expected) is integrated in closed form instead
    /// (`rd_disk`), times the mean Et of the points inside it; the sum covers the rest.
    pub fn mo(&self, m: &Subsurface, x: Vec3, error: f32) -> Rgb {
        if self.nodes.is_empty() {
            return Rgb::ZERO;
        }
        let rho2 = INNER_POINTS / std::f32::consts::PI * self.point_area;
        let (mut inner, mut inner_n) = (Rgb::ZERO, 0u32);
        let mut sum = Rgb::ZERO;
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            let d2 = (x - node.centre).length_squared();
            let outside = x.cmplt(node.lo).any() || x.cmpgt(node.hi).any();
            if outside && node.area < error * d2 {
                sum += m.profile.rd(d2) * node.flux;
                continue;
            }
            if node.left == 0 || top + 2 > stack.len() {
                for k in node.start as usize..(node.start + node.count) as usize {
                    let r2 = (x - self.pos[k]).length_squared();
                    if r2 < rho2 {
                        inner += self.flux[k];
                        inner_n += 1;
                    } else {
                        sum += m.profile.rd(r2) * self.flux[k];
                    }
                }
            } else {
                stack[top] = node.left;
                stack[top + 1] = node.left + 1;
                top += 2;
            }
        }
        if inner_n > 0 {
            // Mean Et inside the disk (each point carries Et ΔA) times the disk's integral.
            sum += m.profile.rd_disk(rho2) * inner / (inner_n as f32 * self.point_area);
        }
        sum
    }
}

/// Median split of node `i` on its box's longest axis, ties broken by index: the same
/// points in the same order give the same tree.
fn split(nodes: &mut Vec<Node>, i: usize, order: &mut [u32], pos: &[Vec3]) {
    let (start, count) = (nodes[i].start as usize, nodes[i].count as usize);
    if count <= LEAF {
        return;
    }
    let r = &mut order[start..start + count];
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for &k in r.iter() {
        lo = lo.min(pos[k as usize]);
        hi = hi.max(pos[k as usize]);
    }
    let axis = (hi - lo).max_position();
    r.sort_unstable_by(|&a, &b| {
        pos[a as usize][axis]
            .total_cmp(&pos[b as usize][axis])
            .then(a.cmp(&b))
    });
    let half = count / 2;
    let left = nodes.len() as u32;
    for (s, c) in [(start, half), (start + half, count - half)] {
        nodes.push(Node::leaf(s, c));
    }
    nodes[i].left = left;
    split(nodes, left as usize, order, pos);
    split(nodes, left as usize + 1, order, pos);
}

/// Points uniform over `object`'s surface (stratified over its area), as (point, normal).
pub fn sample_points(
    scene: &Scene,
    object: u32,
    n: usize,
    seed: u64,
    iteration: u32,
) -> Vec<(Vec3, Vec3)> {
    let prims: Vec<&Shape> = scene
        .bvh
        .prims
        .iter()
        .filter(|p| p.object == object)
        .map(|p| &p.shape)
        .collect();
    let mut cdf = Vec::with_capacity(prims.len());
    let mut total = 0.0f64;
    for s in &prims {
        total += s.area() as f64;
        cdf.push(total);
    }
    if total <= 0.0 || n == 0 {
        return Vec::new();
    }
    let offset =
        Rng::keyed(seed, Domain::Subsurface, iteration, object as u64, u64::MAX).f32() as f64;
    (0..n)
        .into_par_iter()
        .map(|k| {
            let mut rng = Rng::keyed(seed, Domain::Subsurface, iteration, object as u64, k as u64);
            // A jittered Fibonacci lattice over the area: (k + ξ)/n along the primitives'
            // cumulative area, frac(k/φ + offset) across. The cloud sums a peaked irradiance
            // (a lamp's spot) over ΔA; iid points clump, and a 300-point spot then read ±5%.
            let u = (k as f64 + rng.f32() as f64) / n as f64 * total;
            let i = cdf.partition_point(|&c| c < u).min(prims.len() - 1);
            let below = if i == 0 { 0.0 } else { cdf[i - 1] };
            let along =
                (((u - below) / (cdf[i] - below).max(1e-300)) as f32).clamp(0.0, 0.999_999_94);
            let across = (k as f64 * 0.618_033_988_749_895 + offset).fract() as f32;
            let uv = glam::Vec2::new(along, across);
            let sp = match *prims[i] {
                Shape::Triangle { p, n } => triangle_point(p, n, sample_uniform_triangle(uv), 6),
                Shape::Sphere { center, radius } => {
                    sphere_point(center, radius, sample_uniform_sphere(uv))
                }
            };
            (sp.p, sp.ng)
        })
        .collect()
}

/// One translucent object's cloud as shipped: the object, each point's area ΔA, and the
/// points (Et ΔA as flux) in the order they were sampled.
#[derive(Clone, Debug, PartialEq)]
pub struct CloudArray {
    pub object: u32,
    pub point_area: f32,
    pub points: Vec<Photon>,
}

/// The point clouds of every translucent object: `points` spread over them by area (at
/// least 64 each), each point's Et ΔA from the global map.
pub fn compute(
    scene: &Scene,
    maps: &PhotonMaps,
    points: usize,
    seed: u64,
    iteration: u32,
) -> Vec<CloudArray> {
    let objects = translucent_objects(scene);
    let areas: Vec<f32> = objects.iter().map(|&o| object_area(scene, o)).collect();
    let all: f64 = areas.iter().map(|&a| a as f64).sum();
    objects
        .iter()
        .zip(&areas)
        .map(|(&o, &area)| {
            let Material::Subsurface(m) =
                &scene.materials[scene.objects[o as usize].material as usize]
            else {
                unreachable!("translucent_objects keeps subsurface materials only")
            };
            let n = ((points as f64 * area as f64 / all.max(1e-30)).round() as usize).max(64);
            let da = area / n as f32;
            let cloud: Vec<Photon> = sample_points(scene, o, n, seed, iteration)
                .into_par_iter()
                .filter_map(|(p, ng)| {
                    let e = maps.transmitted_irradiance(p, ng, |cos| m.enter_weight(cos));
                    Photon::new(p, ng, e * da, ng).ok()
                })
                .collect();
            CloudArray {
                object: o,
                point_area: da,
                points: cloud,
            }
        })
        .collect()
}
