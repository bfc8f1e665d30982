//! `pm`: two-pass photon mapping (Jensen). The light pass shoots a global and a caustic
//! map (and, with precomputed radiance, irradiance at every 4th global photon); camera
//! paths follow perfect specular bounces to the first non-specular hit, where direct light
//! comes from shadow rays (MIS with BSDF sampling), caustics from the caustic map and the
//! rest from final gathering into the global map. Gather rays ignore emitters, so no path
//! is counted twice.

mod estimate;
mod gather;
mod light_pass;

pub use estimate::{li, CausticMemo, NoPhotons, SurfaceEstimates};
pub use gather::{
    build_irradiance_cache, final_gather, gather_hit_radiance, gather_irradiance, gather_ray,
};
use light_pass::built_clouds;
pub use light_pass::prepare;

use super::registry::{
    self, Integrator, IntegratorLimits, IterationData, ParamError, PixelContext, Prepare,
    Registration,
};
use super::sections::{SectionReader, SectionWriter};
use super::{Prepared, RenderSettings};
use crate::film::{PixelAccumulator, TileStats};
use crate::photon::bandwidth::KChoice;
use crate::photon::irradiance_cache::{IcReport, IrradianceCache, IrradianceRecord};
use crate::photon::record::Photon;
use crate::photon::subsurface::CloudArray;
use crate::photon::{PhotonMaps, PhotonSettings};
use crate::scene::format::Toggle;
use crate::scene::Scene;
use serde::{Deserialize, Serialize};
use std::any::Any;
use std::sync::Arc;

/// Which terms of the estimate at the first non-specular hit a render adds up. A full render
/// uses all; the sweep renders terms alone to measure each one's error against a reference
/// split the same way (tools/reference/).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Terms {
    /// Emission seen through specular chains and direct lighting.
    pub direct: bool,
    pub caustic: bool,
    pub indirect: bool,
}

impl Terms {
    pub const ALL: Terms = Terms {
        direct: true,
        caustic: true,
        indirect: true,
    };
    pub const DIRECT: Terms = Terms {
        direct: true,
        caustic: false,
        indirect: false,
    };
    pub const CAUSTIC: Terms = Terms {
        direct: false,
        caustic: true,
        indirect: false,
    };
    pub const INDIRECT: Terms = Terms {
        direct: false,
        caustic: false,
        indirect: true,
    };
}

impl Default for Terms {
    fn default() -> Self {
        Terms::ALL
    }
}

/// Parameters of `pm`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PmDesc {
    /// Stored photons in the global map (0 = no indirect diffuse light).
    pub photons: u32,
    /// Stored photons in the caustic map (0 = no caustics).
    pub caustic_photons: u32,
    /// Nearest photons per estimate.
    pub global_k: u32,
    pub caustic_k: u32,
    /// Largest search radius; default 0.1 (global) and 0.03 (caustic) × the scene's bounding radius.
    pub global_radius: Option<f32>,
    pub caustic_radius: Option<f32>,
    /// Final-gather rays per camera sample (0 = no final gathering); per pixel: spp × gather_rays.
    pub gather_rays: u32,
    /// Look up precomputed irradiance at gather hits (Christensen) instead of k-nearest estimates.
    pub precomputed_radiance: bool,
    /// Emit caustic photons toward perfect specular objects only (projection maps).
    pub caustic_projection: bool,
    /// Irradiance caching of final gathering on Lambertian surfaces (`auto` lets the analysis
    /// decide).
    pub irradiance_cache: Toggle,
    /// Ward's error bound a of the irradiance cache.
    pub ic_error: f32,
    /// A record's validity radius stays within [min, max] pixels.
    pub ic_min_spacing: f32,
    pub ic_max_spacing: f32,
    /// Gather rays per irradiance record.
    pub ic_rays: u32,
    /// Irradiance points over all translucent (`subsurface`) objects together, spread by
    /// area (at least 64 per object); used when the scene has a translucent material.
    pub subsurface_points: u32,
    /// Error bound ε of the subsurface hierarchy: a node of area ΔA at distance d stands
    /// for its points when ΔA / d² < ε (0 sums every point).
    pub subsurface_error: f32,
}

impl Default for PmDesc {
    fn default() -> Self {
        PmDesc {
            photons: 200_000,
            caustic_photons: 100_000,
            global_k: 50,
            caustic_k: 50,
            global_radius: None,
            caustic_radius: None,
            gather_rays: 4,
            precomputed_radiance: true,
            caustic_projection: true,
            irradiance_cache: Toggle::Auto,
            ic_error: 0.2,
            ic_min_spacing: 1.5,
            ic_max_spacing: 32.0,
            ic_rays: 256,
            subsurface_points: 50_000,
            subsurface_error: 0.05,
        }
    }
}

