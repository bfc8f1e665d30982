//! `ppm`: progressive photon mapping in the probabilistic formulation of Knaus & Zwicker
//! (2011). Every iteration shoots a fresh photon map (each photon's path from its own stream,
//! keyed by the iteration) and renders an ordinary image: camera paths pass through perfect
//! specular surfaces and, at their first non-specular vertex, estimate all light arriving
//! there (direct included) from the photons within radius rᵢ:
//!
//! L = Σ f(wo, wp) Φp / (π rᵢ²),   rᵢ = r₁ · i^((α−1)/2),  i = 1, 2, …
//!
//! The iterations' images average (the film's weights do it). With α ∈ (0, 1) the radius
//! shrinks slowly enough that variance still falls as 1/N while the bias (∝ rᵢ²) vanishes:
//! the average converges to the true image. Emission is counted where a camera path meets it
//! before its first non-specular vertex (E S* L); the merge supplies the rest.
//!
//! Photons are the global map's (stored at every non-specular hit, the first one too), with
//! their depth: a merge after b specular camera bounces counts photons of depth ≤ D − b, so
//! that merged paths respect `max_depth` D as `pt`'s do. Photons count only on surfaces whose
//! normal agrees with the query's (as `pm`'s estimates), which keeps light from leaking
//! through thin walls and around corners.

use super::registry::{
    self, Integrator, IntegratorLimits, IterationData, ParamError, PixelContext, Prepare,
    Registration,
};
use super::sections::{SectionReader, SectionWriter};
use super::RenderSettings;
use crate::film::{PixelAccumulator, TileStats};
use crate::geometry::Ray;
use crate::materials::TransportMode;
use crate::path::{walk, Event, Step, Walk};
use crate::photon::kdtree::{KdTree, Neighbor};
use crate::photon::record::Photon;
use crate::photon::shoot::{shoot_iteration, Emission, MapKind};
use crate::rng::Rng;
use crate::scene::Scene;
use crate::shading::{direct_lighting, emitted, Shading};
use crate::Rgb;
use std::any::Any;
use std::cell::RefCell;
use std::f32::consts::PI;
use std::sync::Arc;
use std::time::Instant;

/// Parameters of `ppm`.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PpmDesc {
    /// Photons stored per iteration.
    pub photons: u32,
    /// The first iteration's merge radius in scene units; default: the radius whose disk
    /// would hold 20 photons if the map covered every surface evenly.
    pub radius: Option<f32>,
    /// The radius schedule's α in (0, 1): rᵢ = r₁ · i^((α−1)/2).
    pub alpha: f32,
}

impl Default for PpmDesc {
    fn default() -> Self {
        PpmDesc {
            photons: 100_000,
            radius: None,
            alpha: 0.75,
        }
    }
}

/// Resolved `ppm` parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PpmSettings {
    /// Photons stored per iteration.
    pub photons: u32,
    /// r₁, the first iteration's merge radius.
    pub radius: f32,
    /// α of the radius schedule.
    pub alpha: f32,
}

/// Knaus & Zwicker's radius for (0-based) `iteration`: rᵢ = r₁ · i^((α−1)/2), i = iteration + 1.
/// `ppm`, `bpm` and `vcm` share it.
pub fn merge_radius(r1: f32, alpha: f32, iteration: u32) -> f32 {
    r1 * ((iteration + 1) as f32).powf(0.5 * (alpha - 1.0))
}

/// Photons a first-iteration disk holds on average under the default radius.
const DEFAULT_DISK_PHOTONS: f32 = 20.0;

impl PpmSettings {
    /// The default r₁ puts about 20 photons in a disk if the map spread evenly over every
    /// surface: π r₁² · photons / area = 20.
    pub fn from_desc(d: &PpmDesc, scene: &Scene) -> PpmSettings {
        let area: f32 =
            scene.bvh.prims.iter().map(|p| p.shape.area()).sum::<f32>() + scene.instances.area();
        let radius = d.radius.unwrap_or_else(|| {
            (DEFAULT_DISK_PHOTONS * area / (PI * d.photons.max(1) as f32)).sqrt()
        });
        PpmSettings {
            photons: d.photons,
            radius,
            alpha: d.alpha,
        }
    }

