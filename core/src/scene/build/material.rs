//! Materials of the scene file into render materials, their textures through the glTF cache.

use super::layered::{principled_any, rough_plastic, smooth_plastic};
use super::*;
use crate::scene::NormalMap;

/// How a texture's texels are read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Texels {
    /// sRGB colour that must stay a reflectance (≤ 1 times its scale).
    Reflectance,
    /// sRGB colour, any non-negative value (emission).
    Colour,
    /// Stored values in [0, 1], not sRGB-decoded (normal and metallic-roughness maps).
    Data,
    /// The alpha channel, in all three components.
    Alpha,
    /// The Rec. 709 luminance of the sRGB-decoded colour, in all three components.
    Luminance,
    /// As `Luminance`, any non-negative value (an index of refraction).
    Scalar,
}

/// The scene's images, each decoded once per way it is read.
pub(super) struct TextureLoader<'a> {
    pub gltf: &'a crate::scene::gltf::Cache<'a>,
    pub textures: Vec<Texture>,
    /// What was decoded, keyed by everything that makes its texels: source and reading.
    loaded: HashMap<(String, Texels), u32>,
}

impl<'a> TextureLoader<'a> {
    pub fn new(gltf: &'a crate::scene::gltf::Cache<'a>) -> Self {
        TextureLoader {
            gltf,
            textures: Vec::new(),
            loaded: HashMap::new(),
        }
    }

    /// The slot of texture `t` read as `texels` (`f` names the field in errors).
    pub fn load(
        &mut self,
        ctx: &Ctx,
        f: &str,
        t: &TextureRef,
        texels: Texels,
    ) -> Result<TexSlot, SceneError> {
        if let Some(m) = t.transform {
            if !m.iter().flatten().all(|x| x.is_finite()) {
                return Err(ctx.err(format!("{f}.transform"), "the transform is not finite"));
            }
        }
        let key = (
            format!(
                "{:?}",
                (&t.texture, t.image, t.checkerboard, t.raw, t.filter, t.wrap)
            ),
            texels,
        );
        if let Some(&k) = self.loaded.get(&key) {
            return Ok(TexSlot {
                texture: k,
                transform: t.transform,
            });
        }
        // A checkerboard is its own nearest-neighbour 2 × 2 texture.
        let texture = match t.checkerboard {
            Some(c) => checkerboard(ctx, f, t, c, texels)?,
            None => self
                .decode(ctx, f, t, texels)?
                .with_sampling(t.filter, t.wrap),
        };
        self.textures.push(texture);
        let k = (self.textures.len() - 1) as u32;
        self.loaded.insert(key, k);
        Ok(TexSlot {
            texture: k,
            transform: t.transform,
        })
    }

    /// The image file of `t`, decoded and checked as `texels` says.
    fn decode(
        &mut self,
        ctx: &Ctx,
        f: &str,
        t: &TextureRef,
        texels: Texels,
    ) -> Result<Texture, SceneError> {
        if t.texture.is_empty() {
            return Err(ctx.err(
                format!("{f}.texture"),
                "give an image file (`texture`) or a `checkerboard`",
            ));
        }
        let bytes = match t.image {
            None => self.gltf.assets().read(&t.texture),
            Some(i) => self.gltf.image(&t.texture, i),
        }
        .map_err(|e| ctx.err(format!("{f}.texture"), e))?;
        let name = match t.image {
            None => t.texture.clone(),
            Some(i) => format!("{} image {i}", t.texture),
        };
        let srgb = !t.raw
            && matches!(
                texels,
                Texels::Reflectance | Texels::Colour | Texels::Luminance | Texels::Scalar
            );
        let (w, h, rgb, alpha) = crate::image_io::decode(&bytes, srgb)
            .map_err(|e| ctx.err(format!("{f}.texture"), format!("{name}: {e}")))?;
        if w == 0 || h == 0 {
            return Err(ctx.err(
                format!("{f}.texture"),
                format!("{name}: the image is empty"),
            ));
        }
        let texels_of = match texels {
            Texels::Alpha => alpha.iter().map(|&a| Rgb::splat(a)).collect(),
            Texels::Luminance | Texels::Scalar => rgb
                .iter()
                .map(|c| Rgb::splat(crate::math::luminance(*c)))
                .collect(),
            _ => rgb,
        };
        let scale = t.scale;
        let bad = |c: &Rgb| {
            !c.is_finite()
                || c.min_element() < 0.0
                || match texels {
                    Texels::Reflectance => (*c * scale).max_element() > 1.0,
                    Texels::Colour | Texels::Scalar => false,
                    Texels::Data | Texels::Alpha | Texels::Luminance => c.max_element() > 1.0,
                }
        };
        if let Some(k) = texels_of.iter().position(bad) {
            let what = match texels {
                Texels::Reflectance => {
                    format!("times scale {scale} is not a reflectance in [0, 1]")
                }
                Texels::Colour | Texels::Scalar => {
                    "is not a finite non-negative colour".to_string()
                }
                Texels::Data | Texels::Alpha | Texels::Luminance => "is not in [0, 1]".to_string(),
            };
            return Err(ctx.err(
                format!("{f}.texture"),
                format!(
                    "{name}: texel ({}, {}) = {} {what}",
                    k % w as usize,
                    k / w as usize,
                    texels_of[k]
                ),
            ));
        }
        Ok(Texture::new(w as usize, h as usize, texels_of))
    }
}