/// Resolved settings of `pm` (radii in scene units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PmSettings {
    pub photons: PhotonSettings,
    pub terms: Terms,
}

impl PmSettings {
    pub fn from_desc(d: &PmDesc, scene: &Scene) -> PmSettings {
        PmSettings {
            photons: PhotonSettings::from_desc(d, scene),
            terms: Terms::ALL,
        }
    }
}

pub static REGISTRATION: Registration = Registration {
    name: "pm",
    summary: "two-pass photon mapping with final gathering (the default)",
    iterates: false,
    light_path_per_sample: false,
    connects_to_camera: false,
    unbiased: false,
    subsurface_profile: true,
    parse: registry::parse_params::<PmDesc>,
    defaults: registry::default_params::<PmDesc>,
    resolve: |params, scene| {
        let p: PmDesc = registry::typed_params(params)?;
        for (name, v) in [
            ("global_radius", p.global_radius),
            ("caustic_radius", p.caustic_radius),
        ] {
            if let Some(v) = v.filter(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(ParamError::new(
                    name,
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
                return Err(ParamError::new(
                    name,
                    format!("must be finite and > 0 (got {v})"),
                ));
            }
        }
        if p.ic_max_spacing < p.ic_min_spacing {
            return Err(ParamError::new(
                "ic_max_spacing",
                format!(
                    "must be at least ic_min_spacing ({} < {})",
                    p.ic_max_spacing, p.ic_min_spacing
                ),
            ));
        }
        Ok(Arc::new(PmSettings::from_desc(&p, scene)))
    },
    from_settings: registry::typed_settings::<PmSettings>,
};

impl Integrator for PmSettings {
    fn name(&self) -> &'static str {
        REGISTRATION.name
    }
    fn settings_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("settings serialise")
    }
    fn check_limits(&self, l: &IntegratorLimits) -> Result<(), String> {
        let ps = &self.photons;
        let photons = ps.global_photons as u64 + ps.caustic_photons as u64;
        if photons > l.max_photons {
            return Err(format!(
                "{photons} photons exceed the limit of {}",
                l.max_photons
            ));
        }
        if ps.gather_rays > l.max_gather_rays {
            return Err(format!(
                "render.integrator.pm.gather_rays {} exceeds the limit of {}",
                ps.gather_rays, l.max_gather_rays
            ));
        }
        Ok(())
    }
    fn prepare(&self, scene: &Scene, render: &RenderSettings, iteration: u32) -> Prepare {
        let (data, effects, report) = prepare(
            scene,
            self,
            render.effects,
            render.max_depth,
            render.seed,
            iteration,
        );
        Prepare {
            integrator: Arc::new(data.settings),
            data: Box::new(data),
            effects,
            report: report.map(|r| Arc::new(r) as Arc<dyn registry::Report>),
        }
    }
    fn decode(
        &self,
        render: &RenderSettings,
        _: u32,
        sections: &mut SectionReader,
    ) -> Result<Box<dyn IterationData>, String> {
        let global = sections.take_photons(GLOBAL)?;
        let caustic = sections.take_photons(CAUSTIC)?;
        let precomputed = sections.take_photons(PRECOMPUTED)?;
        let records: Vec<IrradianceRecord> = sections.take(IC_RECORDS)?;
        if records.iter().any(|r| {
            !bytemuck::cast_slice::<IrradianceRecord, f32>(std::slice::from_ref(r))
                .iter()
                .all(|x| x.is_finite())
        }) {
            return Err("an irradiance record is not finite".into());
        }
        let mut clouds = Vec::new();
        for name in sections.names_with_prefix(CLOUD_PREFIX) {
            let (meta, points) = sections
                .take_with_meta(&name)?
                .expect("the section was listed");
            let meta: CloudMeta =
                serde_json::from_value(meta).map_err(|e| format!("section {name}: {e}"))?;
            if !(meta.point_area.is_finite() && meta.point_area >= 0.0) {
                return Err("a subsurface cloud's point area is not finite".into());
            }
            let photons: &[Photon] = &points;
            if photons
                .iter()
                .any(|p| !p.position().is_finite() || !p.flux().is_finite())
            {
                return Err(format!("a point of {name} is not finite"));
            }
            clouds.push(CloudArray {
                object: meta.object,
                point_area: meta.point_area,
                points,
            });
        }
        Ok(Box::new(PmData::from_arrays(
            *self,
            render.max_depth,
            global,
            caustic,
            Some(precomputed),
            records,
            clouds,
        )))
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

const GLOBAL: &str = "global";
const CAUSTIC: &str = "caustic";
const PRECOMPUTED: &str = "precomputed";
const IC_RECORDS: &str = "irradiance_records";
/// One section per translucent object's point cloud: `subsurface.<i>`, with [`CloudMeta`].
const CLOUD_PREFIX: &str = "subsurface.";

/// What a cloud's section says besides its points.
#[derive(Serialize, Deserialize)]
struct CloudMeta {
    object: u32,
    point_area: f32,
}

/// Camera samples of a pixel that share one caustic memo (its reuse of the last estimate).
const CAUSTIC_MEMO_SPAN: u32 = 16;

impl IterationData for PmData {
    fn render_pixel(
        &self,
        scene: &Scene,
        px: &PixelContext,
        stats: &mut TileStats,
    ) -> PixelAccumulator {
        let max_depth = px.settings.max_depth;
        let terms = self.settings.terms;
        let mut memo = CausticMemo::default();
        px.samples(scene, stats, |ray, rng, sample, stats| {
            // The memo starts afresh every span, so a render in rounds cut at spans
            // repeats one pass.
            if sample.is_multiple_of(CAUSTIC_MEMO_SPAN) {
                memo = CausticMemo::default();
            }
            li(
                scene,
                self.estimates(),
                ray,
                max_depth,
                terms,
                rng,
                &mut memo,
                stats,
            )
        })
    }
    fn encode(&self, out: &mut SectionWriter, _: bool) {
        out.put(GLOBAL, &self.global);
        out.put(CAUSTIC, &self.caustic);
        out.put(PRECOMPUTED, &self.precomputed);
        out.put(IC_RECORDS, &self.records);
        for (i, c) in self.subsurface.iter().enumerate() {
            let meta = CloudMeta {
                object: c.object,
                point_area: c.point_area,
            };
            out.put_with_meta(
                &format!("{CLOUD_PREFIX}{i}"),
                serde_json::to_value(meta).expect("meta serialises"),
                &c.points,
            );
        }
    }
    fn sample_span(&self) -> Option<u32> {
        Some(CAUSTIC_MEMO_SPAN)
    }
    fn records(&self) -> (&'static str, usize) {
        (
            "photons",
            self.global.len() + self.caustic.len() + self.precomputed.len(),
        )
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

impl Prepared {
    /// Renders only `terms` of `pm`'s estimate from now on (the sweep's per-term errors);
    /// the light-side data stays as it is.
    pub fn set_terms(&mut self, terms: Terms) {
        let Some(d) = self.data_as_mut::<PmData>() else {
            return;
        };
        d.settings.terms = terms;
        self.settings
            .update_integrator::<PmSettings>(|p| p.terms = terms);
    }

    /// Camera samples per pixel and final-gather rays per sample from now on. Neither enters
    /// the light pass, so the result renders exactly as a fresh `prepare` with these settings.
    pub fn set_sampling(&mut self, spp: u32, gather_rays: u32) {
        self.settings.spp = spp;
        let Some(d) = self.data_as_mut::<PmData>() else {
            return;
        };
        d.settings.photons.gather_rays = gather_rays;
        if let Some(m) = &mut d.maps {
            m.settings.gather_rays = gather_rays;
        }
        self.settings
            .update_integrator::<PmSettings>(|p| p.photons.gather_rays = gather_rays);
    }

    /// Final-gather rays per camera sample (0 for integrators without final gathering).
    pub fn gather_rays(&self) -> u32 {
        self.data_as::<PmData>()
            .map_or(0, |d| d.settings.photons.gather_rays)
    }
}

/// What `pm` prepares per iteration: the built maps, and the photon arrays they were built
/// from (shoot order), which are what goes to a worker.
pub struct PmData {
    pub settings: PmSettings,
    pub max_depth: u32,
    /// None when the analysis turned every photon pass off (direct light only).
    pub maps: Option<PhotonMaps>,
    pub global: Vec<Photon>,
    pub caustic: Vec<Photon>,
    /// Precomputed irradiance photons, computed once where the light pass ran.
    pub precomputed: Vec<Photon>,
    /// Irradiance-cache records, computed once where the light pass ran (empty when off).
    pub records: Vec<IrradianceRecord>,
    /// Translucent objects' irradiance point clouds, computed once where the light pass ran.
    pub subsurface: Vec<CloudArray>,
}

/// Figures of `pm`'s light pass, for summaries and `--stats-json`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PmReport {
    pub global_emitted: u64,
    pub global_stored: u64,
    pub caustic_emitted: u64,
    pub caustic_stored: u64,
    /// Emitted caustic paths that stored a caustic photon (the caustic yield).
    pub caustic_yield: f64,
    /// Caustic photons were emitted through projection maps.
    pub caustic_projection: bool,
    pub global_bytes: u64,
    pub caustic_bytes: u64,
    pub shoot_seconds: f64,
    pub kdtree_build_seconds: f64,
    pub precompute_seconds: f64,
    pub precomputed_photons: u64,
    pub gather_rays: u32,
    pub global_k: u32,
    pub caustic_k: u32,
    pub precomputed_radiance: bool,
    /// The irradiance cache's pre-pass, when it ran.
    pub irradiance_cache: Option<IcReport>,
    /// How a time budget sized the global map, when one did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub light_budget: Option<LightBudgetReport>,
    /// How the caustic k was chosen from the map, when the light pass chose it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_choice: Option<KChoiceReport>,
    pub warnings: Vec<String>,
    /// Irradiance points of the subsurface pass and the seconds it took.
    pub subsurface_points: u64,
    pub subsurface_seconds: f64,
}

/// The light pass within a budget (`light_pass::budgeted_pass`).
#[derive(Clone, Debug, Default, Serialize)]
pub struct LightBudgetReport {
    /// What the light pass might take, the probe included.
    pub seconds: f64,
    pub probe_photons: u64,
    /// The probe map's shooting, trees and precomputed irradiance.
    pub probe_seconds: f64,
    /// The caustic map's shooting (its count is the scene's, not the budget's).
    pub caustic_seconds: f64,
    /// Global photons asked for and given.
    pub most_photons: u64,
    pub photons: u64,
    /// Seconds the global map's shooting, the trees and the precomputed irradiance were
    /// predicted to take (0 when the probe's map served).
    pub predicted_seconds: f64,
}

/// The caustic map's k, chosen from the map (`bandwidth::choose`). The global map's k is not
/// chosen: it is seen through final gathering, which averages the map's noise over the
/// gather rays' footprints but not its blur, so the map's own error is the wrong measure
/// (on the Cornell box it picked k = 320, and image RMSE rose with k from 25 on).
#[derive(Clone, Debug, Serialize)]
pub struct KChoiceReport {
    #[serde(flatten)]
    pub choice: KChoice,
    pub seconds: f64,
}

impl PmData {
    /// Builds the maps from photon arrays: with `precomputed` given (shipped from where the
    /// light pass ran) identical to what `prepare` built; with None, computed here.
    pub fn from_arrays(
        settings: PmSettings,
        max_depth: u32,
        global: Vec<Photon>,
        caustic: Vec<Photon>,
        precomputed: Option<Vec<Photon>>,
        records: Vec<IrradianceRecord>,
        subsurface: Vec<CloudArray>,
    ) -> PmData {
        let ps = settings.photons;
        if global.is_empty() && caustic.is_empty() {
            return PmData {
                settings,
                max_depth,
                maps: None,
                global,
                caustic,
                precomputed: Vec::new(),
                records: Vec::new(),
                subsurface: Vec::new(),
            };
        }
        let (maps, precomputed) = match precomputed {
            Some(pre) => {
                let pre_in = ps.precomputed_radiance.then(|| pre.clone());
                let maps =
                    PhotonMaps::from_parts(global.clone(), caustic.clone(), pre_in, ps, max_depth);
                (maps, pre)
            }
            None => PhotonMaps::build_with_input(global.clone(), caustic.clone(), ps, max_depth),
        };
        let mut maps = maps;
        if ps.ic.enabled && !maps.global.is_empty() {
            maps.cache = Some(IrradianceCache::from_records(ps.ic, records.clone()));
        }
        maps.subsurface = built_clouds(&subsurface);
        PmData {
            settings,
            max_depth,
            maps: Some(maps),
            global,
            caustic,
            precomputed,
            records,
            subsurface,
        }
    }

    pub fn estimates(&self) -> &dyn SurfaceEstimates {
        match &self.maps {
            Some(m) => m,
            None => &NoPhotons,
        }
    }
}
