//! Mitsuba's layered and principled materials from their descriptions: the smooth and the
//! rough plastic (their coats' tables computed once) and the principled BSDF.

use super::material::{base_map, ggx_alpha, unit_interval, TextureLoader};
use super::*;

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

/// Mitsuba's principled BSDF: every weight in [0, 1], η from `eta` or `specular`.
fn principled(
    ctx: &Ctx,
    field: &str,
    p: &crate::scene::format::PrincipledDesc,
) -> Result<Material, SceneError> {
    let f = format!("{field}.principled");
    let unit = |name: &str, x: f32| unit_interval(ctx, format!("{f}.{name}"), x);
    let Albedo::Colour(base) = p.base_colour else {
        unreachable!("`material` moved the texture into the maps")
    };
    let spec_trans = unit("spec_trans", p.spec_trans)?;
    let eta = match p.eta {
        Some(eta) => ctx.positive(&format!("{f}.eta"), eta, "eta")?,
        None => {
            // Mitsuba: specular 0 (η = 1) would make transmission meaningless.
            let mut s = unit("specular", p.specular)?;
            if spec_trans > 0.0 && s == 0.0 {
                s = 1e-3;
            }
            2.0 / (1.0 - (0.08 * s).sqrt()) - 1.0
        }
    };
    Ok(Material::Principled(crate::materials::Principled {
        base: ctx.reflectance(&format!("{f}.base_colour"), base)?,
        roughness: unit("roughness", p.roughness)?,
        metallic: unit("metallic", p.metallic)?,
        spec_trans,
        eta: if spec_trans > 0.0 && eta == 1.0 {
            1.001
        } else {
            eta
        },
        spec_tint: unit("spec_tint", p.spec_tint)?,
        sheen: unit("sheen", p.sheen)?,
        sheen_tint: unit("sheen_tint", p.sheen_tint)?,
        flatness: unit("flatness", p.flatness)?,
        clearcoat: unit("clearcoat", p.clearcoat)?,
        clearcoat_gloss: unit("clearcoat_gloss", p.clearcoat_gloss)?,
    }))
}

/// Mitsuba's rough plastic, its coat's tables computed once.
pub(super) fn rough_plastic(
    ctx: &Ctx,
    field: &str,
    (diffuse, specular, ior, roughness, nonlinear): (Vec3, Vec3, f32, f32, bool),
) -> Result<Material, SceneError> {
    let f = format!("{field}.rough_plastic");
    let eta = ctx.positive(&format!("{f}.ior"), ior, "ior")?;
    let alpha = ggx_alpha(ctx, format!("{f}.roughness"), roughness)?;
    Ok(Material::RoughPlastic(RoughPlastic {
        diffuse: ctx.reflectance(&format!("{f}.diffuse"), diffuse)?,
        specular: ctx.reflectance(&format!("{f}.specular"), specular)?,
        eta,
        alpha,
        nonlinear,
        coat: std::sync::Arc::new(CoatTables::new(eta, alpha)),
    }))
}

/// Mitsuba's thin principled BSDF: every weight in [0, 1], `diff_trans` in [0, 2].
fn principled_thin(
    ctx: &Ctx,
    field: &str,
    p: &crate::scene::format::PrincipledThinDesc,
) -> Result<Material, SceneError> {
    let f = format!("{field}.principled_thin");
    let unit = |name: &str, x: f32| unit_interval(ctx, format!("{f}.{name}"), x);
    let Albedo::Colour(base) = p.base_colour else {
        unreachable!("`material` moved the texture into the maps")
    };
    Ok(Material::PrincipledThin(crate::materials::PrincipledThin {
        base: ctx.reflectance(&format!("{f}.base_colour"), base)?,
        roughness: unit("roughness", p.roughness)?,
        spec_trans: unit("spec_trans", p.spec_trans)?,
        diff_trans: unit("diff_trans", p.diff_trans / 2.0)?,
        eta: ctx.positive(&format!("{f}.eta"), p.eta, "eta")?,
        spec_tint: unit("spec_tint", p.spec_tint)?,
        sheen: unit("sheen", p.sheen)?,
        sheen_tint: unit("sheen_tint", p.sheen_tint)?,
        flatness: unit("flatness", p.flatness)?,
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
            Ok((principled(ctx, field, &p)?, maps))
        }
        MaterialDesc::PrincipledThin(p) => {
            let mut p = (**p).clone();
            let f = format!("{field}.principled_thin.base_colour");
            base_map(ctx, &f, &mut p.base_colour, loader, &mut maps)?;
            Ok((principled_thin(ctx, field, &p)?, maps))
        }
        _ => unreachable!("a principled material"),
    }
}
