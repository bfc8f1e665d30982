//! Validation of a parsed [`SceneDesc`] into the render-ready [`Scene`]: every error names
//! the file and the field. Positions are converted to render space (relative to the eye, in
//! f64 first) here and nowhere else.

mod instances;
mod layered;
mod lights;
mod material;
mod shapes;
mod textured;

use super::check::*;
use super::format::*;
use super::mesh::*;
use super::{AssetSource, Cutout, MaterialMaps, Object, Scene, SceneError};
use crate::accel::Bvh;
use crate::camera::Camera;
use crate::envmap::EnvMap;
use crate::geometry::{Primitive, Shape};
use crate::light::{AreaLight, Light};
use crate::materials::{
    CoatTables, Conductor, Dielectric, Diffuse, Material, Mirror, Pbr, Phong, Plastic,
    RoughDielectric, RoughPlastic, SmoothPlastic, ThinDielectric, MIN_ALPHA,
};
use crate::math::{Distribution1D, Frame};
use crate::texture::{TexSlot, Texture};
use crate::Rgb;
use glam::{DVec3, Mat3, Mat4, Vec2, Vec3, Vec4};
use lights::{area_lights, emitter_bounds, light};
use material::{material, Texels, TextureLoader};
use shapes::shape_prims;
use std::collections::{BTreeMap, HashMap};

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
    let mut material_maps = Vec::new();
    let gltf = super::gltf::Cache::new(assets);
    let mut loader = TextureLoader::new(&gltf);
    for (name, m) in &desc.materials {
        material_index.insert(name.clone(), materials.len() as u32);
        let (mat, maps) = material(&ctx, &format!("materials.{name}"), m, &mut loader)?;
        materials.push(mat);
        material_maps.push(maps);
        material_names.push(name.clone());
    }

    // Objects → world-space primitives.
    let Built {
        prims,
        side:
            SideTables {
                uvs,
                colours: mut vertex_colours,
                sphere_axes,
            },
        mut objects,
        emissions,
        instances,
    } = objects(&ctx, desc, &material_index, origin, &mut loader)?;
    if vertex_colours.iter().flatten().all(|&c| c == Rgb::ONE) {
        vertex_colours = Vec::new();
    }
    let textures = loader.textures;

    let bounds = scene_bounds(&prims, &instances);
    let t0 = std::time::Instant::now();
    let bvh = Bvh::build(prims);
    let bvh_build_seconds = t0.elapsed().as_secs_f64();

    let mut lights = area_lights(&bvh, &mut objects, &emissions, (&textures, &uvs));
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
    let environment = environment(&ctx, &lights, background)?;
    Ok(Scene {
        camera,
        materials,
        material_names,
        objects,
        bvh,
        instances,
        lights,
        light_distr,
        emitter_bounds,
        environment,
        has_cutouts: material_maps.iter().any(|m| m.cutout.is_some()),
        uvs,
        vertex_colours,
        sphere_axes,
        textures,
        material_maps,
        background,
        bounds,
        bvh_build_seconds,
        world_origin: origin,
    })
}

/// The index of the scene's one environment light, if any (then without a `background`).
fn environment(ctx: &Ctx, lights: &[Light], background: Rgb) -> Result<Option<u32>, SceneError> {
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
    Ok(environment)
}

/// The box around every primitive, instances included (empty scenes: the origin).
fn scene_bounds(prims: &[Primitive], instances: &crate::instance::Instances) -> (Vec3, Vec3) {
    match instances.bounds() {
        Some(placed) if prims.is_empty() => placed,
        Some((lo, hi)) => {
            let (a, b) = prim_bounds(prims);
            (a.min(lo), b.max(hi))
        }
        None => prim_bounds(prims),
    }
}

/// The box around every primitive (empty scenes: the origin).
fn prim_bounds(prims: &[Primitive]) -> (Vec3, Vec3) {
    if prims.is_empty() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    prims.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| {
            let (a, b) = p.shape.bounds();
            (lo.min(a), hi.max(b))
        },
    )
}

/// What the objects of a scene file become before the BVH: primitives (object order), their
/// texture coordinates, the objects and each one's emission.
struct Built {
    prims: Vec<Primitive>,
    side: SideTables,
    objects: Vec<Object>,
    /// Each object's emitted radiance and the texture that multiplies it.
    emissions: Vec<Option<(Rgb, Option<TexSlot>)>>,
    /// The groups (their objects after the others) and the instances that place them.
    instances: crate::instance::Instances,
}

/// Per-primitive tables that `Primitive::uv` indexes: texture coordinates and vertex
/// colours (parallel), and rotated spheres' axes.
#[derive(Default)]
pub(super) struct SideTables {
    pub uvs: Vec<[Vec2; 3]>,
    pub colours: Vec<[Rgb; 3]>,
    pub sphere_axes: Vec<Mat3>,
}

