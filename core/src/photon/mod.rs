//! Photon mapping (Jensen): the photon pass (`shoot`), the compressed photon
//! record (`record`), the kD-tree (`kdtree`), radiance estimates, precomputed
//! radiance photons (Christensen) and final gathering, wired into the camera
//! integrator through [`PhotonEstimates`].

pub mod bandwidth;
pub mod hash_grid;
pub mod irradiance_cache;
pub mod kdtree;
pub mod projection;
pub mod record;
pub mod shoot;
pub mod subsurface;

use crate::materials::TransportMode;
use crate::math::INV_PI;
use crate::scene::Scene;
use crate::shading::Shading;
use crate::Rgb;
use glam::Vec3;
use kdtree::{KdTree, Neighbor};
use rayon::prelude::*;
use record::Photon;
use std::cell::RefCell;
use std::f32::consts::PI;

/// Photon-mapping settings; every one is in the scene's `render.integrator.pm` section and on the CLI.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhotonSettings {
    pub global_photons: usize,
    pub caustic_photons: usize,
    pub global_k: usize,
    pub caustic_k: usize,
    pub global_radius: f32,
    pub caustic_radius: f32,
    pub gather_rays: u32,
    pub precomputed_radiance: bool,
    /// Most perfect-specular bounces a gather ray follows before it gives up.
    pub gather_specular_bounces: u32,
    /// Emit caustic photons toward specular objects only (projection maps).
    pub caustic_projection: bool,
    /// Irradiance caching of final gathering (`enabled` as the scene analysis decided).
    #[serde(default)]
    pub ic: irradiance_cache::IcSettings,
    /// Choose `caustic_k` from the shot caustic map (`bandwidth::choose`) before anything is
    /// estimated from it; the light pass then records the chosen value here and clears the
    /// flag (a time budget sets it, see `integrators::budget`).
    #[serde(default)]
    pub choose_caustic_k: bool,
    /// Wall seconds the irradiance cache's pre-pass may take: the light pass then measures a
    /// probe pre-pass at few rays and gives the records the rays that fit (at most `ic.rays`),
    /// records the count in `ic.rays` and clears this (a time budget sets it, see
    /// `integrators::budget::ic_seconds_for`).
    #[serde(default)]
    pub ic_budget_seconds: Option<f32>,
    /// Wall seconds the light pass may take (shooting, the maps' trees, the precomputed
    /// irradiance): the light pass then times a probe map of a sixteenth of `global_photons`
    /// and shoots the global photons that fit (at most `global_photons`), records the count
    /// there and clears this (a time budget sets it, see `integrators::budget::light_seconds_for`).
    #[serde(default)]
    pub light_budget_seconds: Option<f32>,
    /// Irradiance points over all translucent objects' surfaces (0: no subsurface pass).
    #[serde(default)]
    pub subsurface_points: usize,
    /// The subsurface hierarchy's error bound ε (a node stands for its points when ΔA/d² < ε).
    #[serde(default)]
    pub subsurface_error: f32,
}

/// Minimum cosine between a query's normal and a photon's surface normal for the photon to count.
const NORMAL_COMPAT: f32 = 0.7;
/// Cone filter constant (Jensen): weights fall from 1 at the centre to 1 - 1/K at radius r.
const CONE_K: f32 = 1.1;

/// Built maps, ready for lookups (rebuilt on each worker from the photon arrays).
pub struct PhotonMaps {
    pub settings: PhotonSettings,
    pub max_depth: u32,
    pub global: KdTree,
    pub caustic: KdTree,
    /// Irradiance at every 4th global photon (flux field = irradiance, same normal).
    pub precomputed: KdTree,
    /// Deepest photon in each map (segments from the light): a lookup whose depth limit is at
    /// least this needs no depth test, and the precomputed irradiance (which counts every
    /// global photon) holds for it.
    pub global_max_depth: u32,
    pub caustic_max_depth: u32,
    /// Irradiance records for final gathering at Lambertian camera hits, when enabled.
    pub cache: Option<irradiance_cache::IrradianceCache>,
    /// Translucent objects' point clouds, when the subsurface pass ran.
    pub subsurface: Vec<subsurface::Cloud>,
    pub build_seconds: f64,
    pub precompute_seconds: f64,
}