/// Mitsuba's checkerboard of two colours, checked as `texels` says (a reflectance's
/// colours, times the scale, within [0, 1]).
fn checkerboard(
    ctx: &Ctx,
    f: &str,
    t: &TextureRef,
    c: [Vec3; 2],
    texels: Texels,
) -> Result<Texture, SceneError> {
    if !t.texture.is_empty() || t.image.is_some() {
        return Err(ctx.err(
            format!("{f}.checkerboard"),
            "a checkerboard names no image file",
        ));
    }
    for (i, colour) in c.iter().enumerate() {
        let field = format!("{f}.checkerboard[{i}]");
        match texels {
            Texels::Reflectance => {
                ctx.reflectance(&field, *colour * t.scale)?;
            }
            _ => {
                ctx.colour(&field, *colour)?;
            }
        }
    }
    Ok(Texture::checkerboard(c[0], c[1]))
}

/// A material and the textures it reads at hits (a textured colour's scale becomes the
/// material's colour, which the texel multiplies).
pub(super) fn material(
    ctx: &Ctx,
    field: &str,
    m: &MaterialDesc,
    loader: &mut TextureLoader,
) -> Result<(Material, MaterialMaps), SceneError> {
    let mut maps = MaterialMaps::default();
    let mut plain = m.clone();
    match &mut plain {
        MaterialDesc::Diffuse { albedo } => base_map(
            ctx,
            &format!("{field}.diffuse.albedo"),
            albedo,
            loader,
            &mut maps,
        )?,
        MaterialDesc::Plastic {
            diffuse: albedo, ..
        } => base_map(
            ctx,
            &format!("{field}.plastic.diffuse"),
            albedo,
            loader,
            &mut maps,
        )?,
        MaterialDesc::SmoothPlastic {
            diffuse: albedo, ..
        } => base_map(
            ctx,
            &format!("{field}.smooth_plastic.diffuse"),
            albedo,
            loader,
            &mut maps,
        )?,
        MaterialDesc::RoughPlastic {
            diffuse: albedo, ..
        } => base_map(
            ctx,
            &format!("{field}.rough_plastic.diffuse"),
            albedo,
            loader,
            &mut maps,
        )?,
        MaterialDesc::Pbr(p) => return pbr(ctx, field, p, loader),
        MaterialDesc::Principled(_) | MaterialDesc::PrincipledThin(_) => {
            return principled_any(ctx, field, m, loader);
        }
        MaterialDesc::Cutout(c) => {
            let f = format!("{field}.cutout");
            let (m, mut maps) = material(ctx, &format!("{f}.material"), &c.material, loader)?;
            maps.cutout = Some(cutout(ctx, &format!("{f}.alpha"), &c.alpha, loader)?);
            return Ok((m, maps));
        }
        MaterialDesc::NormalMapped(n) => {
            let f = format!("{field}.normal_mapped");
            let slot = loader.load(
                ctx,
                &format!("{f}.normal_map"),
                &n.normal_map,
                Texels::Colour,
            )?;
            let map = NormalMap::Tangent {
                slot,
                scale: 1.0,
                gltf: false,
            };
            return mapped(ctx, &f, &n.material, map, loader);
        }
        MaterialDesc::Textured(t) => return super::textured::textured(ctx, field, t, loader),
        MaterialDesc::Blend(b) => return blend(ctx, field, b, loader),
        MaterialDesc::BumpMapped(b) => {
            let f = format!("{field}.bump_mapped");
            let slot = loader.load(ctx, &format!("{f}.height"), &b.height, Texels::Luminance)?;
            let scale = ctx.finite(&format!("{f}.scale"), Vec3::splat(b.scale))?.x;
            return mapped(
                ctx,
                &f,
                &b.material,
                NormalMap::Bump { slot, scale },
                loader,
            );
        }
        _ => {}
    }
    Ok((material_plain(ctx, field, &plain)?, maps))
}

