//! The render pipeline, once, and the integrators that plug into it (one file each).
//!
//! Every caller — `photonfarm render`, the sweep, the coordinator, the worker and the
//! tests — renders through the same three steps:
//!
//! 1. [`RenderSettings::from_desc`]: the scene's `render` section (and CLI overrides,
//!    already applied to it) resolved against the built scene.
//! 2. [`prepare`]`(scene, settings, iteration) →` [`Prepared`]: the scene analysis and the
//!    light-side pass of one iteration (for `pm`: the photon maps). `Prepared` is what a
//!    worker needs besides the scene; [`Prepared::to_bytes`] / [`Prepared::from_bytes`]
//!    move it losslessly, and a worker's rebuilt copy renders the same tiles.
//! 3. [`render_tile`]`(scene, &Prepared, rect) →` [`Tile`], a pure function; tiles (and, for
//!    integrators that splat, the light pass's splat image) merge into a [`Film`] in a fixed
//!    order. [`render_image`] does steps 3 on all cores with dynamic work distribution.

pub mod budget;
pub mod lt;
pub mod mis;
pub mod pm;
pub mod ppm;
pub mod pt;
pub mod shading;
pub mod subsurface;
pub mod vcm;

use crate::effects::Decision;
use crate::film::{tiles, Film, PixelAccumulator, Tile, TileRect, TileStats};
use crate::photon::irradiance_cache::IrradianceRecord;
use crate::photon::record::{self, Photon};
use crate::rng::Rng;
use crate::scene::format::{EffectOverrides, IntegratorDesc, RenderDesc};
use crate::scene::{Scene, SceneError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// An integrator with its resolved parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorSettings {
    Pm(pm::PmSettings),
    Pt(pt::PtSettings),
    Lt(lt::LtSettings),
    Ppm(ppm::PpmSettings),
    Bpt(vcm::VcmSettings),
    Bpm(vcm::VcmSettings),
    Vcm(vcm::VcmSettings),
}

impl IntegratorSettings {
    pub fn name(&self) -> &'static str {
        match self {
            IntegratorSettings::Pm(_) => "pm",
            IntegratorSettings::Pt(_) => "pt",
            IntegratorSettings::Lt(_) => "lt",
            IntegratorSettings::Ppm(_) => "ppm",
            IntegratorSettings::Bpt(_) => "bpt",
            IntegratorSettings::Bpm(_) => "bpm",
            IntegratorSettings::Vcm(_) => "vcm",
        }
    }
}