/// The scene file's objects as render-space primitives, each checked (its material known,
/// its emission a colour).
fn objects(
    ctx: &Ctx,
    desc: &SceneDesc,
    material_index: &BTreeMap<String, u32>,
    origin: DVec3,
    loader: &mut TextureLoader,
) -> Result<Built, SceneError> {
    let to_render = |p: DVec3| (p - origin).as_vec3();
    let mut prims = Vec::new();
    let mut side = SideTables::default();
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
            ctx,
            &field,
            o,
            object,
            &to_render,
            loader.gltf,
            (&mut prims, &mut side),
        )?;
        let texture = match (&o.emission_texture, o.emission) {
            (Some(t), Some(_)) => {
                Some(loader.load(ctx, &format!("{field}.emission_texture"), t, Texels::Colour)?)
            }
            (Some(_), None) => {
                return Err(ctx.err(
                    format!("{field}.emission_texture"),
                    "an emission texture multiplies `emission`, which is missing",
                ))
            }
            _ => None,
        };
        let light = match o.emission {
            Some(e) => {
                let e = ctx.colour(&format!("{field}.emission"), e)?;
                (e != Vec3::ZERO).then_some((e, texture))
            }
            None => None,
        };
        emissions.push(light);
        objects.push(Object {
            name: o.name.clone().unwrap_or_else(|| format!("object{i}")),
            material,
            light: None,
            two_sided: o.two_sided || o.back_material.is_some(),
            back: None,
        });
    }
    back_sides(ctx, desc, material_index, &mut objects, &mut emissions)?;
    let instances = instances::instances(
        ctx,
        desc,
        material_index,
        origin,
        loader,
        &mut objects,
        &mut side,
    )?;
    Ok(Built {
        prims,
        side,
        objects,
        emissions,
        instances,
    })
}

/// An object per back material, after all the others (their indices unchanged): no
/// primitives, no emission, the back material, two-sided.
fn back_sides(
    ctx: &Ctx,
    desc: &SceneDesc,
    material_index: &BTreeMap<String, u32>,
    objects: &mut Vec<Object>,
    emissions: &mut Vec<Option<(Rgb, Option<TexSlot>)>>,
) -> Result<(), SceneError> {
    for (i, o) in desc.objects.iter().enumerate() {
        let Some(back) = &o.back_material else {
            continue;
        };
        let field = format!("objects[{i}].back_material");
        let k = *material_index
            .get(back)
            .ok_or_else(|| ctx.err(&field, format!("unknown material `{back}`")))?;
        for (name, f) in [(&o.material, "material"), (back, "back_material")] {
            let m = &desc.materials[name];
            if matches!(
                m,
                MaterialDesc::Dielectric { .. }
                    | MaterialDesc::ThinDielectric { .. }
                    | MaterialDesc::Subsurface { .. }
            ) {
                return Err(ctx.err(
                    format!("objects[{i}].{f}"),
                    format!("`{name}` transmits: a surface with two sides' materials must reflect on both"),
                ));
            }
        }
        let twin = objects.len() as u32;
        objects.push(Object {
            name: format!("{} (back)", objects[i].name),
            material: k,
            light: None,
            two_sided: true,
            back: None,
        });
        emissions.push(None);
        objects[i].back = Some(twin);
    }
    Ok(())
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
    .with_lens(c.aperture_radius, focus_distance)
    .with_filter(filter_kind(ctx, &c.filter)?)
    .with_orthographic(ortho_height(ctx, c)?);
    Ok((camera, origin))
}

/// The orthographic view's height, checked (> 0, no thin lens).
fn ortho_height(ctx: &Ctx, c: &CameraDesc) -> Result<Option<f32>, SceneError> {
    let Some(h) = c.ortho_height else {
        return Ok(None);
    };
    if !(h.is_finite() && h > 0.0) {
        return Err(ctx.err("camera.ortho_height", format!("must be > 0 (got {h})")));
    }
    if c.aperture_radius > 0.0 {
        return Err(ctx.err(
            "camera.aperture_radius",
            "an orthographic camera has no lens",
        ));
    }
    Ok(Some(h))
}

/// The camera's pixel filter, its size checked (None: the box).
fn filter_kind(
    ctx: &Ctx,
    f: &crate::scene::format::FilterDesc,
) -> Result<Option<crate::filter::FilterKind>, SceneError> {
    use crate::filter::FilterKind;
    use crate::scene::format::FilterDesc;
    let (kind, field, value) = match *f {
        FilterDesc::Box => return Ok(None),
        FilterDesc::Gaussian { stddev } => (
            FilterKind::Gaussian { stddev },
            "camera.filter.gaussian.stddev",
            stddev,
        ),
        FilterDesc::Tent { radius } => (
            FilterKind::Tent { radius },
            "camera.filter.tent.radius",
            radius,
        ),
    };
    let r = kind.radius();
    if !(r.is_finite() && (0.05..=6.0).contains(&r)) {
        return Err(ctx.err(
            field,
            format!("{value} gives a radius of {r} pixels; it must be within [0.05, 6]"),
        ));
    }
    Ok(Some(kind))
}
