//! Mitsuba's `principled` and `principledthin` BSDFs into their photonfarm descriptions,
//! their weights numbers or scalar textures.

use super::bsdf::scalar;
use super::*;

impl Importer {
    /// `principled` or `principledthin` (textures on the colour and the weights),
    /// and the properties read.
    pub(super) fn principled(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
        kind: &str,
    ) -> R<(MaterialDesc, &'static [&'static str])> {
        use crate::scene::format::{Albedo, PrincipledDesc, Weight};
        let base_colour = match p.get("base_color") {
            Some(Value::Texture(t)) => Albedo::Texture((**t).clone()),
            _ => p
                .colour(self, file, doc, "base_color")?
                .unwrap_or(Vec3::splat(0.5))
                .into(),
        };
        if p.get("eta").is_some() && p.get("specular").is_some() {
            return Err(self.err(
                file,
                doc,
                node,
                "principled takes `eta` or `specular`, not both",
            ));
        }
        let float = |name: &str, default: f32| -> R<f32> {
            if let Some(Value::Texture(_)) = p.get(name) {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!("{kind}: a texture on `{name}` is not supported"),
                ));
            }
            Ok(p.float(self, file, doc, name)?.unwrap_or(default))
        };
        // A weight: a number, or a texture read as a scalar (Mitsuba's `eval_1`).
        let weight = |name: &str, default: f32| -> R<Weight> {
            match p.get(name) {
                Some(Value::Texture(t)) => Ok(Weight::Texture(scalar((**t).clone()))),
                _ => Ok(Weight::Value(
                    p.float(self, file, doc, name)?.unwrap_or(default),
                )),
            }
        };
        if kind == "principledthin" {
            return principled_thin(base_colour, &weight, &float);
        }
        let desc = PrincipledDesc {
            base_colour,
            roughness: weight("roughness", 0.5)?,
            metallic: weight("metallic", 0.0)?,
            spec_trans: weight("spec_trans", 0.0)?,
            eta: p.float(self, file, doc, "eta")?,
            specular: float("specular", 0.5)?,
            spec_tint: weight("spec_tint", 0.0)?,
            sheen: weight("sheen", 0.0)?,
            sheen_tint: weight("sheen_tint", 0.0)?,
            flatness: weight("flatness", 0.0)?,
            clearcoat: weight("clearcoat", 0.0)?,
            clearcoat_gloss: weight("clearcoat_gloss", 0.0)?,
            anisotropic: weight("anisotropic", 0.0)?,
        };
        // The sampling rates change only how Mitsuba samples, not the image.
        Ok((
            MaterialDesc::Principled(Box::new(desc)),
            &[
                "base_color",
                "roughness",
                "metallic",
                "spec_trans",
                "eta",
                "specular",
                "spec_tint",
                "sheen",
                "sheen_tint",
                "flatness",
                "clearcoat",
                "clearcoat_gloss",
                "anisotropic",
                "main_specular_sampling_rate",
                "clearcoat_sampling_rate",
                "diffuse_reflectance_sampling_rate",
            ],
        ))
    }
}

/// `principledthin` from its base colour, its weights and its index.
fn principled_thin(
    base_colour: crate::scene::format::Albedo,
    weight: &dyn Fn(&str, f32) -> R<crate::scene::format::Weight>,
    float: &dyn Fn(&str, f32) -> R<f32>,
) -> R<(MaterialDesc, &'static [&'static str])> {
    let desc = crate::scene::format::PrincipledThinDesc {
        base_colour,
        roughness: weight("roughness", 0.5)?,
        spec_trans: weight("spec_trans", 0.0)?,
        diff_trans: weight("diff_trans", 0.0)?,
        eta: float("eta", 1.5)?,
        spec_tint: weight("spec_tint", 0.0)?,
        sheen: weight("sheen", 0.0)?,
        sheen_tint: weight("sheen_tint", 0.0)?,
        flatness: weight("flatness", 0.0)?,
        anisotropic: weight("anisotropic", 0.0)?,
    };
    Ok((
        MaterialDesc::PrincipledThin(Box::new(desc)),
        &[
            "base_color",
            "roughness",
            "spec_trans",
            "diff_trans",
            "eta",
            "spec_tint",
            "sheen",
            "sheen_tint",
            "flatness",
            "anisotropic",
            "spec_refl_sampling_rate",
            "spec_trans_sampling_rate",
            "diff_trans_sampling_rate",
            "diff_refl_sampling_rate",
        ],
    ))
}
