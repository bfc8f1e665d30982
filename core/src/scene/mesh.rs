//! Triangle meshes as the importers hand them over (flat arrays), and OBJ/PLY files read into
//! checked triangles. Shared by the scene builder and the glTF importer.

use super::check::{Ctx, MAX_COORD};
use super::{AssetSource, SceneError};
use glam::{Vec2, Vec3};

/// A quad's two triangles, its corners at texture coordinates (0, 0), (1, 0), (1, 1), (0, 1).
pub(crate) fn quad(c: [Vec3; 4]) -> Vec<Tri> {
    let uv = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
    vec![
        ([c[0], c[1], c[2]], None, Some([uv[0], uv[1], uv[2]]), None),
        ([c[0], c[2], c[3]], None, Some([uv[0], uv[2], uv[3]]), None),
    ]
}

/// Triangles (with optional vertex normals) of a shape in object space; spheres are separate.
/// A mesh's flat arrays: positions (xyz), normals (xyz or empty), texture coordinates (uv or
/// empty), vertex colours (linear rgb or empty), triangle indices.
pub(crate) type MeshArrays<'a> = (&'a [f32], &'a [f32], &'a [f32], &'a [f32], &'a [u32]);
/// The same arrays, owned.
pub(crate) type OwnedMesh = (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>, Vec<u32>);

/// A triangle's vertices, vertex normals, texture coordinates and vertex colours.
pub(crate) type Tri = (
    [Vec3; 3],
    Option<[Vec3; 3]>,
    Option<[Vec2; 3]>,
    Option<[crate::Rgb; 3]>,
);

/// Which colours of a PLY mesh multiply its material's albedo.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MeshColours {
    None,
    Vertex,
    Face,
}

pub(crate) fn load_mesh(
    ctx: &Ctx,
    field: &str,
    file: &str,
    (smooth, colours, shape_index): (bool, MeshColours, Option<u32>),
    assets: &dyn AssetSource,
) -> Result<Vec<Tri>, SceneError> {
    let bytes = assets
        .read(file)
        .map_err(|e| ctx.err(format!("{field}.file"), e))?;
    let serialized = file.to_ascii_lowercase().ends_with(".serialized");
    if shape_index.is_some() && !serialized {
        return Err(ctx.err(
            format!("{field}.shape_index"),
            format!("{file}: shape_index picks a mesh of a .serialized file"),
        ));
    }
    if serialized {
        return serialized_mesh(ctx, field, file, &bytes, (smooth, colours, shape_index));
    }
    if file.to_ascii_lowercase().ends_with(".ply") {
        return ply_mesh(ctx, field, file, &bytes, (smooth, colours));
    }
    if colours != MeshColours::None {
        return Err(ctx.err(
            format!("{field}.vertex_colours"),
            format!("{file}: vertex and face colours are read from PLY meshes only"),
        ));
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
                &[][..],
                &m.mesh.indices[..],
            )
        })
        .collect();
    triangles(ctx, field, file, smooth, &meshes, true)
}

