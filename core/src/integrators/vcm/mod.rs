//! `vcm`: vertex connection and merging (Georgiev, Křivánek, Davidovič, Slusallek 2012), and
//! the two integrators that are its halves: `bpt` (Veach's bidirectional path tracing: the
//! connections only) and `bpm` (Vorba's bidirectional photon mapping: merging at every
//! non-specular camera vertex, the merges weighted against each other). One engine, three
//! modes, as in SmallVCM; the weights are `mis.rs`'s recursive ones.
//!
//! An iteration i:
//! - light pass (`prepare`): N = `light_paths` × spp × pixels light paths, path j drawing
//!   only from `Rng::keyed(seed, LightPaths, i, j)`. Every non-specular vertex is stored as a
//!   [`LightVertex`] (flat, in path order, with each path's start) and, when connecting,
//!   joined to the eye by a shadow ray (light tracing); those splats go into an image in path
//!   order, so it is the same for any thread count. Merging grids the vertices
//!   (`HashGrid`, cell 2rᵢ).
//! - camera pass (tiles): camera sample s of pixel p follows its path; at each non-specular
//!   vertex it samples a light (connecting), connects to every vertex of light path
//!   (p·spp + s) mod N (connecting) and merges with the vertices within rᵢ (merging), each
//!   contribution weighted by its MIS weight. Emission a camera path finds is weighted
//!   against light sampling and connections; in `bpm`, which has neither, only purely
//!   specular camera paths (E S* L) count what they find, the rest is merging's.
//!
//! The radius shrinks as in `ppm`: rᵢ = r₁ · i^((α−1)/2). `max_depth` D bounds the scattering
//! vertices of every path (as in `pt`): a light vertex after c light bounces connected to a
//! camera vertex after b camera bounces makes b + c + 2 of them, merged b + c + 1.

mod camera;
mod light_path;
mod weights;

pub use camera::li;
pub use light_path::*;
pub use weights::*;

use super::lens_sample;
use super::lt::{add_splats, in_path_order, lens_point, splat_filtered, start_light_path};
use super::mis::{self, Emission, MisFactors, SubpathMis};
use super::registry::{
    self, Integrator, IterationData, ParamError, PixelContext, Prepare, Registration,
};
use super::sections::{SectionReader, SectionWriter};
use super::RenderSettings;
use crate::film::{PixelAccumulator, TileStats};
use crate::geometry::{Ray, SurfacePoint};
use crate::light::{Light, LightSample};
use crate::materials::TransportMode;
use crate::math::Frame;
use crate::path::{walk, Event, PathVertex, Step, Walk};
use crate::photon::hash_grid::HashGrid;
use crate::rng::Rng;
use crate::scene::{Intersection, Scene};
use crate::shading::{emitted, Shading};
use crate::Rgb;
use bytemuck::{Pod, Zeroable};
use glam::{DVec3, Vec3};
use std::any::Any;
use std::f32::consts::PI;
use std::sync::Arc;
use std::time::Instant;

/// Which strategies run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Connections: light sampling, light vertex to camera vertex, light vertex to eye.
    Bpt,
    /// Merging at every non-specular camera vertex.
    Bpm,
    /// Both.
    Vcm,
}

impl Mode {
    pub fn connects(self) -> bool {
        matches!(self, Mode::Bpt | Mode::Vcm)
    }
    pub fn merges(self) -> bool {
        matches!(self, Mode::Bpm | Mode::Vcm)
    }
    pub fn name(self) -> &'static str {
        match self {
            Mode::Bpt => "bpt",
            Mode::Bpm => "bpm",
            Mode::Vcm => "vcm",
        }
    }

    /// Light paths per camera sample unless the scene says: at 15 s on cornell-box,
    /// cornell-spheres, mirror-ball and glass-point, a quarter cut vcm's RMSE by 17–30% on
    /// every one, and half cut bpt's by 6–12% on three, costing 9% on glass-point, whose
    /// caustics only light tracing finds (docs/PERFORMANCE.md). bpm is not measured: 1.
    pub fn default_light_paths(self) -> f32 {
        match self {
            Mode::Bpt => 0.5,
            Mode::Bpm => every_sample(),
            Mode::Vcm => 0.25,
        }
    }
}

/// Parameters of `bpm` and `vcm`.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct VcmDesc {
    /// The first iteration's merge radius in scene units; default: 1% of the scene's
    /// bounding-box diagonal.
    pub radius: Option<f32>,
    /// The radius schedule's α in (0, 1): rᵢ = r₁ · i^((α−1)/2).
    pub alpha: f32,
    /// Light paths per iteration per camera sample, in (0, 1]; default
    /// [`Mode::default_light_paths`].
    pub light_paths: Option<f32>,
}

