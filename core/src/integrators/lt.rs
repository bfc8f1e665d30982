//! `lt`: light tracing (particle tracing, Veach's t = 1 strategies): paths start at the lights
//! and every vertex, the light's own point included, connects to the camera by a shadow ray.
//! Unbiased; it finds caustics seen directly (L S* D E) that camera paths find only by chance,
//! and cannot find anything seen through a perfect mirror or glass (its last vertex before the
//! camera would have to be specular).
//!
//! All of it is light-side work, so it runs in `prepare`: an iteration traces `spp × pixels`
//! paths (spp stays "samples per pixel": one light path per pixel sample), path i drawing only
//! from `Rng::keyed(seed, LightPaths, iteration, i)`, and adds their contributions into a splat
//! image in path order (f64), so the image is the same for any thread count. Tiles add
//! nothing; `Prepared::add_light_image` puts the splats on the film, each pixel divided by spp.
//!
//! With the camera's importance normalised over the whole image (camera.rs), a pixel's value
//! is (pixels / paths) Σ contributions = Σ / spp, where a vertex x with throughput β (flux
//! over the densities that made it) contributes β f(x, →camera) |cos θx| We / p_cam, with
//! p_cam = d² / cos θcam the connection's density (pbrt's convention for a pinhole), and the
//! light's own point Le |cos θx| We / (p_cam p_pos pmf). `max_depth` D bounds scattering
//! events as for `pt`: a connection at a vertex after b events adds one more, so b < D.

use super::lens_sample;
use super::registry::{self, Integrator, IterationData, PixelContext, Prepare, Registration};
use super::sections::{SectionReader, SectionWriter};
use super::RenderSettings;
use crate::camera::{Camera, CameraSample};
use crate::film::PixelAccumulator;
use crate::film::TileStats;
use crate::geometry::SurfacePoint;
use crate::light::Light;
use crate::materials::TransportMode;
use crate::path::{walk, Event, Step, Walk};
use crate::rng::{Domain, Rng};
use crate::scene::Scene;
use crate::Rgb;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::any::Any;
use std::sync::Arc;
use std::time::Instant;

/// Parameters of `lt` (none yet: `"integrator": {"lt": {}}`).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LtDesc {}

/// `lt` has no parameters of its own yet.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LtSettings {}

pub static REGISTRATION: Registration = Registration {
    name: "lt",
    summary: "light tracing: light paths connected to the camera",
    iterates: true,
    light_path_per_sample: false,
    connects_to_camera: true,
    unbiased: true,
    subsurface_profile: false,
    parse: registry::parse_params::<LtDesc>,
    defaults: registry::default_params::<LtDesc>,
    resolve: |_, _| Ok(Arc::new(LtSettings {})),
    from_settings: registry::typed_settings::<LtSettings>,
};