/// Two materials mixed by a weight or a weight texture.
fn blend(
    ctx: &Ctx,
    field: &str,
    b: &crate::scene::format::BlendDesc,
    loader: &mut TextureLoader,
) -> Result<(Material, MaterialMaps), SceneError> {
    use crate::scene::format::Weight;
    let f = format!("{field}.blend");
    let mut built = Vec::new();
    for (i, m) in b.materials.iter().enumerate() {
        let fi = format!("{f}.materials[{i}]");
        let (m, maps) = material(ctx, &fi, m, loader)?;
        if maps.normal.is_some() || maps.cutout.is_some() {
            return Err(ctx.err(fi, "a blended material cannot carry its own normal map, bump map or cutout (put them around the blend)"));
        }
        if matches!(m, Material::Subsurface(_)) {
            return Err(ctx.err(fi, "a translucent (subsurface) material cannot be blended"));
        }
        built.push((m, maps));
    }
    let [(m0, maps0), (m1, maps1)]: [_; 2] = built.try_into().expect("two materials");
    let (weight, weight_map) = match &b.weight {
        Weight::Value(w) => (unit_interval(ctx, format!("{f}.weight"), *w)?, None),
        Weight::Texture(t) => (
            0.5,
            Some(loader.load(ctx, &format!("{f}.weight"), t, Texels::Luminance)?),
        ),
    };
    let reads = |m: &MaterialMaps| {
        m.base.is_some()
            || m.metallic_roughness.is_some()
            || m.alpha.is_some()
            || m.specular.is_some()
            || !m.params.is_empty()
            || m.blend.is_some()
    };
    let mut maps = MaterialMaps::default();
    if weight_map.is_some() || reads(&maps0) || reads(&maps1) {
        maps.blend = Some(Box::new(crate::scene::BlendMaps {
            weight: weight_map,
            materials: [maps0, maps1],
        }));
    }
    let blend = crate::materials::Blend {
        weight,
        materials: [m0, m1],
    };
    Ok((Material::Blend(Box::new(blend)), maps))
}

/// The material inside a normal- or bump-mapped one, with `map` as its shading normal.
fn mapped(
    ctx: &Ctx,
    f: &str,
    inner: &MaterialDesc,
    map: NormalMap,
    loader: &mut TextureLoader,
) -> Result<(Material, MaterialMaps), SceneError> {
    let (m, mut maps) = material(ctx, &format!("{f}.material"), inner, loader)?;
    if maps.normal.is_some() {
        return Err(ctx.err(
            format!("{f}.material"),
            "the material already has a normal map",
        ));
    }
    maps.normal = Some(map);
    Ok((m, maps))
}

/// A textured colour's texture into `maps.base`, leaving its scale as the colour.
pub(super) fn base_map(
    ctx: &Ctx,
    f: &str,
    albedo: &mut Albedo,
    loader: &mut TextureLoader,
    maps: &mut MaterialMaps,
) -> Result<(), SceneError> {
    if let Albedo::Texture(t) = albedo {
        let scale = ctx.reflectance(&format!("{f}.scale"), t.scale)?;
        maps.base = Some(loader.load(ctx, f, t, Texels::Reflectance)?);
        *albedo = Albedo::Colour(scale);
    }
    Ok(())
}

/// Alpha coverage: its factor, its texture read as `channel` says, its cutoff.
fn cutout(
    ctx: &Ctx,
    f: &str,
    a: &AlphaDesc,
    loader: &mut TextureLoader,
) -> Result<Cutout, SceneError> {
    let unit = |name: &str, x: f32| unit_interval(ctx, format!("{f}.{name}"), x);
    let texels = match a.channel {
        AlphaChannel::Alpha => Texels::Alpha,
        AlphaChannel::Luminance => Texels::Luminance,
    };
    let texture = match &a.texture {
        Some(t) => Some(loader.load(ctx, f, t, texels)?),
        None => None,
    };
    Ok(Cutout {
        factor: unit("factor", a.factor)?,
        texture,
        cutoff: unit("cutoff", a.cutoff)?,
    })
}

