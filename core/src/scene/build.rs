//! Validation of a parsed [`SceneDesc`] into the render-ready [`Scene`]: every error names
//! the file and the field. Positions are converted to render space (relative to the eye, in
//! f64 first) here and nowhere else.

use super::format::*;
use super::{AssetSource, Object, Scene, SceneError};
use crate::accel::Bvh;
use crate::camera::Camera;
use crate::envmap::EnvMap;
use crate::geometry::{Primitive, Shape};
use crate::light::{AreaLight, Light};
use crate::materials::{
    Conductor, Dielectric, Diffuse, Material, Mirror, Phong, Plastic, ThinDielectric, MIN_ALPHA,
};
use crate::math::{Distribution1D, Frame};
use crate::texture::Texture;
use crate::Rgb;
use glam::{DVec3, Mat3, Mat4, Vec2, Vec3, Vec4};
use std::collections::BTreeMap;

pub(super) struct Ctx<'a> {
    pub(super) file: &'a str,
}

impl Ctx<'_> {
    fn err(&self, field: impl Into<String>, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.file.to_string(),
            line: None,
            column: None,
            field: field.into(),
            message: message.into(),
        }
    }
    fn finite(&self, field: &str, v: Vec3) -> Result<Vec3, SceneError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, format!("vector {v} is not finite")))
        }
    }
    fn colour(&self, field: &str, v: Vec3) -> Result<Vec3, SceneError> {
        self.finite(field, v)?;
        if v.min_element() < 0.0 {
            return Err(self.err(field, format!("colour {v} has a negative component")));
        }
        Ok(v)
    }
    fn reflectance(&self, field: &str, v: Vec3) -> Result<Vec3, SceneError> {
        self.colour(field, v)?;
        if v.max_element() > 1.0 {
            return Err(self.err(
                field,
                format!("reflectance {v} exceeds 1 (the surface would create energy)"),
            ));
        }
        Ok(v)
    }
    fn positive(&self, field: &str, x: f32, what: &str) -> Result<f32, SceneError> {
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(
                field,
                format!("{what} must be a finite number > 0 (got {x})"),
            ))
        }
    }
    fn direction(&self, field: &str, v: Vec3) -> Result<Vec3, SceneError> {
        self.finite(field, v)?;
        let n = v.normalize_or_zero();
        if n == Vec3::ZERO || !n.is_finite() {
            return Err(self.err(field, "direction must be a non-zero vector"));
        }
        Ok(n)
    }
}

/// Largest coordinate accepted; beyond it f32 products overflow.
const MAX_COORD: f32 = 1e18;
/// Most triangles a tessellated disk may have.
const MAX_SEGMENTS: u32 = 1 << 16;

/// A material and its albedo texture, if it has one (the material's albedo is then the
/// texture's scale, which the texel at a hit multiplies).
fn material(
    ctx: &Ctx,
    field: &str,
    m: &MaterialDesc,
    gltf: &super::gltf::Cache,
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
            // Measured media are given by σs′ alone: isotropic (g = 0, σs = σs′), as Jensen
            // et al. and Mitsuba take them.
            let (sa, ss, g) = match (medium, sigma_a, sigma_s) {
                (Some(name), None, None) => {
                    let (ssp, sa) =
                        crate::materials::subsurface::measured(name).ok_or_else(|| {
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
                    if !(-1.0 < *g && *g < 1.0) {
                        return Err(
                            ctx.err(format!("{f}.g"), format!("g must be in (−1, 1) (got {g})"))
                        );
                    }
                    (
                        ctx.colour(&format!("{f}.sigma_a"), *sa)?,
                        ctx.colour(&format!("{f}.sigma_s"), *ss)?,
                        *g,
                    )
                }
                _ => {
                    return Err(ctx.err(
                        &f,
                        "give either `medium` (a measured one) or both `sigma_a` and `sigma_s`",
                    ))
                }
            };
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
        MaterialDesc::Phong { kd, ks, exponent } => {
            let kd = ctx.reflectance(&format!("{field}.phong.kd"), *kd)?;
            let ks = ctx.reflectance(&format!("{field}.phong.ks"), *ks)?;
            if (kd + ks).max_element() > 1.0 {
                return Err(ctx.err(
                    format!("{field}.phong"),
                    "kd + ks exceeds 1 (the lobe would create energy)",
                ));
            }
            if !(exponent.is_finite() && *exponent >= 0.0) {
                return Err(ctx.err(
                    format!("{field}.phong.exponent"),
                    format!("exponent must be ≥ 0 (got {exponent})"),
                ));
            }
            Material::Phong(Phong {
                kd,
                ks,
                exponent: *exponent,
            })
        }
    })
}

