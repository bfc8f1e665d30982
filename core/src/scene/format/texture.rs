//! A texture of the scene file: an image file or Mitsuba's checkerboard, and how it is read.

use super::{one, one3, MaterialDesc};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// `{"texture": "wood.png", "scale": [r, g, b]}`: an image file relative to the scene's folder
/// (PNG/JPEG as sRGB, EXR/HDR linear), looked up at the surface's texture coordinates; or
/// `{"checkerboard": [colour0, colour1]}`, Mitsuba's procedural checkerboard (colour0 where
/// u mod 1 and v mod 1 are on the same side of ½).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TextureRef {
    /// The image file; empty for a checkerboard.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub texture: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkerboard: Option<[Vec3; 2]>,
    /// Texel lookup: `"bilinear"` (the default) or `"nearest"`.
    #[serde(default, skip_serializing_if = "TexFilter::is_bilinear")]
    pub filter: TexFilter,
    /// Outside [0, 1]²: `"repeat"` (the default), `"mirror"` or `"clamp"`.
    #[serde(default, skip_serializing_if = "TexWrap::is_repeat")]
    pub wrap: TexWrap,
    /// The file's stored values as they are, not sRGB-decoded (Mitsuba's `raw`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub raw: bool,
    #[serde(default = "one3")]
    pub scale: Vec3,
    /// When `texture` is a glTF file (`.gltf`/`.glb`): the index of the image it holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<u32>,
    /// An affine map of the texture coordinates before the lookup, as two rows
    /// `[[a, b, c], [d, e, f]]`: u′ = a u + b v + c, v′ = d u + e v + f (photonfarm's v-up
    /// convention; glTF's KHR_texture_transform is converted to it on import).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transform: Option<[[f32; 3]; 2]>,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum TexFilter {
    #[default]
    Bilinear,
    Nearest,
}

impl TexFilter {
    pub fn is_bilinear(&self) -> bool {
        *self == TexFilter::Bilinear
    }
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum TexWrap {
    #[default]
    Repeat,
    Mirror,
    Clamp,
}

impl TexWrap {
    pub fn is_repeat(&self) -> bool {
        *self == TexWrap::Repeat
    }
}

impl TextureRef {
    /// A whole image file, unscaled and untransformed.
    pub fn file(texture: impl Into<String>) -> TextureRef {
        TextureRef {
            texture: texture.into(),
            checkerboard: None,
            filter: TexFilter::Bilinear,
            wrap: TexWrap::Repeat,
            raw: false,
            scale: Vec3::ONE,
            image: None,
            transform: None,
        }
    }
}

/// Any material with parameters read from textures at each hit (Mitsuba's textured `alpha`,
/// `specular_reflectance`, …): `{"textured": {"alpha": {...}, "specular": {...},
/// "material": {...}}}`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TexturedDesc {
    /// α itself (the texel's luminance; Mitsuba's parameter, not a perceptual roughness),
    /// replacing the material's roughness along and across the tangent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<TextureRef>,
    /// α along the tangent ∂p/∂u only (Mitsuba's `alpha_u`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_u: Option<TextureRef>,
    /// α across the tangent only (Mitsuba's `alpha_v`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_v: Option<TextureRef>,
    /// Multiplies the specular colour: a conductor's or mirror's tint, a plastic's coat, a
    /// dielectric's reflection.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub specular: Option<TextureRef>,
    /// Multiplies a dielectric's transmitted light (Mitsuba's `specular_transmittance`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transmission: Option<TextureRef>,
    /// A conductor's η per channel (the texel's colour), or a thin principled sheet's η (its
    /// luminance), replacing the material's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<TextureRef>,
    /// A conductor's k per channel, replacing the material's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k: Option<TextureRef>,
    pub material: MaterialDesc,
}

impl TexturedDesc {
    /// Every texture field by its name (the scene's files are gathered from these).
    pub fn slots(&self) -> [(&'static str, &Option<TextureRef>); 7] {
        [
            ("alpha", &self.alpha),
            ("alpha_u", &self.alpha_u),
            ("alpha_v", &self.alpha_v),
            ("specular", &self.specular),
            ("transmission", &self.transmission),
            ("eta", &self.eta),
            ("k", &self.k),
        ]
    }
}

/// A normal map's texels n = 2c − 1 in the frame (t, n × t, n), t = ∂p/∂u made orthogonal
/// to the shading normal n (Mitsuba's frame; glTF's `pbr` takes the bitangent's sign from
/// the texture coordinates instead). The texels are sRGB-decoded unless the texture is `raw`,
/// as in Mitsuba.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NormalMappedDesc {
    pub normal_map: TextureRef,
    pub material: MaterialDesc,
}

/// The surface displaced along its normal by `scale` × the height map's luminance h(u, v):
/// the shading normal is ∂p′/∂u × ∂p′/∂v with ∂p′/∂u = ∂p/∂u − n (n·∂p/∂u) + n ∂h/∂u (and
/// likewise v), turned to the geometric normal's side (Mitsuba's `bumpmap`); sRGB-decoded
/// unless `raw`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BumpMappedDesc {
    pub height: TextureRef,
    #[serde(default = "one")]
    pub scale: f32,
    pub material: MaterialDesc,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BlendDesc {
    /// w, the second material's share: a number in [0, 1] or a texture's luminance.
    #[serde(default = "half_weight")]
    pub weight: Weight,
    pub materials: [MaterialDesc; 2],
}

/// A number, or a texture read as its luminance (clamped to [0, 1]).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Weight {
    Value(f32),
    Texture(TextureRef),
}

impl Default for Weight {
    fn default() -> Weight {
        Weight::Value(0.0)
    }
}

pub(super) fn half_weight() -> Weight {
    Weight::Value(0.5)
}
