//! The scene file as written by people: JSON, parsed by serde into these typed
//! structs (`deny_unknown_fields` everywhere), then validated by `load` into a
//! render-ready [`crate::scene::Scene`]. See docs/scene-format.md.

use crate::integrators::registry;
use crate::materials::Distribution;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

mod light;
mod pbr;
mod texture;
pub use light::LightDesc;
pub use pbr::{principled_textures, PbrDesc, PrincipledDesc, PrincipledThinDesc};
pub use texture::{
    BlendDesc, BumpMappedDesc, NormalMappedDesc, TexFilter, TexWrap, TextureRef, TexturedDesc,
    Weight,
};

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
    /// Groups of objects built once, in their own space, and placed by `instances`
    /// (Mitsuba's `shapegroup`): their geometry is shared, not copied. No emitters.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub groups: BTreeMap<String, Vec<ObjectDesc>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub instances: Vec<InstanceDesc>,
}

/// One placement of a group (Mitsuba's `instance`): the group's space mapped by `transform`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstanceDesc {
    pub group: String,
    #[serde(default)]
    pub transform: Option<TransformDesc>,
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
    /// An orthographic camera whose view is this many scene units high (the width follows
    /// the aspect ratio); `fov_deg` is then unused. Rendered by the camera-path integrators
    /// (pt, pm, ppm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ortho_height: Option<f32>,
    /// The pixel reconstruction filter: the box (the default: each pixel its own samples),
    /// or Mitsuba's Gaussian or tent (`filter.rs`).
    #[serde(default, skip_serializing_if = "FilterDesc::is_box")]
    pub filter: FilterDesc,
}

/// A spot light's falloff between its beam and its cone (`light.rs` has the formulas).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SpotFalloff {
    #[default]
    Smoothstep,
    Linear,
}

impl SpotFalloff {
    pub fn is_smoothstep(&self) -> bool {
        *self == SpotFalloff::Smoothstep
    }
}

/// A pixel filter of the scene file: `"box"`, `{"gaussian": {"stddev": 0.5}}` (radius 4σ,
/// Mitsuba's default film filter) or `{"tent": {"radius": 1}}`; radii in pixels, at most 6.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum FilterDesc {
    #[default]
    Box,
    Gaussian {
        #[serde(default = "half")]
        stddev: f32,
    },
    Tent {
        #[serde(default = "one")]
        radius: f32,
    },
}

impl FilterDesc {
    pub fn is_box(&self) -> bool {
        *self == FilterDesc::Box
    }
}