    /// rᵢ for iteration `iteration` (0-based).
    pub fn radius_at(&self, iteration: u32) -> f32 {
        merge_radius(self.radius, self.alpha, iteration)
    }
}

/// One iteration's photons (shoot order, what a worker rebuilds the tree from) and tree.
pub struct PpmData {
    pub settings: PpmSettings,
    pub photons: Vec<Photon>,
    pub tree: KdTree,
    /// This iteration's merge radius.
    pub radius: f32,
}

impl PpmData {
    pub fn from_photons(settings: PpmSettings, iteration: u32, photons: Vec<Photon>) -> PpmData {
        PpmData {
            settings,
            tree: KdTree::build(photons.clone()),
            photons,
            radius: settings.radius_at(iteration),
        }
    }
}

pub static REGISTRATION: Registration = Registration {
    name: "ppm",
    summary: "progressive photon mapping: a fresh map per iteration, a shrinking radius",
    iterates: true,
    light_path_per_sample: false,
    connects_to_camera: false,
    unbiased: false,
    subsurface_profile: false,
    parse: registry::parse_params::<PpmDesc>,
    defaults: registry::default_params::<PpmDesc>,
    resolve: |params, scene| {
        let p: PpmDesc = registry::typed_params(params)?;
        if let Some(v) = p.radius.filter(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(ParamError::new(
                "radius",
                format!("merge radius must be finite and > 0 (got {v})"),
            ));
        }
        if !(p.alpha > 0.0 && p.alpha < 1.0) {
            return Err(ParamError::new(
                "alpha",
                format!("alpha must lie in (0, 1) (got {})", p.alpha),
            ));
        }
        if p.photons == 0 {
            return Err(ParamError::new(
                "photons",
                "photons per iteration must be ≥ 1",
            ));
        }
        Ok(Arc::new(PpmSettings::from_desc(&p, scene)))
    },
    from_settings: registry::typed_settings::<PpmSettings>,
};