pub(super) fn transform(
    ctx: &Ctx,
    field: &str,
    t: &Option<TransformDesc>,
) -> Result<Mat4, SceneError> {
    let Some(t) = t else {
        return Ok(Mat4::IDENTITY);
    };
    let m = if let Some(rows) = t.matrix {
        if t.scale.is_some() || t.rotate.is_some() || t.translate.is_some() {
            return Err(ctx.err(
                field,
                "give either `matrix` or scale/rotate/translate, not both",
            ));
        }
        let m = Mat4::from_cols(
            Vec4::from(rows[0]),
            Vec4::from(rows[1]),
            Vec4::from(rows[2]),
            Vec4::from(rows[3]),
        )
        .transpose();
        if m.row(3) != Vec4::new(0.0, 0.0, 0.0, 1.0) {
            return Err(ctx.err(
                format!("{field}.matrix"),
                "the last row must be [0, 0, 0, 1] (no projective transforms)",
            ));
        }
        m
    } else {
        let s = ctx.finite(&format!("{field}.scale"), t.scale.unwrap_or(Vec3::ONE))?;
        let r = match &t.rotate {
            Some(r) => {
                let axis = ctx.direction(&format!("{field}.rotate.axis"), r.axis)?;
                if !r.angle_deg.is_finite() {
                    return Err(ctx.err(format!("{field}.rotate.angle_deg"), "angle is not finite"));
                }
                glam::Quat::from_axis_angle(axis, r.angle_deg.to_radians())
            }
            None => glam::Quat::IDENTITY,
        };
        let tr = ctx.finite(
            &format!("{field}.translate"),
            t.translate.unwrap_or(Vec3::ZERO),
        )?;
        Mat4::from_scale_rotation_translation(s, r, tr)
    };
    if !m.is_finite() || m.determinant().abs() < 1e-30 || !m.determinant().is_finite() {
        return Err(ctx.err(field, "transform is singular or not finite"));
    }
    Ok(m)
}

/// A quad's two triangles, its corners at texture coordinates (0, 0), (1, 0), (1, 1), (0, 1).
fn quad(c: [Vec3; 4]) -> Vec<Tri> {
    let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    vec![
        ([c[0], c[1], c[2]], None, Some([uv[0], uv[1], uv[2]])),
        ([c[0], c[2], c[3]], None, Some([uv[0], uv[2], uv[3]])),
    ]
}

/// Triangles (with optional vertex normals) of a shape in object space; spheres are separate.
/// A mesh's flat arrays: positions (xyz), normals (xyz or empty), texture coordinates (uv or
/// empty), triangle indices.
type MeshArrays<'a> = (&'a [f32], &'a [f32], &'a [f32], &'a [u32]);
/// The same arrays, owned.
pub(crate) type OwnedMesh = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<u32>);

/// A triangle's vertices, vertex normals and texture coordinates.
type Tri = ([Vec3; 3], Option<[Vec3; 3]>, Option<[Vec2; 3]>);

