//! A material's scalar parameters read from textures at each hit (the principled BSDFs'
//! weights), and how a texel sets them.

use crate::materials::Material;

/// A principled BSDF's weight that a texture drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarParam {
    Roughness,
    Metallic,
    SpecTrans,
    /// Mitsuba's `diff_trans` ∈ [0, 2]: the texel is halved.
    DiffTrans,
    SpecTint,
    Sheen,
    SheenTint,
    Flatness,
    Clearcoat,
    ClearcoatGloss,
    Anisotropic,
}

impl ScalarParam {
    /// Sets this parameter of `m` from the texel's value `x` (clamped to [0, 1]).
    pub fn apply(self, m: &mut Material, x: f32) {
        use ScalarParam::*;
        let x = x.clamp(0.0, 1.0);
        match m {
            Material::Principled(p) => match self {
                Roughness => p.roughness = x,
                Metallic => p.metallic = x,
                SpecTrans => p.spec_trans = x,
                SpecTint => p.spec_tint = x,
                Sheen => p.sheen = x,
                SheenTint => p.sheen_tint = x,
                Flatness => p.flatness = x,
                Clearcoat => p.clearcoat = x,
                ClearcoatGloss => p.clearcoat_gloss = x,
                Anisotropic => p.anisotropic = x,
                DiffTrans => {}
            },
            Material::PrincipledThin(p) => match self {
                Roughness => p.roughness = x,
                SpecTrans => p.spec_trans = x,
                DiffTrans => p.diff_trans = x / 2.0,
                SpecTint => p.spec_tint = x,
                Sheen => p.sheen = x,
                SheenTint => p.sheen_tint = x,
                Flatness => p.flatness = x,
                Anisotropic => p.anisotropic = x,
                Metallic | Clearcoat | ClearcoatGloss => {}
            },
            _ => {}
        }
    }
}
