//! The integrator interface and the registry: the one list of integrator names.
//!
//! An integrator is one file that provides three things:
//! - a [`Registration`] (`pub static REGISTRATION`): its name, a one-line summary, how the
//!   scene file's `render.integrator.<name>` parameters are read (typed, `deny_unknown_fields`),
//!   resolved against the scene and read back from the prepared data's header;
//! - its resolved settings, which implement [`Integrator`]: the coordinator's limits, the
//!   light pass of one iteration (`prepare`), and decoding that pass's data from sections;
//! - its iteration data, which implements [`IterationData`]: the estimate of one pixel's
//!   samples, and encoding itself as named sections.
//!
//! The built-in integrators are listed once, in [`BUILTIN`]; [`register`] adds one at run
//! time (the toy integrator of `tests/tests/toy_integrator.rs` does). The scene format, the
//! CLI, the sweep and the coordinator all look names up here.

use super::sections::{SectionReader, SectionWriter};
use super::{auto, lt, pm, ppm, pt, vcm, RenderSettings};
use crate::effects::Decision;
use crate::film::{PixelAccumulator, TileStats};
use crate::geometry::Ray;
use crate::rng::Rng;
use crate::scene::Scene;
use crate::Rgb;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;
use std::any::Any;
use std::sync::{Arc, RwLock};

/// A parameter that does not resolve: the field under `render.integrator.<name>` and why.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    pub field: String,
    pub message: String,
}

impl ParamError {
    pub fn new(field: &str, message: impl Into<String>) -> ParamError {
        ParamError {
            field: field.to_string(),
            message: message.into(),
        }
    }
}

/// What the coordinator's operator allows per iteration; an integrator checks what it spends.
#[derive(Clone, Copy, Debug)]
pub struct IntegratorLimits {
    pub max_photons: u64,
    pub max_gather_rays: u32,
}

/// Resolves parsed parameters against the scene into the integrator's settings.
pub type Resolve = fn(&Value, &Scene) -> Result<Arc<dyn Integrator>, ParamError>;

/// One registered integrator.
pub struct Registration {
    /// The name in scene files (`{"integrator": {"<name>": {...}}}`), on the CLI and on the wire.
    pub name: &'static str,
    /// One line for help texts.
    pub summary: &'static str,
    /// Whether `--time` repeats iterations (a fresh light pass each) rather than adding samples.
    pub iterates: bool,
    /// Whether each iteration traces light paths in proportion to its camera samples and
    /// connects or merges against all of them, so that its cost grows with the square of its
    /// spp: chosen on the command line, such an integrator renders 1 spp per iteration unless
    /// told otherwise.
    pub light_path_per_sample: bool,
    /// Whether light paths connect to the camera (its importance `We`, `sample_wi`): such an
    /// integrator cannot render through a camera whose direction is a delta (orthographic).
    pub connects_to_camera: bool,
    /// Whether the estimate's expectation is the image at any effort (no merge radius, no
    /// density estimate): `auto`'s pilot measures the others' bias against such integrators.
    pub unbiased: bool,
    /// Whether translucent (`subsurface`) surfaces are rendered with their diffusion profile;
    /// the others render its local limit (a diffuse lobe at the entry point), another image:
    /// `auto` leaves them out of a scene with translucent objects when one of these is a
    /// candidate.
    pub subsurface_profile: bool,
    /// Reads the scene file's parameters (typed, so errors keep line, column and field) into
    /// canonical JSON, defaults filled in: use [`parse_params`]`::<YourDesc>`.
    pub parse: fn(&mut dyn erased_serde::Deserializer) -> Result<Value, erased_serde::Error>,
    /// The parameters' defaults: use [`default_params`]`::<YourDesc>`.
    pub defaults: fn() -> Value,
    /// The parameters checked and resolved against the built scene.
    pub resolve: Resolve,
    /// The resolved settings as [`Integrator::settings_json`] wrote them (the prepared data's
    /// header).
    pub from_settings: fn(&Value) -> Result<Arc<dyn Integrator>, String>,
}