fn load_mesh(
    ctx: &Ctx,
    field: &str,
    file: &str,
    smooth: bool,
    assets: &dyn AssetSource,
) -> Result<Vec<Tri>, SceneError> {
    let bytes = assets
        .read(file)
        .map_err(|e| ctx.err(format!("{field}.file"), e))?;
    if file.to_ascii_lowercase().ends_with(".ply") {
        let m = super::ply::parse(&bytes).map_err(|e| {
            ctx.err(
                format!("{field}.file"),
                format!("{file}: not a valid PLY mesh: {e}"),
            )
        })?;
        let positions: Vec<f32> = m.positions.iter().flat_map(|v| v.to_array()).collect();
        let normals: Vec<f32> = m
            .normals
            .iter()
            .flatten()
            .flat_map(|v| v.to_array())
            .collect();
        let uvs: Vec<f32> = m.uvs.iter().flatten().flat_map(|v| v.to_array()).collect();
        let indices: Vec<u32> = m.triangles.iter().flatten().copied().collect();
        return triangles(
            ctx,
            field,
            file,
            smooth,
            &[(&positions, &normals, &uvs, &indices)],
        );
    }
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut std::io::Cursor::new(bytes), &opts, |_| {
        Ok((Vec::new(), Default::default()))
    })
    .map_err(|e| {
        ctx.err(
            format!("{field}.file"),
            format!("{file}: not a valid OBJ mesh: {e}"),
        )
    })?;
    let meshes: Vec<_> = models
        .iter()
        .map(|m| {
            (
                &m.mesh.positions[..],
                &m.mesh.normals[..],
                &m.mesh.texcoords[..],
                &m.mesh.indices[..],
            )
        })
        .collect();
    triangles(ctx, field, file, smooth, &meshes)
}

/// Triangles of meshes given as flat positions, normals (empty, or one per position) and
/// triangle indices, with every vertex checked.
fn triangles(
    ctx: &Ctx,
    field: &str,
    file: &str,
    smooth: bool,
    meshes: &[MeshArrays],
) -> Result<Vec<Tri>, SceneError> {
    let mut tris = Vec::new();
    for &(positions, normals, texcoords, indices) in meshes {
        let pos = |i: u32| -> Result<Vec3, SceneError> {
            let i = i as usize;
            let v = Vec3::new(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]);
            if !v.is_finite() || v.abs().max_element() > MAX_COORD {
                return Err(ctx.err(
                    format!("{field}.file"),
                    format!("{file}: vertex {} is not finite or too large: {v}", i + 1),
                ));
            }
            Ok(v)
        };
        let has_n = smooth && normals.len() == positions.len();
        for f in indices.chunks_exact(3) {
            let p = [pos(f[0])?, pos(f[1])?, pos(f[2])?];
            let n = has_n.then(|| {
                let n = |i: u32| {
                    let i = i as usize;
                    Vec3::new(normals[3 * i], normals[3 * i + 1], normals[3 * i + 2])
                };
                [n(f[0]), n(f[1]), n(f[2])]
            });
            let n = n.filter(|n| n.iter().all(|v| v.is_finite()));
            // Texture coordinates, one pair per vertex (OBJ `vt`).
            let uv = (texcoords.len() / 2 == positions.len() / 3).then(|| {
                let t = |i: u32| {
                    let i = i as usize;
                    Vec2::new(texcoords[2 * i], texcoords[2 * i + 1])
                };
                [t(f[0]), t(f[1]), t(f[2])]
            });
            let uv = uv.filter(|uv| uv.iter().all(|t| t.is_finite()));
            tris.push((p, n, uv));
        }
    }
    if tris.is_empty() {
        return Err(ctx.err(
            format!("{field}.file"),
            format!("{file}: mesh has no triangles"),
        ));
    }
    Ok(tris)
}