impl Integrator for PpmSettings {
    fn name(&self) -> &'static str {
        REGISTRATION.name
    }
    fn settings_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("settings serialise")
    }
    fn check_limits(&self, l: &IntegratorLimits) -> Result<(), String> {
        if self.photons as u64 > l.max_photons {
            return Err(format!(
                "{} photons per iteration exceed the limit of {}",
                self.photons, l.max_photons
            ));
        }
        Ok(())
    }
    fn prepare(&self, scene: &Scene, render: &RenderSettings, iteration: u32) -> Prepare {
        let (data, report) = prepare(scene, self, render.max_depth, render.seed, iteration);
        Prepare::unchanged(Arc::new(*self), data, Some(Arc::new(report)))
    }
    fn decode(
        &self,
        _: &RenderSettings,
        iteration: u32,
        sections: &mut SectionReader,
    ) -> Result<Box<dyn IterationData>, String> {
        let photons = sections.take_photons(PHOTONS)?;
        Ok(Box::new(PpmData::from_photons(*self, iteration, photons)))
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

const PHOTONS: &str = "photons";

impl IterationData for PpmData {
    fn render_pixel(
        &self,
        scene: &Scene,
        px: &PixelContext,
        stats: &mut TileStats,
    ) -> PixelAccumulator {
        let max_depth = px.settings.max_depth;
        px.samples(scene, stats, |ray, rng, _, stats| {
            li(scene, self, ray, max_depth, rng, stats)
        })
    }
    fn encode(&self, out: &mut SectionWriter, _: bool) {
        out.put(PHOTONS, &self.photons);
    }
    fn records(&self) -> (&'static str, usize) {
        ("photons", self.photons.len())
    }
    fn merge_radius(&self) -> Option<f32> {
        Some(self.radius)
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// Figures of one iteration's light pass.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct PpmReport {
    pub photons: u64,
    pub emitted: u64,
    pub radius: f32,
    pub seconds: f64,
    pub warnings: Vec<String>,
}

/// The light pass of `iteration`: a fresh map of `photons` photons.
pub fn prepare(
    scene: &Scene,
    s: &PpmSettings,
    max_depth: u32,
    seed: u64,
    iteration: u32,
) -> (PpmData, PpmReport) {
    let t0 = Instant::now();
    let (photons, stats) = shoot_iteration(
        scene,
        MapKind::Global,
        Emission::Full,
        s.photons as usize,
        seed,
        iteration,
        max_depth,
    );
    let data = PpmData::from_photons(*s, iteration, photons);
    let report = PpmReport {
        photons: data.photons.len() as u64,
        emitted: stats.emitted,
        radius: data.radius,
        seconds: t0.elapsed().as_secs_f64(),
        warnings: stats.warning.into_iter().collect(),
    };
    (data, report)
}

thread_local! {
    static SCRATCH: RefCell<Vec<Neighbor>> = const { RefCell::new(Vec::new()) };
}

/// Σ f Φ / (π r²) over the photons within r of the hit, of depth ≤ `max_photon_depth`.
fn merge(data: &PpmData, sh: &Shading, max_photon_depth: u32, stats: &mut TileStats) -> Rgb {
    let r = data.radius;
    stats.photon_lookups += 1;
    SCRATCH.with_borrow_mut(|nb| {
        data.tree.within(sh.sp.p, r, nb);
        let mut sum = Rgb::ZERO;
        for x in nb.iter() {
            let ph = &data.tree.photons[x.index as usize];
            if ph.depth() > max_photon_depth || !crate::photon::compatible_at(ph, sh) {
                continue;
            }
            let wi = sh.frame.to_local(ph.wi());
            let f = sh.material.eval(sh.wo_local, wi, TransportMode::Radiance);
            sum += f * sh.bump_shadowing(ph.wi()) * ph.flux();
        }
        sum / (PI * r * r)
    })
}

/// Radiance along a camera ray.
pub fn li(
    scene: &Scene,
    data: &PpmData,
    ray: Ray,
    max_depth: u32,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    let mut l = Rgb::ZERO;
    // As in pm's `li`: direct light at a traced material counted emission by MIS.
    let mut after_traced = false;
    let cfg = Walk {
        mode: TransportMode::Radiance,
        max_vertices: max_depth.saturating_add(1),
        roulette: true,
        roulette_from: 0,
    };
    walk(
        scene,
        ray,
        Rgb::ONE,
        0.0,
        &cfg,
        rng,
        None,
        |ev, rng| match ev {
            Event::Escaped {
                ray, beta, bounces, ..
            } => {
                stats.bounce_rays += (bounces > 0) as u64;
                // Only the eye and specular bounces come before: the environment in full.
                if !after_traced {
                    l += beta * (scene.background + scene.escaped(ray.d).0);
                }
                Step::Stop
            }
            Event::Vertex(v) => {
                stats.bounce_rays += (v.bounces > 0) as u64;
                // Every vertex so far followed only specular bounces: emission counts in full.
                if !after_traced {
                    l += v.beta * emitted(scene, &v.hit, v.wo);
                }
                after_traced = false;
                let Some(sh) = &v.sh else {
                    return Step::Stop;
                };
                if v.bounces >= max_depth {
                    return Step::Stop;
                }
                if v.delta {
                    return Step::Scatter;
                }
                if sh.material.is_traced() {
                    l += v.beta * direct_lighting(scene, sh, rng, stats);
                    after_traced = true;
                    return Step::Scatter;
                }
                l += v.beta * merge(data, sh, max_depth - v.bounces, stats);
                // A mixed material's mirror lobe, traced on like a perfect specular bounce.
                if sh.material.is_mixed() {
                    Step::ScatterDelta
                } else {
                    Step::Stop
                }
            }
        },
    );
    l
}
