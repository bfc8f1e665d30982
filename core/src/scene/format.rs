//! The scene file as written by people: JSON, parsed by serde into these typed
//! structs (`deny_unknown_fields` everywhere), then validated by `load` into a
//! render-ready [`crate::scene::Scene`]. See docs/scene-format.md.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    pub camera: CameraDesc,
    #[serde(default)]
    pub render: RenderDesc,
    pub materials: BTreeMap<String, MaterialDesc>,
    pub objects: Vec<ObjectDesc>,
    #[serde(default)]
    pub lights: Vec<LightDesc>,
    /// Radiance of rays that leave the scene.
    #[serde(default)]
    pub background: Option<Vec3>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub eye: Vec3,
    pub target: Vec3,
    #[serde(default = "default_up")]
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_deg: f32,
    pub width: u32,
    pub height: u32,
    /// Thin-lens aperture radius in scene units; 0 (the default) is a pinhole.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub aperture_radius: f32,
    /// Distance from the eye to the plane in focus, along the view axis; by default the
    /// distance to `target`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub focus_distance: Option<f32>,
}

fn is_zero(x: &f32) -> bool {
    *x == 0.0
}

fn default_up() -> Vec3 {
    Vec3::Y
}

/// Render settings that travel with the scene: what every integrator shares, and the
/// integrator with its own parameters. Every field has a default and can be overridden on
/// the command line.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RenderDesc {
    /// Samples per pixel (for `lt`: light paths per pixel), per iteration.
    pub spp: u32,
    /// Iterations of a progressive render: independent light passes (fresh photons or light
    /// paths each) whose images average. 1 renders once.
    pub iterations: u32,
    /// Longest camera path (specular bounces count; 1 = direct light only).
    pub max_depth: u32,
    pub seed: u64,
    pub tile_size: u32,
    /// How camera samples draw their numbers: `sobol` (padded Owen-scrambled Sobol per pixel,
    /// the default) or `independent`.
    pub sampler: crate::rng::SamplerKind,
    /// Per-effect overrides of the scene analysis.
    pub effects: EffectOverrides,
    /// The integrator and its parameters: `{"pm": {...}}`.
    pub integrator: IntegratorDesc,
}

/// One variant per integrator (externally tagged, so parse errors keep their line and path).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum IntegratorDesc {
    /// Two-pass photon mapping (Jensen): caustic map + final gathering into the global map.
    Pm(PmDesc),
    /// Unidirectional path tracing with next-event estimation and MIS.
    Pt(PtDesc),
    /// Light tracing: light paths connected to the camera.
    Lt(LtDesc),
    /// Progressive photon mapping (Knaus & Zwicker): a fresh map per iteration, merged at the
    /// first non-specular camera vertex with a shrinking radius.
    Ppm(PpmDesc),
    /// Bidirectional path tracing (Veach): every connection strategy, MIS-weighted.
    Bpt(BptDesc),
    /// Bidirectional photon mapping (Vorba): merging at every non-specular camera vertex,
    /// MIS-weighted.
    Bpm(VcmDesc),
    /// Vertex connection and merging (Georgiev et al.): `bpt`'s connections and `bpm`'s
    /// merges in one MIS.
    Vcm(VcmDesc),
}

/// Parameters of `bpm` and `vcm`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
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
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct BptDesc {}

/// Parameters of `ppm`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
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

/// Parameters of `lt` (none yet: `"integrator": {"lt": {}}`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LtDesc {}

/// Parameters of `pt` (none yet: `"integrator": {"pt": {}}`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct PtDesc {}

impl Default for IntegratorDesc {
    fn default() -> Self {
        IntegratorDesc::Pm(PmDesc::default())
    }
}

