//! One random walk for every path the renderer traces: camera paths, photon paths and
//! final-gather rays. The walk intersects, orients the hit (`Shading`), asks the caller's
//! visitor what to do there, and if told to go on samples the BSDF, checks that a
//! reflection leaves on its own side, updates the throughput `beta` (with Russian roulette
//! for photons) and spawns the next ray. Random numbers are drawn in one fixed order per
//! vertex (the visitor's, then the BSDF's `u_lobe`, `u`, then the roulette's), which is what
//! keeps every caller's stream the same as before they shared this code.
//!
//! With a vertex buffer the walk records each vertex with its forward and reverse area
//! densities (pbrt-v4's `pdfFwd`/`pdfRev`; 0 with `delta` set for a perfect specular
//! scattering), which bidirectional methods need for their MIS weights.

use crate::geometry::Ray;
use crate::materials::TransportMode;
use crate::math::luminance;
use crate::rng::Rng;
use crate::scene::{Intersection, Scene};
use crate::shading::Shading;
use crate::Rgb;
use glam::Vec3;

/// A scattering point of a path.
#[derive(Clone)]
pub struct PathVertex<'a> {
    pub hit: Intersection,
    /// Toward the previous vertex (unit).
    pub wo: Vec3,
    /// None when a one-sided reflector is seen from behind: the path ends black there.
    pub sh: Option<Shading<'a>>,
    /// Throughput from the path's start up to (not including) scattering here.
    pub beta: Rgb,
    /// Scattering events before this vertex.
    pub bounces: u32,
    /// Area density of sampling this vertex from the previous one (0 after a delta lobe).
    pub pdf_fwd: f32,
    /// Area density of sampling the previous vertex from this one, in the reverse direction;
    /// set once the walk has scattered here (0 until then, and for delta lobes).
    pub pdf_rev: f32,
    /// Every lobe of the material here is a Dirac delta (no connection or light sample).
    pub delta: bool,
    /// The previous vertex scattered toward this one by a delta lobe (a mixed material's
    /// mirror lobe included): what MIS needs, per sample.
    pub delta_in: bool,
}

impl PathVertex<'_> {
    pub fn p(&self) -> Vec3 {
        self.hit.sp.p
    }
}

