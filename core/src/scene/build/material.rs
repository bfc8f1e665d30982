//! Materials of the scene file into render materials, their textures through the glTF cache.

use super::*;

/// A material and its albedo texture, if it has one (the material's albedo is then the
/// texture's scale, which the texel at a hit multiplies).
pub(super) fn material(
    ctx: &Ctx,
    field: &str,
    m: &MaterialDesc,
    gltf: &crate::scene::gltf::Cache,
    textures: &mut Vec<Texture>,
) -> Result<(Material, Option<u32>), SceneError> {
    let (f, t) = match m {
        MaterialDesc::Diffuse {
            albedo: Albedo::Texture(t),
        } => (format!("{field}.diffuse.albedo"), t),
        MaterialDesc::Plastic {
            diffuse: Albedo::Texture(t),
            ..
        } => (format!("{field}.plastic.diffuse"), t),
        _ => return Ok((material_plain(ctx, field, m)?, None)),
    };
    let scale = ctx.reflectance(&format!("{f}.scale"), t.scale)?;
    let bytes = match t.image {
        None => gltf.assets().read(&t.texture),
        Some(i) => gltf.image(&t.texture, i),
    }
    .map_err(|e| ctx.err(format!("{f}.texture"), e))?;
    let name = match t.image {
        None => t.texture.clone(),
        Some(i) => format!("{} image {i}", t.texture),
    };
    let (w, h, texels) = crate::image_io::decode_linear(&bytes)
        .map_err(|e| ctx.err(format!("{f}.texture"), format!("{name}: {e}")))?;
    if w == 0 || h == 0 {
        return Err(ctx.err(
            format!("{f}.texture"),
            format!("{name}: the image is empty"),
        ));
    }
    if let Some(k) = texels
        .iter()
        .position(|c| !c.is_finite() || c.min_element() < 0.0 || (*c * scale).max_element() > 1.0)
    {
        return Err(ctx.err(
            format!("{f}.texture"),
            format!(
                "{name}: texel ({}, {}) = {} times scale {scale} is not a reflectance in [0, 1]",
                k % w as usize,
                k / w as usize,
                texels[k]
            ),
        ));
    }
    textures.push(Texture::new(w as usize, h as usize, texels));
    // The untextured material with the scale as its colour: the texel multiplies it at hits.
    let mut plain = m.clone();
    match &mut plain {
        MaterialDesc::Diffuse { albedo }
        | MaterialDesc::Plastic {
            diffuse: albedo, ..
        } => *albedo = Albedo::Colour(scale),
        _ => unreachable!(),
    }
    Ok((
        material_plain(ctx, field, &plain)?,
        Some((textures.len() - 1) as u32),
    ))
}

fn material_plain(ctx: &Ctx, field: &str, m: &MaterialDesc) -> Result<Material, SceneError> {
    let alpha = |name: &str, r: f32| -> Result<f32, SceneError> {
        if !(0.0..=1.0).contains(&r) {
            return Err(ctx.err(
                format!("{field}.{name}"),
                format!("roughness must be in [0, 1] (got {r})"),
            ));
        }
        Ok((r * r).max(MIN_ALPHA))
    };
    Ok(match m {
        MaterialDesc::Diffuse {
            albedo: Albedo::Colour(albedo),
        } => Material::Diffuse(Diffuse {
            albedo: ctx.reflectance(&format!("{field}.diffuse.albedo"), *albedo)?,
        }),
        MaterialDesc::Diffuse {
            albedo: Albedo::Texture(_),
        }
        | MaterialDesc::Plastic {
            diffuse: Albedo::Texture(_),
            ..
        } => unreachable!("textured materials are built by `material`"),
        MaterialDesc::Mirror { reflectance } => Material::Mirror(Mirror {
            reflectance: ctx.reflectance(&format!("{field}.mirror.reflectance"), *reflectance)?,
        }),
        MaterialDesc::Dielectric { ior, tint } => {
            let f = format!("{field}.dielectric.ior");
            Material::Dielectric(Dielectric {
                ior: ctx.positive(&f, *ior, "ior")?,
                tint: ctx.reflectance(&format!("{field}.dielectric.tint"), *tint)?,
            })
        }
        MaterialDesc::ThinDielectric { ior, tint } => Material::ThinDielectric(ThinDielectric {
            ior: ctx.positive(&format!("{field}.thin_dielectric.ior"), *ior, "ior")?,
            tint: ctx.reflectance(&format!("{field}.thin_dielectric.tint"), *tint)?,
        }),
        MaterialDesc::Conductor { f0, roughness } => Material::Conductor(Conductor {
            f0: ctx.reflectance(&format!("{field}.conductor.f0"), *f0)?,
            alpha: alpha("conductor.roughness", *roughness)?,
        }),
        MaterialDesc::Plastic {
            diffuse: Albedo::Colour(diffuse),
            specular,
            ior,
            roughness,
        } => Material::Plastic(Plastic {
            diffuse: ctx.reflectance(&format!("{field}.plastic.diffuse"), *diffuse)?,
            specular: ctx.reflectance(&format!("{field}.plastic.specular"), *specular)?,
            ior: ctx.positive(&format!("{field}.plastic.ior"), *ior, "ior")?,
            alpha: alpha("plastic.roughness", *roughness)?,
        }),
        MaterialDesc::Subsurface {
            ior,
            roughness,
            sigma_a,
            sigma_s,
            g,
            medium,
            scale,
            profile,
            single_scattering,
        } => {
            let f = format!("{field}.subsurface");
            let ior = ctx.positive(&format!("{f}.ior"), *ior, "ior")?;
            let rough = alpha("subsurface.roughness", *roughness)?;
            let rough = if *roughness == 0.0 { 0.0 } else { rough };
            let (sa, ss, g) = subsurface_medium(ctx, &f, medium, *sigma_a, *sigma_s, *g, *scale)?;
            let ssp = ss * (1.0 - g);
            if (sa + ssp).min_element() <= 0.0 || !(sa + ssp).is_finite() {
                return Err(ctx.err(
                    &f,
                    "the medium must scatter or absorb in every channel (σa + σs′ > 0)",
                ));
            }
            Material::Subsurface(Box::new(crate::materials::Subsurface::new(
                ior,
                rough,
                sa,
                ss,
                g,
                *profile,
                *single_scattering,
            )))
        }
        MaterialDesc::Phong { kd, ks, exponent } => phong(ctx, field, *kd, *ks, *exponent)?,
    })
}

