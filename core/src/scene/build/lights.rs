//! Lights: area lights from emissive objects, the light list's entries, emitter bounds.

use super::*;
use crate::light::Projector;

/// Area lights from emissive objects, over their primitives in BVH order.
pub(super) fn area_lights(
    bvh: &Bvh,
    objects: &mut [Object],
    emissions: &[Option<(Rgb, Option<TexSlot>)>],
    (textures, uvs): (&[Texture], &[[Vec2; 3]]),
) -> Vec<Light> {
    let mut lights = Vec::new();
    let mut per_object: Vec<Vec<u32>> = vec![Vec::new(); objects.len()];
    for (i, p) in bvh.prims.iter().enumerate() {
        per_object[p.object as usize].push(i as u32);
    }
    for (oi, e) in emissions.iter().enumerate() {
        let Some((radiance, texture)) = e else {
            continue;
        };
        let ids = &per_object[oi];
        if ids.is_empty() {
            continue;
        }
        let areas: Vec<f32> = ids
            .iter()
            .map(|&i| bvh.prims[i as usize].shape.area())
            .collect();
        let area: f32 = areas.iter().sum();
        objects[oi].light = Some(lights.len() as u32);
        let texture = texture.map(|slot| {
            let uvs: Vec<[Vec2; 3]> = ids
                .iter()
                .map(|&i| match bvh.prims[i as usize] {
                    Primitive {
                        shape: Shape::Triangle { .. },
                        uv,
                        ..
                    } if uv != crate::geometry::NO_UV => uvs[uv as usize],
                    _ => [Vec2::ZERO; 3],
                })
                .collect();
            emission_texture(&textures[slot.texture as usize], slot, uvs, &areas)
        });
        lights.push(Light::Area(AreaLight {
            radiance: *radiance,
            two_sided: objects[oi].two_sided,
            prims: ids.clone(),
            distr: Distribution1D::new(&areas),
            area,
            texture,
        }));
    }
    lights
}

/// A textured emitter's image with its mean over the surface: each triangle's texel mean
/// by an 8 × 8 stratified midpoint rule in its barycentric square, weighted by its area.
fn emission_texture(
    image: &Texture,
    slot: TexSlot,
    uvs: Vec<[Vec2; 3]>,
    areas: &[f32],
) -> std::sync::Arc<crate::light::EmissionTexture> {
    let mut t = crate::light::EmissionTexture {
        image: image.clone(),
        transform: slot.transform,
        uvs,
        mean: Rgb::ZERO,
    };
    let (mut sum, mut total) = (glam::DVec3::ZERO, 0.0f64);
    const K: usize = 8;
    for (c, &a) in t.uvs.iter().zip(areas) {
        let mut tri = glam::DVec3::ZERO;
        for i in 0..K {
            for j in 0..K {
                let u = Vec2::new((i as f32 + 0.5) / K as f32, (j as f32 + 0.5) / K as f32);
                let b = crate::math::sample_uniform_triangle(u);
                tri += t.texel(c[0] * b[0] + c[1] * b[1] + c[2] * b[2]).as_dvec3();
            }
        }
        sum += tri / (K * K) as f64 * a as f64;
        total += a as f64;
    }
    t.mean = (sum / total.max(1e-300)).as_vec3();
    std::sync::Arc::new(t)
}

/// One box around each area light's primitives, padded so that a slab test against it is
/// conservative (see `Scene::may_hit_emitter`).
pub(super) fn emitter_bounds(bvh: &Bvh, lights: &[Light]) -> Vec<(Vec3, Vec3)> {
    lights
        .iter()
        .filter_map(|l| match l {
            Light::Area(a) => Some(a.prims.iter().fold(
                (Vec3::INFINITY, Vec3::NEG_INFINITY),
                |(lo, hi), &i| {
                    let (plo, phi) = bvh.prims[i as usize].shape.bounds();
                    (lo.min(plo), hi.max(phi))
                },
            )),
            _ => None,
        })
        .map(|(lo, hi)| {
            let pad = (lo.abs().max(hi.abs()) + (hi - lo)) * 1e-4;
            (lo - pad, hi + pad)
        })
        .collect()
}

