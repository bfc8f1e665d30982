//! The scene file's physically based materials: glTF 2.0's `pbr` and Mitsuba 3's
//! `principled` BSDF (Burley's Disney BSDF) with its parameter names and defaults.

use super::texture::half_weight;
use super::{default_pbr_ior, is_one, is_zero, one, one3, Albedo, AlphaDesc, TextureRef, Weight};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// glTF 2.0's metallic-roughness material (`materials::Pbr` has the formulas). Texture
/// channels as glTF reads them: `metallic_roughness`'s blue is metallic and green is
/// roughness (multiplying the factors), `normal_map` is a tangent-space normal map
/// (x, y scaled by `normal_scale`), all of them linear; `base_colour` is sRGB.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PbrDesc {
    pub base_colour: Albedo,
    pub metallic: f32,
    pub roughness: f32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metallic_roughness: Option<TextureRef>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_map: Option<TextureRef>,
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub normal_scale: f32,
    #[serde(default = "default_pbr_ior")]
    pub ior: f32,
    /// KHR_materials_specular: the weight of the dielectric's specular layer and its
    /// colour (multiplying the normal-incidence reflectance).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub specular: f32,
    #[serde(default = "one3")]
    pub specular_colour: Vec3,
    /// KHR_materials_clearcoat: weight and perceptual roughness of the coat.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub clearcoat: f32,
    #[serde(default, skip_serializing_if = "is_zero")]
    pub clearcoat_roughness: f32,
    /// Alpha coverage (cutout); opaque when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<AlphaDesc>,
}

/// Mitsuba's principled BSDF (`materials/principled.rs` has the formulas). Its weights are
/// numbers in [0, 1] or textures read as their luminance (`Weight`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PrincipledDesc {
    /// A colour or a texture (Mitsuba's `base_color`; default 0.5).
    #[serde(default = "grey")]
    pub base_colour: Albedo,
    #[serde(default = "half_weight")]
    pub roughness: Weight,
    #[serde(default)]
    pub metallic: Weight,
    /// The share of the dielectric lobe that transmits (Mitsuba's `spec_trans`).
    #[serde(default)]
    pub spec_trans: Weight,
    /// Interior over exterior index; without it, from `specular`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eta: Option<f32>,
    /// Burley's specular: η = 2 / (1 − √(0.08 specular)) − 1 (default 0.5: η ≈ 1.5).
    #[serde(default = "half")]
    pub specular: f32,
    #[serde(default)]
    pub spec_tint: Weight,
    #[serde(default)]
    pub sheen: Weight,
    #[serde(default)]
    pub sheen_tint: Weight,
    #[serde(default)]
    pub flatness: Weight,
    #[serde(default)]
    pub clearcoat: Weight,
    #[serde(default)]
    pub clearcoat_gloss: Weight,
    /// Stretches the specular lobe along the tangent ∂p/∂u (Mitsuba's `anisotropic`).
    #[serde(default)]
    pub anisotropic: Weight,
}

fn grey() -> Albedo {
    Albedo::Colour(Vec3::splat(0.5))
}

fn half() -> f32 {
    0.5
}

/// Mitsuba's thin principled BSDF (`materials/principled_thin.rs`), a sheet with no interior.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PrincipledThinDesc {
    #[serde(default = "grey")]
    pub base_colour: Albedo,
    #[serde(default = "half_weight")]
    pub roughness: Weight,
    #[serde(default)]
    pub spec_trans: Weight,
    /// Diffuse transmission in [0, 2], as Mitsuba's `diff_trans` (1: half the diffuse light
    /// passes).
    #[serde(default)]
    pub diff_trans: Weight,
    #[serde(default = "thin_eta")]
    pub eta: f32,
    #[serde(default)]
    pub spec_tint: Weight,
    #[serde(default)]
    pub sheen: Weight,
    #[serde(default)]
    pub sheen_tint: Weight,
    #[serde(default)]
    pub flatness: Weight,
    #[serde(default)]
    pub anisotropic: Weight,
}

fn thin_eta() -> f32 {
    1.5
}

/// The textured weights of a principled material: (field under the material, texture).
pub fn principled_textures(m: &super::MaterialDesc) -> Vec<(String, &TextureRef)> {
    let fields: Vec<(&str, &Weight)> = match m {
        super::MaterialDesc::Principled(p) => vec![
            ("roughness", &p.roughness),
            ("metallic", &p.metallic),
            ("spec_trans", &p.spec_trans),
            ("spec_tint", &p.spec_tint),
            ("sheen", &p.sheen),
            ("sheen_tint", &p.sheen_tint),
            ("flatness", &p.flatness),
            ("clearcoat", &p.clearcoat),
            ("clearcoat_gloss", &p.clearcoat_gloss),
            ("anisotropic", &p.anisotropic),
        ],
        super::MaterialDesc::PrincipledThin(p) => vec![
            ("roughness", &p.roughness),
            ("spec_trans", &p.spec_trans),
            ("diff_trans", &p.diff_trans),
            ("spec_tint", &p.spec_tint),
            ("sheen", &p.sheen),
            ("sheen_tint", &p.sheen_tint),
            ("flatness", &p.flatness),
            ("anisotropic", &p.anisotropic),
        ],
        _ => Vec::new(),
    };
    let kind = if matches!(m, super::MaterialDesc::Principled(_)) {
        "principled"
    } else {
        "principled_thin"
    };
    fields
        .into_iter()
        .filter_map(|(name, w)| match w {
            Weight::Texture(t) => Some((format!("{kind}.{name}"), t)),
            Weight::Value(_) => None,
        })
        .collect()
}