impl Default for VcmDesc {
    fn default() -> Self {
        VcmDesc {
            radius: None,
            alpha: 0.75,
            light_paths: None,
        }
    }
}

/// Parameters of `bpt`.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BptDesc {
    /// Light paths per iteration per camera sample, in (0, 1]; default
    /// [`Mode::default_light_paths`].
    pub light_paths: Option<f32>,
}

/// Resolved parameters of `bpt`, `bpm` and `vcm`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VcmSettings {
    pub mode: Mode,
    /// r₁, the first iteration's merge radius (unused by `bpt`).
    pub radius: f32,
    pub alpha: f32,
    /// Which strategies' weighted contributions the image keeps (all but in tests). The others
    /// are still computed, so the random numbers and the weights do not change.
    #[serde(default)]
    pub strategies: Strategies,
    /// Light paths per iteration per camera sample, in (0, 1] (see [`light_paths`]).
    #[serde(default = "every_sample")]
    pub light_paths: f32,
}

fn every_sample() -> f32 {
    1.0
}

/// A set of strategies, for rendering each one's weighted contribution alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Strategies(pub u8);

impl Strategies {
    /// Camera paths that reach emission (or the background).
    pub const EMISSION: Strategies = Strategies(1);
    /// Light sampling at camera vertices.
    pub const DIRECT: Strategies = Strategies(2);
    /// Camera vertex to light vertex.
    pub const CONNECT: Strategies = Strategies(4);
    /// Light vertex to the eye (light tracing).
    pub const CAMERA: Strategies = Strategies(8);
    /// Merges.
    pub const MERGE: Strategies = Strategies(16);
    pub const ALL: Strategies = Strategies(31);
    pub const EACH: [Strategies; 5] = [
        Self::EMISSION,
        Self::DIRECT,
        Self::CONNECT,
        Self::CAMERA,
        Self::MERGE,
    ];

    /// 1 if `self` keeps `s`, else 0 (a factor, so that nothing else changes).
    fn keep(self, s: Strategies) -> f32 {
        if self.0 & s.0 != 0 {
            1.0
        } else {
            0.0
        }
    }
}

impl Default for Strategies {
    fn default() -> Self {
        Strategies::ALL
    }
}

/// The default r₁ as a fraction of the scene's bounding-box diagonal. Merges that are wider
/// blur corners and contact shadows (at 32² a radius sized to hold 20 light vertices per disk
/// darkened the corners of sds-lamp by 10–15%); MIS hands the paths that connections find well
/// to connections anyway, so merging only needs to be wide where nothing else works.
const DEFAULT_RADIUS_FRACTION: f32 = 0.01;

impl VcmSettings {
    /// The default r₁: 1% of the scene's bounding-box diagonal.
    pub fn from_desc(mode: Mode, d: &VcmDesc, scene: &Scene) -> VcmSettings {
        // The box around every primitive, instances included.
        let (lo, hi) = if scene.bvh.prims.is_empty() && scene.instances.is_empty() {
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY))
        } else {
            scene.bounds
        };
        let diagonal = (hi - lo).length();
        let radius = d
            .radius
            .unwrap_or(if diagonal.is_finite() && diagonal > 0.0 {
                DEFAULT_RADIUS_FRACTION * diagonal
            } else {
                1e-3
            });
        VcmSettings {
            mode,
            radius,
            alpha: d.alpha,
            strategies: Strategies::ALL,
            light_paths: d.light_paths.unwrap_or(mode.default_light_paths()),
        }
    }

    /// rᵢ for iteration `iteration` (0-based).
    pub fn radius_at(&self, iteration: u32) -> f32 {
        super::ppm::merge_radius(self.radius, self.alpha, iteration)
    }
}

fn resolve(
    mode: Mode,
    params: &serde_json::Value,
    scene: &Scene,
) -> Result<Arc<dyn Integrator>, ParamError> {
    let p: VcmDesc = match mode {
        Mode::Bpt => {
            let b: BptDesc = registry::typed_params(params)?;
            VcmDesc {
                light_paths: b.light_paths,
                ..VcmDesc::default()
            }
        }
        _ => registry::typed_params(params)?,
    };
    if let Some(v) = p.light_paths.filter(|v| !(*v > 0.0 && *v <= 1.0)) {
        return Err(ParamError::new(
            "light_paths",
            format!("light paths per camera sample must lie in (0, 1] (got {v})"),
        ));
    }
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
    Ok(Arc::new(VcmSettings::from_desc(mode, &p, scene)))
}