/// [`Registration::parse`] for a typed parameter struct.
pub fn parse_params<D: Serialize + DeserializeOwned>(
    de: &mut dyn erased_serde::Deserializer,
) -> Result<Value, erased_serde::Error> {
    let d: D = erased_serde::deserialize(de)?;
    serde_json::to_value(&d).map_err(serde::de::Error::custom)
}

/// [`Registration::defaults`] for a typed parameter struct.
pub fn default_params<D: Serialize + Default>() -> Value {
    serde_json::to_value(D::default()).expect("parameters serialise")
}

/// Reads canonical parameters back into their typed struct (they were written by
/// [`parse_params`] or [`default_params`] of the same type, so this fails only on a bug).
pub fn typed_params<D: DeserializeOwned>(v: &Value) -> Result<D, ParamError> {
    serde_json::from_value(v.clone()).map_err(|e| ParamError::new("", e.to_string()))
}

/// Settings as written by [`Integrator::settings_json`], read back.
pub fn typed_settings<S: DeserializeOwned + Integrator>(
    v: &Value,
) -> Result<Arc<dyn Integrator>, String> {
    serde_json::from_value::<S>(v.clone())
        .map(|s| Arc::new(s) as Arc<dyn Integrator>)
        .map_err(|e| e.to_string())
}

/// What the light pass of one iteration made.
pub struct Prepare {
    /// The settings as the pass resolved them (for `pm`: budgets the scene analysis turned off
    /// are zero), which is what tiles and workers render with.
    pub integrator: Arc<dyn Integrator>,
    pub data: Box<dyn IterationData>,
    pub effects: Vec<Decision>,
    /// The integrator's own figures (e.g. [`pm::PmReport`]); read with [`super::PrepareReport::get`].
    pub report: Option<Arc<dyn Report>>,
}

impl Prepare {
    /// A light pass that left the settings as they were and decided no effects.
    pub fn unchanged(
        integrator: Arc<dyn Integrator>,
        data: impl IterationData + 'static,
        report: Option<Arc<dyn Report>>,
    ) -> Prepare {
        Prepare {
            integrator,
            data: Box::new(data),
            effects: Vec::new(),
            report,
        }
    }
}

/// An integrator with its resolved settings.
pub trait Integrator: Send + Sync + std::fmt::Debug + Any {
    /// Its [`Registration::name`].
    fn name(&self) -> &'static str;
    /// The settings, read back by [`Registration::from_settings`].
    fn settings_json(&self) -> Value;
    /// Refuses settings whose light pass exceeds the operator's limits; the message names the
    /// setting.
    fn check_limits(&self, _limits: &IntegratorLimits) -> Result<(), String> {
        Ok(())
    }
    /// The light pass of `iteration` (0-based): everything tiles need besides the scene.
    fn prepare(&self, scene: &Scene, render: &RenderSettings, iteration: u32) -> Prepare;
    /// Rebuilds what [`IterationData::encode`] wrote; `sections` must be consumed whole.
    fn decode(
        &self,
        render: &RenderSettings,
        iteration: u32,
        sections: &mut SectionReader,
    ) -> Result<Box<dyn IterationData>, String>;
    fn as_any(&self) -> &dyn Any;
}

