//! `pt`: unidirectional path tracing with next-event estimation and multiple importance
//! sampling (power heuristic), Russian roulette on throughput. The unbiased baseline every
//! other integrator is compared with.
//!
//! At every non-specular vertex one light sample (weighted against BSDF sampling of its
//! direction); the path continues by BSDF sampling, and emission it finds is weighted against
//! light sampling from the previous vertex. Emission after a specular bounce, or seen from the
//! camera, has no light-sampling partner and counts in full. `max_depth` bounds the scattering
//! events of a path as in `pm`: a vertex after `max_depth` events adds only its emission.

use super::registry::{self, Integrator, IterationData, PixelContext, Prepare, Registration};
use super::sections::{SectionReader, SectionWriter};
use super::RenderSettings;
use crate::film::{PixelAccumulator, TileStats};
use crate::geometry::Ray;
use crate::materials::TransportMode;
use crate::math::power_heuristic;
use crate::path::{walk, Event, Step, Walk};
use crate::rng::Rng;
use crate::scene::Scene;
use crate::shading::{emitted, light_pdf, light_sample_mis};
use crate::Rgb;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::any::Any;
use std::sync::Arc;

/// Parameters of `pt` (none yet: `"integrator": {"pt": {}}`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PtDesc {}

/// `pt` has no parameters of its own yet; the struct keeps the scene section and the wire
/// format ready for them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PtSettings {}

pub static REGISTRATION: Registration = Registration {
    name: "pt",
    summary: "unbiased path tracing with next-event estimation and MIS",
    iterates: false,
    light_path_per_sample: false,
    connects_to_camera: false,
    unbiased: true,
    subsurface_profile: false,
    parse: registry::parse_params::<PtDesc>,
    defaults: registry::default_params::<PtDesc>,
    resolve: |_, _| Ok(Arc::new(PtSettings {})),
    from_settings: registry::typed_settings::<PtSettings>,
};

impl Integrator for PtSettings {
    fn name(&self) -> &'static str {
        REGISTRATION.name
    }
    fn settings_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("settings serialise")
    }
    fn prepare(&self, _: &Scene, _: &RenderSettings, _: u32) -> Prepare {
        Prepare::unchanged(Arc::new(*self), PtData, None)
    }
    fn decode(
        &self,
        _: &RenderSettings,
        _: u32,
        _: &mut SectionReader,
    ) -> Result<Box<dyn IterationData>, String> {
        Ok(Box::new(PtData))
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// Path tracing prepares nothing.
pub struct PtData;

impl IterationData for PtData {
    fn render_pixel(
        &self,
        scene: &Scene,
        px: &PixelContext,
        stats: &mut TileStats,
    ) -> PixelAccumulator {
        let depths = (px.settings.max_depth, px.settings.rr_depth);
        px.samples(scene, stats, |ray, rng, _, stats| {
            li(scene, ray, depths, rng, stats)
        })
    }
    fn sample_span(&self) -> Option<u32> {
        Some(1)
    }
    fn encode(&self, _: &mut SectionWriter, _: bool) {}
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// Radiance along a camera ray; Russian roulette starts after `rr_depth` scattering events.
pub fn li(
    scene: &Scene,
    ray: Ray,
    (max_depth, rr_depth): (u32, u32),
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    let mut l = Rgb::ZERO;
    let cfg = Walk {
        mode: TransportMode::Radiance,
        max_vertices: max_depth.saturating_add(1),
        roulette: true,
        roulette_from: rr_depth,
    };
    // The previous vertex's position.
    let mut prev: Option<Vec3> = None;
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
                ray,
                beta,
                bounces,
                pdf_dir,
                delta,
            } => {
                stats.bounce_rays += (bounces > 0) as u64;
                l += beta * scene.background;
                // The environment, weighted against the light sample of the previous vertex.
                let (le, pdf_light) = scene.escaped(ray.d);
                if le != Rgb::ZERO {
                    let w = if bounces == 0 || delta {
                        1.0
                    } else {
                        power_heuristic(pdf_dir, pdf_light)
                    };
                    l += beta * le * w;
                }
                Step::Stop
            }
            Event::Vertex(v) => {
                stats.bounce_rays += (v.bounces > 0) as u64;
                let le = emitted(scene, &v.hit, v.wo);
                if le != Rgb::ZERO {
                    let w = match prev {
                        Some(p) if !v.delta_in => {
                            // The BSDF's solid-angle density, back from the walk's area density.
                            let d = v.hit.sp.p - p;
                            let d2 = d.length_squared();
                            let cos = v.hit.sp.ng.dot(d).abs() / d2.sqrt();
                            let pdf_bsdf = if cos > 0.0 { v.pdf_fwd * d2 / cos } else { 0.0 };
                            power_heuristic(pdf_bsdf, light_pdf(scene, p, &v.hit))
                        }
                        _ => 1.0,
                    };
                    l += v.beta * le * w;
                }
                if v.bounces >= max_depth {
                    return Step::Stop;
                }
                let Some(sh) = &v.sh else {
                    return Step::Stop;
                };
                if !v.delta {
                    rng.begin_event();
                    let u = (rng.f32(), rng.f32(), rng.vec2());
                    l += v.beta * light_sample_mis(scene, sh, u, stats).0;
                }
                prev = Some(sh.sp.p);
                Step::Scatter
            }
        },
    );
    l
}
