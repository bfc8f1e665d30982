//! `vcm`: vertex connection and merging (Georgiev, Křivánek, Davidovič, Slusallek 2012), and
//! the two integrators that are its halves: `bpt` (Veach's bidirectional path tracing: the
//! connections only) and `bpm` (Vorba's bidirectional photon mapping: merging at every
//! non-specular camera vertex, the merges weighted against each other). One engine, three
//! modes, as in SmallVCM; the weights are `mis.rs`'s recursive ones.
//!
//! An iteration i:
//! - light pass (`prepare`): one light path per camera sample (spp × pixels), path j drawing
//!   only from `Rng::keyed(seed, LightPaths, i, j)`. Every non-specular vertex is stored as a
//!   [`LightVertex`] (flat, in path order, with each path's start) and, when connecting,
//!   joined to the eye by a shadow ray (light tracing); those splats go into an image in path
//!   order, so it is the same for any thread count. Merging grids the vertices
//!   (`HashGrid`, cell 2rᵢ).
//! - camera pass (tiles): camera sample s of pixel p follows its path; at each non-specular
//!   vertex it samples a light (connecting), connects to every vertex of light path
//!   p·spp + s (connecting) and merges with the vertices within rᵢ (merging), each
//!   contribution weighted by its MIS weight. Emission a camera path finds is weighted
//!   against light sampling and connections; in `bpm`, which has neither, only purely
//!   specular camera paths (E S* L) count what they find, the rest is merging's.
//!
//! The radius shrinks as in `ppm`: rᵢ = r₁ · i^((α−1)/2). `max_depth` D bounds the scattering
//! vertices of every path (as in `pt`): a light vertex after c light bounces connected to a
//! camera vertex after b camera bounces makes b + c + 2 of them, merged b + c + 1.

use super::lens_sample;
use super::lt::{add_splats, in_path_order, lens_point, start_light_path};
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
}

impl Default for VcmDesc {
    fn default() -> Self {
        VcmDesc {
            radius: None,
            alpha: 0.75,
        }
    }
}

/// Parameters of `bpt` (none yet: `"integrator": {"bpt": {}}`).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BptDesc {}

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
        let (lo, hi) = scene.bvh.prims.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| {
                let (a, b) = p.shape.bounds();
                (lo.min(a), hi.max(b))
            },
        );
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
            let _: BptDesc = registry::typed_params(params)?;
            VcmDesc::default()
        }
        _ => registry::typed_params(params)?,
    };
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
        Prepare {
            integrator: Arc::new(*self),
            data: Box::new(data),
            effects: Vec::new(),
            report: Some(Arc::new(report)),
        }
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

/// Light paths per iteration: one per camera sample.
pub fn light_paths(scene: &Scene, spp: u32) -> u64 {
    spp as u64 * scene.camera.width as u64 * scene.camera.height as u64
}

/// A stored light-path vertex: what a camera vertex needs to connect to it or merge it, in
/// full f32 (the MIS quantities feed sums of squared density ratios; positions and normals
/// spawn shadow rays). 100 bytes, little-endian f32/u32, no padding:
///
/// | bytes | field |
/// |---|---|
/// | 0–11 | p |
/// | 12–23 | p_err (the intersection's error bound) |
/// | 24–35 | ng, oriented as `Shading` oriented it |
/// | 36–47 | ns, likewise |
/// | 48–59 | wo, toward the previous vertex of the light path |
/// | 60–71 | beta, flux over the densities so far (not including scattering here) |
/// | 72–83 | d_vcm, d_vc, d_vm |
/// | 84–87 | object |
/// | 88–91 | bounces (light bounces before this vertex) |
/// | 92–99 | uv (texture coordinates, for a textured albedo) |
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, PartialEq)]
pub struct LightVertex {
    pub p: [f32; 3],
    pub p_err: [f32; 3],
    pub ng: [f32; 3],
    pub ns: [f32; 3],
    pub wo: [f32; 3],
    pub beta: [f32; 3],
    pub d_vcm: f32,
    pub d_vc: f32,
    pub d_vm: f32,
    pub object: u32,
    pub bounces: u32,
    /// Texture coordinates, for a textured material's albedo when the vertex is shaded again.
    pub uv: [f32; 2],
}