/// One light of the scene's `lights` list. Directional lights cover the scene's bounding
/// sphere (`center`, `radius`).
pub(super) fn light(
    ctx: &Ctx,
    f: &str,
    l: &LightDesc,
    to_render: &impl Fn(DVec3) -> Vec3,
    (center, radius): (Vec3, f32),
    assets: &dyn AssetSource,
) -> Result<Light, SceneError> {
    Ok(match l {
        LightDesc::Point {
            position,
            intensity,
        } => Light::Point {
            p: to_render(
                ctx.finite(&format!("{f}.point.position"), *position)?
                    .as_dvec3(),
            ),
            intensity: ctx.colour(&format!("{f}.point.intensity"), *intensity)?,
        },
        LightDesc::Spot { .. } => spot(ctx, f, l, to_render, assets)?,
        LightDesc::Projector { .. } => projector(ctx, f, l, &to_render, assets)?,
        LightDesc::Directional {
            direction,
            irradiance,
        } => Light::Directional {
            w: ctx.direction(&format!("{f}.directional.direction"), *direction)?,
            irradiance: ctx.colour(&format!("{f}.directional.irradiance"), *irradiance)?,
            center,
            radius,
        },
        LightDesc::Environment {
            radiance,
            map,
            scale,
            transform: t,
        } => environment(ctx, f, (radiance, map, scale, t), (center, radius), assets)?,
    })
}

/// An environment light: a constant radiance or an image, turned by a rotation only.
fn environment(
    ctx: &Ctx,
    f: &str,
    (radiance, map, scale, t): (
        &Option<Vec3>,
        &Option<String>,
        &Vec3,
        &Option<TransformDesc>,
    ),
    (center, radius): (Vec3, f32),
    assets: &dyn AssetSource,
) -> Result<Light, SceneError> {
    let f = format!("{f}.environment");
    let scale = ctx.colour(&format!("{f}.scale"), *scale)?;
    let m = Mat3::from_mat4(transform(ctx, &format!("{f}.transform"), t)?);
    // Only a rotation turns a sky: its columns must be orthonormal and right-handed.
    let err = (m.transpose() * m - Mat3::IDENTITY)
        .to_cols_array()
        .iter()
        .fold(0.0f32, |a, x| a.max(x.abs()));
    if err > 1e-3 || m.determinant() < 0.0 {
        return Err(ctx.err(
            format!("{f}.transform"),
            "an environment can only be rotated (no scale, shear or mirror)",
        ));
    }
    let env = match (radiance, map) {
        (Some(r), None) => EnvMap::constant(ctx.colour(&format!("{f}.radiance"), *r)? * scale),
        (None, Some(file)) => {
            let field = format!("{f}.map");
            let bytes = assets.read(file).map_err(|e| ctx.err(&field, e))?;
            let (w, h, texels) = crate::image_io::decode_linear(&bytes)
                .map_err(|e| ctx.err(&field, format!("{file}: {e}")))?;
            if let Some(k) = texels
                .iter()
                .position(|t| !t.is_finite() || t.min_element() < 0.0)
            {
                return Err(ctx.err(
                    &field,
                    format!(
                        "{file}: texel ({}, {}) is {} (must be finite and ≥ 0)",
                        k % w as usize,
                        k / w as usize,
                        texels[k]
                    ),
                ));
            }
            if w == 0 || h == 0 {
                return Err(ctx.err(&field, format!("{file}: the image is empty")));
            }
            EnvMap::image(w as usize, h as usize, texels, scale, m)
        }
        _ => {
            return Err(ctx.err(
                &f,
                "give exactly one of `radiance` (constant) and `map` (an image file)",
            ))
        }
    };
    Ok(Light::Environment {
        map: std::sync::Arc::new(env),
        center,
        radius,
    })
}

