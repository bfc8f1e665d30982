//! The render pipeline, once, and the integrators that plug into it (one file each).
//!
//! Every caller — `photonfarm render`, the sweep, the coordinator, the worker and the
//! tests — renders through the same three steps:
//!
//! 1. [`RenderSettings::from_desc`]: the scene's `render` section (and CLI overrides,
//!    already applied to it) resolved against the built scene; the integrator is looked up
//!    in the [`registry`] by name and resolves its own parameters.
//! 2. [`prepare`]`(scene, settings, iteration) →` [`Prepared`]: the scene analysis and the
//!    light-side pass of one iteration ([`Integrator::prepare`]). `Prepared` is what a worker
//!    needs besides the scene; [`Prepared::to_bytes`] / [`Prepared::from_bytes`] move it
//!    losslessly as named sections, and a worker's rebuilt copy renders the same tiles.
//! 3. [`render_tile`]`(scene, &Prepared, rect) →` [`Tile`](crate::film::Tile), a pure
//!    function; tiles (and, for integrators that splat, the light pass's splat image) merge
//!    into a [`Film`](crate::film::Film) in a fixed order ([`driver`]).

pub mod auto;
pub mod budget;
pub mod driver;
pub mod lt;
pub mod mis;
mod overrides;
pub mod pm;
pub mod ppm;
mod prepared;
pub mod pt;
pub mod registry;
pub mod rounds;
pub mod sections;
pub mod subsurface;
pub mod vcm;

pub use driver::{
    accumulate, iteration_film, job, render_image, render_progressive, render_progressive_with,
    render_scene, render_tile, Progress, Progressive, RenderOutput,
};
pub use overrides::{Overrides, PmOverrides, Sky, Sun, Unused};
pub use prepared::{prepare, PrepareReport, Prepared, PreparedError};
pub use registry::{Integrator, IterationData, PixelContext, Registration};

use crate::rng::Rng;
use crate::scene::format::{EffectOverrides, RenderDesc};
use crate::scene::{Scene, SceneError};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::sync::Arc;

/// Everything a render is told, resolved: what all integrators share, and the integrator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderSettings {
    pub spp: u32,
    /// Iterations of a progressive render (`render_iterations`); 1 renders once.
    #[serde(default = "one")]
    pub iterations: u32,
    pub max_depth: u32,
    /// `pt`'s Russian roulette starts after this many scattering events.
    #[serde(default)]
    pub rr_depth: u32,
    pub seed: u64,
    pub tile_size: u32,
    #[serde(default)]
    pub sampler: crate::rng::SamplerKind,
    pub effects: EffectOverrides,
    pub integrator: IntegratorSettings,
}

fn one() -> u32 {
    1
}

/// A resolved integrator, shared: serialised as `{"name": …, "settings": …}` and read back
/// through the registry.
#[derive(Clone, Debug)]
pub struct IntegratorSettings(pub Arc<dyn Integrator>);

impl IntegratorSettings {
    pub fn name(&self) -> &'static str {
        self.0.name()
    }

    /// The settings as type `T`, if this integrator's settings are a `T`.
    pub fn get<T: Integrator>(&self) -> Option<&T> {
        self.0.as_any().downcast_ref()
    }
}

impl std::ops::Deref for IntegratorSettings {
    type Target = dyn Integrator;
    fn deref(&self) -> &dyn Integrator {
        &*self.0
    }
}

impl PartialEq for IntegratorSettings {
    fn eq(&self, o: &Self) -> bool {
        self.name() == o.name() && self.settings_json() == o.settings_json()
    }
}

#[derive(Serialize, Deserialize)]
struct NamedSettings {
    name: String,
    settings: serde_json::Value,
}

impl Serialize for IntegratorSettings {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        NamedSettings {
            name: self.name().to_string(),
            settings: self.settings_json(),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for IntegratorSettings {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let n = NamedSettings::deserialize(d)?;
        let r = registry::lookup(&n.name).ok_or_else(|| {
            D::Error::custom(format!(
                "unknown integrator {:?} (known: {})",
                n.name,
                registry::names_list()
            ))
        })?;
        (r.from_settings)(&n.settings)
            .map(IntegratorSettings)
            .map_err(D::Error::custom)
    }
}

impl RenderSettings {
    /// Validates the scene's `render` section; defaults that depend on the scene's size
    /// (search radii) are resolved here. Errors name `file` and the field.
    pub fn from_desc(r: &RenderDesc, scene: &Scene, file: &str) -> Result<Self, SceneError> {
        let err = |field: &str, message: String| SceneError {
            file: file.to_string(),
            line: None,
            column: None,
            field: field.to_string(),
            message,
        };
        if r.spp == 0 {
            return Err(err("render.spp", "spp must be ≥ 1".into()));
        }
        if r.iterations == 0 {
            return Err(err("render.iterations", "iterations must be ≥ 1".into()));
        }
        if r.tile_size == 0 {
            return Err(err("render.tile_size", "tile_size must be ≥ 1".into()));
        }
        let name = r.integrator.name();
        let reg = registry::lookup(name).ok_or_else(|| {
            err(
                "render.integrator",
                format!(
                    "unknown integrator {name:?} (known: {})",
                    registry::names_list()
                ),
            )
        })?;
        if reg.connects_to_camera && scene.camera.is_orthographic() {
            return Err(err(
                "render.integrator",
                format!("{name} connects light paths to the camera, which an orthographic camera's single direction per point rules out; use pt, pm or ppm"),
            ));
        }
        let integrator = (reg.resolve)(r.integrator.params(), scene).map_err(|e| {
            let field = if e.field.is_empty() {
                format!("render.integrator.{name}")
            } else {
                format!("render.integrator.{name}.{}", e.field)
            };
            err(&field, e.message)
        })?;
        Ok(RenderSettings {
            spp: r.spp,
            iterations: r.iterations,
            max_depth: r.max_depth,
            rr_depth: r.rr_depth,
            seed: r.seed,
            tile_size: r.tile_size,
            sampler: r.sampler,
            effects: r.effects,
            integrator: IntegratorSettings(integrator),
        })
    }

    /// The integrator's settings as type `T`, if it is one.
    pub fn integrator_as<T: Integrator>(&self) -> Option<&T> {
        self.integrator.get()
    }

    /// Changes the integrator's settings if they are a `T`; false otherwise.
    pub fn update_integrator<T: Integrator + Clone>(&mut self, f: impl FnOnce(&mut T)) -> bool {
        let Some(t) = self.integrator.get::<T>() else {
            return false;
        };
        let mut t = t.clone();
        f(&mut t);
        self.integrator = IntegratorSettings(Arc::new(t));
        true
    }
}

/// The camera ray of one sample: pixel position and then, for a thin lens, the lens point,
/// from the sample's first event (a pinhole draws no lens sample).
pub(crate) fn primary_ray(
    camera: &crate::camera::Camera,
    x: u32,
    y: u32,
    rng: &mut Rng,
) -> (crate::geometry::Ray, f32) {
    let (u, weight) = camera
        .filter
        .sample(x, y, camera.width, camera.height, rng.vec2());
    let lens = lens_sample(camera, rng);
    (camera.generate_ray(x, y, u, lens), weight)
}

/// A lens sample for a thin lens; none drawn for a pinhole.
pub(crate) fn lens_sample(camera: &crate::camera::Camera, rng: &mut Rng) -> glam::Vec2 {
    if camera.has_lens() {
        rng.vec2()
    } else {
        glam::Vec2::ZERO
    }
}