thread_local! {
    static SCRATCH: RefCell<Vec<Neighbor>> = const { RefCell::new(Vec::new()) };
}

/// The neighbour that set the search radius, when the query found all k: it lies on the disk's
/// edge, and counting it biases Σ Φ / (π r²) by k/(k−1) (for Poisson photons, the k−1 inside
/// are uniform over the disk). None when the radius was the maximum radius.
fn boundary_photon(nb: &[Neighbor], k: usize) -> Option<usize> {
    if nb.len() < k {
        return None;
    }
    nb.iter()
        .enumerate()
        .max_by(|a, b| a.1.d2.total_cmp(&b.1.d2))
        .map(|(i, _)| i)
}

pub(crate) fn compatible(p: &Photon, n: Vec3) -> bool {
    p.normal().dot(n) >= NORMAL_COMPAT && p.wi().dot(n) > 0.0
}

/// `compatible` for a radiance estimate at `sh`: a transmissive surface also takes the
/// photons that arrived from its other side (its BSDF carries them through).
pub(crate) fn compatible_at(p: &Photon, sh: &Shading) -> bool {
    p.normal().dot(sh.sp.ng) >= NORMAL_COMPAT && sh.arrives_on_shaded_side(p.wi())
}

impl PhotonMaps {
    /// Builds the kD-trees and, if enabled, computes the precomputed irradiance photons.
    pub fn build(
        global: Vec<Photon>,
        caustic: Vec<Photon>,
        settings: PhotonSettings,
        max_depth: u32,
    ) -> PhotonMaps {
        Self::build_with_input(global, caustic, settings, max_depth).0
    }

    /// Like `build`, and also returns the precomputed irradiance photons before their tree
    /// reorders them: the array a worker's `from_parts` takes to rebuild the same maps.
    pub fn build_with_input(
        global: Vec<Photon>,
        caustic: Vec<Photon>,
        settings: PhotonSettings,
        max_depth: u32,
    ) -> (PhotonMaps, Vec<Photon>) {
        let mut maps = Self::from_parts(global, caustic, Some(Vec::new()), settings, max_depth);
        let pre = maps.precompute();
        (maps, pre)
    }

    /// Computes the precomputed irradiance photons (if enabled) of maps built with an empty
    /// list, and returns them before their tree reorders them.
    pub fn precompute(&mut self) -> Vec<Photon> {
        let t1 = std::time::Instant::now();
        let pre = if self.settings.precomputed_radiance {
            self.precomputed_input()
        } else {
            Vec::new()
        };
        self.precomputed = KdTree::build(pre.clone());
        self.precompute_seconds = t1.elapsed().as_secs_f64();
        pre
    }

    /// Like `build`, but with precomputed irradiance photons already computed (by
    /// [`PhotonMaps::precomputed_input`] elsewhere, e.g. once on the coordinator): the
    /// result is identical to `build`'s.
    pub fn from_parts(
        global: Vec<Photon>,
        caustic: Vec<Photon>,
        precomputed: Option<Vec<Photon>>,
        settings: PhotonSettings,
        max_depth: u32,
    ) -> PhotonMaps {
        let t0 = std::time::Instant::now();
        let (global, caustic) = rayon::join(|| KdTree::build(global), || KdTree::build(caustic));
        let build_seconds = t0.elapsed().as_secs_f64();
        let t1 = std::time::Instant::now();
        let deepest = |t: &KdTree| t.photons.par_iter().map(Photon::depth).max().unwrap_or(0);
        let mut maps = PhotonMaps {
            settings,
            max_depth,
            global_max_depth: deepest(&global),
            cache: None,
            subsurface: Vec::new(),
            caustic_max_depth: deepest(&caustic),
            global,
            caustic,
            precomputed: KdTree::build(Vec::new()),
            build_seconds,
            precompute_seconds: 0.0,
        };
        if settings.precomputed_radiance {
            let pre = precomputed.unwrap_or_else(|| maps.precomputed_input());
            maps.precomputed = KdTree::build(pre);
        }
        maps.precompute_seconds = t1.elapsed().as_secs_f64();
        maps
    }