/// A spot light; with an image, the textured pinhole (`Projector` with `Profile::Spot`).
fn spot(
    ctx: &Ctx,
    f: &str,
    l: &LightDesc,
    to_render: &impl Fn(DVec3) -> Vec3,
    assets: &dyn AssetSource,
) -> Result<Light, SceneError> {
    let LightDesc::Spot {
        position,
        target,
        intensity,
        cone_deg,
        falloff_start_deg,
        falloff,
        image,
        raw,
        up,
    } = l
    else {
        unreachable!("the caller matched a spot")
    };
    let p = ctx.finite(&format!("{f}.spot.position"), *position)?;
    let t = ctx.finite(&format!("{f}.spot.target"), *target)?;
    let dir = ctx.direction(&format!("{f}.spot.target"), t - p)?;
    let p = to_render(p.as_dvec3());
    if !(*cone_deg > 0.0 && *cone_deg <= 180.0) {
        return Err(ctx.err(
            format!("{f}.spot.cone_deg"),
            format!("cone half-angle must be in (0, 180] (got {cone_deg})"),
        ));
    }
    if !(*falloff_start_deg >= 0.0 && falloff_start_deg <= cone_deg) {
        return Err(ctx.err(
            format!("{f}.spot.falloff_start_deg"),
            "falloff start must be in [0, cone_deg]",
        ));
    }
    let intensity = ctx.colour(&format!("{f}.spot.intensity"), *intensity)?;
    let (cos_total, cos_falloff_start) = (
        cone_deg.to_radians().cos(),
        falloff_start_deg.to_radians().cos(),
    );
    let profile = crate::light::Profile::Spot {
        cos_total,
        cos_falloff_start,
        falloff: *falloff,
    };
    Ok(match image {
        Some(file) => {
            let f = format!("{f}.spot");
            let frame = image_frame(ctx, &format!("{f}.up"), dir, *up)?;
            if *cone_deg >= 90.0 {
                return Err(ctx.err(
                    format!("{f}.cone_deg"),
                    "a spot with an image needs a cone narrower than 90°",
                ));
            }
            let tan = cone_deg.to_radians().tan();
            let (w, h, texels) = image_texels(ctx, &format!("{f}.image"), file, *raw, assets)?;
            let spot = Projector::new(p, frame, (tan, tan), intensity)
                .with_image(w, h, texels)
                .with_profile(profile);
            Light::Projector(Box::new(spot))
        }
        None => Light::Spot {
            p,
            frame: Frame::from_z(dir),
            intensity,
            cos_total,
            cos_falloff_start,
            falloff: *falloff,
        },
    })
}

/// A projector, its image decoded and checked.
fn projector(
    ctx: &Ctx,
    f: &str,
    l: &LightDesc,
    to_render: &impl Fn(DVec3) -> Vec3,
    assets: &dyn AssetSource,
) -> Result<Light, SceneError> {
    let LightDesc::Projector {
        position,
        target,
        up,
        fov_deg,
        image,
        raw,
        scale,
    } = l
    else {
        unreachable!("the caller matched a projector")
    };
    let f = format!("{f}.projector");
    let p = ctx.finite(&format!("{f}.position"), *position)?;
    let t = ctx.finite(&format!("{f}.target"), *target)?;
    let forward = ctx.direction(&format!("{f}.target"), t - p)?;
    let frame = image_frame(ctx, &format!("{f}.up"), forward, *up)?;
    if !(*fov_deg > 0.0 && *fov_deg < 180.0) {
        return Err(ctx.err(
            format!("{f}.fov_deg"),
            format!("the field of view must be in (0, 180) degrees (got {fov_deg})"),
        ));
    }
    let scale = ctx.colour(&format!("{f}.scale"), *scale)?;
    let tan_x = (fov_deg.to_radians() * 0.5).tan();
    let light = |aspect: f32| {
        Projector::new(
            to_render(p.as_dvec3()),
            frame,
            (tan_x, tan_x / aspect),
            scale,
        )
    };
    let Some(file) = image else {
        return Ok(Light::Projector(Box::new(light(1.0))));
    };
    let (w, h, texels) = image_texels(ctx, &format!("{f}.image"), file, *raw, assets)?;
    Ok(Light::Projector(Box::new(
        light(w as f32 / h as f32).with_image(w, h, texels),
    )))
}

/// An image's frame: z along `forward`, x toward its right, y toward its top (`up`).
fn image_frame(ctx: &Ctx, field: &str, forward: Vec3, up: Vec3) -> Result<Frame, SceneError> {
    let right = forward
        .cross(up)
        .try_normalize()
        .ok_or_else(|| ctx.err(field, "`up` is parallel to the light's axis"))?;
    Ok(Frame {
        x: right,
        y: right.cross(forward),
        z: forward,
    })
}

/// A light's image as linear texels (sRGB-decoded unless `raw`), checked finite and ≥ 0.
fn image_texels(
    ctx: &Ctx,
    field: &str,
    file: &str,
    raw: bool,
    assets: &dyn AssetSource,
) -> Result<(usize, usize, Vec<Rgb>), SceneError> {
    let bytes = assets.read(file).map_err(|e| ctx.err(field, e))?;
    let (w, h, texels, _) = crate::image_io::decode(&bytes, !raw)
        .map_err(|e| ctx.err(field, format!("{file}: {e}")))?;
    if texels
        .iter()
        .any(|c| !c.is_finite() || c.min_element() < 0.0)
    {
        return Err(ctx.err(field, format!("{file}: texels must be finite and ≥ 0")));
    }
    Ok((w as usize, h as usize, texels))
}