/// A PLY mesh's triangles with the colours `colours` asks for.
fn ply_mesh(
    ctx: &Ctx,
    field: &str,
    file: &str,
    bytes: &[u8],
    (smooth, colours): (bool, MeshColours),
) -> Result<Vec<Tri>, SceneError> {
    let m = super::ply::parse(bytes).map_err(|e| {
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
    let wanted = colours;
    let colours: Vec<f32> = match (&m.colours, wanted) {
        (Some(c), MeshColours::Vertex) => c.iter().flat_map(|v| v.to_array()).collect(),
        (None, MeshColours::Vertex) => {
            return Err(ctx.err(
                format!("{field}.vertex_colours"),
                format!("{file}: the mesh has no vertex colours (r g b or red green blue)"),
            ))
        }
        _ => Vec::new(),
    };
    let indices: Vec<u32> = m.triangles.iter().flatten().copied().collect();
    let mut tris = triangles(
        ctx,
        field,
        file,
        smooth,
        &[(&positions, &normals, &uvs, &colours, &indices)],
        true,
    )?;
    if wanted == MeshColours::Face {
        let Some(faces) = &m.face_colours else {
            return Err(ctx.err(
                format!("{field}.face_colours"),
                format!("{file}: the mesh's faces have no colours (r g b or red green blue)"),
            ));
        };
        // `triangles` keeps the file's triangles in order, one each.
        for (t, c) in tris.iter_mut().zip(faces) {
            let c = (c.is_finite() && c.min_element() >= 0.0).then_some([*c; 3]);
            t.3 = c;
        }
    }
    Ok(tris)
}

/// Mesh `shape_index` (0 by default) of a Mitsuba `.serialized` file.
fn serialized_mesh(
    ctx: &Ctx,
    field: &str,
    file: &str,
    bytes: &[u8],
    (smooth, colours, shape_index): (bool, MeshColours, Option<u32>),
) -> Result<Vec<Tri>, SceneError> {
    if colours != MeshColours::None {
        return Err(ctx.err(
            format!("{field}.vertex_colours"),
            format!("{file}: vertex and face colours are read from PLY meshes only"),
        ));
    }
    let m = super::serialized::parse(bytes, shape_index.unwrap_or(0))
        .map_err(|e| ctx.err(format!("{field}.file"), format!("{file}: {e}")))?;
    // Mitsuba's (u, v) is photonfarm's (u, 1 − v) (its v runs down the image).
    let uvs: Vec<f32> = m
        .uvs
        .chunks_exact(2)
        .flat_map(|t| [t[0], 1.0 - t[1]])
        .collect();
    let arrays = (
        &m.positions[..],
        &m.normals[..],
        &uvs[..],
        &[][..],
        &m.indices[..],
    );
    triangles(ctx, field, file, smooth && !m.face_normals, &[arrays], true)
}

/// Vertex normals as Mitsuba computes them for a mesh that has none (Thürmer and Wüthrich
/// 1998, as Mitsuba 3's `Mesh::recompute_vertex_normals`): the sum over the faces at a vertex
/// of each face's unit normal times its angle there, normalised. Vertices are the file's
/// (OBJ's `v/vt/vn` combinations, PLY's vertices), so a seam of split vertices stays a seam.
pub(crate) fn angle_weighted_normals(positions: &[f32], indices: &[u32]) -> Vec<f32> {
    let count = positions.len() / 3;
    let p = |i: u32| {
        let i = 3 * i as usize;
        Vec3::new(positions[i], positions[i + 1], positions[i + 2])
    };
    let mut sum = vec![Vec3::ZERO; count];
    for f in indices.chunks_exact(3) {
        if f.iter().any(|&i| i as usize >= count) {
            continue;
        }
        let v = [p(f[0]), p(f[1]), p(f[2])];
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        let len2 = n.length_squared();
        if !(len2 > 0.0 && len2.is_finite()) {
            continue;
        }
        let n = n / len2.sqrt();
        for j in 0..3 {
            let d0 = (v[(j + 1) % 3] - v[j]).normalize_or_zero();
            let d1 = (v[(j + 2) % 3] - v[j]).normalize_or_zero();
            sum[f[j] as usize] += n * unit_angle(d0, d1);
        }
    }
    sum.iter()
        .flat_map(|n| n.try_normalize().unwrap_or(Vec3::X).to_array())
        .collect()
}

/// The angle between unit vectors, accurate near 0 and π (Mitsuba's `unit_angle`).
fn unit_angle(a: Vec3, b: Vec3) -> f32 {
    if a.dot(b) < 0.0 {
        std::f32::consts::PI - 2.0 * (0.5 * (a + b).length()).min(1.0).asin()
    } else {
        2.0 * (0.5 * (a - b).length()).min(1.0).asin()
    }
}

/// Triangles of meshes given as flat positions, normals (empty, or one per position) and
/// triangle indices, with every vertex checked.
pub(crate) fn triangles(
    ctx: &Ctx,
    field: &str,
    file: &str,
    smooth: bool,
    meshes: &[MeshArrays],
    compute_normals: bool,
) -> Result<Vec<Tri>, SceneError> {
    let mut tris = Vec::new();
    for &(positions, normals, texcoords, colours, indices) in meshes {
        // A smooth OBJ or PLY mesh without normals gets Mitsuba's; glTF asks for flat ones.
        let computed;
        let normals = if smooth && compute_normals && normals.len() != positions.len() {
            computed = angle_weighted_normals(positions, indices);
            &computed[..]
        } else {
            normals
        };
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
            let colour = (colours.len() == positions.len()).then(|| {
                [f[0], f[1], f[2]].map(|i| {
                    let i = 3 * i as usize;
                    crate::Rgb::new(colours[i], colours[i + 1], colours[i + 2])
                })
            });
            let colour =
                colour.filter(|c| c.iter().all(|c| c.is_finite() && c.min_element() >= 0.0));
            tris.push((p, n, uv, colour));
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