fn half() -> f32 {
    0.5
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
    /// `pt`: scattering events before Russian roulette starts (0: from the first; Mitsuba's
    /// `rr_depth`, 5 by its default, for an imported `path` integrator). The expected image
    /// is the same; the noise is not.
    #[serde(skip_serializing_if = "is_zero_u32")]
    pub rr_depth: u32,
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

/// The integrator and its parameters, `{"<name>": {...}}`: the name is looked up in the
/// integrator registry, whose entry reads the parameters typed (so parse errors keep their
/// line, column and path) and keeps them as canonical JSON with defaults filled in. Read them
/// back typed with [`IntegratorDesc::params_as`].
#[derive(Clone, Debug, PartialEq)]
pub struct IntegratorDesc {
    name: String,
    params: serde_json::Value,
}

pub use crate::integrators::lt::LtDesc;
pub use crate::integrators::pm::PmDesc;
pub use crate::integrators::ppm::PpmDesc;
pub use crate::integrators::pt::PtDesc;
pub use crate::integrators::vcm::{BptDesc, VcmDesc};

impl Default for IntegratorDesc {
    fn default() -> Self {
        IntegratorDesc::named("pm").expect("pm is registered")
    }
}

impl IntegratorDesc {
    /// A registered integrator with its default parameters.
    pub fn named(name: &str) -> Result<IntegratorDesc, String> {
        let r = registry::lookup(name).ok_or_else(|| {
            format!(
                "unknown integrator {name:?} (known: {})",
                registry::names_list()
            )
        })?;
        Ok(IntegratorDesc {
            name: r.name.to_string(),
            params: (r.defaults)(),
        })
    }

    /// `name` with typed parameters.
    pub fn new<T: Serialize>(name: &str, params: &T) -> IntegratorDesc {
        IntegratorDesc {
            name: name.to_string(),
            params: serde_json::to_value(params).expect("parameters serialise"),
        }
    }

    /// The name the scene and `--integrator` use.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The parameters as canonical JSON.
    pub fn params(&self) -> &serde_json::Value {
        &self.params
    }

    /// The parameters as type `T`, if they are exactly one (`PmDesc` for `pm`, …): they read
    /// as a `T` and a `T` writes them back unchanged.
    pub fn params_as<T: serde::de::DeserializeOwned + Serialize>(&self) -> Option<T> {
        let t: T = serde_json::from_value(self.params.clone()).ok()?;
        (serde_json::to_value(&t).ok()? == self.params).then_some(t)
    }

    /// Switches to integrator `name`, keeping the parameters if the new integrator reads them
    /// as they are (`bpm` ↔ `vcm`), else taking its defaults.
    pub fn switch_to(&mut self, name: &str) -> Result<(), String> {
        if self.name == name {
            return Ok(());
        }
        let mut next = IntegratorDesc::named(name)?;
        let r = registry::lookup(name).expect("named() found it");
        let mut de = <dyn erased_serde::Deserializer>::erase(self.params.clone());
        if let Ok(params) = (r.parse)(&mut de) {
            if params == self.params {
                next.params = params;
            }
        }
        *self = next;
        Ok(())
    }

    /// Changes the parameters if they are a `T`; false otherwise.
    pub fn update<T: serde::de::DeserializeOwned + Serialize>(
        &mut self,
        f: impl FnOnce(&mut T),
    ) -> bool {
        self.params_mut::<T>().map(|mut t| f(&mut t)).is_some()
    }

    /// The parameters as a `T` to change in place (written back when the guard drops), if
    /// they are one.
    pub fn params_mut<T: serde::de::DeserializeOwned + Serialize>(
        &mut self,
    ) -> Option<ParamsMut<'_, T>> {
        let value = self.params_as::<T>()?;
        Some(ParamsMut { desc: self, value })
    }

    /// The photon-mapping parameters to change in place, if this is `pm`.
    pub fn pm_mut(&mut self) -> Option<ParamsMut<'_, PmDesc>> {
        self.params_mut()
    }

    /// True for the integrators whose `--time` runs iterations (each a fresh light pass).
    pub fn iterates(&self) -> bool {
        registry::lookup(&self.name).is_some_and(|r| r.iterates)
    }

    /// The photon-mapping parameters, if this is `pm`.
    pub fn pm(&self) -> Option<PmDesc> {
        self.params_as()
    }
}

/// Typed parameters borrowed from an [`IntegratorDesc`], written back on drop.
pub struct ParamsMut<'a, T: Serialize> {
    desc: &'a mut IntegratorDesc,
    value: T,
}

impl<T: Serialize> std::ops::Deref for ParamsMut<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.value
    }
}

impl<T: Serialize> std::ops::DerefMut for ParamsMut<'_, T> {
    fn deref_mut(&mut self) -> &mut T {
        &mut self.value
    }
}

impl<T: Serialize> Drop for ParamsMut<'_, T> {
    fn drop(&mut self) {
        self.desc.params = serde_json::to_value(&self.value).expect("parameters serialise");
    }
}

impl Serialize for IntegratorDesc {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(1))?;
        m.serialize_entry(&self.name, &self.params)?;
        m.end()
    }
}

impl<'de> Deserialize<'de> for IntegratorDesc {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_map(DescVisitor)
    }
}

struct DescVisitor;

impl<'de> serde::de::Visitor<'de> for DescVisitor {
    type Value = IntegratorDesc;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "one integrator: {{\"<name>\": {{...}}}} with <name> one of {}",
            registry::names_list()
        )
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(
        self,
        mut map: A,
    ) -> Result<IntegratorDesc, A::Error> {
        use serde::de::Error;
        let name: String = map
            .next_key()?
            .ok_or_else(|| A::Error::custom("an integrator needs a name, e.g. {\"pm\": {}}"))?;
        let r = registry::lookup(&name).ok_or_else(|| {
            A::Error::custom(format!(
                "unknown integrator `{name}`, expected one of {}",
                registry::names_list()
            ))
        })?;
        let params = map.next_value_seed(ParamsSeed(r))?;
        if map.next_key::<String>()?.is_some() {
            return Err(A::Error::custom("give one integrator"));
        }
        Ok(IntegratorDesc {
            name: r.name.to_string(),
            params,
        })
    }
}