/// One iteration's light-side data, ready for tiles.
pub trait IterationData: Send + Sync + Any {
    /// The estimate of one pixel: usually [`PixelContext::samples`] with the integrator's `li`.
    fn render_pixel(
        &self,
        scene: &Scene,
        px: &PixelContext,
        stats: &mut TileStats,
    ) -> PixelAccumulator;
    /// Writes the data as named sections; `light_image` false leaves out the splat image
    /// (tiles do not need it: it is added where the light pass ran).
    fn encode(&self, out: &mut SectionWriter, light_image: bool);
    /// The light pass's splat image (per pixel, not yet divided by spp), if it splats.
    fn light_image(&self) -> Option<&[glam::DVec3]> {
        None
    }
    /// The light-side records this iteration ships, by kind, and their count.
    fn records(&self) -> (&'static str, usize) {
        ("none", 0)
    }
    /// This iteration's merge radius, for integrators that merge.
    fn merge_radius(&self) -> Option<f32> {
        None
    }
    /// Where a pixel's samples may be cut into rounds that continue its accumulator and
    /// leave it bit for bit as one pass would: at multiples of this many samples (None: not
    /// at all, as for an integrator whose pixel keeps state across its samples that a cut
    /// would lose). `--time`'s render in rounds ([`rounds`](super::rounds)) needs it.
    fn sample_span(&self) -> Option<u32> {
        None
    }
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

/// An integrator's figures of one light pass.
pub trait Report: Any + Send + Sync + std::fmt::Debug {
    fn as_any(&self) -> &dyn Any;
}

impl<T: Any + Send + Sync + std::fmt::Debug> Report for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// One pixel of one tile: where its samples' random numbers come from.
pub struct PixelContext<'a> {
    pub settings: &'a RenderSettings,
    pub iteration: u32,
    pub x: u32,
    pub y: u32,
    /// y · width + x.
    pub pixel: u64,
    /// The samples to take now: all of them (0..spp) but for a render in rounds.
    pub samples: std::ops::Range<u32>,
    /// The accumulator the samples continue (empty but for a render in rounds).
    pub start: PixelAccumulator,
}

impl PixelContext<'_> {
    /// The pixel's samples (`samples`, added to `start`): sample s draws from
    /// [`Rng::camera`] of (sampler, seed, iteration, pixel, s) and starts with the camera
    /// ray; `li(ray, rng, s, stats)` is its radiance. Non-finite or negative results are
    /// counted and left out.
    pub fn samples(
        &self,
        scene: &Scene,
        stats: &mut TileStats,
        mut li: impl FnMut(Ray, &mut Rng, u32, &mut TileStats) -> Rgb,
    ) -> PixelAccumulator {
        let s = self.settings;
        let mut acc = self.start;
        for sample in self.samples.clone() {
            let mut rng = Rng::camera(s.sampler, s.seed, self.iteration, self.pixel, sample, s.spp);
            let (ray, weight) = super::primary_ray(&scene.camera, self.x, self.y, &mut rng);
            stats.camera_rays += 1;
            let l = li(ray, &mut rng, sample, stats) * weight;
            stats.samples += 1;
            if !acc.add(l) {
                stats.rejected_samples += 1;
            }
        }
        acc
    }
}

/// The built-in integrators, `pm` (the default) first; `auto` (last) is no integrator of its
/// own but the choice of one for a time budget, and resolves only through `auto::choose`.
pub static BUILTIN: [&Registration; 8] = [
    &pm::REGISTRATION,
    &pt::REGISTRATION,
    &lt::REGISTRATION,
    &ppm::REGISTRATION,
    &vcm::BPT,
    &vcm::BPM,
    &vcm::VCM,
    &auto::REGISTRATION,
];

static EXTRA: RwLock<Vec<&'static Registration>> = RwLock::new(Vec::new());

/// Adds an integrator; false if another one has its name (registering the same one twice is
/// fine).
pub fn register(r: &'static Registration) -> bool {
    let mut extra = EXTRA.write().unwrap_or_else(|e| e.into_inner());
    if let Some(existing) = lookup_in(&extra, r.name) {
        return std::ptr::eq(existing, r);
    }
    extra.push(r);
    true
}

fn lookup_in(extra: &[&'static Registration], name: &str) -> Option<&'static Registration> {
    BUILTIN
        .iter()
        .chain(extra.iter())
        .find(|r| r.name == name)
        .copied()
}

/// The integrator called `name`.
pub fn lookup(name: &str) -> Option<&'static Registration> {
    lookup_in(&EXTRA.read().unwrap_or_else(|e| e.into_inner()), name)
}

/// Every integrator's name, the built-in ones first.
pub fn names() -> Vec<&'static str> {
    let extra = EXTRA.read().unwrap_or_else(|e| e.into_inner());
    BUILTIN.iter().chain(extra.iter()).map(|r| r.name).collect()
}

/// "pm, pt, …" for error messages.
pub fn names_list() -> String {
    names().join(", ")
}