/// Everything a render is told, resolved: what all integrators share, and the integrator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RenderSettings {
    pub spp: u32,
    /// Iterations of a progressive render (`render_iterations`); 1 renders once.
    #[serde(default = "one")]
    pub iterations: u32,
    pub max_depth: u32,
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
        let integrator = match &r.integrator {
            IntegratorDesc::Pm(p) => {
                for (name, v) in [
                    ("global_radius", p.global_radius),
                    ("caustic_radius", p.caustic_radius),
                ] {
                    if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                        return Err(err(
                            &format!("render.integrator.pm.{name}"),
                            format!("search radius must be finite and > 0 (got {v})"),
                        ));
                    }
                }
                for (name, v) in [
                    ("ic_error", p.ic_error),
                    ("ic_min_spacing", p.ic_min_spacing),
                    ("ic_max_spacing", p.ic_max_spacing),
                ] {
                    if !(v.is_finite() && v > 0.0) {
                        return Err(err(
                            &format!("render.integrator.pm.{name}"),
                            format!("must be finite and > 0 (got {v})"),
                        ));
                    }
                }
                if p.ic_max_spacing < p.ic_min_spacing {
                    return Err(err(
                        "render.integrator.pm.ic_max_spacing",
                        format!(
                            "must be at least ic_min_spacing ({} < {})",
                            p.ic_max_spacing, p.ic_min_spacing
                        ),
                    ));
                }
                IntegratorSettings::Pm(pm::PmSettings::from_desc(p, scene))
            }
            IntegratorDesc::Pt(_) => IntegratorSettings::Pt(pt::PtSettings::default()),
            IntegratorDesc::Lt(_) => IntegratorSettings::Lt(lt::LtSettings::default()),
            IntegratorDesc::Ppm(p) => {
                if let Some(v) = p.radius.filter(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(err(
                        "render.integrator.ppm.radius",
                        format!("merge radius must be finite and > 0 (got {v})"),
                    ));
                }
                if !(p.alpha > 0.0 && p.alpha < 1.0) {
                    return Err(err(
                        "render.integrator.ppm.alpha",
                        format!("alpha must lie in (0, 1) (got {})", p.alpha),
                    ));
                }
                if p.photons == 0 {
                    return Err(err(
                        "render.integrator.ppm.photons",
                        "photons per iteration must be ≥ 1".into(),
                    ));
                }
                IntegratorSettings::Ppm(ppm::PpmSettings::from_desc(p, scene))
            }
            IntegratorDesc::Bpt(_) => IntegratorSettings::Bpt(vcm::VcmSettings::from_desc(
                vcm::Mode::Bpt,
                &Default::default(),
                scene,
            )),
            IntegratorDesc::Bpm(p) | IntegratorDesc::Vcm(p) => {
                let (name, mode) = match &r.integrator {
                    IntegratorDesc::Bpm(_) => ("bpm", vcm::Mode::Bpm),
                    _ => ("vcm", vcm::Mode::Vcm),
                };
                if let Some(v) = p.radius.filter(|v| !(v.is_finite() && *v > 0.0)) {
                    return Err(err(
                        &format!("render.integrator.{name}.radius"),
                        format!("merge radius must be finite and > 0 (got {v})"),
                    ));
                }
                if !(p.alpha > 0.0 && p.alpha < 1.0) {
                    return Err(err(
                        &format!("render.integrator.{name}.alpha"),
                        format!("alpha must lie in (0, 1) (got {})", p.alpha),
                    ));
                }
                let s = vcm::VcmSettings::from_desc(mode, p, scene);
                match mode {
                    vcm::Mode::Bpm => IntegratorSettings::Bpm(s),
                    _ => IntegratorSettings::Vcm(s),
                }
            }
        };
        Ok(RenderSettings {
            spp: r.spp,
            iterations: r.iterations,
            max_depth: r.max_depth,
            seed: r.seed,
            tile_size: r.tile_size,
            sampler: r.sampler,
            effects: r.effects,
            integrator,
        })
    }

    /// The `pm` settings, if this render uses `pm`.
    pub fn pm_mut(&mut self) -> Option<&mut pm::PmSettings> {
        match &mut self.integrator {
            IntegratorSettings::Pm(p) => Some(p),
            _ => None,
        }
    }
}

/// The integrator-specific part of [`Prepared`]. (One exists per render and worker job, so the
/// variants' size difference costs nothing worth a box.)
#[allow(clippy::large_enum_variant)]
pub enum PreparedData {
    Pm(pm::PmData),
    /// Path tracing prepares nothing.
    Pt,
    /// Light tracing: the whole image, as splats.
    Lt(lt::LtData),
    /// Progressive photon mapping: this iteration's photons.
    Ppm(ppm::PpmData),
    /// `bpt`, `bpm`, `vcm`: this iteration's light vertices (and light tracing's splats).
    Vcm(vcm::VcmData),
}

/// One iteration's light-side data, ready for tiles. The settings are those after the scene
/// analysis (passes it turned off have zero budgets), so a worker renders exactly this.
pub struct Prepared {
    pub settings: RenderSettings,
    pub iteration: u32,
    pub data: PreparedData,
}

/// What preparing did, for summaries and `--stats-json`.
#[derive(Clone, Debug, Default)]
pub struct PrepareReport {
    pub effects: Vec<Decision>,
    pub seconds: f64,
    pub pm: Option<pm::PmReport>,
    pub lt: Option<lt::LtReport>,
    pub ppm: Option<ppm::PpmReport>,
    pub vcm: Option<vcm::VcmReport>,
}