const _: () = assert!(std::mem::size_of::<LightVertex>() == 100);

impl LightVertex {
    fn new(sh: &Shading, beta: Rgb, mis: &SubpathMis, bounces: u32) -> LightVertex {
        LightVertex {
            p: sh.sp.p.to_array(),
            p_err: sh.sp.p_err.to_array(),
            ng: sh.sp.ng.to_array(),
            ns: sh.sp.ns.to_array(),
            wo: sh.wo.to_array(),
            beta: beta.to_array(),
            d_vcm: mis.d_vcm,
            d_vc: mis.d_vc,
            d_vm: mis.d_vm,
            object: sh.object,
            bounces,
            uv: sh.uv.to_array(),
        }
    }

    pub fn mis(&self) -> SubpathMis {
        SubpathMis {
            d_vcm: self.d_vcm,
            d_vc: self.d_vc,
            d_vm: self.d_vm,
        }
    }

    /// The vertex prepared for shading again, exactly as the light pass shaded it.
    pub fn shading<'a>(&self, scene: &'a Scene) -> Shading<'a> {
        let sp = SurfacePoint {
            p: self.p.into(),
            p_err: self.p_err.into(),
            ng: self.ng.into(),
            ns: self.ns.into(),
        };
        let frame = Frame::from_z(sp.ns);
        let wo = Vec3::from(self.wo);
        Shading {
            sp,
            frame,
            wo,
            wo_local: frame.to_local(wo),
            material: scene.material_at(self.object, self.uv.into()),
            object: self.object,
            uv: self.uv.into(),
        }
    }

    /// Every float finite (prepared data from the wire; the object index is checked where
    /// the scene is known).
    pub fn is_finite(&self) -> bool {
        let f: &[f32] = &bytemuck::cast_slice::<LightVertex, f32>(std::slice::from_ref(self))[..21];
        f.iter().all(|x| x.is_finite())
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
    positions: Vec<Vec3>,
    grid: Option<HashGrid>,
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
        let positions: Vec<Vec3> = vertices.iter().map(|v| Vec3::from(v.p)).collect();
        let grid = settings
            .mode
            .merges()
            .then(|| HashGrid::build(&positions, radius));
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
            positions,
            grid,
        }
    }

    fn path(&self, j: u64) -> &[LightVertex] {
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

/// The previous vertex of a walk, for the MIS update at the next one.
pub enum Prev<'a> {
    /// The path's start: the eye or the light's point; `infinite` for a directional light.
    Start {
        p: Vec3,
        infinite: bool,
    },
    Scattered {
        sh: Shading<'a>,
        delta: bool,
    },
}

/// Updates `mis` for arriving at `v` from `prev`; false if the density of the step there
/// cannot be evaluated (the path ends).
pub fn arrive(
    mis: &mut SubpathMis,
    prev: &Prev,
    v: &PathVertex,
    mode: TransportMode,
    f: &MisFactors,
) -> bool {
    let from = match prev {
        Prev::Start { p, .. } => *p,
        Prev::Scattered { sh, .. } => sh.sp.p,
    };
    let d = v.p() - from;
    let d2 = d.length_squared();
    if d2.is_nan() || d2 <= 0.0 {
        return false;
    }
    let dir = d / d2.sqrt();
    let cos_in = v.hit.sp.ng.dot(dir).abs();
    if let Prev::Start { infinite, .. } = prev {
        mis.arrive((!infinite).then_some(d2), cos_in);
        return cos_in > 0.0;
    }
    if !leave(mis, prev, dir, mode, f) {
        return false;
    }
    mis.arrive(Some(d2), cos_in);
    cos_in > 0.0
}

