//! One object's shape into render-space primitives: built-in shapes, meshes, glTF primitives.

use super::*;

/// The render-space primitives of one object's shape (transformed, validated, zero-area
/// triangles dropped), appended to `prims`.
pub(super) fn shape_prims(
    ctx: &Ctx,
    field: &str,
    o: &ObjectDesc,
    object: u32,
    to_render: &impl Fn(DVec3) -> Vec3,
    gltf: &crate::scene::gltf::Cache,
    (prims, side): (&mut Vec<Primitive>, &mut SideTables),
) -> Result<(), SceneError> {
    let m = transform(ctx, &format!("{field}.transform"), &o.transform)?;
    let n_m = Mat3::from_mat4(m).inverse().transpose();
    let sf = format!("{field}.shape");
    let mut tris: Vec<Tri> = Vec::new();
    match &o.shape {
        ShapeDesc::Sphere { center, radius } => prims.push(sphere(
            ctx,
            (field, &sf),
            (*center, *radius),
            (m, object),
            to_render,
            side,
        )?),
        ShapeDesc::Quad { corners, uvs } => tris = quad_triangles(ctx, &sf, corners, uvs)?,
        ShapeDesc::Triangle { vertices } => {
            for (k, c) in vertices.iter().enumerate() {
                ctx.finite(&format!("{sf}.triangle.vertices[{k}]"), *c)?;
            }
            tris.push((*vertices, None, Some([Vec2::ZERO, Vec2::X, Vec2::Y]), None));
        }
        ShapeDesc::Box { min, max } => tris = box_triangles(ctx, &sf, *min, *max)?,
        ShapeDesc::Disk {
            center,
            normal,
            radius,
            segments,
        } => tris = disk_triangles(ctx, &sf, (*center, *normal, *radius, *segments))?,
        ShapeDesc::Cylinder {
            p0,
            p1,
            radius,
            segments,
            flip_normals,
        } => cylinder(
            ctx,
            &format!("{sf}.cylinder"),
            (*p0, *p1, *radius, *segments, *flip_normals),
            &mut tris,
        )?,
        ShapeDesc::Mesh {
            file: mf,
            smooth,
            vertex_colours,
            face_colours,
            shape_index,
        } => {
            let f = format!("{sf}.mesh");
            let colours = match (*vertex_colours, *face_colours) {
                (false, false) => MeshColours::None,
                (true, false) => MeshColours::Vertex,
                (false, true) => MeshColours::Face,
                (true, true) => {
                    return Err(ctx.err(
                        format!("{f}.face_colours"),
                        "vertex_colours and face_colours: the mesh reads one of them",
                    ))
                }
            };
            let options = (*smooth, colours, *shape_index);
            tris = load_mesh(ctx, &f, mf, options, gltf.assets())?;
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
                .map(|(p, n, t, c, i)| (&p[..], &n[..], &t[..], &c[..], &i[..]))
                .collect();
            tris = triangles(ctx, &f, file, *smooth, &arrays, false)?;
        }
    }
    // glTF keeps a mirrored node's front faces (its specification turns the winding back
    // under a negative determinant). photonfarm's own shapes do not: a mirroring transform
    // turns their front, which is how a box with scale −1 is a room seen from inside.
    if m.determinant() < 0.0 && matches!(o.shape, ShapeDesc::Gltf { .. }) {
        tris.iter_mut().for_each(reverse_winding);
    }
    push_triangles(ctx, &sf, tris, (m, n_m, object), to_render, (prims, side))
}

/// A quad's two triangles, with its corners' texture coordinates if given.
fn quad_triangles(
    ctx: &Ctx,
    sf: &str,
    corners: &[Vec3; 4],
    uvs: &Option<[Vec2; 4]>,
) -> Result<Vec<Tri>, SceneError> {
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
    Ok(q.to_vec())
}

/// The triangle wound the other way, its per-vertex data with it.
fn reverse_winding((p, n, uv, colour): &mut Tri) {
    p.swap(1, 2);
    if let Some(c) = colour {
        c.swap(1, 2);
    }
    if let Some(n) = n {
        n.swap(1, 2);
    }
    if let Some(uv) = uv {
        uv.swap(1, 2);
    }
}