/// Validates a parsed scene and builds the render-ready scene.
pub fn build(desc: &SceneDesc, file: &str, assets: &dyn AssetSource) -> Result<Scene, SceneError> {
    let ctx = Ctx { file };
    let (camera, origin) = camera(&ctx, &desc.camera)?;
    // Camera-relative rendering: world positions are computed in f64 and stored relative to
    // the eye, so a scene far from the world origin keeps full f32 precision where it is seen.
    let to_render = |p: DVec3| (p - origin).as_vec3();
    // Materials.
    let mut material_index = BTreeMap::new();
    let mut materials = Vec::new();
    let mut material_names = Vec::new();
    let mut textures = Vec::new();
    let mut material_textures = Vec::new();
    let gltf = super::gltf::Cache::new(assets);
    for (name, m) in &desc.materials {
        material_index.insert(name.clone(), materials.len() as u32);
        let (mat, tex) = material(&ctx, &format!("materials.{name}"), m, &gltf, &mut textures)?;
        materials.push(mat);
        material_textures.push(tex);
        material_names.push(name.clone());
    }

    // Objects → world-space primitives.
    let mut prims = Vec::new();
    let mut uvs = Vec::new();
    let mut objects = Vec::new();
    let mut emissions = Vec::new();
    for (i, o) in desc.objects.iter().enumerate() {
        let field = format!("objects[{i}]");
        let material = *material_index.get(&o.material).ok_or_else(|| {
            let known: Vec<&str> = desc.materials.keys().map(String::as_str).collect();
            ctx.err(
                format!("{field}.material"),
                format!(
                    "unknown material `{}` (defined: {})",
                    o.material,
                    known.join(", ")
                ),
            )
        })?;
        let object = objects.len() as u32;
        shape_prims(
            &ctx,
            &field,
            o,
            object,
            &to_render,
            &gltf,
            (&mut prims, &mut uvs),
        )?;
        let light = match o.emission {
            Some(e) => {
                let e = ctx.colour(&format!("{field}.emission"), e)?;
                (e != Vec3::ZERO).then_some(e)
            }
            None => None,
        };
        emissions.push(light);
        objects.push(Object {
            name: o.name.clone().unwrap_or_else(|| format!("object{i}")),
            material,
            light: None,
            two_sided: o.two_sided,
        });
    }

    let mut bounds = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in &prims {
        let (lo, hi) = p.shape.bounds();
        bounds = (bounds.0.min(lo), bounds.1.max(hi));
    }
    if prims.is_empty() {
        bounds = (Vec3::ZERO, Vec3::ZERO);
    }
    let t0 = std::time::Instant::now();
    let bvh = Bvh::build(prims);
    let bvh_build_seconds = t0.elapsed().as_secs_f64();

    let mut lights = area_lights(&bvh, &mut objects, &emissions);
    let (center, radius) = {
        let c = 0.5 * (bounds.0 + bounds.1);
        (c, (0.5 * (bounds.1 - bounds.0).length()).max(1e-30))
    };
    for (i, l) in desc.lights.iter().enumerate() {
        lights.push(light(
            &ctx,
            &format!("lights[{i}]"),
            l,
            &to_render,
            (center, radius),
            assets,
        )?);
    }
    let powers: Vec<f32> = lights
        .iter()
        .map(|l| crate::math::luminance(l.phi()))
        .collect();
    let light_distr = Distribution1D::new(&powers);
    let background = ctx.colour("background", desc.background.unwrap_or(Vec3::ZERO))?;

    let emitter_bounds = emitter_bounds(&bvh, &lights);
    let environments: Vec<usize> = (0..lights.len())
        .filter(|&k| matches!(lights[k], Light::Environment { .. }))
        .collect();
    if environments.len() > 1 {
        return Err(ctx.err("lights", "more than one environment light"));
    }
    let environment = environments.first().map(|&k| k as u32);
    if environment.is_some() && background != Vec3::ZERO {
        return Err(ctx.err(
            "background",
            "an environment light is what escaped rays see; remove `background`",
        ));
    }
    Ok(Scene {
        camera,
        materials,
        material_names,
        objects,
        bvh,
        lights,
        light_distr,
        emitter_bounds,
        environment,
        uvs,
        textures,
        material_textures,
        background,
        bounds,
        bvh_build_seconds,
        world_origin: origin,
    })
}