/// glTF's metallic-roughness material and its maps.
fn pbr(
    ctx: &Ctx,
    field: &str,
    m: &PbrDesc,
    loader: &mut TextureLoader,
) -> Result<(Material, MaterialMaps), SceneError> {
    let PbrDesc {
        base_colour,
        metallic,
        roughness,
        metallic_roughness,
        normal_map,
        normal_scale,
        ior,
        specular,
        specular_colour,
        clearcoat,
        clearcoat_roughness,
        alpha,
    } = m;
    let f = format!("{field}.pbr");
    let unit = |name: &str, x: f32| unit_interval(ctx, format!("{f}.{name}"), x);
    let mut maps = MaterialMaps::default();
    let mut base = base_colour.clone();
    base_map(
        ctx,
        &format!("{f}.base_colour"),
        &mut base,
        loader,
        &mut maps,
    )?;
    let Albedo::Colour(base) = base else {
        unreachable!("base_map leaves a colour")
    };
    let (metallic, roughness) = (unit("metallic", *metallic)?, unit("roughness", *roughness)?);
    if let Some(t) = metallic_roughness {
        let slot = loader.load(ctx, &format!("{f}.metallic_roughness"), t, Texels::Data)?;
        maps.metallic_roughness = Some((slot, metallic, roughness));
    }
    if let Some(t) = normal_map {
        let s = ctx.finite(&format!("{f}.normal_scale"), Vec3::splat(*normal_scale))?;
        let slot = loader.load(ctx, &format!("{f}.normal_map"), t, Texels::Data)?;
        maps.normal = Some(NormalMap::Tangent {
            slot,
            scale: s.x,
            gltf: true,
        });
    }
    if let Some(a) = alpha {
        maps.cutout = Some(cutout(ctx, &format!("{f}.alpha"), a, loader)?);
    }
    let ior = ctx.positive(&format!("{f}.ior"), *ior, "ior")?;
    let colour = ctx.reflectance(&format!("{f}.specular_colour"), *specular_colour)?;
    let r0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
    let rough_alpha = |r: f32| (r * r).max(MIN_ALPHA);
    Ok((
        Material::Pbr(Pbr {
            base: ctx.reflectance(&format!("{f}.base_colour"), base)?,
            metallic,
            alpha: rough_alpha(roughness),
            f0: (colour * r0).min(Rgb::ONE),
            specular: unit("specular", *specular)?,
            clearcoat: unit("clearcoat", *clearcoat)?,
            clearcoat_alpha: rough_alpha(unit("clearcoat_roughness", *clearcoat_roughness)?),
        }),
        maps,
    ))
}

/// `x` if it is in [0, 1] (`f` names the field in errors).
pub(super) fn unit_interval(ctx: &Ctx, f: String, x: f32) -> Result<f32, SceneError> {
    if !(0.0..=1.0).contains(&x) {
        return Err(ctx.err(f, format!("must be in [0, 1] (got {x})")));
    }
    Ok(x)
}

/// GGX α of a perceptual roughness in [0, 1] (`f` names the field in errors).
pub(super) fn ggx_alpha(ctx: &Ctx, f: String, r: f32) -> Result<f32, SceneError> {
    if !(0.0..=1.0).contains(&r) {
        return Err(ctx.err(f, format!("roughness must be in [0, 1] (got {r})")));
    }
    Ok((r * r).max(MIN_ALPHA))
}

