//! `pm`: two-pass photon mapping (Jensen). The light pass shoots a global and a caustic
//! map (and, with precomputed radiance, irradiance at every 4th global photon); camera
//! paths follow perfect specular bounces to the first non-specular hit, where direct light
//! comes from shadow rays (MIS with BSDF sampling), caustics from the caustic map and the
//! rest from final gathering into the global map. Gather rays ignore emitters, so no path
//! is counted twice.

use super::registry::{
    self, Integrator, IntegratorLimits, IterationData, ParamError, PixelContext, Prepare,
    Registration,
};
use super::sections::{SectionReader, SectionWriter};
use super::subsurface::single_scattering;
use super::{Prepared, RenderSettings};
use crate::effects::{self, Decision};
use crate::film::{PixelAccumulator, TileStats};
use crate::geometry::Ray;
use crate::materials::diffusion::Single;
use crate::materials::{Material, TransportMode};
use crate::path::{walk, Event, Step, Walk};
use crate::photon::bandwidth::{self, KChoice};
use crate::photon::irradiance_cache::{IcReport, IrradianceCache, IrradianceRecord};
use crate::photon::record::Photon;
use crate::photon::subsurface::{self, Cloud, CloudArray};
use crate::photon::{shoot_maps_iteration, PhotonMaps, PhotonSettings};
use crate::rng::Rng;
use crate::scene::format::{EffectOverrides, Toggle};
use crate::scene::Scene;
use crate::shading::{direct_lighting, emitted, Shading};
use crate::Rgb;
use serde::{Deserialize, Serialize};
use std::any::Any;
use std::sync::Arc;
use std::time::Instant;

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
        px.samples(scene, stats, |ray, rng, _, stats| {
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

/// Photon-map estimates at a non-specular camera hit; `NoPhotons` renders direct light only.
pub trait SurfaceEstimates: Sync {
    /// Caustic radiance toward `wo` (light → specular+ → here). `memo` carries the pixel's
    /// last estimate, which nearby samples of the same pixel may reuse. `bounces` scatterings
    /// happened before this hit.
    fn caustic(
        &self,
        scene: &Scene,
        sh: &Shading,
        bounces: u32,
        memo: &mut CausticMemo,
        stats: &mut TileStats,
    ) -> Rgb;
    /// Indirect radiance toward `wo`: light that reached a non-specular surface before this
    /// one. `bounces` scatterings happened before this hit.
    fn indirect(
        &self,
        scene: &Scene,
        sh: &Shading,
        bounces: u32,
        rng: &mut Rng,
        stats: &mut TileStats,
    ) -> Rgb;
    /// At a translucent surface with a point cloud: the light that scattered under the
    /// surface and leaves toward `wo` (Ft(wo)/(π(1 − F̄)) Mo); None without a cloud.
    fn subsurface(&self, _sh: &Shading) -> Option<Rgb> {
        None
    }
}

pub struct NoPhotons;

/// A pixel's last caustic estimate. The k-nearest estimate is deterministic given the map: a
/// blur of radius r over the photons. Samples of one pixel that hit the same object within
/// δ = r/2 of the last estimate's point, with the same normal, on a Lambertian surface (whose
/// estimate does not depend on wo), reuse it: in effect a second blur of radius ≤ r/2 (a kernel
/// ≈ √(1 + 1/4) ≈ 1.12× as wide). Where photons are sparse r is large and most samples reuse;
/// in a bright caustic r shrinks below the pixel's footprint and every sample estimates
/// afresh. Measured (cornell-spheres, 128², 16 spp, caustic term alone): lookups 242k → 96k,
/// RMSE against Mitsuba's caustic term 0.008520 → 0.008530.
#[derive(Default)]
pub struct CausticMemo {
    /// (object, point, normal, r², photon depth limit, estimate).
    last: Option<(u32, glam::Vec3, glam::Vec3, f32, u32, Rgb)>,
}

/// Reuse within this fraction of the estimate's radius.
const MEMO_REUSE: f32 = 0.5;

impl CausticMemo {
    fn reuse(&self, sh: &Shading, limit: u32) -> Option<Rgb> {
        let (object, p, n, r2, l, v) = self.last?;
        let near = object == sh.object
            && l == limit
            && (sh.sp.p - p).length_squared() <= MEMO_REUSE * MEMO_REUSE * r2
            && n.dot(sh.sp.ng) > 0.999;
        near.then_some(v)
    }
    fn store(&mut self, sh: &Shading, limit: u32, v: Rgb, r2: f32) {
        self.last = sh
            .material
            .is_lambertian()
            .then_some((sh.object, sh.sp.p, sh.sp.ng, r2, limit, v));
    }
}

impl SurfaceEstimates for NoPhotons {
    fn caustic(
        &self,
        _: &Scene,
        _: &Shading,
        _: u32,
        _: &mut CausticMemo,
        _: &mut TileStats,
    ) -> Rgb {
        Rgb::ZERO
    }
    fn indirect(&self, _: &Scene, _: &Shading, _: u32, _: &mut Rng, _: &mut TileStats) -> Rgb {
        Rgb::ZERO
    }
}

impl SurfaceEstimates for PhotonMaps {
    fn subsurface(&self, sh: &Shading) -> Option<Rgb> {
        let Material::Subsurface(m) = &*sh.material else {
            return None;
        };
        let cloud = self.subsurface.iter().find(|c| c.object == sh.object)?;
        let mo = cloud.mo(m, sh.sp.p, self.settings.subsurface_error);
        Some(m.exit_weight(sh.wo_local.z) * mo)
    }

    fn caustic(
        &self,
        _: &Scene,
        sh: &Shading,
        bounces: u32,
        memo: &mut CausticMemo,
        stats: &mut TileStats,
    ) -> Rgb {
        // Camera segments so far: bounces + 1; the whole path has at most max_depth + 1.
        let limit = self.max_depth.saturating_sub(bounces);
        if self.caustic.is_empty() || limit == 0 {
            return Rgb::ZERO;
        }
        if let Some(v) = memo.reuse(sh, limit) {
            return v;
        }
        stats.photon_lookups += 1;
        let s = &self.settings;
        let (l, r2) = self.radiance_estimate(
            &self.caustic,
            s.caustic_k,
            s.caustic_radius,
            sh,
            true,
            limit,
        );
        memo.store(sh, limit, l, r2);
        l
    }

    fn indirect(
        &self,
        scene: &Scene,
        sh: &Shading,
        bounces: u32,
        rng: &mut Rng,
        stats: &mut TileStats,
    ) -> Rgb {
        if self.global.is_empty() || self.settings.gather_rays == 0 || bounces + 1 >= self.max_depth
        {
            return Rgb::ZERO;
        }
        // Segments at a gather hit: bounces + 2 (+ the gather's specular bounces).
        let limit = self.max_depth.saturating_sub(bounces + 1);
        // Records were gathered for hits seen directly; through specular bounces they hold
        // while the depth limit still admits every photon.
        if let Some(cache) = &self.cache {
            if sh.material.is_lambertian() && (bounces == 0 || limit >= self.global_max_depth) {
                // Not timed: two clock reads cost more than most interpolations.
                if let Some(e) = cache.interpolate(sh.sp.p, sh.frame.z) {
                    return sh.material.lambertian() * crate::math::INV_PI * e;
                }
                stats.ic_misses += 1;
            }
        }
        let t0 = Instant::now();
        let l = final_gather(self, scene, sh, limit, rng, stats);
        stats.gather_seconds += t0.elapsed().as_secs_f64();
        l
    }
}

/// Final gathering: BSDF-sampled rays from the camera hit, through at most
/// `gather_specular_bounces` perfect specular bounces, to a non-specular hit whose outgoing
/// radiance comes from the global map, from photons of at most `max_photon_depth` segments
/// (less one per specular bounce of the gather ray).
fn final_gather(
    maps: &PhotonMaps,
    scene: &Scene,
    sh: &Shading,
    max_photon_depth: u32,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    let n = maps.settings.gather_rays;
    let mut sum = Rgb::ZERO;
    for _ in 0..n {
        rng.begin_event();
        let Some(bs) =
            sh.material
                .sample(sh.wo_local, rng.f32(), rng.vec2(), TransportMode::Radiance)
        else {
            continue;
        };
        if bs.delta {
            continue;
        }
        let wi = sh.frame.to_world(bs.wi);
        let f = sh.f_cos(wi);
        if f == Rgb::ZERO {
            continue;
        }
        let (l, _) = maps.gather_ray(scene, sh, wi, max_photon_depth, rng, stats);
        sum += f / bs.pdf * l;
    }
    sum / n.max(1) as f32
}

/// Radiance along a camera ray: emission reached directly or through perfect specular
/// bounces (no MIS partner), then at the first non-specular hit direct light, caustics and
/// indirect light. `max_depth` bounds the number of scattering events.
#[allow(clippy::too_many_arguments)]
pub fn li(
    scene: &Scene,
    estimates: &dyn SurfaceEstimates,
    ray: Ray,
    max_depth: u32,
    terms: Terms,
    rng: &mut Rng,
    memo: &mut CausticMemo,
    stats: &mut TileStats,
) -> Rgb {
    let mut l = Rgb::ZERO;
    let cfg = Walk {
        mode: TransportMode::Radiance,
        max_vertices: u32::MAX,
        roulette: false,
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
                if terms.direct {
                    l += beta * (scene.background + scene.escaped(ray.d).0);
                }
                Step::Stop
            }
            Event::Vertex(v) => {
                stats.bounce_rays += (v.bounces > 0) as u64;
                if terms.direct {
                    l += v.beta * emitted(scene, &v.hit, v.wo);
                }
                if v.bounces >= max_depth {
                    return Step::Stop;
                }
                let Some(sh) = &v.sh else {
                    return Step::Stop;
                };
                if v.delta {
                    return Step::Scatter;
                }
                if let (Some(ss), Material::Subsurface(m)) =
                    (estimates.subsurface(sh), &*sh.material)
                {
                    // The BSSRDF's diffusion term (all light entering nearby), and the
                    // boundary's reflection (a mirror, or one sample of a rough lobe),
                    // traced on.
                    if terms.direct {
                        l += v.beta * ss;
                        if m.single == Single::Lights {
                            l += v.beta * single_scattering(scene, sh, m, rng, stats);
                        }
                    }
                    let u = if m.alpha > 0.0 {
                        glam::Vec2::new(rng.f32(), rng.f32())
                    } else {
                        glam::Vec2::ZERO
                    };
                    let reflection = m.sample_reflection(sh.wo_local, u);
                    if let (Some((wl, weight)), true) = (reflection, v.bounces + 1 < max_depth) {
                        let wi = sh.frame.to_world(wl);
                        let rest = max_depth - v.bounces - 1;
                        l += v.beta
                            * weight
                            * li(
                                scene,
                                estimates,
                                sh.sp.spawn_ray(wi),
                                rest,
                                terms,
                                rng,
                                memo,
                                stats,
                            );
                    }
                    return Step::Stop;
                }
                if terms.direct {
                    l += v.beta * direct_lighting(scene, sh, rng, stats);
                }
                if terms.caustic {
                    l += v.beta * estimates.caustic(scene, sh, v.bounces, memo, stats);
                }
                if terms.indirect {
                    l += v.beta * estimates.indirect(scene, sh, v.bounces, rng, stats);
                }
                Step::Stop
            }
        },
    );
    l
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
    /// How the caustic k was chosen from the map, when the light pass chose it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub k_choice: Option<KChoiceReport>,
    pub warnings: Vec<String>,
    /// Irradiance points of the subsurface pass and the seconds it took.
    pub subsurface_points: u64,
    pub subsurface_seconds: f64,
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

/// The light pass of iteration `iteration`: analysis, shooting (paths keyed by the iteration), maps.
pub fn prepare(
    scene: &Scene,
    settings: &PmSettings,
    overrides: EffectOverrides,
    max_depth: u32,
    seed: u64,
    iteration: u32,
) -> (PmData, Vec<Decision>, Option<PmReport>) {
    let mut settings = *settings;
    let ps = &mut settings.photons;
    let mut decisions = effects::analyze(scene, ps, max_depth, overrides);
    let mut ps = *ps;
    if ps.global_photons + ps.caustic_photons == 0 {
        let data = PmData {
            settings,
            max_depth,
            maps: None,
            global: Vec::new(),
            caustic: Vec::new(),
            precomputed: Vec::new(),
            records: Vec::new(),
            subsurface: Vec::new(),
        };
        return (data, decisions, None);
    }
    let t = Instant::now();
    let pass = shoot_maps_iteration(scene, &ps, seed, iteration, max_depth);
    effects::note_caustic_yield(&mut decisions, &pass.caustic_stats);
    let size = std::mem::size_of::<Photon>() as u64;
    let mut report = PmReport {
        global_emitted: pass.global_stats.emitted,
        global_stored: pass.global.len() as u64,
        caustic_emitted: pass.caustic_stats.emitted,
        caustic_stored: pass.caustic.len() as u64,
        caustic_yield: pass.caustic_stats.yield_fraction(),
        caustic_projection: pass.caustic_stats.projected,
        global_bytes: pass.global.len() as u64 * size,
        caustic_bytes: pass.caustic.len() as u64 * size,
        shoot_seconds: t.elapsed().as_secs_f64(),
        gather_rays: ps.gather_rays,
        global_k: ps.global_k as u32,
        caustic_k: ps.caustic_k as u32,
        precomputed_radiance: ps.precomputed_radiance,
        warnings: [pass.global_stats.warning, pass.caustic_stats.warning]
            .into_iter()
            .flatten()
            .collect(),
        ..Default::default()
    };
    let mut maps = PhotonMaps::from_parts(
        pass.global.clone(),
        pass.caustic.clone(),
        Some(Vec::new()),
        ps,
        max_depth,
    );
    if ps.choose_caustic_k {
        let t = Instant::now();
        let choice = bandwidth::choose(&maps.caustic, ps.caustic_radius);
        ps.caustic_k = choice.as_ref().map_or(ps.caustic_k, |c| c.k);
        ps.choose_caustic_k = false;
        maps.settings = ps;
        settings.photons = ps;
        report.caustic_k = ps.caustic_k as u32;
        report.k_choice = choice.map(|choice| KChoiceReport {
            choice,
            seconds: t.elapsed().as_secs_f64(),
        });
    }
    let precomputed = maps.precompute();
    report.kdtree_build_seconds = maps.build_seconds;
    report.precompute_seconds = maps.precompute_seconds;
    report.precomputed_photons = precomputed.len() as u64;
    let mut records = Vec::new();
    if ps.ic.enabled && !maps.global.is_empty() {
        let (cache, ic) = IrradianceCache::build(
            scene,
            &maps,
            ps.ic,
            seed,
            iteration,
            max_depth.saturating_sub(1),
        );
        records = cache.records.clone();
        maps.cache = Some(cache);
        report.irradiance_cache = Some(ic);
    }
    let mut clouds = Vec::new();
    if ps.subsurface_points > 0 && !maps.global.is_empty() {
        let t = Instant::now();
        clouds = subsurface::compute(scene, &maps, ps.subsurface_points, seed, iteration);
        maps.subsurface = built_clouds(&clouds);
        report.subsurface_points = clouds.iter().map(|c| c.points.len() as u64).sum();
        report.subsurface_seconds = t.elapsed().as_secs_f64();
    }
    let data = PmData {
        settings,
        max_depth,
        maps: Some(maps),
        global: pass.global,
        caustic: pass.caustic,
        precomputed,
        records,
        subsurface: clouds,
    };
    (data, decisions, Some(report))
}

/// The hierarchies over shipped clouds: built from the arrays as shipped, here and on every
/// worker alike.
fn built_clouds(arrays: &[CloudArray]) -> Vec<Cloud> {
    arrays
        .iter()
        .map(|c| Cloud::build(c.object, c.points.clone(), c.point_area))
        .collect()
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