/// The scattering half of `arrive`: updates `mis` for leaving `prev` in direction `dir`
/// (nothing at the path's start); false if the density of that direction is zero.
fn leave(
    mis: &mut SubpathMis,
    prev: &Prev,
    dir: Vec3,
    mode: TransportMode,
    f: &MisFactors,
) -> bool {
    let Prev::Scattered { sh, delta } = prev else {
        return true;
    };
    let cos_out = sh.sp.ng.dot(dir).abs();
    if *delta {
        mis.scatter_delta(cos_out);
    } else {
        let wi = sh.frame.to_local(dir);
        let pdf_fwd = sh.material.pdf(sh.wo_local, wi, mode);
        if pdf_fwd.is_nan() || pdf_fwd <= 0.0 {
            return false;
        }
        let pdf_rev = sh.material.pdf_rev(sh.wo_local, wi, mode);
        mis.scatter(cos_out, pdf_fwd, pdf_rev, f);
    }
    true
}

/// What tracing one light path left: its vertices and its splats (pixel, contribution).
#[derive(Default)]
struct LightPath {
    vertices: Vec<LightVertex>,
    splats: Vec<(u32, Rgb)>,
}

#[allow(clippy::too_many_arguments)]
fn trace_light(
    scene: &Scene,
    s: &VcmSettings,
    f: &MisFactors,
    seed: u64,
    iteration: u32,
    index: u64,
    max_depth: u32,
    stats: &mut TileStats,
) -> LightPath {
    let mut out = LightPath::default();
    if max_depth == 0 {
        return out;
    }
    let Some((mut rng, light, pmf, e)) = start_light_path(scene, seed, iteration, index) else {
        return out;
    };
    let emission = emission(light, pmf, &e.p, e.ray.d.normalize());
    if !(emission.pdf_emit > 0.0 && emission.pdf_direct > 0.0) {
        return out;
    }
    let mut state = SubpathMis::light(&emission, f);
    let mut prev = Prev::Start {
        p: e.p.p,
        infinite: light.is_infinite(),
    };
    let cam = &scene.camera;
    let connects = s.mode.connects();
    let cfg = Walk {
        mode: TransportMode::Importance,
        max_vertices: max_depth,
        roulette: true,
    };
    walk(
        scene,
        e.ray,
        e.beta / pmf,
        if e.delta_dir { 0.0 } else { e.pdf_dir },
        &cfg,
        &mut rng,
        None,
        |ev, rng| {
            let v = match ev {
                Event::Escaped { bounces, .. } => {
                    stats.bounce_rays += (bounces > 0) as u64;
                    return Step::Stop;
                }
                Event::Vertex(v) => v,
            };
            stats.bounce_rays += (v.bounces > 0) as u64;
            let Some(sh) = &v.sh else {
                return Step::Stop;
            };
            if !arrive(&mut state, &prev, v, TransportMode::Importance, f) {
                return Step::Stop;
            }
            if !v.delta {
                out.vertices
                    .push(LightVertex::new(sh, v.beta, &state, v.bounces));
                if connects {
                    if let Some(cs) = cam.sample_wi(sh.sp.p, lens_sample(cam, rng)) {
                        let fc = sh.f_cos_mode(cs.wi, TransportMode::Importance);
                        if fc != Rgb::ZERO {
                            let w = weight_camera(cam, sh, cs.p_lens, &state, f);
                            let l = v.beta
                                * fc
                                * (cs.we / cs.pdf * w * s.strategies.keep(Strategies::CAMERA));
                            stats.shadow_rays += 1;
                            let ray = sh
                                .sp
                                .spawn_ray_to(&lens_point(cs.p_lens, sh.sp.p - cs.p_lens));
                            if l != Rgb::ZERO && !scene.occluded(&ray) {
                                let (x, y) = (cs.raster.x as u32, cs.raster.y as u32);
                                out.splats.push((y * cam.width + x, l));
                            }
                        }
                    }
                }
            }
            prev = Prev::Scattered {
                sh: sh.clone(),
                delta: v.delta,
            };
            if v.bounces + 1 >= max_depth {
                Step::Stop
            } else {
                Step::Scatter
            }
        },
    );
    out
}