fn material_plain(ctx: &Ctx, field: &str, m: &MaterialDesc) -> Result<Material, SceneError> {
    let alpha = |name: &str, r: f32| ggx_alpha(ctx, format!("{field}.{name}"), r);
    Ok(match m {
        MaterialDesc::Diffuse {
            albedo: Albedo::Colour(albedo),
        } => Material::Diffuse(Diffuse {
            albedo: ctx.reflectance(&format!("{field}.diffuse.albedo"), *albedo)?,
        }),
        MaterialDesc::Mirror {
            reflectance,
            eta,
            k,
        } => Material::Mirror(Mirror {
            reflectance: ctx.reflectance(&format!("{field}.mirror.reflectance"), *reflectance)?,
            eta_k: complex_ior(ctx, &format!("{field}.mirror"), *eta, *k)?,
        }),
        MaterialDesc::Dielectric { .. } | MaterialDesc::ThinDielectric { .. } => {
            dielectric(ctx, field, m)?
        }
        MaterialDesc::RoughDielectric {
            ior,
            roughness,
            roughness_v,
            tint,
            reflect_tint,
            distribution,
        } => {
            let f = format!("{field}.rough_dielectric");
            Material::RoughDielectric(RoughDielectric {
                ior: ctx.positive(&format!("{f}.ior"), *ior, "ior")?,
                alpha: alpha("rough_dielectric.roughness", *roughness)?,
                alpha_v: alpha(
                    "rough_dielectric.roughness_v",
                    roughness_v.unwrap_or(*roughness),
                )?,
                transmit_tint: ctx.reflectance(&format!("{f}.tint"), *tint)?,
                reflect_tint: ctx.reflectance(&format!("{f}.reflect_tint"), *reflect_tint)?,
                distribution: *distribution,
            })
        }
        MaterialDesc::Conductor {
            f0,
            roughness,
            roughness_v,
            eta,
            k,
            distribution,
        } => Material::Conductor(Conductor {
            f0: ctx.reflectance(&format!("{field}.conductor.f0"), *f0)?,
            alpha: alpha("conductor.roughness", *roughness)?,
            alpha_v: alpha("conductor.roughness_v", roughness_v.unwrap_or(*roughness))?,
            eta_k: complex_ior(ctx, &format!("{field}.conductor"), *eta, *k)?,
            distribution: *distribution,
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
        MaterialDesc::SmoothPlastic {
            diffuse: Albedo::Colour(diffuse),
            specular,
            ior,
            nonlinear,
        } => smooth_plastic(ctx, field, (*diffuse, *specular, *ior, *nonlinear))?,
        MaterialDesc::RoughPlastic {
            diffuse: Albedo::Colour(diffuse),
            specular,
            ior,
            roughness,
            nonlinear,
            distribution,
        } => rough_plastic(
            ctx,
            field,
            (*diffuse, *specular, *ior, *roughness, *nonlinear),
            *distribution,
        )?,
        MaterialDesc::Subsurface { .. } => subsurface(ctx, field, m)?,
        MaterialDesc::Phong { kd, ks, exponent } => phong(ctx, field, *kd, *ks, *exponent)?,
        // Textured colours and the wrappers (pbr, cutout, maps, textured, blend).
        _ => unreachable!("textured materials are built by `material`"),
    })
}

/// A smooth or thin dielectric: its index, transmission tint and reflection tint (`tint`
/// unless given).
fn dielectric(ctx: &Ctx, field: &str, m: &MaterialDesc) -> Result<Material, SceneError> {
    let (thin, ior, tint, reflect_tint) = match m {
        MaterialDesc::Dielectric {
            ior,
            tint,
            reflect_tint,
        } => (false, ior, tint, reflect_tint),
        MaterialDesc::ThinDielectric {
            ior,
            tint,
            reflect_tint,
        } => (true, ior, tint, reflect_tint),
        _ => unreachable!("the caller matched a dielectric"),
    };
    let f = format!(
        "{field}.{}",
        if thin {
            "thin_dielectric"
        } else {
            "dielectric"
        }
    );
    let ior = ctx.positive(&format!("{f}.ior"), *ior, "ior")?;
    let reflect_tint = reflect_tint.unwrap_or(*tint);
    let tint = ctx.reflectance(&format!("{f}.tint"), *tint)?;
    let reflect_tint = ctx.reflectance(&format!("{f}.reflect_tint"), reflect_tint)?;
    Ok(if thin {
        Material::ThinDielectric(ThinDielectric {
            ior,
            tint,
            reflect_tint,
        })
    } else {
        Material::Dielectric(Dielectric {
            ior,
            tint,
            reflect_tint,
        })
    })
}

/// A conductor's complex index: both parts or neither, finite and ≥ 0.
fn complex_ior(
    ctx: &Ctx,
    f: &str,
    eta: Option<Vec3>,
    k: Option<Vec3>,
) -> Result<Option<(Rgb, Rgb)>, SceneError> {
    match (eta, k) {
        (None, None) => Ok(None),
        (Some(eta), Some(k)) => Ok(Some((
            ctx.colour(&format!("{f}.eta"), eta)?,
            ctx.colour(&format!("{f}.k"), k)?,
        ))),
        _ => Err(ctx.err(f, "give both `eta` and `k` (the complex index), or neither")),
    }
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

/// The translucent material: its boundary, its medium (given or measured) and its profile.
fn subsurface(ctx: &Ctx, field: &str, m: &MaterialDesc) -> Result<Material, SceneError> {
    let MaterialDesc::Subsurface {
        ior,
        roughness,
        sigma_a,
        sigma_s,
        g,
        medium,
        scale,
        profile,
        single_scattering,
    } = m
    else {
        unreachable!("called for subsurface materials")
    };
    let alpha = |name: &str, r: f32| ggx_alpha(ctx, format!("{field}.{name}"), r);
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
    Ok(Material::Subsurface(Box::new(
        crate::materials::Subsurface::new(ior, rough, sa, ss, g, *profile, *single_scattering),
    )))
}