    /// Irradiance at every 4th global photon (in tree order), before its own tree is built.
    pub fn precomputed_input(&self) -> Vec<Photon> {
        self.global
            .photons
            .par_iter()
            .enumerate()
            .filter(|(i, _)| i % 4 == 0)
            .filter_map(|(_, p)| {
                let e = self.irradiance(p.position(), p.normal());
                record::rgbe_encode(e)
                    .ok()
                    .map(|rgbe| Photon { rgbe, ..*p })
            })
            .collect()
    }

    /// Irradiance at `p` (normal `n`) from the k nearest global photons, each weighted by
    /// `weight(cos θ)` of its incidence: what enters a translucent surface (weight = Ft).
    pub fn transmitted_irradiance(&self, p: Vec3, n: Vec3, weight: impl Fn(f32) -> f32) -> Rgb {
        let s = &self.settings;
        SCRATCH.with_borrow_mut(|nb| {
            let r2 = self.global.knn(p, s.global_k, s.global_radius, nb);
            if nb.is_empty() || r2 <= 0.0 {
                return Rgb::ZERO;
            }
            let edge = boundary_photon(nb, s.global_k);
            let mut sum = Rgb::ZERO;
            for (i, x) in nb.iter().enumerate() {
                let ph = &self.global.photons[x.index as usize];
                if Some(i) != edge && compatible(ph, n) {
                    sum += ph.flux() * weight(ph.wi().dot(n));
                }
            }
            sum / (PI * r2)
        })
    }

    /// Irradiance E at `p` with normal `n` from the k nearest global photons.
    pub fn irradiance(&self, p: Vec3, n: Vec3) -> Rgb {
        // × 1.0 is exact: the same sums as ever.
        self.transmitted_irradiance(p, n, |_| 1.0)
    }

    /// Radiance estimate L = Σ f Φ / (π r²) from the k nearest photons of `tree`, with the cone
    /// filter if `cone`, and the squared search radius it used. Photons deeper than
    /// `max_photon_depth` segments are left out of the sum (as incompatible ones are): their
    /// paths with the camera's would exceed `max_depth`.
    #[allow(clippy::too_many_arguments)]
    pub fn radiance_estimate(
        &self,
        tree: &KdTree,
        k: usize,
        max_r: f32,
        sh: &Shading,
        cone: bool,
        max_photon_depth: u32,
    ) -> (Rgb, f32) {
        self.estimate_with(tree, k, max_r, sh, cone, max_photon_depth, |wi| {
            sh.material.eval(sh.wo_local, wi, TransportMode::Radiance)
        })
    }

    /// Σ f(wi) Φ / (π r²) for a given `f` of the photon's local incident direction.
    #[allow(clippy::too_many_arguments)]
    pub fn estimate_with(
        &self,
        tree: &KdTree,
        k: usize,
        max_r: f32,
        sh: &Shading,
        cone: bool,
        max_photon_depth: u32,
        f: impl Fn(Vec3) -> Rgb,
    ) -> (Rgb, f32) {
        SCRATCH.with_borrow_mut(|nb| {
            let r2 = tree.knn(sh.sp.p, k, max_r, nb);
            if nb.is_empty() || r2 <= 0.0 {
                return (Rgb::ZERO, r2);
            }
            let r = r2.sqrt();
            let edge = boundary_photon(nb, k);
            let mut sum = Rgb::ZERO;
            for (i, x) in nb.iter().enumerate() {
                let ph = &tree.photons[x.index as usize];
                if Some(i) == edge || !compatible_at(ph, sh) || ph.depth() > max_photon_depth {
                    continue;
                }
                let f = f(sh.frame.to_local(ph.wi())) * sh.bump_shadowing(ph.wi());
                let w = if cone {
                    1.0 - x.d2.sqrt() / (CONE_K * r)
                } else {
                    1.0
                };
                sum += f * ph.flux() * w;
            }
            let norm = if cone {
                1.0 - 2.0 / (3.0 * CONE_K)
            } else {
                1.0
            };
            (sum / (norm * PI * r2), r2)
        })
    }