/// The light pass of `iteration`.
pub fn prepare(
    scene: &Scene,
    s: &VcmSettings,
    spp: u32,
    max_depth: u32,
    seed: u64,
    iteration: u32,
) -> (VcmData, VcmReport) {
    let t0 = Instant::now();
    let paths = light_paths(scene, spp);
    let radius = s.radius_at(iteration);
    let f = MisFactors::new(radius, paths, s.mode.connects(), s.mode.merges());
    let n_px = scene.camera.width as usize * scene.camera.height as usize;
    let mut splats = if s.mode.connects() {
        vec![DVec3::ZERO; n_px]
    } else {
        Vec::new()
    };
    let mut vertices = Vec::new();
    let mut path_starts = Vec::with_capacity(paths as usize + 1);
    path_starts.push(0u32);
    let mut report = VcmReport {
        light_paths: paths,
        radius,
        ..Default::default()
    };
    in_path_order(
        paths,
        |i, stats| trace_light(scene, s, &f, seed, iteration, i, max_depth, stats),
        |path, stats| {
            report.shadow_rays += stats.shadow_rays;
            report.bounce_rays += stats.bounce_rays;
            vertices.extend_from_slice(&path.vertices);
            path_starts.push(vertices.len() as u32);
            let (landed, rejected) = add_splats(&mut splats, &path.splats);
            report.splats += landed;
            report.rejected += rejected;
        },
    );
    report.vertices = vertices.len() as u64;
    report.trace_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let data = VcmData::from_parts(*s, iteration, paths, vertices, path_starts, splats);
    report.build_seconds = t1.elapsed().as_secs_f64();
    (data, report)
}

// The MIS weight of each strategy as the integrator computes it: the densities of the two
// vertices it joins, in the conventions of `mis.rs`. Public for the tests that check the
// weights of all strategies of a path sum to one.

/// A camera path (state `cam` on arrival) hits area light emission at `hit`, leaving toward `wo`.
pub fn weight_emission(scene: &Scene, hit: &Intersection, wo: Vec3, cam: &SubpathMis) -> f32 {
    let Some(k) = scene.objects[hit.object as usize].light else {
        return 0.0;
    };
    let Light::Area(a) = &scene.lights[k as usize] else {
        return 0.0;
    };
    let pdf_direct = scene.light_distr.pmf(k as usize) * a.pdf_point();
    let pdf_emit = pdf_direct * a.pdf_dir(hit.sp.ng, wo);
    mis::emission_weight(cam, pdf_direct, pdf_emit)
}

/// Light sample `ls` of `light` (picked with probability `pmf`) at camera vertex `sh`.
pub fn weight_direct(
    light: &Light,
    pmf: f32,
    ls: &LightSample,
    sh: &Shading,
    cam: &SubpathMis,
    f: &MisFactors,
) -> f32 {
    let wi = sh.frame.to_local(ls.wi);
    let pdf_bsdf = sh.material.pdf(sh.wo_local, wi, TransportMode::Radiance);
    let pdf_rev = sh
        .material
        .pdf_rev(sh.wo_local, wi, TransportMode::Radiance);
    let cos_x = sh.sp.ng.dot(ls.wi).abs();
    let (pdf_pos, pdf_dir) = light.pdf_le(&Ray::new(ls.p_light.p, -ls.wi), ls.p_light.ng);
    let emit_ratio = if light.is_infinite() {
        pdf_pos * cos_x
    } else {
        pdf_dir * cos_x / (ls.p_light.p - sh.sp.p).length_squared()
    };
    let pdf_light = (!ls.delta).then_some(pmf * ls.pdf);
    mis::direct_weight(cam, pdf_bsdf, pdf_rev, pdf_light, emit_ratio, f)
}

