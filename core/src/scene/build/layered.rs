//! Mitsuba's layered and principled materials from their descriptions: the smooth and the
//! rough plastic (their coats' tables computed once) and the principled BSDF.

use super::material::{base_map, ggx_alpha, unit_interval, Texels, TextureLoader};
use super::*;
use crate::scene::ScalarParam;

/// Mitsuba's smooth plastic, its coat's internal diffuse reflectance computed once.
pub(super) fn smooth_plastic(
    ctx: &Ctx,
    field: &str,
    (diffuse, specular, ior, nonlinear): (Vec3, Vec3, f32, bool),
) -> Result<Material, SceneError> {
    let f = format!("{field}.smooth_plastic");
    let eta = ctx.positive(&format!("{f}.ior"), ior, "ior")?;
    Ok(Material::SmoothPlastic(SmoothPlastic {
        diffuse: ctx.reflectance(&format!("{f}.diffuse"), diffuse)?,
        specular: ctx.reflectance(&format!("{f}.specular"), specular)?,
        eta,
        nonlinear,
        fdr_int: crate::materials::internal_diffuse_reflectance(eta),
    }))
}

/// A weight's value, or for a texture its slot added to `maps` (and ½ until a hit reads it:
/// nonzero, so a textured `spec_trans` keeps the material transmissive).
fn weight(
    ctx: &Ctx,
    f: &str,
    (name, w, param): (&str, &Weight, ScalarParam),
    loader: &mut TextureLoader,
    maps: &mut MaterialMaps,
) -> Result<f32, SceneError> {
    let field = format!("{f}.{name}");
    match w {
        Weight::Value(x) if param == ScalarParam::DiffTrans => {
            Ok(unit_interval(ctx, field, *x / 2.0)? * 2.0)
        }
        Weight::Value(x) => unit_interval(ctx, field, *x),
        Weight::Texture(t) => {
            maps.params
                .push((param, loader.load(ctx, &field, t, Texels::Luminance)?));
            Ok(0.5)
        }
    }
}

/// Mitsuba's principled BSDF: every weight in [0, 1] or a texture, η from `eta` or `specular`.
fn principled(
    ctx: &Ctx,
    field: &str,
    p: &crate::scene::format::PrincipledDesc,
    loader: &mut TextureLoader,
    maps: &mut MaterialMaps,
) -> Result<Material, SceneError> {
    use ScalarParam::*;
    let f = format!("{field}.principled");
    let mut w = |name, x, param| weight(ctx, &f, (name, x, param), loader, maps);
    let Albedo::Colour(base) = p.base_colour else {
        unreachable!("`material` moved the texture into the maps")
    };
    let roughness = w("roughness", &p.roughness, Roughness)?;
    let metallic = w("metallic", &p.metallic, Metallic)?;
    let spec_trans = w("spec_trans", &p.spec_trans, SpecTrans)?;
    let spec_tint = w("spec_tint", &p.spec_tint, SpecTint)?;
    let sheen = w("sheen", &p.sheen, Sheen)?;
    let sheen_tint = w("sheen_tint", &p.sheen_tint, SheenTint)?;
    let flatness = w("flatness", &p.flatness, Flatness)?;
    let clearcoat = w("clearcoat", &p.clearcoat, Clearcoat)?;
    let clearcoat_gloss = w("clearcoat_gloss", &p.clearcoat_gloss, ClearcoatGloss)?;
    let anisotropic = w("anisotropic", &p.anisotropic, Anisotropic)?;
    let eta = match p.eta {
        Some(eta) => ctx.positive(&format!("{f}.eta"), eta, "eta")?,
        None => {
            // Mitsuba: specular 0 (η = 1) would make transmission meaningless.
            let mut s = unit_interval(ctx, format!("{f}.specular"), p.specular)?;
            if spec_trans > 0.0 && s == 0.0 {
                s = 1e-3;
            }
            2.0 / (1.0 - (0.08 * s).sqrt()) - 1.0
        }
    };
    Ok(Material::Principled(crate::materials::Principled {
        base: ctx.reflectance(&format!("{f}.base_colour"), base)?,
        roughness,
        metallic,
        spec_trans,
        eta: if spec_trans > 0.0 && eta == 1.0 {
            1.001
        } else {
            eta
        },
        spec_tint,
        sheen,
        sheen_tint,
        flatness,
        clearcoat,
        clearcoat_gloss,
        anisotropic,
    }))
}