/// A sphere moved by `m` (a similarity) into render space, its axes recorded when turned.
fn sphere(
    ctx: &Ctx,
    (field, sf): (&str, &str),
    (center, radius): (Vec3, f32),
    (m, object): (Mat4, u32),
    to_render: &impl Fn(DVec3) -> Vec3,
    side: &mut SideTables,
) -> Result<Primitive, SceneError> {
    let center = ctx.finite(&format!("{sf}.sphere.center"), center)?;
    let radius = ctx.positive(&format!("{sf}.sphere.radius"), radius, "radius")?;
    let l = Mat3::from_mat4(m);
    let (a, b, cc) = (l.x_axis.length(), l.y_axis.length(), l.z_axis.length());
    let ortho =
        l.x_axis.dot(l.y_axis).abs() + l.y_axis.dot(l.z_axis).abs() + l.x_axis.dot(l.z_axis).abs();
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
            sf,
            format!("sphere is not finite or extends beyond ±{MAX_COORD:e}"),
        ));
    }
    // Its texture coordinates turn (and mirror) with the transform, as Mitsuba's.
    let axes = l * (1.0 / a);
    let uv = if axes.abs_diff_eq(Mat3::IDENTITY, 1e-6) {
        crate::geometry::NO_UV
    } else {
        side.sphere_axes.push(axes);
        (side.sphere_axes.len() - 1) as u32
    };
    Ok(Primitive {
        shape: Shape::Sphere { center, radius },
        object,
        uv,
    })
}

/// A box's six faces as quads.
fn box_triangles(ctx: &Ctx, sf: &str, min: Vec3, max: Vec3) -> Result<Vec<Tri>, SceneError> {
    let lo = ctx.finite(&format!("{sf}.box.min"), min)?;
    let hi = ctx.finite(&format!("{sf}.box.max"), max)?;
    if hi.cmple(lo).any() {
        return Err(ctx.err(
            format!("{sf}.box"),
            format!("max {hi} must exceed min {lo} on every axis"),
        ));
    }
    let v =
        |x: usize, y: usize, z: usize| Vec3::new([lo.x, hi.x][x], [lo.y, hi.y][y], [lo.z, hi.z][z]);
    // Faces counter-clockwise seen from outside, each with the index of its corner where
    // Mitsuba's cube starts the face: the corners from there get (0, 0), (1, 0), (1, 1),
    // (0, 1), Mitsuba's texture coordinates with v turned up.
    let faces = [
        ([v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1)], 0), // +x
        ([v(0, 0, 0), v(0, 0, 1), v(0, 1, 1), v(0, 1, 0)], 1), // -x
        ([v(0, 1, 0), v(0, 1, 1), v(1, 1, 1), v(1, 1, 0)], 3), // +y
        ([v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1)], 1), // -y
        ([v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1)], 1), // +z
        ([v(0, 0, 0), v(0, 1, 0), v(1, 1, 0), v(1, 0, 0)], 2), // -z
    ];
    let square = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    let mut tris = Vec::new();
    for (corners, start) in faces {
        let t: [Vec2; 4] = std::array::from_fn(|c| square[(c + 4 - start) % 4]);
        let mut q = quad(corners);
        q[0].2 = Some([t[0], t[1], t[2]]);
        q[1].2 = Some([t[0], t[2], t[3]]);
        tris.extend(q);
    }
    Ok(tris)
}

/// A disk as a fan of `segments` triangles.
fn disk_triangles(
    ctx: &Ctx,
    sf: &str,
    (center, normal, radius, segments): (Vec3, Vec3, f32, u32),
) -> Result<Vec<Tri>, SceneError> {
    let mut tris = Vec::new();
    let center = ctx.finite(&format!("{sf}.disk.center"), center)?;
    let normal = ctx.direction(&format!("{sf}.disk.normal"), normal)?;
    let radius = ctx.positive(&format!("{sf}.disk.radius"), radius, "radius")?;
    if !(3..=MAX_SEGMENTS).contains(&segments) {
        return Err(ctx.err(
            format!("{sf}.disk.segments"),
            format!("a disk needs 3 to {MAX_SEGMENTS} segments (got {segments})"),
        ));
    }
    // φ from x about +z (as Mitsuba's disk, in its own frame), else any frame.
    let f = if normal == Vec3::Z {
        Frame {
            x: Vec3::X,
            y: Vec3::Y,
            z: Vec3::Z,
        }
    } else {
        Frame::from_z(normal)
    };
    let pt = |k: u32| {
        let a = 2.0 * std::f32::consts::PI * k as f32 / segments as f32;
        center + radius * (f.x * a.cos() + f.y * a.sin())
    };
    // Texture coordinates (r, 1 − φ / 2π): Mitsuba's (r, φ / 2π), v turned up.
    let v = |k: f32| 1.0 - k / segments as f32;
    for k in 0..segments {
        // Close the fan on the very same vertex: pt(segments) differs from pt(0) by rounding.
        let kf = k as f32;
        let uv = [
            Vec2::new(0.0, v(kf + 0.5)),
            Vec2::new(1.0, v(kf)),
            Vec2::new(1.0, v(kf + 1.0)),
        ];
        tris.push((
            [center, pt(k), pt((k + 1) % segments)],
            None,
            Some(uv),
            None,
        ));
    }
    Ok(tris)
}

