//! The photon pass. Photon path i of a map draws only from the stream
//! (seed, map domain, i); paths run in fixed-size batches on rayon and are
//! collected in path order, so the map is the same for any thread count.

use super::projection::Projection;
use super::record::Photon;
use crate::materials::TransportMode;
use crate::path::{walk, Event, Step, Walk};
use crate::rng::{Domain, Rng};
use crate::scene::Scene;
use crate::Rgb;
use rayon::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MapKind {
    /// Every photon that lands on a non-specular surface.
    Global,
    /// Photons whose path from the light is one or more perfect specular bounces, then this hit.
    Caustic,
}

impl MapKind {
    fn domain(self) -> Domain {
        match self {
            MapKind::Global => Domain::GlobalPhotons,
            MapKind::Caustic => Domain::CausticPhotons,
        }
    }
}

/// What one map's pass did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShootStats {
    pub emitted: u64,
    pub stored: u64,
    pub seconds: f64,
    /// Emitted through projection maps (toward specular objects only).
    pub projected: bool,
    /// Set when the pass gave up because photons found nowhere to land.
    pub warning: Option<String>,
}

impl ShootStats {
    /// Fraction of emitted paths that stored a photon (for the caustic map: the caustic yield).
    pub fn yield_fraction(&self) -> f64 {
        if self.emitted == 0 {
            0.0
        } else {
            self.stored as f64 / self.emitted as f64
        }
    }
}

const BATCH: u64 = 8192;
/// Safety cap for albedo-1 loops; high enough that ρ^MAX_BOUNCES is negligible for ρ ≤ 0.99.
const MAX_BOUNCES: u32 = 4096;
/// Give up when fewer than 1 photon per `GIVE_UP_RATIO` paths was stored after `GIVE_UP_AFTER` paths.
const GIVE_UP_AFTER: u64 = 100_000;
const GIVE_UP_RATIO: u64 = 1024;

/// Traces photon path `index`; stores photons (with unnormalised flux: the caller divides by paths emitted).
/// A photon before compression; flux not yet divided by the number of paths emitted.
#[derive(Clone, Copy)]
struct RawPhoton {
    p: glam::Vec3,
    wi: glam::Vec3,
    flux: Rgb,
    n: glam::Vec3,
    /// Segments from the light (1 = direct).
    depth: u32,
}

fn trace_path(
    scene: &Scene,
    kind: MapKind,
    projection: Option<&Projection>,
    (seed, iteration): (u64, u32),
    index: u64,
    max_segments: u32,
    out: &mut Vec<RawPhoton>,
) {
    let mut rng = Rng::keyed(seed, kind.domain(), iteration, index, 0);
    let distr = projection.map_or(&scene.light_distr, |p| &p.light_distr);
    let Some((li, pmf)) = distr.sample_pmf(rng.f32()) else {
        return;
    };
    let light = &scene.lights[li];
    let e = match projection {
        Some(pm) => pm.sample_le(light, &mut rng, &scene.bvh.prims),
        None => light.sample_le(&mut rng, &scene.bvh.prims),
    };
    let Some(e) = e else {
        return;
    };
    let cfg = Walk {
        mode: TransportMode::Importance,
        max_vertices: MAX_BOUNCES,
        roulette: true,
        roulette_from: 0,
    };
    // A caustic photon goes on only through delta lobes (below), so every vertex it reaches
    // ends a specular chain from the light.
    walk(
        scene,
        e.ray,
        e.beta / pmf,
        0.0,
        &cfg,
        &mut rng,
        None,
        |ev, _| {
            let Event::Vertex(v) = ev else {
                return Step::Stop;
            };
            let Some(sh) = &v.sh else {
                return Step::Stop;
            };
            let depth = v.bounces + 1;
            if depth > max_segments {
                return Step::Stop;
            }
            let mut step = Step::Scatter;
            // A traced material carries photons on as a specular bounce does.
            if !sh.material.is_traced() {
                let store = match kind {
                    MapKind::Global => true,
                    MapKind::Caustic => v.bounces > 0,
                };
                if store {
                    out.push(RawPhoton {
                        p: sh.sp.p,
                        wi: v.wo,
                        flux: v.beta,
                        n: sh.sp.ng,
                        depth,
                    });
                }
                if kind == MapKind::Caustic {
                    // A mixed material's mirror lobe carries the chain on; nothing else does.
                    if !sh.material.is_mixed() {
                        return Step::Stop;
                    }
                    step = Step::ScatterDelta;
                }
            }
            if depth == max_segments {
                return Step::Stop;
            }
            step
        },
    );
}