impl Integrator for LtSettings {
    fn name(&self) -> &'static str {
        REGISTRATION.name
    }
    fn settings_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("settings serialise")
    }
    fn prepare(&self, scene: &Scene, render: &RenderSettings, iteration: u32) -> Prepare {
        let paths = render.spp as u64 * scene.camera.width as u64 * scene.camera.height as u64;
        let (data, report) = prepare(scene, render.max_depth, render.seed, iteration, paths);
        Prepare::unchanged(Arc::new(*self), data, Some(Arc::new(report)))
    }
    fn decode(
        &self,
        _: &RenderSettings,
        _: u32,
        sections: &mut SectionReader,
    ) -> Result<Box<dyn IterationData>, String> {
        let splats: Vec<DVec3> = sections.take(SPLATS)?;
        if splats.iter().any(|s| !s.is_finite()) {
            return Err("a splat is not finite".into());
        }
        Ok(Box::new(LtData { splats }))
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The section of the splat image (3 × f64 per pixel).
pub(crate) const SPLATS: &str = "splats";

impl IterationData for LtData {
    /// The light pass made the whole image (`Prepared::add_light_image`): tiles add nothing.
    fn render_pixel(&self, _: &Scene, _: &PixelContext, _: &mut TileStats) -> PixelAccumulator {
        PixelAccumulator::default()
    }
    fn encode(&self, out: &mut SectionWriter, light_image: bool) {
        if light_image {
            out.put(SPLATS, &self.splats);
        }
    }
    fn light_image(&self) -> Option<&[DVec3]> {
        Some(&self.splats)
    }
    fn records(&self) -> (&'static str, usize) {
        ("splat pixels", self.splats.len())
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// One iteration's splat image: per pixel (row-major) the sum of the contributions that
/// landed there, not yet divided by spp.
pub struct LtData {
    pub splats: Vec<DVec3>,
}

/// Figures of the light pass.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LtReport {
    pub paths: u64,
    /// Connections to the camera that were unoccluded and landed on the image.
    pub splats: u64,
    /// Contributions dropped as non-finite or negative.
    pub rejected: u64,
    pub shadow_rays: u64,
    pub bounce_rays: u64,
    pub seconds: f64,
}

/// Paths traced per parallel batch; their splats are applied in path order after each batch.
const BATCH: u64 = 1 << 14;

/// The lens as a surface point, for shadow rays that end there.
pub(crate) fn lens_point(p: Vec3, toward: Vec3) -> SurfacePoint {
    SurfacePoint {
        p,
        p_err: Vec3::ZERO,
        ng: toward,
        ns: toward,
    }
}

/// The start of light path `index` of `iteration`: its stream, the light picked by power (and
/// the pick's probability) and the emitted ray. Every integrator that traces light paths starts
/// them here, so path j of an iteration is the same stream for all of them.
pub(crate) fn start_light_path(
    scene: &Scene,
    seed: u64,
    iteration: u32,
    index: u64,
) -> Option<(Rng, &Light, f32, crate::light::EmissionSample)> {
    let mut rng = Rng::keyed(seed, Domain::LightPaths, iteration, index, 0);
    let (li, pmf) = scene.light_distr.sample_pmf(rng.f32())?;
    let light = &scene.lights[li];
    let e = light.sample_le(&mut rng, &scene.bvh.prims)?;
    Some((rng, light, pmf, e))
}

impl LtReport {
    /// Adds another light pass's figures (iterations of one render).
    pub fn add(&mut self, o: &LtReport) {
        self.paths += o.paths;
        self.splats += o.splats;
        self.rejected += o.rejected;
        self.shadow_rays += o.shadow_rays;
        self.bounce_rays += o.bounce_rays;
        self.seconds += o.seconds;
    }
}

/// Traces light path `index` and returns its (pixel, contribution) splats in vertex order.
fn trace(
    scene: &Scene,
    seed: u64,
    iteration: u32,
    index: u64,
    max_depth: u32,
    out: &mut Vec<(u32, Rgb)>,
    stats: &mut TileStats,
) {
    let Some((mut rng, light, pmf, e)) = start_light_path(scene, seed, iteration, index) else {
        return;
    };
    let cam = &scene.camera;
    let splat = |out: &mut Vec<(u32, Rgb)>,
                 p: &SurfacePoint,
                 l: Rgb,
                 cs: &CameraSample,
                 stats: &mut TileStats| {
        if l == Rgb::ZERO {
            return;
        }
        stats.shadow_rays += 1;
        let ray = p.spawn_ray_to(&lens_point(cs.p_lens, p.p - cs.p_lens));
        if !scene.occluded(&ray) {
            splat_filtered(cam, cs.raster, l, out);
        }
    };
    // s = 1: an area light's own point seen by the camera. Point and spot lights are not
    // seen (camera paths cannot hit them, nor can Mitsuba's; a pinhole would put all of one
    // in a single pixel), nor directional ones (a delta direction a pinhole cannot meet).
    if let Light::Area(a) = light {
        if let Some(cs) = cam.sample_wi(e.p.p, lens_sample(cam, &mut rng)) {
            let le_cos = a.le(e.p.ng, cs.wi, e.uv) * e.p.ng.dot(cs.wi).abs() / e.pdf_pos;
            let l = le_cos * (cs.we / (cs.pdf * pmf));
            splat(out, &e.p, l, &cs, stats);
        }
    }
    if max_depth == 0 {
        return;
    }
    let cfg = Walk {
        mode: TransportMode::Importance,
        max_vertices: max_depth,
        roulette: true,
        roulette_from: 0,
    };
    let beta = e.beta / pmf;
    walk(
        scene,
        e.ray,
        beta,
        if e.delta_dir { 0.0 } else { e.pdf_dir },
        &cfg,
        &mut rng,
        None,
        |ev, rng| match ev {
            Event::Escaped { bounces, .. } => {
                stats.bounce_rays += (bounces > 0) as u64;
                Step::Stop
            }
            Event::Vertex(v) => {
                stats.bounce_rays += (v.bounces > 0) as u64;
                let Some(sh) = &v.sh else {
                    return Step::Stop;
                };
                if !v.delta {
                    if let Some(cs) = cam.sample_wi(sh.sp.p, lens_sample(cam, rng)) {
                        let f = sh.f_cos_mode(cs.wi, TransportMode::Importance);
                        let l = v.beta * f * (cs.we / cs.pdf);
                        splat(out, &sh.sp, l, &cs, stats);
                    }
                }
                if v.bounces + 1 >= max_depth {
                    Step::Stop
                } else {
                    Step::Scatter
                }
            }
        },
    );
}

/// Consecutive paths one task traces into one accumulator: per-path vectors and a serial
/// hand-over per path cost a third of bpt's light pass on cornell-box.
pub(crate) const CHUNK: u64 = 64;

/// Traces paths 0..`paths` in parallel batches, chunks of [`CHUNK`] consecutive paths each
/// into an accumulator made by `new` (in path order), and hands each chunk, with its ray
/// counts, to `apply` in path order: what keeps a light pass the same for any thread count.
pub(crate) fn in_path_order<C: Send>(
    paths: u64,
    new: impl Fn() -> C + Sync,
    trace: impl Fn(u64, &mut C, &mut TileStats) + Sync,
    mut apply: impl FnMut(C, TileStats),
) {
    let mut next = 0u64;
    while next < paths {
        let end = (next + BATCH).min(paths);
        let chunks: Vec<(C, TileStats)> = (next..end)
            .step_by(CHUNK as usize)
            .collect::<Vec<u64>>()
            .into_par_iter()
            .map(|start| {
                let mut stats = TileStats::default();
                let mut chunk = new();
                for i in start..(start + CHUNK).min(end) {
                    trace(i, &mut chunk, &mut stats);
                }
                (chunk, stats)
            })
            .collect();
        for (chunk, stats) in chunks {
            apply(chunk, stats);
        }
        next = end;
    }
}

/// A contribution `l` landing at raster point `q`, as (pixel, contribution) pairs through the
/// camera's pixel filter (one pixel for the box).
pub(crate) fn splat_filtered(cam: &Camera, q: glam::Vec2, l: Rgb, out: &mut Vec<(u32, Rgb)>) {
    let width = cam.width;
    cam.filter.splat(q, width, cam.height, |x, y, w| {
        out.push((y * width + x, l * w))
    });
}

/// Adds one path's (pixel, contribution) splats to the image; returns how many landed and
/// how many were dropped as non-finite or negative.
pub(crate) fn add_splats(image: &mut [DVec3], list: &[(u32, Rgb)]) -> (u64, u64) {
    let (mut landed, mut rejected) = (0, 0);
    for &(px, l) in list {
        if l.is_finite() && l.min_element() >= 0.0 {
            image[px as usize] += l.as_dvec3();
            landed += 1;
        } else {
            rejected += 1;
        }
    }
    (landed, rejected)
}

/// The light pass of `iteration`: `paths` light paths (spp × pixels) into one splat image.
pub fn prepare(
    scene: &Scene,
    max_depth: u32,
    seed: u64,
    iteration: u32,
    paths: u64,
) -> (LtData, LtReport) {
    let t0 = Instant::now();
    let n_px = scene.camera.width as usize * scene.camera.height as usize;
    let mut splats = vec![DVec3::ZERO; n_px];
    let mut report = LtReport {
        paths,
        ..Default::default()
    };
    in_path_order(
        paths,
        Vec::new,
        |i, list, stats| trace(scene, seed, iteration, i, max_depth, list, stats),
        |list, stats| {
            report.shadow_rays += stats.shadow_rays;
            report.bounce_rays += stats.bounce_rays;
            let (landed, rejected) = add_splats(&mut splats, &list);
            report.splats += landed;
            report.rejected += rejected;
        },
    );
    report.seconds = t0.elapsed().as_secs_f64();
    (LtData { splats }, report)
}