    /// (ρ/π) E from the nearest precomputed irradiance photon with a compatible normal.
    pub fn precomputed_lookup(&self, sh: &Shading, lambertian: Rgb) -> Rgb {
        // The nearest one with a compatible normal, however many incompatible ones are
        // nearer: giving up (black) when the few nearest lay on another surface (a corner,
        // the far side of a thin wall) darkened such regions by up to 30%.
        let n = sh.sp.ng;
        let best = self
            .precomputed
            .nearest_where(sh.sp.p, self.settings.global_radius, |ph| {
                ph.normal().dot(n) >= NORMAL_COMPAT
            });
        match best {
            Some(x) => lambertian * INV_PI * self.precomputed.photons[x.index as usize].flux(),
            None => Rgb::ZERO,
        }
    }
}

/// Everything the photon pass produced for one render.
pub struct PhotonPass {
    pub global: Vec<Photon>,
    pub caustic: Vec<Photon>,
    pub global_stats: shoot::ShootStats,
    pub caustic_stats: shoot::ShootStats,
}

/// Shoots both maps with the scene's seed. Under `max_depth` (scattering events of a whole
/// path, as for camera paths: a path has at most `max_depth + 1` segments), a caustic photon
/// (first used one camera segment from the eye) can use `max_depth` segments and a global
/// photon (first used at a gather hit, two segments from the eye) `max_depth - 1`.
pub fn shoot_maps(
    scene: &Scene,
    settings: &PhotonSettings,
    seed: u64,
    max_depth: u32,
) -> PhotonPass {
    shoot_maps_iteration(scene, settings, seed, 0, max_depth)
}

/// `shoot_maps` for iteration `iteration` of a progressive render (iteration 0 is `shoot_maps`).
pub fn shoot_maps_iteration(
    scene: &Scene,
    settings: &PhotonSettings,
    seed: u64,
    iteration: u32,
    max_depth: u32,
) -> PhotonPass {
    let (global, global_stats) =
        shoot_global(scene, settings.global_photons, seed, iteration, max_depth);
    let (caustic, caustic_stats) = shoot_caustic(scene, settings, seed, iteration, max_depth);
    PhotonPass {
        global,
        caustic,
        global_stats,
        caustic_stats,
    }
}

/// The global map of `shoot_maps_iteration` with `count` photons: each path is keyed by its
/// index, so a map of fewer photons is the start of a map of more.
pub fn shoot_global(
    scene: &Scene,
    count: usize,
    seed: u64,
    iteration: u32,
    max_depth: u32,
) -> (Vec<Photon>, shoot::ShootStats) {
    shoot::shoot_iteration(
        scene,
        shoot::MapKind::Global,
        shoot::Emission::Full,
        count,
        seed,
        iteration,
        max_depth.saturating_sub(1),
    )
}

/// The caustic map of `shoot_maps_iteration`.
pub fn shoot_caustic(
    scene: &Scene,
    settings: &PhotonSettings,
    seed: u64,
    iteration: u32,
    max_depth: u32,
) -> (Vec<Photon>, shoot::ShootStats) {
    let emission = if settings.caustic_projection {
        shoot::Emission::Projected
    } else {
        shoot::Emission::Full
    };
    shoot::shoot_iteration(
        scene,
        shoot::MapKind::Caustic,
        emission,
        settings.caustic_photons,
        seed,
        iteration,
        max_depth,
    )
}