/// Step 2 of the pipeline: the analysis and the light pass of `iteration`.
pub fn prepare(
    scene: &Scene,
    settings: &RenderSettings,
    iteration: u32,
) -> (Prepared, PrepareReport) {
    let t0 = Instant::now();
    let mut settings = settings.clone();
    let (mut lt_report, mut ppm_report, mut vcm_report) = (None, None, None);
    let (data, effects, pm_report) = match &mut settings.integrator {
        IntegratorSettings::Pm(p) => {
            let (data, effects, report) = pm::prepare(
                scene,
                p,
                settings.effects,
                settings.max_depth,
                settings.seed,
                iteration,
            );
            *p = data.settings;
            (PreparedData::Pm(data), effects, report)
        }
        IntegratorSettings::Pt(_) => (PreparedData::Pt, Vec::new(), None),
        IntegratorSettings::Lt(_) => {
            let paths =
                settings.spp as u64 * scene.camera.width as u64 * scene.camera.height as u64;
            let (data, report) =
                lt::prepare(scene, settings.max_depth, settings.seed, iteration, paths);
            lt_report = Some(report);
            (PreparedData::Lt(data), Vec::new(), None)
        }
        IntegratorSettings::Ppm(p) => {
            let (data, report) =
                ppm::prepare(scene, p, settings.max_depth, settings.seed, iteration);
            ppm_report = Some(report);
            (PreparedData::Ppm(data), Vec::new(), None)
        }
        IntegratorSettings::Bpt(v) | IntegratorSettings::Bpm(v) | IntegratorSettings::Vcm(v) => {
            let (data, report) = vcm::prepare(
                scene,
                v,
                settings.spp,
                settings.max_depth,
                settings.seed,
                iteration,
            );
            vcm_report = Some(report);
            (PreparedData::Vcm(data), Vec::new(), None)
        }
    };
    let prepared = Prepared {
        settings,
        iteration,
        data,
    };
    let report = PrepareReport {
        effects,
        seconds: t0.elapsed().as_secs_f64(),
        pm: pm_report,
        lt: lt_report,
        ppm: ppm_report,
        vcm: vcm_report,
    };
    (prepared, report)
}

#[derive(Debug, thiserror::Error)]
pub enum PreparedError {
    #[error("prepared data is malformed: {0}")]
    Malformed(String),
}

/// The header of [`Prepared::to_bytes`]: JSON, then the Pod arrays it counts.
#[derive(Serialize, Deserialize)]
struct BytesHeader {
    format: u32,
    settings: RenderSettings,
    iteration: u32,
    /// Element counts of the arrays that follow, in order.
    arrays: Vec<u64>,
    /// Irradiance-cache records (112 bytes each) after the photon arrays.
    #[serde(default)]
    ic_records: u64,
    /// Splat-image pixels (3 × f64 each) after the records.
    #[serde(default)]
    splat_pixels: u64,
    /// Light vertices (100 bytes each) after the splats, then `light_vertex_paths + 1` path
    /// starts (u32) when there are light paths.
    #[serde(default)]
    light_vertices: u64,
    #[serde(default)]
    light_vertex_paths: u64,
    /// `pm`'s subsurface clouds: (object, point area) of each photon array after the third.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    subsurface: Vec<(u32, f32)>,
}

const BYTES_MAGIC: &[u8; 8] = b"PFPREP\0\x01";

impl Prepared {
    /// A self-describing byte image: magic, header length (u32 LE), JSON header, then the
    /// 20-byte photon records of each array. Lossless: `from_bytes` rebuilds the same data.
    pub fn to_bytes(&self) -> Vec<u8> {
        self.bytes(true)
    }

    /// [`Prepared::to_bytes`] without the light image (light tracing's splats): what tiles
    /// need, and so what a farm worker is sent — the image is added where the light pass ran.
    pub fn to_tile_bytes(&self) -> Vec<u8> {
        self.bytes(false)
    }