impl IntegratorDesc {
    /// The name the scene and `--integrator` use.
    pub fn name(&self) -> &'static str {
        match self {
            IntegratorDesc::Pm(_) => "pm",
            IntegratorDesc::Pt(_) => "pt",
            IntegratorDesc::Lt(_) => "lt",
            IntegratorDesc::Ppm(_) => "ppm",
            IntegratorDesc::Bpt(_) => "bpt",
            IntegratorDesc::Bpm(_) => "bpm",
            IntegratorDesc::Vcm(_) => "vcm",
        }
    }

    /// True for the integrators whose `--time` runs iterations (each a fresh light pass).
    pub fn iterates(&self) -> bool {
        !matches!(self, IntegratorDesc::Pm(_) | IntegratorDesc::Pt(_))
    }

    /// The photon-mapping parameters, if this is `pm`.
    pub fn pm_mut(&mut self) -> Option<&mut PmDesc> {
        match self {
            IntegratorDesc::Pm(p) => Some(p),
            _ => None,
        }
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

/// `auto` lets the scene analysis decide; `on` and `off` force a pass.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Toggle {
    #[default]
    Auto,
    On,
    Off,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(deny_unknown_fields, default)]
pub struct EffectOverrides {
    pub caustics: Toggle,
    pub final_gather: Toggle,
}