/// The camera, placed at the render-space origin, and the eye's world position.
fn camera(ctx: &Ctx, c: &CameraDesc) -> Result<(Camera, DVec3), SceneError> {
    let eye = ctx.finite("camera.eye", c.eye)?;
    let target = ctx.finite("camera.target", c.target)?;
    let up = ctx.direction("camera.up", c.up)?;
    let fwd = (target - eye).normalize_or_zero();
    if fwd == Vec3::ZERO {
        return Err(ctx.err("camera.target", "target equals eye"));
    }
    if fwd.cross(up).length() < 1e-6 {
        return Err(ctx.err("camera.up", "up is parallel to the viewing direction"));
    }
    if !(c.fov_deg.is_finite() && c.fov_deg > 0.0 && c.fov_deg < 180.0) {
        return Err(ctx.err(
            "camera.fov_deg",
            format!(
                "field of view must be in (0, 180) degrees (got {})",
                c.fov_deg
            ),
        ));
    }
    if c.width == 0 || c.height == 0 {
        return Err(ctx.err("camera", "width and height must be ≥ 1"));
    }
    if !(c.aperture_radius.is_finite() && c.aperture_radius >= 0.0) {
        return Err(ctx.err(
            "camera.aperture_radius",
            format!("must be ≥ 0 (got {})", c.aperture_radius),
        ));
    }
    let focus_distance = c.focus_distance.unwrap_or((target - eye).length());
    if !(focus_distance.is_finite() && focus_distance > 0.0) {
        return Err(ctx.err(
            "camera.focus_distance",
            format!("must be > 0 (got {focus_distance})"),
        ));
    }
    // Camera-relative rendering: world positions are computed in f64 and stored relative to
    // the eye, so a scene far from the world origin keeps full f32 precision where it is seen.
    let origin = eye.as_dvec3();
    let camera = Camera::look_at(
        Vec3::ZERO,
        (target.as_dvec3() - origin).as_vec3(),
        up,
        c.fov_deg,
        c.width,
        c.height,
    )
    .with_lens(c.aperture_radius, focus_distance);
    Ok((camera, origin))
}