/// A translucent material's medium: σa, σs and g, from a measured medium's name (σs′ alone,
/// isotropic, as Jensen et al. and Mitsuba take them; `scale` scene units per millimetre) or
/// given directly.
fn subsurface_medium(
    ctx: &Ctx,
    f: &str,
    medium: &Option<String>,
    sigma_a: Option<Vec3>,
    sigma_s: Option<Vec3>,
    g: f32,
    scale: Option<f32>,
) -> Result<(Vec3, Vec3, f32), SceneError> {
    Ok(match (medium, sigma_a, sigma_s) {
        (Some(name), None, None) => {
            let (ssp, sa) = crate::materials::subsurface::measured(name).ok_or_else(|| {
                ctx.err(
                    format!("{f}.medium"),
                    format!(
                        "unknown medium `{name}` (known: {})",
                        crate::materials::subsurface::MEASURED.join(", ")
                    ),
                )
            })?;
            let mm = ctx.positive(&format!("{f}.scale"), scale.unwrap_or(1.0), "scale")?;
            (sa / mm, ssp / mm, 0.0)
        }
        (None, Some(sa), Some(ss)) => {
            if scale.is_some() {
                return Err(ctx.err(
                    format!("{f}.scale"),
                    "`scale` (scene units per millimetre) is for a named `medium`",
                ));
            }
            if !(-1.0 < g && g < 1.0) {
                return Err(ctx.err(format!("{f}.g"), format!("g must be in (−1, 1) (got {g})")));
            }
            (
                ctx.colour(&format!("{f}.sigma_a"), sa)?,
                ctx.colour(&format!("{f}.sigma_s"), ss)?,
                g,
            )
        }
        _ => {
            return Err(ctx.err(
                f,
                "give either `medium` (a measured one) or both `sigma_a` and `sigma_s`",
            ))
        }
    })
}

/// A modified-Phong material: kd + ks ≤ 1 (energy) and a finite exponent ≥ 0.
fn phong(
    ctx: &Ctx,
    field: &str,
    kd: Vec3,
    ks: Vec3,
    exponent: f32,
) -> Result<Material, SceneError> {
    let kd = ctx.reflectance(&format!("{field}.phong.kd"), kd)?;
    let ks = ctx.reflectance(&format!("{field}.phong.ks"), ks)?;
    if (kd + ks).max_element() > 1.0 {
        return Err(ctx.err(
            format!("{field}.phong"),
            "kd + ks exceeds 1 (the lobe would create energy)",
        ));
    }
    if !(exponent.is_finite() && exponent >= 0.0) {
        return Err(ctx.err(
            format!("{field}.phong.exponent"),
            format!("exponent must be ≥ 0 (got {exponent})"),
        ));
    }
    Ok(Material::Phong(Phong { kd, ks, exponent }))
}