/// Camera vertex `sh` (state `cam`) connected to light vertex `lsh` (state `light`).
pub fn weight_connect(
    sh: &Shading,
    cam: &SubpathMis,
    lsh: &Shading,
    light: &SubpathMis,
    f: &MisFactors,
) -> f32 {
    let d = lsh.sp.p - sh.sp.p;
    let d2 = d.length_squared();
    let dir = d / d2.sqrt();
    let wc = sh.frame.to_local(dir);
    let wl = lsh.frame.to_local(-dir);
    let cam_pdf = sh.material.pdf(sh.wo_local, wc, TransportMode::Radiance);
    let cam_rev = sh
        .material
        .pdf_rev(sh.wo_local, wc, TransportMode::Radiance);
    let light_pdf = lsh
        .material
        .pdf(lsh.wo_local, wl, TransportMode::Importance);
    let light_rev = lsh
        .material
        .pdf_rev(lsh.wo_local, wl, TransportMode::Importance);
    let cam_pdf_a = cam_pdf * lsh.sp.ng.dot(dir).abs() / d2;
    let light_pdf_a = light_pdf * sh.sp.ng.dot(dir).abs() / d2;
    mis::connect_weight(
        cam,
        light,
        (cam_pdf_a, cam_rev),
        (light_pdf_a, light_rev),
        f,
    )
}

/// Light vertex `sh` (state `light`) connected to lens point `p_lens`.
pub fn weight_camera(
    camera: &crate::camera::Camera,
    sh: &Shading,
    p_lens: Vec3,
    light: &SubpathMis,
    f: &MisFactors,
) -> f32 {
    let d = p_lens - sh.sp.p;
    let d2 = d.length_squared();
    let wi = d / d2.sqrt();
    let rev = sh.material.pdf_rev(
        sh.wo_local,
        sh.frame.to_local(wi),
        TransportMode::Importance,
    );
    let pdf_cam = camera.pdf_dir(-wi) * sh.sp.ng.dot(wi).abs() / d2;
    mis::camera_weight(light, pdf_cam, rev, f)
}

/// A light vertex that arrived from direction `wi` (state `light`) merged at camera vertex `sh`.
pub fn weight_merge(
    sh: &Shading,
    cam: &SubpathMis,
    wi: Vec3,
    light: &SubpathMis,
    f: &MisFactors,
) -> f32 {
    let wi_l = sh.frame.to_local(wi);
    let cam_pdf = sh.material.pdf(sh.wo_local, wi_l, TransportMode::Radiance);
    let cam_rev = sh
        .material
        .pdf_rev(sh.wo_local, wi_l, TransportMode::Radiance);
    mis::merge_weight(cam, light, cam_pdf, cam_rev, f)
}

/// The densities of a light path that leaves `light` (picked with probability `pmf`) at `p`
/// in direction `w`.
pub fn emission(light: &Light, pmf: f32, p: &SurfacePoint, w: Vec3) -> Emission {
    // Delta positions and directions have density 1 here (pdf_le says so).
    let (pdf_pos, pdf_dir) = light.pdf_le(&Ray::new(p.p, w), p.ng);
    if let Light::Environment { .. } = light {
        // Light sampling picks the environment's direction (solid angle); emission adds the
        // disk's point. Its disk faces the direction (cos 1), and escaped camera paths hit it.
        return Emission {
            pdf_direct: pmf * pdf_dir,
            pdf_emit: pmf * pdf_pos * pdf_dir,
            cos_light: 1.0,
            hittable: true,
        };
    }
    Emission {
        pdf_direct: pmf * if light.is_delta() { 1.0 } else { pdf_pos },
        pdf_emit: pmf * pdf_pos * pdf_dir,
        cos_light: if light.is_delta() {
            1.0
        } else {
            p.ng.dot(w).abs()
        },
        hittable: matches!(light, Light::Area(_)),
    }
}