    fn bytes(&self, light_image: bool) -> Vec<u8> {
        let (arrays, records): (Vec<&[Photon]>, &[IrradianceRecord]) = match &self.data {
            PreparedData::Pm(d) => {
                let mut a: Vec<&[Photon]> = vec![&d.global, &d.caustic, &d.precomputed];
                a.extend(d.subsurface.iter().map(|c| &c.points[..]));
                (a, &d.records)
            }
            PreparedData::Ppm(d) => (vec![&d.photons], &[]),
            PreparedData::Pt | PreparedData::Lt(_) | PreparedData::Vcm(_) => (Vec::new(), &[]),
        };
        let splats: &[glam::DVec3] = match &self.data {
            PreparedData::Lt(d) if light_image => &d.splats,
            PreparedData::Vcm(d) if light_image => &d.splats,
            _ => &[],
        };
        let (vertices, path_starts): (&[vcm::LightVertex], &[u32]) = match &self.data {
            PreparedData::Vcm(d) => (&d.vertices, &d.path_starts),
            _ => (&[], &[]),
        };
        let header = BytesHeader {
            format: 1,
            settings: self.settings.clone(),
            iteration: self.iteration,
            arrays: arrays.iter().map(|a| a.len() as u64).collect(),
            ic_records: records.len() as u64,
            splat_pixels: splats.len() as u64,
            light_vertices: vertices.len() as u64,
            light_vertex_paths: path_starts.len().saturating_sub(1) as u64,
            subsurface: match &self.data {
                PreparedData::Pm(d) => d
                    .subsurface
                    .iter()
                    .map(|c| (c.object, c.point_area))
                    .collect(),
                _ => Vec::new(),
            },
        };
        let json = serde_json::to_vec(&header).expect("settings serialise");
        let body: usize = arrays.iter().map(|a| std::mem::size_of_val(*a)).sum();
        let mut out = Vec::with_capacity(12 + json.len() + body);
        out.extend_from_slice(BYTES_MAGIC);
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(&json);
        for a in arrays {
            out.extend_from_slice(record::as_bytes(a));
        }
        out.extend_from_slice(bytemuck::cast_slice(records));
        for s in splats {
            for c in s.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        out.extend_from_slice(bytemuck::cast_slice(vertices));
        out.extend_from_slice(bytemuck::cast_slice(path_starts));
        out
    }

    /// Puts what the light pass splatted (light tracing) on `film`: the splat sums, each
    /// pixel divided by spp. Nothing for integrators whose image is all tiles. False if the
    /// splat image is not the film's size (malformed prepared data).
    pub fn add_light_image(&self, film: &mut Film) -> bool {
        match &self.data {
            PreparedData::Lt(d) => {
                film.set_splat_scale(self.settings.spp as f64);
                film.add_splats(&d.splats)
            }
            PreparedData::Vcm(d) if !d.splats.is_empty() => {
                film.set_splat_scale(self.settings.spp as f64);
                film.add_splats(&d.splats)
            }
            _ => true,
        }
    }

    /// The light-side records this iteration ships, by kind, and their count: what the
    /// farm's wire figures are per.
    pub fn records(&self) -> (&'static str, usize) {
        match &self.data {
            PreparedData::Pm(d) => (
                "photons",
                d.global.len() + d.caustic.len() + d.precomputed.len(),
            ),
            PreparedData::Pt => ("none", 0),
            PreparedData::Lt(d) => ("splat pixels", d.splats.len()),
            PreparedData::Ppm(d) => ("photons", d.photons.len()),
            PreparedData::Vcm(d) => ("light vertices", d.vertices.len()),
        }
    }

    /// The merge radius of this iteration (`ppm`, `bpm`, `vcm`).
    pub fn merge_radius(&self) -> Option<f32> {
        match (&self.data, &self.settings.integrator) {
            (PreparedData::Ppm(d), _) => Some(d.radius),
            (PreparedData::Vcm(d), IntegratorSettings::Bpm(_) | IntegratorSettings::Vcm(_)) => {
                Some(d.radius)
            }
            _ => None,
        }
    }

    /// Renders only `terms` of `pm`'s estimate from now on (the sweep's per-term errors);
    /// the light-side data stays as it is.
    pub fn set_terms(&mut self, terms: pm::Terms) {
        let PreparedData::Pm(d) = &mut self.data else {
            return;
        };
        d.settings.terms = terms;
        if let Some(p) = self.settings.pm_mut() {
            p.terms = terms;
        }
    }

    /// Camera samples per pixel and final-gather rays per sample from now on. Neither enters
    /// the light pass, so the result renders exactly as a fresh `prepare` with these settings.
    pub fn set_sampling(&mut self, spp: u32, gather_rays: u32) {
        self.settings.spp = spp;
        let PreparedData::Pm(d) = &mut self.data else {
            return;
        };
        d.settings.photons.gather_rays = gather_rays;
        if let Some(m) = &mut d.maps {
            m.settings.gather_rays = gather_rays;
        }
        if let Some(p) = self.settings.pm_mut() {
            p.photons.gather_rays = gather_rays;
        }
    }

    /// Final-gather rays per camera sample (0 for integrators without final gathering).
    pub fn gather_rays(&self) -> u32 {
        match &self.data {
            PreparedData::Pm(d) => d.settings.photons.gather_rays,
            _ => 0,
        }
    }

    /// Rebuilds what `to_bytes` wrote, search structures included.
    pub fn from_bytes(bytes: &[u8]) -> Result<Prepared, PreparedError> {
        let bad = |m: &str| PreparedError::Malformed(m.to_string());
        if bytes.len() < 12 || &bytes[..8] != BYTES_MAGIC {
            return Err(bad("not a photonfarm prepared-data image"));
        }
        let n = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes")) as usize;
        let json = bytes
            .get(12..12 + n)
            .ok_or_else(|| bad("header runs past the end"))?;
        let h: BytesHeader =
            serde_json::from_slice(json).map_err(|e| bad(&format!("header: {e}")))?;
        if h.format != 1 {
            return Err(bad(&format!("format {} is not 1", h.format)));
        }
        let size = std::mem::size_of::<Photon>() as u64;
        let mut rest = &bytes[12 + n..];
        let mut arrays = Vec::new();
        for &count in &h.arrays {
            let len = count
                .checked_mul(size)
                .filter(|&l| l <= rest.len() as u64)
                .ok_or_else(|| bad("an array runs past the end"))? as usize;
            let photons = record::from_bytes(&rest[..len]);
            if photons
                .iter()
                .any(|p| !p.position().is_finite() || !p.flux().is_finite())
            {
                return Err(bad("a photon is not finite"));
            }
            arrays.push(photons);
            rest = &rest[len..];
        }
        let size = std::mem::size_of::<IrradianceRecord>() as u64;
        let len = h
            .ic_records
            .checked_mul(size)
            .filter(|&l| l <= rest.len() as u64)
            .ok_or_else(|| bad("the irradiance records run past the end"))?
            as usize;
        let records: Vec<IrradianceRecord> = rest[..len]
            .chunks_exact(size as usize)
            .map(bytemuck::pod_read_unaligned)
            .collect();
        if records.iter().any(|r| {
            !bytemuck::cast_slice::<IrradianceRecord, f32>(std::slice::from_ref(r))
                .iter()
                .all(|x| x.is_finite())
        }) {
            return Err(bad("an irradiance record is not finite"));
        }
        rest = &rest[len..];
        let len = h
            .splat_pixels
            .checked_mul(24)
            .filter(|&l| l <= rest.len() as u64)
            .ok_or_else(|| bad("the splat image runs past the end"))? as usize;
        let splats: Vec<glam::DVec3> = rest[..len]
            .chunks_exact(24)
            .map(|c| {
                let f = |i: usize| f64::from_le_bytes(c[8 * i..8 * i + 8].try_into().expect("8"));
                glam::DVec3::new(f(0), f(1), f(2))
            })
            .collect();
        if splats.iter().any(|s| !s.is_finite()) {
            return Err(bad("a splat is not finite"));
        }
        rest = &rest[len..];
        let size = std::mem::size_of::<vcm::LightVertex>() as u64;
        let len = h
            .light_vertices
            .checked_mul(size)
            .filter(|&l| l <= rest.len() as u64)
            .ok_or_else(|| bad("the light vertices run past the end"))? as usize;
        let vertices: Vec<vcm::LightVertex> = rest[..len]
            .chunks_exact(size as usize)
            .map(bytemuck::pod_read_unaligned)
            .collect();
        if !vertices.iter().all(vcm::LightVertex::is_finite) {
            return Err(bad("a light vertex is not finite"));
        }
        rest = &rest[len..];
        let starts = if h.light_vertex_paths > 0 {
            h.light_vertex_paths + 1
        } else {
            0
        };
        let len = starts
            .checked_mul(4)
            .filter(|&l| l <= rest.len() as u64)
            .ok_or_else(|| bad("the light paths' starts run past the end"))?
            as usize;
        let path_starts: Vec<u32> = rest[..len]
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes")))
            .collect();
        rest = &rest[len..];
        if path_starts.first().is_some_and(|&s| s != 0)
            || path_starts.windows(2).any(|w| w[0] > w[1])
            || path_starts
                .last()
                .is_some_and(|&s| s as usize != vertices.len())
        {
            return Err(bad(
                "the light paths' starts are not a partition of the vertices",
            ));
        }
        if !rest.is_empty() {
            return Err(bad("trailing bytes"));
        }
        let data = match &h.settings.integrator {
            IntegratorSettings::Pm(p) => {
                if arrays.len() != 3 + h.subsurface.len() {
                    return Err(bad("pm takes 3 photon arrays and one per subsurface cloud"));
                }
                let mut arrays = arrays;
                let clouds: Vec<_> = arrays
                    .split_off(3)
                    .into_iter()
                    .zip(&h.subsurface)
                    .map(
                        |(points, &(object, point_area))| crate::photon::subsurface::CloudArray {
                            object,
                            point_area,
                            points,
                        },
                    )
                    .collect();
                if clouds
                    .iter()
                    .any(|c| !(c.point_area.is_finite() && c.point_area >= 0.0))
                {
                    return Err(bad("a subsurface cloud's point area is not finite"));
                }
                let [global, caustic, precomputed]: [Vec<Photon>; 3] = arrays
                    .try_into()
                    .map_err(|_| bad("pm takes 3 photon arrays"))?;
                PreparedData::Pm(pm::PmData::from_arrays(
                    *p,
                    h.settings.max_depth,
                    global,
                    caustic,
                    Some(precomputed),
                    records,
                    clouds,
                ))
            }
            IntegratorSettings::Pt(_) => {
                if !arrays.is_empty() || !splats.is_empty() {
                    return Err(bad("pt takes no arrays"));
                }
                PreparedData::Pt
            }
            IntegratorSettings::Lt(_) => {
                if !arrays.is_empty() {
                    return Err(bad("lt takes no photon arrays"));
                }
                PreparedData::Lt(lt::LtData { splats })
            }
            IntegratorSettings::Ppm(p) => {
                let [photons]: [Vec<Photon>; 1] = arrays
                    .try_into()
                    .map_err(|_| bad("ppm takes 1 photon array"))?;
                PreparedData::Ppm(ppm::PpmData::from_photons(*p, h.iteration, photons))
            }
            IntegratorSettings::Bpt(v)
            | IntegratorSettings::Bpm(v)
            | IntegratorSettings::Vcm(v) => {
                if !arrays.is_empty() {
                    return Err(bad("bpt, bpm and vcm take no photon arrays"));
                }
                if path_starts.is_empty() && !vertices.is_empty() {
                    return Err(bad("light vertices without their paths' starts"));
                }
                PreparedData::Vcm(vcm::VcmData::from_parts(
                    *v,
                    h.iteration,
                    h.light_vertex_paths,
                    vertices,
                    path_starts,
                    splats,
                ))
            }
        };
        Ok(Prepared {
            settings: h.settings,
            iteration: h.iteration,
            data,
        })
    }
}

/// Step 3: one tile, a pure function of (scene, prepared, rect). Pixel (x, y)'s sample s
/// draws from [`Rng::camera`] of (sampler, seed, iteration, y·width + x, s).
pub fn render_tile(scene: &Scene, prepared: &Prepared, rect: TileRect) -> Tile {
    let t0 = Instant::now();
    let s = &prepared.settings;
    let mut stats = TileStats::default();
    if let PreparedData::Lt(_) = prepared.data {
        // The light pass made the whole image (`add_light_image`).
        return Tile {
            rect,
            sums: vec![[0.0; 3]; rect.pixel_count()],
            weights: vec![0.0; rect.pixel_count()],
            stats,
        };
    }
    let mut sums = Vec::with_capacity(rect.pixel_count());
    let mut weights = Vec::with_capacity(rect.pixel_count());
    let width = scene.camera.width as u64;
    for y in rect.y0..rect.y0 + rect.height {
        for x in rect.x0..rect.x0 + rect.width {
            let pixel = y as u64 * width + x as u64;
            let mut acc = PixelAccumulator::default();
            let mut memo = pm::CausticMemo::default();
            for sample in 0..s.spp {
                let mut rng =
                    Rng::camera(s.sampler, s.seed, prepared.iteration, pixel, sample, s.spp);
                let ray = primary_ray(&scene.camera, x, y, &mut rng);
                stats.camera_rays += 1;
                let l = match &prepared.data {
                    PreparedData::Pm(d) => {
                        let terms = d.settings.terms;
                        pm::li(
                            scene,
                            d.estimates(),
                            ray,
                            s.max_depth,
                            terms,
                            &mut rng,
                            &mut memo,
                            &mut stats,
                        )
                    }
                    PreparedData::Pt => pt::li(scene, ray, s.max_depth, &mut rng, &mut stats),
                    PreparedData::Ppm(d) => {
                        ppm::li(scene, d, ray, s.max_depth, &mut rng, &mut stats)
                    }
                    PreparedData::Vcm(d) => vcm::li(
                        scene,
                        d,
                        ray,
                        pixel,
                        sample,
                        s.spp,
                        s.max_depth,
                        &mut rng,
                        &mut stats,
                    ),
                    PreparedData::Lt(_) => unreachable!("lt tiles return above"),
                };
                stats.samples += 1;
                if !acc.add(l) {
                    stats.rejected_samples += 1;
                }
            }
            sums.push(acc.sum());
            weights.push(acc.weight());
        }
    }
    stats.seconds = t0.elapsed().as_secs_f64();
    Tile {
        rect,
        sums,
        weights,
        stats,
    }
}

pub struct RenderOutput {
    pub film: Film,
    pub stats: TileStats,
    pub seconds: f64,
    pub tiles: usize,
    /// Thread-seconds the pool's threads spent without a tile while others still rendered.
    pub idle_thread_seconds: f64,
}

/// Renders every tile of `prepared` on the current rayon pool, one tile per task so idle
/// threads steal single tiles; `progress` is called once per finished tile. Tiles merge in
/// tile order.
pub fn render_image(
    scene: &Scene,
    prepared: &Prepared,
    progress: &(dyn Fn() + Sync),
) -> RenderOutput {
    let t0 = Instant::now();
    let rects = tiles(
        scene.camera.width,
        scene.camera.height,
        prepared.settings.tile_size,
    );
    let rendered: Vec<Tile> = rects
        .par_iter()
        .with_max_len(1)
        .map(|&r| {
            let t = render_tile(scene, prepared, r);
            progress();
            t
        })
        .collect();
    let seconds = t0.elapsed().as_secs_f64();
    let mut stats = TileStats::default();
    for t in &rendered {
        stats.add(&t.stats);
    }
    let mut film = Film::from_tiles(
        scene.camera.width,
        scene.camera.height,
        rendered
            .iter()
            .enumerate()
            .map(|(i, t)| ((prepared.iteration, i), t)),
    );
    prepared.add_light_image(&mut film);
    let threads = rayon::current_num_threads() as f64;
    RenderOutput {
        film,
        stats,
        seconds,
        tiles: rendered.len(),
        idle_thread_seconds: (threads * seconds - stats.seconds).max(0.0),
    }
}

/// What a progressive render did.
pub struct Progressive {
    /// The film of all iterations, added in iteration order; stats and seconds summed.
    pub output: RenderOutput,
    pub iterations: u32,
    /// Each iteration's light pass.
    pub reports: Vec<PrepareReport>,
}

/// The progressive pipeline: iterations 0, 1, … each prepared (a fresh light pass) and
/// rendered, their films added in iteration order, until `stop(iterations done, seconds
/// since the start)` says so (asked after each iteration, so at least one runs). Pixels
/// average over every iteration's samples; splats (light tracing) count once per
/// spp × iterations. The image depends only on the number of iterations that ran.
pub fn render_progressive(
    scene: &Scene,
    settings: &RenderSettings,
    stop: &dyn Fn(u32, f64) -> bool,
) -> Progressive {
    let t0 = Instant::now();
    let (prepared, report) = prepare(scene, settings, 0);
    let mut output = render_image(scene, &prepared, &|| {});
    let mut reports = vec![report];
    let iterations = add_iterations(
        scene,
        settings,
        &mut output,
        1,
        &|done| stop(done, t0.elapsed().as_secs_f64()),
        &mut |r| reports.push(r),
    );
    Progressive {
        output,
        iterations,
        reports,
    }
}

/// Continues a progressive render whose first `done` iterations are in `out`: prepares and
/// renders iteration `done`, `done + 1`, … adding each film (in iteration order) until
/// `stop(iterations done)`, handing each light pass's report to `on_report`. Returns the
/// iterations now in `out` and sets its splat scale for them.
pub fn add_iterations(
    scene: &Scene,
    settings: &RenderSettings,
    out: &mut RenderOutput,
    mut done: u32,
    stop: &dyn Fn(u32) -> bool,
    on_report: &mut dyn FnMut(PrepareReport),
) -> u32 {
    while !stop(done) {
        let (prepared, report) = prepare(scene, settings, done);
        on_report(report);
        let o = render_image(scene, &prepared, &|| {});
        out.film.add_film(&o.film);
        out.stats.add(&o.stats);
        out.seconds += o.seconds;
        out.idle_thread_seconds += o.idle_thread_seconds;
        out.tiles += o.tiles;
        done += 1;
    }
    out.film.set_splat_scale(settings.spp as f64 * done as f64);
    done
}

/// The whole pipeline on the current rayon pool: settings, prepare, render (one iteration).
pub fn render_scene(scene: &Scene, settings: &RenderSettings) -> (RenderOutput, PrepareReport) {
    let (prepared, report) = prepare(scene, settings, 0);
    (render_image(scene, &prepared, &|| {}), report)
}

/// The camera ray of one sample: pixel position and then, for a thin lens, the lens point,
/// from the sample's first event (a pinhole draws no lens sample).
pub(crate) fn primary_ray(
    camera: &crate::camera::Camera,
    x: u32,
    y: u32,
    rng: &mut Rng,
) -> crate::geometry::Ray {
    let u = rng.vec2();
    let lens = lens_sample(camera, rng);
    camera.generate_ray(x, y, u, lens)
}

/// A lens sample for a thin lens; none drawn for a pinhole.
pub(crate) fn lens_sample(camera: &crate::camera::Camera, rng: &mut Rng) -> glam::Vec2 {
    if camera.has_lens() {
        rng.vec2()
    } else {
        glam::Vec2::ZERO
    }
}