/// What the visitor sees.
pub enum Event<'v, 'a> {
    /// The ray left the scene carrying `beta`. `pdf_dir`: the solid-angle density its
    /// direction was sampled with (0 for the walk's first ray, whose density the caller
    /// knows, and after a delta lobe, with `delta` set).
    Escaped {
        ray: &'v Ray,
        beta: Rgb,
        bounces: u32,
        pdf_dir: f32,
        delta: bool,
    },
    Vertex(&'v PathVertex<'a>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    Scatter,
    /// Scatter, but go on only if the sample took a delta lobe: a mixed material whose other
    /// lobes the visitor estimated itself (pm's and ppm's perfect specular bounces).
    ScatterDelta,
    Stop,
}

#[derive(Clone, Copy, Debug)]
pub struct Walk {
    pub mode: TransportMode,
    /// Most vertices (intersections) the walk visits; a safety cap, depth rules are the visitor's.
    pub max_vertices: u32,
    /// Russian roulette with survival ∝ the throughput change (photons: constant flux).
    pub roulette: bool,
    /// Scattering events before the roulette starts (Mitsuba's `rr_depth`; 0: from the first).
    pub roulette_from: u32,
}

impl Walk {
    /// A walk without Russian roulette (the visitor decides where it ends).
    pub fn without_roulette(mode: TransportMode, max_vertices: u32) -> Walk {
        Walk {
            mode,
            max_vertices,
            roulette: false,
            roulette_from: 0,
        }
    }
}

/// Converts a solid-angle density at `from` into an area density at the hit `to`.
pub fn solid_angle_to_area(pdf: f32, from: Vec3, to: &Intersection) -> f32 {
    let d = to.sp.p - from;
    let d2 = d.length_squared();
    if d2 <= 0.0 {
        return 0.0;
    }
    pdf * to.sp.ng.dot(d).abs() / (d2 * d2.sqrt())
}

/// Walks from `ray` with throughput `beta`; `pdf_dir` is the solid-angle density with which
/// `ray`'s direction was sampled (for the first vertex's `pdf_fwd`; 0 if unknown). Vertices go
/// into `record` when given.
#[allow(clippy::too_many_arguments)]
pub fn walk<'a>(
    scene: &'a Scene,
    mut ray: Ray,
    mut beta: Rgb,
    mut pdf_dir: f32,
    cfg: &Walk,
    rng: &mut Rng,
    mut record: Option<&mut Vec<PathVertex<'a>>>,
    mut visit: impl FnMut(Event<'_, 'a>, &mut Rng) -> Step,
) {
    let mut bounces = 0u32;
    let mut delta_in = false;
    while bounces < cfg.max_vertices {
        let Some(hit) = scene.intersect(&ray) else {
            visit(
                Event::Escaped {
                    ray: &ray,
                    beta,
                    bounces,
                    pdf_dir: if delta_in { 0.0 } else { pdf_dir },
                    delta: delta_in,
                },
                rng,
            );
            return;
        };
        let wo = -ray.d.normalize();
        let sh = Shading::new(scene, &hit, wo);
        let v = PathVertex {
            hit,
            wo,
            delta: sh.as_ref().is_some_and(|s| s.material.is_delta()),
            sh,
            beta,
            bounces,
            delta_in,
            pdf_fwd: if delta_in {
                0.0
            } else {
                solid_angle_to_area(pdf_dir, ray.o, &hit)
            },
            pdf_rev: 0.0,
        };
        let step = visit(Event::Vertex(&v), rng);
        let Some(sh) = v.sh.clone() else {
            return;
        };
        let index = record.as_ref().map(|r| r.len());
        if let Some(r) = record.as_deref_mut() {
            r.push(v);
        }
        if step == Step::Stop {
            return;
        }
        // One event per bounce: lobe, direction, roulette.
        rng.begin_event();
        let Some(bs) = sh
            .material
            .sample(sh.wo_local, rng.f32(), rng.vec2(), cfg.mode)
            .filter(|bs| bs.delta || step != Step::ScatterDelta)
        else {
            return;
        };
        let wi = sh.frame.to_world(bs.wi);
        // Reflection must leave on the side it came from (shading normals can disagree).
        let reflected = bs.wi.z * sh.wo_local.z > 0.0;
        if reflected && (wi.dot(sh.sp.ng) > 0.0) != (wo.dot(sh.sp.ng) > 0.0) {
            return;
        }
        let mut new_beta = beta * bs.weight() * sh.bump_shadowing_mode(wi, cfg.mode);
        if cfg.mode == TransportMode::Importance && sh.sp.ns != sh.sp.ng {
            new_beta *= sh.shading_normal_correction(wi);
        }
        if cfg.roulette && bounces >= cfg.roulette_from {
            let q = (luminance(new_beta) / luminance(beta).max(1e-30)).min(1.0);
            if q.is_nan() || q <= 0.0 || rng.f32() >= q {
                return;
            }
            beta = new_beta / q;
        } else {
            beta = new_beta;
            if beta == Rgb::ZERO {
                return;
            }
        }
        // The reverse density of the previous vertex: sampling wo from wi here.
        if let (Some(r), Some(i)) = (record.as_deref_mut(), index) {
            if i > 0 && !bs.delta {
                let pdf_rev = sh.material.pdf_rev(sh.wo_local, bs.wi, cfg.mode);
                let prev = r[i - 1].hit;
                r[i - 1].pdf_rev = solid_angle_to_area(pdf_rev, sh.sp.p, &prev);
            }
        }
        delta_in = bs.delta;
        pdf_dir = if bs.delta { 0.0 } else { bs.pdf };
        bounces += 1;
        ray = sh.sp.spawn_ray(wi);
    }
}