/// `tris` moved by `m` (normals by `n_m`) into render space, checked, and appended with
/// their texture coordinates and colours; zero-area ones dropped.
fn push_triangles(
    ctx: &Ctx,
    sf: &str,
    tris: Vec<Tri>,
    (m, n_m, object): (Mat4, Mat3, u32),
    to_render: &impl Fn(DVec3) -> Vec3,
    (prims, side): (&mut Vec<Primitive>, &mut SideTables),
) -> Result<(), SceneError> {
    for (p, n, uv, colour) in tris {
        let m64 = m.as_dmat4();
        let p = p.map(|v| to_render(m64.transform_point3(v.as_dvec3())));
        if p.iter()
            .any(|v| !v.is_finite() || v.abs().max_element() > MAX_COORD)
        {
            return Err(ctx.err(
                sf,
                "a vertex is not finite or too large after the transform",
            ));
        }
        let n = n.map(|n| n.map(|v| (n_m * v).normalize_or_zero()));
        // Zero-area triangles can never be hit; drop them rather than divide by their area.
        let shape = Shape::Triangle { p, n };
        if shape.area() > 0.0 {
            // Vertex colours ride on the texture-coordinate slot (`Scene::vertex_colours` is
            // parallel to `uvs`): a coloured triangle without coordinates gets zeros.
            let uv = match (uv, colour) {
                (None, None) => crate::geometry::NO_UV,
                (uv, colour) => {
                    side.uvs.push(uv.unwrap_or([Vec2::ZERO; 3]));
                    side.colours.push(colour.unwrap_or([crate::Rgb::ONE; 3]));
                    (side.uvs.len() - 1) as u32
                }
            };
            prims.push(Primitive { shape, object, uv });
        }
    }
    Ok(())
}

/// An open cylinder as `segments` quads (two triangles each), wound counter-clockwise seen
/// from outside, with the exact radial vertex normals (turned inward with the winding by
/// `flip`) and Mitsuba's texture coordinates in photonfarm's convention.
fn cylinder(
    ctx: &Ctx,
    f: &str,
    (p0, p1, radius, segments, flip): (Vec3, Vec3, f32, u32, bool),
    tris: &mut Vec<Tri>,
) -> Result<(), SceneError> {
    let p0 = ctx.finite(&format!("{f}.p0"), p0)?;
    let p1 = ctx.finite(&format!("{f}.p1"), p1)?;
    let axis = ctx.direction(&format!("{f}.p1"), p1 - p0)?;
    let radius = ctx.positive(&format!("{f}.radius"), radius, "radius")?;
    if !(3..=MAX_SEGMENTS).contains(&segments) {
        return Err(ctx.err(
            format!("{f}.segments"),
            format!("a cylinder needs 3 to {MAX_SEGMENTS} segments (got {segments})"),
        ));
    }
    let frame = Frame::from_z(axis);
    // The same vertex closes the ring: pt(segments) would differ from pt(0) by rounding.
    let dir = |k: u32| {
        let a = 2.0 * std::f32::consts::PI * (k % segments) as f32 / segments as f32;
        frame.x * a.cos() + frame.y * a.sin()
    };
    let u = |k: u32| k as f32 / segments as f32;
    let s = if flip { -1.0 } else { 1.0 };
    for k in 0..segments {
        let (d0, d1) = (dir(k), dir(k + 1));
        let (a, b) = (p0 + radius * d0, p0 + radius * d1);
        let (c, d) = (p1 + radius * d1, p1 + radius * d0);
        let (ua, ub) = (u(k), u(k + 1));
        let quad = [
            ([a, b, c], [d0, d1, d1], [(ua, 1.0), (ub, 1.0), (ub, 0.0)]),
            ([a, c, d], [d0, d1, d0], [(ua, 1.0), (ub, 0.0), (ua, 0.0)]),
        ];
        for (mut p, mut n, t) in quad {
            let mut uv = t.map(|(x, y)| Vec2::new(x, y));
            if flip {
                p.swap(1, 2);
                n.swap(1, 2);
                uv.swap(1, 2);
            }
            tris.push((p, Some(n.map(|v| v * s)), Some(uv), None));
        }
    }
    Ok(())
}