/// Reads one integrator's parameters with its registered, typed reader.
struct ParamsSeed(&'static registry::Registration);

impl<'de> serde::de::DeserializeSeed<'de> for ParamsSeed {
    type Value = serde_json::Value;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<serde_json::Value, D::Error> {
        let mut erased = <dyn erased_serde::Deserializer>::erase(d);
        (self.0.parse)(&mut erased).map_err(serde::de::Error::custom)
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
            rr_depth: 0,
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
        /// A conductor's complex index η + ik per channel: Fresnel × `reflectance`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        eta: Option<Vec3>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        k: Option<Vec3>,
    },
    /// Smooth glass: `tint` on the transmitted light, and on the reflected unless
    /// `reflect_tint` is given.
    Dielectric {
        ior: f32,
        #[serde(default = "one3")]
        tint: Vec3,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reflect_tint: Option<Vec3>,
    },
    /// Both faces of a thin sheet of glass: reflection, or light straight through (tints as
    /// the dielectric's).
    ThinDielectric {
        ior: f32,
        #[serde(default = "one3")]
        tint: Vec3,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        reflect_tint: Option<Vec3>,
    },
    /// Frosted glass: a rough interface (GGX α = roughness²) that reflects and refracts,
    /// `tint` on the transmitted light and `reflect_tint` on the reflected.
    RoughDielectric {
        ior: f32,
        roughness: f32,
        /// Anisotropic: the roughness across the tangent (along ∂p/∂v); `roughness` is then
        /// the roughness along the tangent ∂p/∂u (Mitsuba's `alpha_u` = roughness²).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        roughness_v: Option<f32>,
        #[serde(default = "one3")]
        tint: Vec3,
        #[serde(default = "one3", skip_serializing_if = "is_one3")]
        reflect_tint: Vec3,
        /// The facets' distribution: `"ggx"` (the default) or `"beckmann"` (Mitsuba's
        /// default for its rough BSDFs), with the same α.
        #[serde(default, skip_serializing_if = "Distribution::is_ggx")]
        distribution: Distribution,
    },
    Conductor {
        /// Reflectance at normal incidence (Schlick), or with `eta` and `k` the tint that
        /// multiplies the conductor Fresnel.
        f0: Vec3,
        /// Perceptual roughness in [0, 1]; GGX α = roughness².
        roughness: f32,
        /// As the rough dielectric's: anisotropic, across the tangent.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        roughness_v: Option<f32>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        eta: Option<Vec3>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        k: Option<Vec3>,
        /// The facets' distribution: `"ggx"` (the default) or `"beckmann"` (Mitsuba's
        /// default for its rough BSDFs), with the same α.
        #[serde(default, skip_serializing_if = "Distribution::is_ggx")]
        distribution: Distribution,
    },
    Plastic {
        diffuse: Albedo,
        #[serde(default = "one3")]
        specular: Vec3,
        #[serde(default = "default_plastic_ior")]
        ior: f32,
        roughness: f32,
    },
    /// Mitsuba's `plastic`: a diffuse base under a smooth coat, with the light the coat
    /// returns to the base (`materials/smooth_plastic.rs`); `nonlinear` as Mitsuba's.
    SmoothPlastic {
        diffuse: Albedo,
        #[serde(default = "one3")]
        specular: Vec3,
        #[serde(default = "default_plastic_ior")]
        ior: f32,
        #[serde(default)]
        nonlinear: bool,
    },
    /// Mitsuba's `roughplastic`: a diffuse base under a rough (GGX α = roughness²) coat, with
    /// the coat's rough transmittance and the light it returns to the base
    /// (`materials/rough_plastic.rs`); `nonlinear` as Mitsuba's.
    RoughPlastic {
        diffuse: Albedo,
        #[serde(default = "one3")]
        specular: Vec3,
        #[serde(default = "default_plastic_ior")]
        ior: f32,
        roughness: f32,
        #[serde(default)]
        nonlinear: bool,
        /// The facets' distribution: `"ggx"` (the default) or `"beckmann"` (Mitsuba's
        /// default for its rough BSDFs), with the same α.
        #[serde(default, skip_serializing_if = "Distribution::is_ggx")]
        distribution: Distribution,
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
    /// glTF 2.0's metallic-roughness material (boxed: it is the largest description).
    Pbr(Box<PbrDesc>),
    /// Mitsuba's principled BSDF (Burley's Disney BSDF): `PrincipledDesc`.
    Principled(Box<PrincipledDesc>),
    /// Mitsuba's thin principled BSDF: `PrincipledThinDesc`.
    PrincipledThin(Box<PrincipledThinDesc>),
    /// Any material with alpha coverage (Mitsuba's `mask`): `{"cutout": {"alpha": {...},
    /// "material": {...}}}`; where the coverage is below the cutoff the surface is absent.
    Cutout(Box<CutoutDesc>),
    /// Any material with its shading normal from a tangent-space normal map (Mitsuba's
    /// `normalmap`): `{"normal_mapped": {"normal_map": {...}, "material": {...}}}`.
    NormalMapped(Box<NormalMappedDesc>),
    /// Any material with its shading normal from a height map's slope (Mitsuba's `bumpmap`):
    /// `{"bump_mapped": {"height": {...}, "scale": 1, "material": {...}}}`.
    BumpMapped(Box<BumpMappedDesc>),
    /// Any material with its GGX α or specular colour from textures (`TexturedDesc`).
    Textured(Box<TexturedDesc>),
    /// Two materials mixed (Mitsuba's `blendbsdf`): `{"blend": {"weight": 0.3, "materials":
    /// [{...}, {...}]}}`, f = (1 − w) f₀ + w f₁.
    Blend(Box<BlendDesc>),
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CutoutDesc {
    pub alpha: AlphaDesc,
    pub material: MaterialDesc,
}

/// Which value of an alpha texture is the coverage.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AlphaChannel {
    /// The alpha channel (glTF).
    #[default]
    Alpha,
    /// The luminance of the sRGB-decoded colour (Mitsuba's opacity bitmaps).
    Luminance,
}

fn is_zero_u32(x: &u32) -> bool {
    *x == 0
}

fn is_one(x: &f32) -> bool {
    *x == 1.0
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

/// glTF's alpha coverage: the base colour's alpha (a factor times the A channel of a
/// texture) against a cutoff. Below it the surface is not there: rays pass through it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AlphaDesc {
    #[serde(default = "one")]
    pub factor: f32,
    /// An image whose alpha channel (linear, not sRGB-decoded) multiplies `factor`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<TextureRef>,
    #[serde(default = "half")]
    pub cutoff: f32,
    /// The texture's value read as coverage (`alpha` by default).
    #[serde(default, skip_serializing_if = "is_default")]
    pub channel: AlphaChannel,
}

fn one() -> f32 {
    1.0
}
fn default_pbr_ior() -> f32 {
    1.5
}

fn one3() -> Vec3 {
    Vec3::ONE
}
fn is_one3(v: &Vec3) -> bool {
    *v == Vec3::ONE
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
    /// An image (sRGB) whose texel multiplies `emission` at each point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub emission_texture: Option<TextureRef>,
    /// Two-sided surfaces reflect (and emit) on both sides; one-sided ones are black from behind.
    #[serde(default)]
    pub two_sided: bool,
    /// A different material for the back side (Mitsuba's `twosided` with two BSDFs); the
    /// object is then two-sided. Both must be reflectors (nothing transmissive).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub back_material: Option<String>,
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
    /// An open cylinder (no caps) around the axis from `p0` to `p1`, normals outward (inward
    /// with `flip_normals`), as `segments` flat quads with the exact radial normals for
    /// shading; texture coordinates (φ / 2π, 1 − t) with t from p0 to p1 (Mitsuba's
    /// (φ / 2π, t) in photonfarm's v-up convention).
    Cylinder {
        #[serde(default)]
        p0: Vec3,
        #[serde(default = "unit_z")]
        p1: Vec3,
        radius: f32,
        #[serde(default = "default_cylinder_segments")]
        segments: u32,
        #[serde(default)]
        flip_normals: bool,
    },
    /// A Wavefront OBJ file, relative to the scene file's folder.
    Mesh {
        file: String,
        /// Use the file's vertex normals for shading when it has them (and compute smooth
        /// ones, as Mitsuba does, when it has none).
        #[serde(default = "yes")]
        smooth: bool,
        /// A PLY file's vertex colours multiply the material's albedo (Mitsuba's
        /// `mesh_attribute` texture `vertex_color`).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        vertex_colours: bool,
        /// A PLY file's face colours (`r g b` or `red green blue` on its faces) multiply the
        /// material's albedo over each face (Mitsuba's `face_color` mesh attribute).
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        face_colours: bool,
        /// Which mesh of a Mitsuba `.serialized` file (0, the first, by default).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        shape_index: Option<u32>,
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
fn default_cylinder_segments() -> u32 {
    256
}
fn unit_z() -> Vec3 {
    Vec3::Z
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