/// The render-space primitives of one object's shape (transformed, validated, zero-area
/// triangles dropped), appended to `prims`.
fn shape_prims(
    ctx: &Ctx,
    field: &str,
    o: &ObjectDesc,
    object: u32,
    to_render: &impl Fn(DVec3) -> Vec3,
    gltf: &super::gltf::Cache,
    (prims, uvs): (&mut Vec<Primitive>, &mut Vec<[Vec2; 3]>),
) -> Result<(), SceneError> {
    let m = transform(ctx, &format!("{field}.transform"), &o.transform)?;
    let n_m = Mat3::from_mat4(m).inverse().transpose();
    let sf = format!("{field}.shape");
    let mut tris: Vec<Tri> = Vec::new();
    match &o.shape {
        ShapeDesc::Sphere { center, radius } => {
            let center = ctx.finite(&format!("{sf}.sphere.center"), *center)?;
            let radius = ctx.positive(&format!("{sf}.sphere.radius"), *radius, "radius")?;
            let l = Mat3::from_mat4(m);
            let (a, b, cc) = (l.x_axis.length(), l.y_axis.length(), l.z_axis.length());
            let ortho = l.x_axis.dot(l.y_axis).abs()
                + l.y_axis.dot(l.z_axis).abs()
                + l.x_axis.dot(l.z_axis).abs();
            if (a - b).abs() > 1e-4 * a || (a - cc).abs() > 1e-4 * a || ortho > 1e-4 * a * a {
                return Err(ctx.err(
                    format!("{field}.transform"),
                    "a sphere's transform must be a uniform scale, rotation and translation",
                ));
            }
            let center = to_render(m.as_dmat4().transform_point3(center.as_dvec3()));
            let radius = radius * a;
            if !(center.is_finite()
                && radius.is_finite()
                && center.abs().max_element() + radius <= MAX_COORD)
            {
                return Err(ctx.err(
                    &sf,
                    format!("sphere is not finite or extends beyond ±{MAX_COORD:e}"),
                ));
            }
            prims.push(Primitive {
                shape: Shape::Sphere { center, radius },
                object,
                uv: crate::geometry::NO_UV,
            });
        }
        ShapeDesc::Quad { corners, uvs } => {
            for (k, c) in corners.iter().enumerate() {
                ctx.finite(&format!("{sf}.quad.corners[{k}]"), *c)?;
            }
            let mut q = quad(*corners);
            if let Some(t) = uvs {
                if !t.iter().all(|v| v.is_finite()) {
                    return Err(ctx.err(
                        format!("{sf}.quad.uvs"),
                        "texture coordinates are not finite",
                    ));
                }
                q[0].2 = Some([t[0], t[1], t[2]]);
                q[1].2 = Some([t[0], t[2], t[3]]);
            }
            tris.extend(q);
        }
        ShapeDesc::Triangle { vertices } => {
            for (k, c) in vertices.iter().enumerate() {
                ctx.finite(&format!("{sf}.triangle.vertices[{k}]"), *c)?;
            }
            tris.push((*vertices, None, Some([Vec2::ZERO, Vec2::X, Vec2::Y])));
        }
        ShapeDesc::Box { min, max } => {
            let lo = ctx.finite(&format!("{sf}.box.min"), *min)?;
            let hi = ctx.finite(&format!("{sf}.box.max"), *max)?;
            if hi.cmple(lo).any() {
                return Err(ctx.err(
                    format!("{sf}.box"),
                    format!("max {hi} must exceed min {lo} on every axis"),
                ));
            }
            let v = |x: usize, y: usize, z: usize| {
                Vec3::new([lo.x, hi.x][x], [lo.y, hi.y][y], [lo.z, hi.z][z])
            };
            // Faces counter-clockwise seen from outside.
            let faces = [
                [v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1)], // +x
                [v(0, 0, 0), v(0, 0, 1), v(0, 1, 1), v(0, 1, 0)], // -x
                [v(0, 1, 0), v(0, 1, 1), v(1, 1, 1), v(1, 1, 0)], // +y
                [v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1)], // -y
                [v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1)], // +z
                [v(0, 0, 0), v(0, 1, 0), v(1, 1, 0), v(1, 0, 0)], // -z
            ];
            for f in faces {
                tris.extend(quad(f));
            }
        }
        ShapeDesc::Disk {
            center,
            normal,
            radius,
            segments,
        } => {
            let center = ctx.finite(&format!("{sf}.disk.center"), *center)?;
            let normal = ctx.direction(&format!("{sf}.disk.normal"), *normal)?;
            let radius = ctx.positive(&format!("{sf}.disk.radius"), *radius, "radius")?;
            if !(3..=MAX_SEGMENTS).contains(segments) {
                return Err(ctx.err(
                    format!("{sf}.disk.segments"),
                    format!("a disk needs 3 to {MAX_SEGMENTS} segments (got {segments})"),
                ));
            }
            let f = Frame::from_z(normal);
            let pt = |k: u32| {
                let a = 2.0 * std::f32::consts::PI * k as f32 / *segments as f32;
                center + radius * (f.x * a.cos() + f.y * a.sin())
            };
            for k in 0..*segments {
                // Close the fan on the very same vertex: pt(segments) differs from pt(0) by rounding.
                tris.push(([center, pt(k), pt((k + 1) % segments)], None, None));
            }
        }
        ShapeDesc::Mesh { file: mf, smooth } => {
            tris = load_mesh(ctx, &format!("{sf}.mesh"), mf, *smooth, gltf.assets())?;
        }
        ShapeDesc::Gltf {
            file,
            mesh,
            primitive,
            smooth,
        } => {
            let f = format!("{sf}.gltf");
            let meshes = gltf
                .mesh(file, *mesh, *primitive)
                .map_err(|e| ctx.err(format!("{f}.mesh"), e))?;
            let arrays: Vec<MeshArrays> = meshes
                .iter()
                .map(|(p, n, t, i)| (&p[..], &n[..], &t[..], &i[..]))
                .collect();
            tris = triangles(ctx, &f, file, *smooth, &arrays)?;
        }
    }
    // glTF keeps a mirrored node's front faces (its specification turns the winding back
    // under a negative determinant). photonfarm's own shapes do not: a mirroring transform
    // turns their front, which is how a box with scale −1 is a room seen from inside.
    if m.determinant() < 0.0 && matches!(o.shape, ShapeDesc::Gltf { .. }) {
        for (p, n, uv) in &mut tris {
            p.swap(1, 2);
            if let Some(n) = n {
                n.swap(1, 2);
            }
            if let Some(uv) = uv {
                uv.swap(1, 2);
            }
        }
    }
    for (p, n, uv) in tris {
        let m64 = m.as_dmat4();
        let p = p.map(|v| to_render(m64.transform_point3(v.as_dvec3())));
        if p.iter()
            .any(|v| !v.is_finite() || v.abs().max_element() > MAX_COORD)
        {
            return Err(ctx.err(
                &sf,
                "a vertex is not finite or too large after the transform",
            ));
        }
        let n = n.map(|n| n.map(|v| (n_m * v).normalize_or_zero()));
        // Zero-area triangles can never be hit; drop them rather than divide by their area.
        let shape = Shape::Triangle { p, n };
        if shape.area() > 0.0 {
            let uv = match uv {
                Some(t) => {
                    uvs.push(t);
                    (uvs.len() - 1) as u32
                }
                None => crate::geometry::NO_UV,
            };
            prims.push(Primitive { shape, object, uv });
        }
    }
    Ok(())
}