/// A camera path (state `cam` at its last vertex, `prev`) escapes in direction `w` to the
/// environment: the weight of that strategy against light sampling, connections and merges
/// of the same path. No arrival update: an infinite light's point has no distance or cosine.
pub fn weight_escape(scene: &Scene, prev: &Prev, w: Vec3, cam: &SubpathMis, f: &MisFactors) -> f32 {
    let Some(k) = scene.environment else {
        return 0.0;
    };
    let mut cam = *cam;
    if !leave(&mut cam, prev, w, TransportMode::Radiance, f) {
        return 0.0;
    }
    let light = &scene.lights[k as usize];
    let (pdf_pos, pdf_dir) = light.pdf_le(&Ray::new(Vec3::ZERO, -w), -w);
    let pdf_direct = scene.light_distr.pmf(k as usize) * pdf_dir;
    mis::emission_weight(&cam, pdf_direct, pdf_direct * pdf_pos)
}

/// Light sampling at a camera vertex, MIS-weighted against the other strategies.
fn direct(
    scene: &Scene,
    sh: &Shading,
    cam: &SubpathMis,
    f: &MisFactors,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    rng.begin_event();
    let (u_sel, u_prim, u) = (rng.f32(), rng.f32(), rng.vec2());
    let Some((li, pmf, _)) = scene.light_distr.sample(u_sel) else {
        return Rgb::ZERO;
    };
    let light = &scene.lights[li];
    let Some(ls) = light.sample_li(&sh.sp, u_prim, u, &scene.bvh.prims) else {
        return Rgb::ZERO;
    };
    let fc = sh.f_cos(ls.wi);
    if fc == Rgb::ZERO {
        return Rgb::ZERO;
    }
    let w = weight_direct(light, pmf, &ls, sh, cam, f);
    let pdf_light = (!ls.delta).then_some(pmf * ls.pdf);
    stats.shadow_rays += 1;
    if scene.occluded(&sh.sp.spawn_ray_to(&ls.p_light)) {
        return Rgb::ZERO;
    }
    fc * ls.li * (w / pdf_light.unwrap_or(pmf))
}

/// Connections of a camera vertex (after `bounces` camera bounces) to a light path's vertices.
#[allow(clippy::too_many_arguments)]
fn connect(
    scene: &Scene,
    sh: &Shading,
    cam: &SubpathMis,
    bounces: u32,
    light_path: &[LightVertex],
    max_depth: u32,
    f: &MisFactors,
    stats: &mut TileStats,
) -> Rgb {
    let mut sum = Rgb::ZERO;
    for lv in light_path {
        if bounces + lv.bounces + 2 > max_depth || lv.object as usize >= scene.objects.len() {
            continue;
        }
        let lsh = lv.shading(scene);
        let d = lsh.sp.p - sh.sp.p;
        let d2 = d.length_squared();
        if d2.is_nan() || d2 <= 0.0 {
            continue;
        }
        let dir = d / d2.sqrt();
        let f_cam = sh.f_cos(dir);
        if f_cam == Rgb::ZERO {
            continue;
        }
        let f_light = lsh.f_cos_mode(-dir, TransportMode::Importance);
        if f_light == Rgb::ZERO {
            continue;
        }
        let w = weight_connect(sh, cam, &lsh, &lv.mis(), f);
        stats.shadow_rays += 1;
        if scene.occluded(&sh.sp.spawn_ray_to(&lsh.sp)) {
            continue;
        }
        sum += f_cam * f_light * Rgb::from(lv.beta) * (w / d2);
    }
    sum
}

/// Minimum cosine between a camera vertex's normal and a light vertex's for a merge, as for
/// photons (keeps light from leaking through thin walls and around corners).
const NORMAL_COMPAT: f32 = 0.7;