impl Default for RenderDesc {
    fn default() -> Self {
        RenderDesc {
            spp: 16,
            iterations: 1,
            max_depth: 64,
            seed: 0,
            tile_size: 32,
            sampler: crate::rng::SamplerKind::default(),
            effects: EffectOverrides::default(),
            integrator: IntegratorDesc::default(),
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum MaterialDesc {
    Diffuse {
        albedo: Albedo,
    },
    Mirror {
        #[serde(default = "one3")]
        reflectance: Vec3,
    },
    Dielectric {
        ior: f32,
        #[serde(default = "one3")]
        tint: Vec3,
    },
    /// Both faces of a thin sheet of glass: reflection, or light straight through.
    ThinDielectric {
        ior: f32,
        #[serde(default = "one3")]
        tint: Vec3,
    },
    Conductor {
        /// Reflectance at normal incidence (Schlick).
        f0: Vec3,
        /// Perceptual roughness in [0, 1]; GGX α = roughness².
        roughness: f32,
    },
    Plastic {
        diffuse: Albedo,
        #[serde(default = "one3")]
        specular: Vec3,
        #[serde(default = "default_plastic_ior")]
        ior: f32,
        roughness: f32,
    },
    Phong {
        kd: Vec3,
        ks: Vec3,
        exponent: f32,
    },
    /// A translucent object: a smooth dielectric boundary over a homogeneous scattering
    /// medium (a diffusion profile; `pm` spreads light under the surface, other integrators use
    /// the profile's local limit). The medium is `sigma_a` + `sigma_s` (inverse scene units)
    /// with the phase function's mean cosine `g`, or a `medium` of Jensen et al. 2001's table
    /// with `scale` scene units per millimetre.
    Subsurface {
        #[serde(default = "default_subsurface_ior")]
        ior: f32,
        /// Perceptual roughness of the boundary in [0, 1] (GGX α = roughness²); 0 is smooth.
        #[serde(default, skip_serializing_if = "is_zero")]
        roughness: f32,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sigma_a: Option<Vec3>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        sigma_s: Option<Vec3>,
        #[serde(default, skip_serializing_if = "is_zero")]
        g: f32,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        medium: Option<String>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        scale: Option<f32>,
        /// The multiple-scattering profile.
        #[serde(default, skip_serializing_if = "is_default")]
        profile: crate::materials::diffusion::Model,
        /// Where single scattering comes from.
        #[serde(default, skip_serializing_if = "is_default")]
        single_scattering: crate::materials::diffusion::Single,
    },
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

fn default_subsurface_ior() -> f32 {
    1.3
}

/// A reflectance colour, or an image texture times a colour.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Albedo {
    Colour(Vec3),
    Texture(TextureRef),
}

impl From<Vec3> for Albedo {
    fn from(c: Vec3) -> Albedo {
        Albedo::Colour(c)
    }
}

/// `{"texture": "wood.png", "scale": [r, g, b]}`: an image file relative to the scene's folder
/// (PNG/JPEG as sRGB, EXR/HDR linear), looked up at the surface's texture coordinates.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TextureRef {
    pub texture: String,
    #[serde(default = "one3")]
    pub scale: Vec3,
    /// When `texture` is a glTF file (`.gltf`/`.glb`): the index of the image it holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<u32>,
}

fn one3() -> Vec3 {
    Vec3::ONE
}
fn default_plastic_ior() -> f32 {
    1.5
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    #[serde(default)]
    pub name: Option<String>,
    pub shape: ShapeDesc,
    /// Name of an entry of `materials`.
    pub material: String,
    /// Emitted radiance (W·m⁻²·sr⁻¹) of a diffuse area emitter; makes this object a light.
    #[serde(default)]
    pub emission: Option<Vec3>,
    /// Two-sided surfaces reflect (and emit) on both sides; one-sided ones are black from behind.
    #[serde(default)]
    pub two_sided: bool,
    #[serde(default)]
    pub transform: Option<TransformDesc>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum ShapeDesc {
    Sphere {
        #[serde(default)]
        center: Vec3,
        radius: f32,
    },
    /// Four corners, counter-clockwise seen from the front: normal = (c1-c0)×(c2-c0).
    Quad {
        corners: [Vec3; 4],
        /// Texture coordinates of the corners; by default (0, 0), (1, 0), (1, 1), (0, 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        uvs: Option<[glam::Vec2; 4]>,
    },
    Triangle {
        vertices: [Vec3; 3],
    },
    /// Axis-aligned box with outward normals, before the object's transform.
    Box {
        #[serde(default = "neg_one3")]
        min: Vec3,
        #[serde(default = "one3")]
        max: Vec3,
    },
    Disk {
        #[serde(default)]
        center: Vec3,
        #[serde(default = "default_up")]
        normal: Vec3,
        radius: f32,
        #[serde(default = "default_segments")]
        segments: u32,
    },
    /// A Wavefront OBJ file, relative to the scene file's folder.
    Mesh {
        file: String,
        /// Use the file's vertex normals for shading when it has them.
        #[serde(default = "yes")]
        smooth: bool,
    },
    /// A mesh of a glTF 2.0 file (`.gltf` or `.glb`, relative to the scene file's folder), in
    /// the mesh's own space: all its primitives, or only `primitive`.
    Gltf {
        file: String,
        mesh: u32,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        primitive: Option<u32>,
        /// Use the file's vertex normals for shading when it has them.
        #[serde(default = "yes")]
        smooth: bool,
    },
}

fn neg_one3() -> Vec3 {
    -Vec3::ONE
}
fn default_segments() -> u32 {
    64
}
fn yes() -> bool {
    true
}

/// Applied as scale, then rotate, then translate; or a full row-major matrix.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformDesc {
    #[serde(default)]
    pub matrix: Option<[[f32; 4]; 4]>,
    #[serde(default)]
    pub scale: Option<Vec3>,
    #[serde(default)]
    pub rotate: Option<RotateDesc>,
    #[serde(default)]
    pub translate: Option<Vec3>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotateDesc {
    pub axis: Vec3,
    pub angle_deg: f32,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum LightDesc {
    /// Isotropic point light; `intensity` in W·sr⁻¹.
    Point { position: Vec3, intensity: Vec3 },
    /// Spot light: `intensity` (W·sr⁻¹) on its axis, smooth falloff from `falloff_start_deg` to `cone_deg` (half-angles).
    Spot {
        position: Vec3,
        target: Vec3,
        intensity: Vec3,
        cone_deg: f32,
        falloff_start_deg: f32,
    },
    /// Distant light travelling along `direction`; `irradiance` in W·m⁻² on a surface facing it.
    Directional { direction: Vec3, irradiance: Vec3 },
    /// Light from every direction, infinitely far away: a constant `radiance`, or an
    /// equirectangular `map` (OpenEXR, or Radiance `.hdr`; linear) times `scale`, turned by
    /// the rotation `transform`. At most one per scene.
    Environment {
        #[serde(default)]
        radiance: Option<Vec3>,
        #[serde(default)]
        map: Option<String>,
        #[serde(default = "one_vec")]
        scale: Vec3,
        #[serde(default)]
        transform: Option<TransformDesc>,
    },
}

fn one_vec() -> Vec3 {
    Vec3::ONE
}