/// Area lights from emissive objects, over their primitives in BVH order.
fn area_lights(bvh: &Bvh, objects: &mut [Object], emissions: &[Option<Rgb>]) -> Vec<Light> {
    let mut lights = Vec::new();
    let mut per_object: Vec<Vec<u32>> = vec![Vec::new(); objects.len()];
    for (i, p) in bvh.prims.iter().enumerate() {
        per_object[p.object as usize].push(i as u32);
    }
    for (oi, e) in emissions.iter().enumerate() {
        let Some(radiance) = e else { continue };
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
        lights.push(Light::Area(AreaLight {
            radiance: *radiance,
            two_sided: objects[oi].two_sided,
            prims: ids.clone(),
            distr: Distribution1D::new(&areas),
            area,
        }));
    }
    lights
}

/// One box around each area light's primitives, padded so that a slab test against it is
/// conservative (see `Scene::may_hit_emitter`).
fn emitter_bounds(bvh: &Bvh, lights: &[Light]) -> Vec<(Vec3, Vec3)> {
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
fn light(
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
        LightDesc::Spot {
            position,
            target,
            intensity,
            cone_deg,
            falloff_start_deg,
        } => {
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
            Light::Spot {
                p,
                frame: Frame::from_z(dir),
                intensity: ctx.colour(&format!("{f}.spot.intensity"), *intensity)?,
                cos_total: cone_deg.to_radians().cos(),
                cos_falloff_start: falloff_start_deg.to_radians().cos(),
            }
        }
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
        } => {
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
                (Some(r), None) => {
                    EnvMap::constant(ctx.colour(&format!("{f}.radiance"), *r)? * scale)
                }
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
            Light::Environment {
                map: std::sync::Arc::new(env),
                center,
                radius,
            }
        }
    })
}