/// Merges at a camera vertex (after `bounces` camera bounces): Σ w f β / (π r² N).
#[allow(clippy::too_many_arguments)]
fn merge(
    scene: &Scene,
    data: &VcmData,
    grid: &HashGrid,
    sh: &Shading,
    cam: &SubpathMis,
    bounces: u32,
    max_depth: u32,
    stats: &mut TileStats,
) -> Rgb {
    stats.photon_lookups += 1;
    let mut sum = Rgb::ZERO;
    let f = &data.factors;
    grid.query(&data.positions, sh.sp.p, |i| {
        let lv = &data.vertices[i as usize];
        if bounces + lv.bounces + 1 > max_depth || lv.object as usize >= scene.objects.len() {
            return;
        }
        let wi = Vec3::from(lv.wo);
        if Vec3::from(lv.ng).dot(sh.sp.ng) < NORMAL_COMPAT || wi.dot(sh.sp.ng) <= 0.0 {
            return;
        }
        let wi_l = sh.frame.to_local(wi);
        let fv = sh.material.eval(sh.wo_local, wi_l, TransportMode::Radiance);
        if fv == Rgb::ZERO {
            return;
        }
        let w = weight_merge(sh, cam, wi, &lv.mis(), f);
        sum += fv * Rgb::from(lv.beta) * w;
    });
    let r = data.radius;
    sum / (PI * r * r * data.light_paths as f32)
}

/// Radiance along camera ray `ray` of sample `sample` of pixel `pixel`.
#[allow(clippy::too_many_arguments)]
pub fn li(
    scene: &Scene,
    data: &VcmData,
    ray: Ray,
    pixel: u64,
    sample: u32,
    spp: u32,
    max_depth: u32,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> Rgb {
    let mode = data.settings.mode;
    let keep = |s: Strategies| data.settings.strategies.keep(s);
    let f = &data.factors;
    let light_path = data.path(pixel * spp as u64 + sample as u64);
    let mut l = Rgb::ZERO;
    let mut state = SubpathMis::camera(scene.camera.pdf_dir(ray.d));
    let mut prev = Prev::Start {
        p: ray.o,
        infinite: false,
    };
    let mut specular_path = true;
    let cfg = Walk {
        mode: TransportMode::Radiance,
        max_vertices: max_depth.saturating_add(1),
        roulette: true,
    };
    walk(scene, ray, Rgb::ONE, 0.0, &cfg, rng, None, |ev, rng| {
        let v = match ev {
            Event::Escaped {
                ray, beta, bounces, ..
            } => {
                stats.bounce_rays += (bounces > 0) as u64;
                // The background is no light: only camera paths find it.
                l += beta * scene.background * keep(Strategies::EMISSION);
                let (le, _) = scene.escaped(ray.d);
                if le != Rgb::ZERO {
                    let w = if bounces == 0 || (!mode.connects() && specular_path) {
                        1.0
                    } else if !mode.connects() {
                        0.0
                    } else {
                        weight_escape(scene, &prev, ray.d.normalize(), &state, f)
                    };
                    l += beta * le * (w * keep(Strategies::EMISSION));
                }
                return Step::Stop;
            }
            Event::Vertex(v) => v,
        };
        stats.bounce_rays += (v.bounces > 0) as u64;
        if !arrive(&mut state, &prev, v, TransportMode::Radiance, f) {
            return Step::Stop;
        }
        let le = emitted(scene, &v.hit, v.wo);
        if le != Rgb::ZERO {
            let w = if v.bounces == 0 || (!mode.connects() && specular_path) {
                1.0
            } else if !mode.connects() {
                0.0
            } else {
                weight_emission(scene, &v.hit, v.wo, &state)
            };
            l += v.beta * le * (w * keep(Strategies::EMISSION));
        }
        let Some(sh) = &v.sh else {
            return Step::Stop;
        };
        if v.bounces >= max_depth {
            return Step::Stop;
        }
        if !v.delta {
            if mode.connects() {
                l += v.beta * direct(scene, sh, &state, f, rng, stats) * keep(Strategies::DIRECT);
                l += v.beta
                    * keep(Strategies::CONNECT)
                    * connect(
                        scene, sh, &state, v.bounces, light_path, max_depth, f, stats,
                    );
            }
            if let Some(grid) = &data.grid {
                l += v.beta
                    * keep(Strategies::MERGE)
                    * merge(scene, data, grid, sh, &state, v.bounces, max_depth, stats);
            }
        }
        specular_path &= v.delta;
        prev = Prev::Scattered {
            sh: sh.clone(),
            delta: v.delta,
        };
        Step::Scatter
    });
    l
}
