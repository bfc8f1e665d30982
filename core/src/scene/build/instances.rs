//! The scene file's `groups` (built once, in their own space) and the `instances` that place
//! them (`crate::instance`).

use super::*;
use crate::instance::{Instance, Instances};
use glam::{Affine3A, DMat4};

/// Each group's primitives into its own `Bvh` (its objects appended to `objects`, its
/// texture coordinates and colours to the scene's arrays), and the instances' render-space
/// transforms: translate(−origin) ∘ the instance's transform.
pub(super) fn instances(
    ctx: &Ctx,
    desc: &SceneDesc,
    material_index: &BTreeMap<String, u32>,
    origin: DVec3,
    loader: &mut TextureLoader,
    objects: &mut Vec<Object>,
    side: &mut SideTables,
) -> Result<Instances, SceneError> {
    let mut names = Vec::new();
    let mut groups = Vec::new();
    let mut has_sphere = Vec::new();
    for (name, members) in &desc.groups {
        let mut prims = Vec::new();
        for (i, o) in members.iter().enumerate() {
            let field = format!("groups.{name}[{i}]");
            if o.emission.is_some() || o.back_material.is_some() {
                return Err(ctx.err(
                    &field,
                    "a group's objects cannot emit or have a back material (Mitsuba's shapegroup \
                     cannot hold emitters either)",
                ));
            }
            let material = *material_index.get(&o.material).ok_or_else(|| {
                ctx.err(
                    format!("{field}.material"),
                    format!("unknown material `{}`", o.material),
                )
            })?;
            let object = objects.len() as u32;
            let local = |p: DVec3| p.as_vec3();
            shape_prims(
                ctx,
                &field,
                o,
                object,
                &local,
                loader.gltf,
                (&mut prims, side),
            )?;
            objects.push(Object {
                name: o.name.clone().unwrap_or_else(|| format!("{name}[{i}]")),
                material,
                light: None,
                two_sided: o.two_sided,
                back: None,
            });
        }
        has_sphere.push(
            prims
                .iter()
                .any(|p| matches!(p.shape, Shape::Sphere { .. })),
        );
        names.push(name.as_str());
        groups.push(Bvh::build(prims));
    }
    let mut list = Vec::new();
    for (i, inst) in desc.instances.iter().enumerate() {
        let field = format!("instances[{i}]");
        let group = names.iter().position(|&n| n == inst.group).ok_or_else(|| {
            ctx.err(
                format!("{field}.group"),
                format!(
                    "unknown group `{}` (defined: {})",
                    inst.group,
                    names.join(", ")
                ),
            )
        })?;
        let m = transform(ctx, &format!("{field}.transform"), &inst.transform)?;
        let to_render = DMat4::from_translation(-origin) * m.as_dmat4();
        let to_world = Affine3A::from_mat4(to_render.as_mat4());
        if to_world.matrix3.determinant().abs() <= 1e-30 || !to_world.is_finite() {
            return Err(ctx.err(&field, "the transform is singular"));
        }
        if has_sphere[group] && !is_similarity(Mat3::from(to_world.matrix3)) {
            return Err(ctx.err(
                &field,
                format!(
                    "group `{}` holds a sphere: its instances may rotate, scale uniformly and \
                     translate it, not shear or scale it unevenly",
                    inst.group
                ),
            ));
        }
        list.push(Instance {
            group: group as u32,
            to_world,
            to_local: to_world.inverse(),
        });
    }
    Ok(Instances::build(groups, list))
}

/// Whether `m` is a rotation (or reflection) times a uniform scale, to 1e-4.
fn is_similarity(m: Mat3) -> bool {
    let g = m.transpose() * m;
    let s = g.x_axis.x;
    let off = [g.x_axis.y, g.x_axis.z, g.y_axis.z];
    (g.y_axis.y - s).abs() <= 1e-4 * s
        && (g.z_axis.z - s).abs() <= 1e-4 * s
        && off.iter().all(|x| x.abs() <= 1e-4 * s)
}