fn from_settings(mode: Mode, v: &serde_json::Value) -> Result<Arc<dyn Integrator>, String> {
    let s: VcmSettings = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
    if s.mode != mode {
        return Err(format!(
            "settings of {} under the name {}",
            s.mode.name(),
            mode.name()
        ));
    }
    Ok(Arc::new(s))
}

pub static BPT: Registration = Registration {
    name: "bpt",
    summary: "bidirectional path tracing: every connection strategy, MIS-weighted",
    iterates: true,
    light_path_per_sample: true,
    connects_to_camera: true,
    unbiased: true,
    subsurface_profile: false,
    parse: registry::parse_params::<BptDesc>,
    defaults: registry::default_params::<BptDesc>,
    resolve: |p, s| resolve(Mode::Bpt, p, s),
    from_settings: |v| from_settings(Mode::Bpt, v),
};

pub static BPM: Registration = Registration {
    name: "bpm",
    summary: "bidirectional photon mapping: merging at every camera vertex, MIS-weighted",
    iterates: true,
    light_path_per_sample: true,
    connects_to_camera: true,
    unbiased: false,
    subsurface_profile: false,
    parse: registry::parse_params::<VcmDesc>,
    defaults: registry::default_params::<VcmDesc>,
    resolve: |p, s| resolve(Mode::Bpm, p, s),
    from_settings: |v| from_settings(Mode::Bpm, v),
};

pub static VCM: Registration = Registration {
    name: "vcm",
    summary: "vertex connection and merging: bpt's connections and bpm's merges in one MIS",
    iterates: true,
    light_path_per_sample: true,
    connects_to_camera: true,
    unbiased: false,
    subsurface_profile: false,
    parse: registry::parse_params::<VcmDesc>,
    defaults: registry::default_params::<VcmDesc>,
    resolve: |p, s| resolve(Mode::Vcm, p, s),
    from_settings: |v| from_settings(Mode::Vcm, v),
};