/// Mitsuba's rough plastic, its coat's tables computed once.
pub(super) fn rough_plastic(
    ctx: &Ctx,
    field: &str,
    (diffuse, specular, ior, roughness, nonlinear): (Vec3, Vec3, f32, f32, bool),
    distribution: crate::materials::Distribution,
) -> Result<Material, SceneError> {
    let f = format!("{field}.rough_plastic");
    let eta = ctx.positive(&format!("{f}.ior"), ior, "ior")?;
    let alpha = ggx_alpha(ctx, format!("{f}.roughness"), roughness)?;
    Ok(Material::RoughPlastic(RoughPlastic {
        diffuse: ctx.reflectance(&format!("{f}.diffuse"), diffuse)?,
        specular: ctx.reflectance(&format!("{f}.specular"), specular)?,
        eta,
        alpha,
        distribution,
        nonlinear,
        coat: std::sync::Arc::new(CoatTables::new(eta, alpha, distribution)),
    }))
}

/// Mitsuba's thin principled BSDF: every weight in [0, 1] or a texture, `diff_trans` in
/// [0, 2].
fn principled_thin(
    ctx: &Ctx,
    field: &str,
    p: &crate::scene::format::PrincipledThinDesc,
    loader: &mut TextureLoader,
    maps: &mut MaterialMaps,
) -> Result<Material, SceneError> {
    use ScalarParam::*;
    let f = format!("{field}.principled_thin");
    let mut w = |name, x, param| weight(ctx, &f, (name, x, param), loader, maps);
    let Albedo::Colour(base) = p.base_colour else {
        unreachable!("`material` moved the texture into the maps")
    };
    Ok(Material::PrincipledThin(crate::materials::PrincipledThin {
        roughness: w("roughness", &p.roughness, Roughness)?,
        spec_trans: w("spec_trans", &p.spec_trans, SpecTrans)?,
        diff_trans: w("diff_trans", &p.diff_trans, DiffTrans)? / 2.0,
        spec_tint: w("spec_tint", &p.spec_tint, SpecTint)?,
        sheen: w("sheen", &p.sheen, Sheen)?,
        sheen_tint: w("sheen_tint", &p.sheen_tint, SheenTint)?,
        flatness: w("flatness", &p.flatness, Flatness)?,
        anisotropic: w("anisotropic", &p.anisotropic, Anisotropic)?,
        base: ctx.reflectance(&format!("{f}.base_colour"), base)?,
        eta: ctx.positive(&format!("{f}.eta"), p.eta, "eta")?,
    }))
}

/// Either principled BSDF, its base colour texture in the maps.
pub(super) fn principled_any(
    ctx: &Ctx,
    field: &str,
    m: &MaterialDesc,
    loader: &mut TextureLoader,
) -> Result<(Material, MaterialMaps), SceneError> {
    let mut maps = MaterialMaps::default();
    match m {
        MaterialDesc::Principled(p) => {
            let mut p = (**p).clone();
            let f = format!("{field}.principled.base_colour");
            base_map(ctx, &f, &mut p.base_colour, loader, &mut maps)?;
            let m = principled(ctx, field, &p, loader, &mut maps)?;
            Ok((m, maps))
        }
        MaterialDesc::PrincipledThin(p) => {
            let mut p = (**p).clone();
            let f = format!("{field}.principled_thin.base_colour");
            base_map(ctx, &f, &mut p.base_colour, loader, &mut maps)?;
            let m = principled_thin(ctx, field, &p, loader, &mut maps)?;
            Ok((m, maps))
        }
        _ => unreachable!("a principled material"),
    }
}