/// How a map's photons leave the lights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Emission {
    /// By each light's own emission distribution.
    Full,
    /// Toward perfect specular objects only (projection maps); caustic map only, where every
    /// stored path starts with a specular hit. Falls back to `Full` without specular objects.
    Projected,
}

/// Shoots photons until `budget` are stored. Paths are kept whole, so the map holds the budget
/// plus at most the photons of the last path (truncating it would bias its deeper bounces).
/// Paths end after `max_segments` segments from the light (the longest photon path a lookup
/// under the render's `max_depth` can use). Returns the map (flux normalised by paths emitted).
pub fn shoot(
    scene: &Scene,
    kind: MapKind,
    emission: Emission,
    budget: usize,
    seed: u64,
    max_segments: u32,
) -> (Vec<Photon>, ShootStats) {
    shoot_iteration(scene, kind, emission, budget, seed, 0, max_segments)
}

/// `shoot` for iteration `iteration` of a progressive render: path i draws from the stream
/// (seed, map domain, iteration, i); iteration 0 is `shoot`'s map.
pub fn shoot_iteration(
    scene: &Scene,
    kind: MapKind,
    emission: Emission,
    budget: usize,
    seed: u64,
    iteration: u32,
    max_segments: u32,
) -> (Vec<Photon>, ShootStats) {
    let t0 = std::time::Instant::now();
    assert!(
        kind == MapKind::Caustic || emission == Emission::Full,
        "projection maps would bias the global map"
    );
    let mut stats = ShootStats::default();
    if budget == 0 || scene.light_distr.is_empty() {
        return (Vec::new(), stats);
    }
    let projection = match emission {
        Emission::Projected => Projection::new(scene),
        Emission::Full => None,
    };
    stats.projected = projection.is_some();
    // Per path: the photons it stored, in order.
    let mut paths: Vec<Vec<RawPhoton>> = Vec::new();
    let mut stored = 0usize;
    let mut next = 0u64;
    while stored < budget {
        let batch: Vec<Vec<RawPhoton>> = (next..next + BATCH)
            .into_par_iter()
            .map(|i| {
                let mut v = Vec::new();
                trace_path(
                    scene,
                    kind,
                    projection.as_ref(),
                    (seed, iteration),
                    i,
                    max_segments,
                    &mut v,
                );
                v
            })
            .collect();
        next += BATCH;
        for v in batch {
            if stored >= budget {
                break;
            }
            stored += v.len();
            paths.push(v);
        }
        if next >= GIVE_UP_AFTER && (stored as u64) * GIVE_UP_RATIO < next {
            stats.warning = Some(format!(
                "{kind:?} map: only {stored} photons stored after {next} emitted; photons have nowhere to land, stopping"
            ));
            break;
        }
    }
    // Emitted = the paths up to the one that stored the last photon (Jensen).
    let emitted = paths.len() as u64;
    let scale = 1.0 / emitted.max(1) as f32;
    let mut photons = Vec::with_capacity(stored);
    for r in paths.into_iter().flatten() {
        // Non-finite photons are rejected here, before they are stored.
        if let Ok(p) = Photon::new(r.p, r.wi, r.flux * scale, r.n) {
            photons.push(p.with_depth(r.depth));
        }
    }
    stats.emitted = emitted;
    stats.stored = photons.len() as u64;
    stats.seconds = t0.elapsed().as_secs_f64();
    (photons, stats)
}