impl Integrator for VcmSettings {
    fn name(&self) -> &'static str {
        self.mode.name()
    }
    fn settings_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("settings serialise")
    }
    fn prepare(&self, scene: &Scene, render: &RenderSettings, iteration: u32) -> Prepare {
        let (data, report) = prepare(
            scene,
            self,
            render.spp,
            render.max_depth,
            render.seed,
            iteration,
        );
        Prepare::unchanged(Arc::new(*self), data, Some(Arc::new(report)))
    }
    fn decode(
        &self,
        _: &RenderSettings,
        iteration: u32,
        sections: &mut SectionReader,
    ) -> Result<Box<dyn IterationData>, String> {
        let vertices: Vec<LightVertex> = sections.take(LIGHT_VERTICES)?;
        if !vertices.iter().all(LightVertex::is_finite) {
            return Err("a light vertex is not finite".into());
        }
        let path_starts: Vec<u32> = sections.take(PATH_STARTS)?;
        if path_starts.is_empty() && !vertices.is_empty() {
            return Err("light vertices without their paths' starts".into());
        }
        if path_starts.first().is_some_and(|&s| s != 0)
            || path_starts.windows(2).any(|w| w[0] > w[1])
            || path_starts
                .last()
                .is_some_and(|&s| s as usize != vertices.len())
        {
            return Err("the light paths' starts are not a partition of the vertices".into());
        }
        let splats: Vec<DVec3> = sections.take(super::lt::SPLATS)?;
        if splats.iter().any(|s| !s.is_finite()) {
            return Err("a splat is not finite".into());
        }
        let paths = path_starts.len().saturating_sub(1) as u64;
        Ok(Box::new(VcmData::from_parts(
            *self,
            iteration,
            paths,
            vertices,
            path_starts,
            splats,
        )))
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

const LIGHT_VERTICES: &str = "light_vertices";
const PATH_STARTS: &str = "path_starts";

impl IterationData for VcmData {
    fn render_pixel(
        &self,
        scene: &Scene,
        px: &PixelContext,
        stats: &mut TileStats,
    ) -> PixelAccumulator {
        let (spp, max_depth) = (px.settings.spp, px.settings.max_depth);
        px.samples(scene, stats, |ray, rng, sample, stats| {
            li(
                scene, self, ray, px.pixel, sample, spp, max_depth, rng, stats,
            )
        })
    }
    fn encode(&self, out: &mut SectionWriter, light_image: bool) {
        out.put(LIGHT_VERTICES, &self.vertices);
        out.put(PATH_STARTS, &self.path_starts);
        if light_image && !self.splats.is_empty() {
            out.put(super::lt::SPLATS, &self.splats);
        }
    }
    fn light_image(&self) -> Option<&[DVec3]> {
        (!self.splats.is_empty()).then_some(&self.splats[..])
    }
    fn records(&self) -> (&'static str, usize) {
        ("light vertices", self.vertices.len())
    }
    fn merge_radius(&self) -> Option<f32> {
        self.settings.mode.merges().then_some(self.radius)
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// Camera samples per iteration.
pub fn camera_samples(scene: &Scene, spp: u32) -> u64 {
    spp as u64 * scene.camera.width as u64 * scene.camera.height as u64
}

/// Light paths per iteration: `per_sample` of the camera samples (at least one). Camera sample
/// k connects to light path k mod N, so fewer paths are shared by several camera paths; the
/// light pass and the merges get cheaper, and MIS counts light tracing's N samples against the
/// camera's (see [`light_share`]).
pub fn light_paths(scene: &Scene, spp: u32, per_sample: f32) -> u64 {
    let n = camera_samples(scene, spp);
    ((n as f64 * per_sample.clamp(0.0, 1.0) as f64).round() as u64).clamp(1, n.max(1))
}

/// N_L / N_cam: light tracing's samples per camera sample. The camera's image density enters
/// the weights divided by it, and light tracing's splats are scaled by its inverse, as in
/// Georgiev et al.'s weights with unequal sample counts.
pub fn light_share(light_paths: u64, camera_samples: u64) -> f32 {
    if camera_samples == 0 {
        1.0
    } else {
        (light_paths as f64 / camera_samples as f64) as f32
    }
}

/// One iteration's light pass, ready for tiles.
pub struct VcmData {
    pub settings: VcmSettings,
    pub radius: f32,
    pub factors: MisFactors,
    pub light_paths: u64,
    /// Stored vertices, path after path.
    pub vertices: Vec<LightVertex>,
    /// Path j's vertices are `vertices[path_starts[j]..path_starts[j + 1]]`.
    pub path_starts: Vec<u32>,
    /// Light tracing's splats (empty for `bpm`).
    pub splats: Vec<DVec3>,
    /// The merge grid over the vertices, and what merges read of them in its slot order.
    grid: Option<(HashGrid, Vec<MergeVertex>)>,
}

impl VcmData {
    /// Rebuilds the search structure from the vertex arrays.
    pub fn from_parts(
        settings: VcmSettings,
        iteration: u32,
        light_paths: u64,
        vertices: Vec<LightVertex>,
        path_starts: Vec<u32>,
        splats: Vec<DVec3>,
    ) -> VcmData {
        let radius = settings.radius_at(iteration);
        let grid = settings.mode.merges().then(|| {
            let positions: Vec<Vec3> = vertices.iter().map(|v| Vec3::from(v.p)).collect();
            let grid = HashGrid::build(&positions, radius);
            let slots = grid
                .order()
                .iter()
                .map(|&i| MergeVertex::new(&vertices[i as usize]))
                .collect();
            (grid, slots)
        });
        VcmData {
            factors: MisFactors::new(
                radius,
                light_paths,
                settings.mode.connects(),
                settings.mode.merges(),
            ),
            settings,
            radius,
            light_paths,
            vertices,
            path_starts,
            splats,
            grid,
        }
    }

    /// The MIS state of a camera path leaving the eye along `d`.
    fn camera_start(&self, scene: &Scene, spp: u32, d: Vec3) -> SubpathMis {
        let share = light_share(self.light_paths, camera_samples(scene, spp));
        SubpathMis::camera(scene.camera.pdf_dir(d), share)
    }

    /// The light path camera sample `k` connects to: k mod N.
    fn path(&self, k: u64) -> &[LightVertex] {
        let j = k % self.light_paths.max(1);
        match (
            self.path_starts.get(j as usize),
            self.path_starts.get(j as usize + 1),
        ) {
            (Some(&a), Some(&b)) if a <= b && b as usize <= self.vertices.len() => {
                &self.vertices[a as usize..b as usize]
            }
            _ => &[],
        }
    }
}

/// Figures of one iteration's light pass.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct VcmReport {
    pub light_paths: u64,
    pub vertices: u64,
    pub splats: u64,
    /// Light-tracing contributions dropped as non-finite or negative.
    pub rejected: u64,
    pub shadow_rays: u64,
    pub bounce_rays: u64,
    pub radius: f32,
    /// Tracing the light paths.
    pub trace_seconds: f64,
    /// Building the merge grid.
    pub build_seconds: f64,
}
