//! glTF 2.0 scenes (`.gltf` with its buffers and images, or a binary `.glb`), imported into
//! photonfarm's own scene description, as the Mitsuba importer does.
//!
//! The description does not copy geometry: each primitive becomes an object whose shape is
//! `{"gltf": {"file", "mesh", "primitive"}}` and whose transform is its node's world matrix,
//! and an image held inside the file is a texture `{"texture": file, "image": i}`. The
//! builder reads the file again (once, through [`Cache`]) for the triangles and texels, so a
//! farm bundle carries the binary file and its buffers rather than JSON numbers.
//!
//! The mapping (docs/scene-format.md has the table): the metallic-roughness material becomes
//! a `conductor` (metallic ≥ ½: F(0) = base colour, same roughness), a `plastic` (diffuse =
//! base colour or its texture, coat ior 1.5 or `KHR_materials_ior`, same roughness), or with
//! `KHR_materials_transmission` ≥ ½ a `dielectric` (with `KHR_materials_volume` thickness) or
//! a `thin_dielectric` (without: glTF's thin-walled case). Emission (times
//! `KHR_materials_emissive_strength`) makes the object an area light. `KHR_lights_punctual`
//! point, spot and directional lights map to ours with intensity read as W·sr⁻¹ (W·m⁻² for
//! directional). The first camera in the scene's node tree is the view.

use super::format::{
    Albedo, CameraDesc, LightDesc, MaterialDesc, ObjectDesc, SceneDesc, ShapeDesc, TextureRef,
    TransformDesc,
};
use super::{AssetSource, SceneError};
use base64::Engine;
use glam::{Mat4, Vec3};
use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::rc::Rc;

/// Extensions this importer reads (a file that requires any other is refused).
const SUPPORTED: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_volume",
    "KHR_materials_emissive_strength",
];

/// Deepest node tree accepted (a cycle is invalid glTF; this stops one).
const MAX_NODE_DEPTH: usize = 256;

/// A parsed, validated glTF file with its buffers' bytes.
pub(crate) struct Opened {
    doc: gltf::Document,
    buffers: Vec<Vec<u8>>,
    /// The file's name as the scene names it, for its siblings' paths.
    file: String,
}

/// `uri` (percent-encoded, relative to `file`'s folder) as a path relative to the scene's
/// folder, with `/` separators: the key a bundle stores it under.
pub fn sibling(file: &str, uri: &str) -> String {
    let uri = percent_encoding::percent_decode_str(uri).decode_utf8_lossy();
    match file.rfind('/') {
        Some(i) => format!("{}/{}", &file[..i], uri),
        None => uri.into_owned(),
    }
}

fn data_uri(uri: &str) -> Option<Result<Vec<u8>, String>> {
    let rest = uri.strip_prefix("data:")?;
    let Some((_, data)) = rest.split_once(";base64,") else {
        return Some(Err("a data: URI that is not base64".into()));
    };
    Some(
        base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| format!("a data: URI is not valid base64: {e}")),
    )
}

/// Where an image's bytes are, read from the JSON: the crate's `Image::source` unwraps a
/// `mimeType` or `uri` that a malformed file may lack.
enum ImageSource<'a> {
    View(gltf::buffer::View<'a>),
    Uri(&'a str),
}

fn image_source<'a>(doc: &'a gltf::Document, index: usize) -> Result<ImageSource<'a>, String> {
    let json = doc
        .as_json()
        .images
        .get(index)
        .ok_or_else(|| format!("there is no image {index}"))?;
    match (&json.buffer_view, &json.uri) {
        (Some(v), _) => doc
            .views()
            .nth(v.value())
            .map(ImageSource::View)
            .ok_or_else(|| format!("image {index} names a missing bufferView")),
        (None, Some(uri)) => Ok(ImageSource::Uri(uri)),
        (None, None) => Err(format!("image {index} has neither a uri nor a bufferView")),
    }
}

/// Runs `f`, turning a panic inside the gltf crate (whose accessors unwrap what its
/// validator may not have checked in a malformed file) into an error.
fn guarded<T>(f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|_| Err("malformed glTF (the gltf reader failed on it)".into()))
}

fn parse(bytes: &[u8]) -> Result<gltf::Gltf, String> {
    let unchecked = gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| format!("not a glTF 2.0 file: {e}"))?;
    if let Some(ext) = unchecked
        .extensions_required()
        .find(|e| !SUPPORTED.contains(e))
    {
        return Err(format!(
            "requires the extension {ext}, which photonfarm does not support (supported: {})",
            SUPPORTED.join(", ")
        ));
    }
    // gltf-json 1.4.1's validator indexes a primitive's POSITION accessor before checking
    // that it exists; check every attribute's accessor first.
    let root = unchecked.document.as_json();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let bad = prim
                .attributes
                .values()
                .chain(prim.indices.as_ref())
                .find(|a| a.value() >= root.accessors.len());
            if let Some(a) = bad {
                return Err(format!(
                    "invalid glTF: meshes[{m}].primitives[{p}] names accessor {}, of {}",
                    a.value(),
                    root.accessors.len()
                ));
            }
        }
    }
    // Any other panic of the validator on a malformed file is an error too.
    match std::panic::catch_unwind(|| gltf::Gltf::from_slice(bytes)) {
        Ok(r) => r.map_err(|e| format!("invalid glTF: {e}")),
        Err(_) => Err("invalid glTF (the glTF validator failed on it)".into()),
    }
}

/// The files besides `file` itself that a glTF file reads (external buffers and images), as
/// paths relative to the scene's folder: what a farm bundle must carry for it.
pub fn external_files(file: &str, bytes: &[u8]) -> Result<Vec<String>, String> {
    guarded(|| external_files_unguarded(file, bytes))
}

fn external_files_unguarded(file: &str, bytes: &[u8]) -> Result<Vec<String>, String> {
    let g = parse(bytes)?;
    let mut out = Vec::new();
    for b in g.buffers() {
        if let gltf::buffer::Source::Uri(u) = b.source() {
            if !u.starts_with("data:") {
                out.push(sibling(file, u));
            }
        }
    }
    for im in g.images() {
        if let Ok(ImageSource::Uri(uri)) = image_source(&g, im.index()) {
            if !uri.starts_with("data:") {
                out.push(sibling(file, uri));
            }
        }
    }
    out.dedup();
    Ok(out)
}

fn open(file: &str, assets: &dyn AssetSource) -> Result<Opened, String> {
    let bytes = assets.read(file)?;
    let g = parse(&bytes).map_err(|e| format!("{file}: {e}"))?;
    let mut buffers = Vec::new();
    for b in g.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => g
                .blob
                .clone()
                .ok_or_else(|| format!("{file}: buffer {} has no GLB chunk", b.index()))?,
            gltf::buffer::Source::Uri(u) => match data_uri(u) {
                Some(d) => d.map_err(|e| format!("{file}: buffer {}: {e}", b.index()))?,
                None => assets.read(&sibling(file, u))?,
            },
        };
        if data.len() < b.length() {
            return Err(format!(
                "{file}: buffer {} holds {} bytes, fewer than its byteLength {}",
                b.index(),
                data.len(),
                b.length()
            ));
        }
        buffers.push(data);
    }
    for v in g.views() {
        if v.offset()
            .checked_add(v.length())
            .is_none_or(|end| end > v.buffer().length())
        {
            return Err(format!(
                "{file}: bufferView {} reaches past the end of its buffer",
                v.index()
            ));
        }
    }
    Ok(Opened {
        doc: g.document,
        buffers,
        file: file.to_string(),
    })
}

/// glTF files opened once per scene build, however many objects and textures name them.
pub(crate) struct Cache<'a> {
    assets: &'a dyn AssetSource,
    files: RefCell<HashMap<String, Rc<Opened>>>,
}

impl<'a> Cache<'a> {
    pub(crate) fn new(assets: &'a dyn AssetSource) -> Self {
        Cache {
            assets,
            files: RefCell::new(HashMap::new()),
        }
    }

    /// Where every file is read from.
    pub(crate) fn assets(&self) -> &'a dyn AssetSource {
        self.assets
    }

    fn get(&self, file: &str) -> Result<Rc<Opened>, String> {
        if let Some(o) = self.files.borrow().get(file) {
            return Ok(o.clone());
        }
        let o = Rc::new(open(file, self.assets)?);
        self.files.borrow_mut().insert(file.to_string(), o.clone());
        Ok(o)
    }

    /// The encoded bytes of image `index` of `file`.
    pub(crate) fn image(&self, file: &str, index: u32) -> Result<Vec<u8>, String> {
        let o = self.get(file)?;
        guarded(|| match image_source(&o.doc, index as usize) {
            Ok(ImageSource::View(view)) => Ok(view_bytes(&o, &view).to_vec()),
            Ok(ImageSource::Uri(uri)) => match data_uri(uri) {
                Some(d) => d.map_err(|e| format!("image {index}: {e}")),
                None => self.assets.read(&sibling(&o.file, uri)),
            },
            Err(e) => Err(e),
        })
        .map_err(|e| format!("{file}: {e}"))
    }

    /// Flat positions, normals, texture coordinates (photonfarm's v-up) and triangle
    /// indices of the primitives of `mesh` (all of them, or only `primitive`).
    pub(crate) fn mesh(
        &self,
        file: &str,
        mesh: u32,
        primitive: Option<u32>,
    ) -> Result<Vec<super::mesh::OwnedMesh>, String> {
        let o = self.get(file)?;
        let m = o
            .doc
            .meshes()
            .nth(mesh as usize)
            .ok_or_else(|| format!("{file} has no mesh {mesh}"))?;
        let mut out = Vec::new();
        for p in m.primitives() {
            if primitive.is_some_and(|k| k as usize != p.index()) {
                continue;
            }
            out.push(
                guarded(|| read_primitive(&o, &p))
                    .map_err(|e| format!("{file}: mesh {mesh} primitive {}: {e}", p.index()))?,
            );
        }
        if out.is_empty() {
            return Err(match primitive {
                Some(k) => format!("{file}: mesh {mesh} has no primitive {k}"),
                None => format!("{file}: mesh {mesh} has no primitives"),
            });
        }
        Ok(out)
    }
}

fn view_bytes<'o>(o: &'o Opened, v: &gltf::buffer::View) -> &'o [u8] {
    // `open` checked every view against its buffer's length, and every buffer's data is at
    // least that long.
    &o.buffers[v.buffer().index()][v.offset()..v.offset() + v.length()]
}

/// Checks that an accessor's elements lie inside its view (the reader would silently stop
/// short otherwise).
fn check_accessor(
    a: &gltf::Accessor,
    what: &str,
    dims: gltf::accessor::Dimensions,
    types: &[gltf::accessor::DataType],
) -> Result<(), String> {
    // The reader assumes the types the specification requires (and panics otherwise).
    if a.dimensions() != dims || !types.contains(&a.data_type()) {
        return Err(format!(
            "{what} accessor {} is {:?} of {:?}, not {dims:?} of {types:?}",
            a.index(),
            a.dimensions(),
            a.data_type()
        ));
    }
    if a.count() == 0 {
        return Err(format!("{what} accessor {} is empty", a.index()));
    }
    if a.sparse().is_some() {
        return Err(format!(
            "{what} accessor {} is sparse, which is not supported",
            a.index()
        ));
    }
    let Some(v) = a.view() else {
        return Err(format!("{what} accessor {} has no bufferView", a.index()));
    };
    let size = a.size();
    let stride = v.stride().unwrap_or(size).max(size);
    let end = (a.count() - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(a.offset()))
        .and_then(|x| x.checked_add(size));
    if end.is_none_or(|e| e > v.length()) {
        return Err(format!(
            "{what} accessor {} reaches past the end of bufferView {}",
            a.index(),
            v.index()
        ));
    }
    Ok(())
}

fn read_primitive(o: &Opened, p: &gltf::Primitive) -> Result<super::mesh::OwnedMesh, String> {
    use gltf::accessor::{DataType::*, Dimensions::*};
    if p.mode() != gltf::mesh::Mode::Triangles {
        return Err(format!("mode {:?} is not triangles", p.mode()));
    }
    let get = |b: gltf::Buffer| o.buffers.get(b.index()).map(Vec::as_slice);
    let reader = p.reader(get);
    let pa = p
        .get(&gltf::Semantic::Positions)
        .ok_or("it has no POSITION")?;
    check_accessor(&pa, "POSITION", Vec3, &[F32])?;
    let positions: Vec<f32> = reader
        .read_positions()
        .ok_or("its POSITION is not readable")?
        .flatten()
        .collect();
    let n = positions.len() / 3;
    let mut normals = Vec::new();
    if let Some(a) = p.get(&gltf::Semantic::Normals) {
        check_accessor(&a, "NORMAL", Vec3, &[F32])?;
        normals = reader
            .read_normals()
            .into_iter()
            .flatten()
            .flatten()
            .collect();
        if normals.len() != positions.len() {
            normals.clear();
        }
    }
    let mut uvs = Vec::new();
    if let Some(a) = p.get(&gltf::Semantic::TexCoords(0)) {
        check_accessor(&a, "TEXCOORD_0", Vec2, &[F32, U8, U16])?;
        if let Some(t) = reader.read_tex_coords(0) {
            // glTF's v runs down the image, photonfarm's (OBJ's) up.
            uvs = t.into_f32().flat_map(|[u, v]| [u, 1.0 - v]).collect();
        }
        if uvs.len() != 2 * n {
            uvs.clear();
        }
    }
    let indices: Vec<u32> = match p.indices() {
        Some(a) => {
            check_accessor(&a, "indices", Scalar, &[U8, U16, U32])?;
            reader
                .read_indices()
                .ok_or("its indices are not readable")?
                .into_u32()
                .collect()
        }
        None => (0..n as u32).collect(),
    };
    if let Some(i) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {i} is past its {n} vertices"));
    }
    if !indices.len().is_multiple_of(3) {
        return Err(format!(
            "{} indices do not make whole triangles",
            indices.len()
        ));
    }
    Ok((positions, normals, uvs, indices))
}

/// An imported scene and what was substituted on the way.
pub struct Imported {
    pub desc: SceneDesc,
    pub warnings: Vec<String>,
}

/// Imports the glTF file `file` (a path relative to `assets`' folder, as the scene will name
/// it); `label` names it in messages.
pub fn import(file: &str, label: &str, assets: &dyn AssetSource) -> Result<Imported, SceneError> {
    let err = |message: String| SceneError {
        file: label.to_string(),
        line: None,
        column: None,
        field: String::new(),
        message,
    };
    let cache = Cache::new(assets);
    let o = cache.get(file).map_err(|e| {
        // `open` names the file; the label already does.
        err(e
            .strip_prefix(&format!("{file}: "))
            .unwrap_or(&e)
            .to_string())
    })?;
    let mut im = Importer {
        doc: &o.doc,
        file,
        label,
        desc: SceneDesc {
            camera: CameraDesc {
                eye: Vec3::ZERO,
                target: -Vec3::Z,
                up: Vec3::Y,
                fov_deg: 45.0,
                width: 640,
                height: 480,
                aperture_radius: 0.0,
                focus_distance: None,
            },
            render: Default::default(),
            materials: BTreeMap::new(),
            objects: Vec::new(),
            lights: Vec::new(),
            background: None,
        },
        materials: HashMap::new(),
        warnings: Vec::new(),
        camera: None,
        bounds: (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
    };
    guarded(|| im.run()).map_err(err)?;
    let mut warnings = im.warnings;
    warnings.dedup();
    Ok(Imported {
        desc: im.desc,
        warnings,
    })
}

impl Importer<'_> {
    fn run(&mut self) -> Result<(), String> {
        let label = self.label;
        let scene = self
            .doc
            .default_scene()
            .or_else(|| self.doc.scenes().next())
            .ok_or("the file has no scene")?;
        for node in scene.nodes() {
            self.node(&node, Mat4::IDENTITY, 0)?;
        }
        if self.desc.objects.is_empty() {
            return Err(format!(
                "scene {} has no triangle meshes to render",
                scene.index()
            ));
        }
        match self.camera.take() {
            Some(c) => self.desc.camera = c,
            None => {
                let (lo, hi) = self.bounds;
                let c = 0.5 * (lo + hi);
                let r = 0.5 * (hi - lo).length();
                let d = r / (22.5f32.to_radians().tan()) * 1.1;
                self.desc.camera.eye = c + Vec3::new(0.0, 0.0, d.max(1e-3));
                self.desc.camera.target = c;
                self.warnings.push(format!(
                    "{label}: the scene has no camera; a 45° view from +z frames the whole scene"
                ));
            }
        }
        if self.desc.lights.is_empty() && self.desc.objects.iter().all(|o| o.emission.is_none()) {
            self.warnings.push(format!(
                "{label}: the scene has no lights (KHR_lights_punctual) and no emissive material; \
             the image will be black"
            ));
        }
        Ok(())
    }
}

struct Importer<'a> {
    doc: &'a gltf::Document,
    file: &'a str,
    label: &'a str,
    desc: SceneDesc,
    /// glTF material index (None: the default material) → photonfarm material name,
    /// emission and two-sidedness.
    materials: HashMap<Option<usize>, (String, Option<Vec3>, bool)>,
    warnings: Vec<String>,
    camera: Option<CameraDesc>,
    /// World bounds of every imported vertex (for a default camera).
    bounds: (Vec3, Vec3),
}

fn matrix_desc(m: Mat4) -> Option<TransformDesc> {
    (m != Mat4::IDENTITY).then(|| TransformDesc {
        matrix: Some(m.transpose().to_cols_array_2d()),
        ..Default::default()
    })
}

impl Importer<'_> {
    fn warn(&mut self, what: String) {
        let w = format!("{}: {what}", self.file);
        if !self.warnings.contains(&w) {
            self.warnings.push(w);
        }
    }

    fn node(&mut self, node: &gltf::Node, parent: Mat4, depth: usize) -> Result<(), String> {
        if depth > MAX_NODE_DEPTH {
            return Err(format!(
                "the node tree is deeper than {MAX_NODE_DEPTH} (node {} is in a cycle?)",
                node.index()
            ));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if !world.is_finite() {
            return Err(format!(
                "node {}: its transform is not finite",
                node.index()
            ));
        }
        let label = match node.name() {
            Some(n) => format!("node {} ({n})", node.index()),
            None => format!("node {}", node.index()),
        };
        if let Some(mesh) = node.mesh() {
            if node.skin().is_some() {
                self.warn(format!(
                    "{label}: skinning is ignored (the bind pose renders)"
                ));
            }
            if mesh
                .primitives()
                .any(|p| p.morph_targets().next().is_some())
            {
                self.warn(format!("{label}: morph targets are ignored"));
            }
            for p in mesh.primitives() {
                if p.mode() != gltf::mesh::Mode::Triangles {
                    self.warn(format!(
                        "{label}: mesh {} primitive {} is drawn as {:?}, not triangles; skipped",
                        mesh.index(),
                        p.index(),
                        p.mode()
                    ));
                    continue;
                }
                let b = p.bounding_box();
                let (lo, hi) = (Vec3::from(b.min), Vec3::from(b.max));
                for k in 0..8 {
                    let c = Vec3::new(
                        if k & 1 == 0 { lo.x } else { hi.x },
                        if k & 2 == 0 { lo.y } else { hi.y },
                        if k & 4 == 0 { lo.z } else { hi.z },
                    );
                    let w = world.transform_point3(c);
                    self.bounds = (self.bounds.0.min(w), self.bounds.1.max(w));
                }
                let (material, emission, two_sided) = self.material(p.material())?;
                self.desc.objects.push(ObjectDesc {
                    name: Some(match mesh.name() {
                        Some(n) => format!("{n}.{}", p.index()),
                        None => format!("mesh{}.{}", mesh.index(), p.index()),
                    }),
                    shape: ShapeDesc::Gltf {
                        file: self.file.to_string(),
                        mesh: mesh.index() as u32,
                        primitive: Some(p.index() as u32),
                        smooth: true,
                    },
                    material,
                    emission,
                    two_sided,
                    transform: matrix_desc(world),
                });
            }
        }
        if let Some(cam) = node.camera() {
            self.camera_node(&cam, world, &label)?;
        }
        if let Some(light) = node.light() {
            self.light(&light, world, &label)?;
        }
        for child in node.children() {
            self.node(&child, world, depth + 1)?;
        }
        Ok(())
    }

    fn camera_node(&mut self, cam: &gltf::Camera, world: Mat4, label: &str) -> Result<(), String> {
        if self.camera.is_some() {
            self.warn(format!(
                "{label}: more than one camera; the first one in the node tree is used"
            ));
            return Ok(());
        }
        let gltf::camera::Projection::Perspective(p) = cam.projection() else {
            return Err(format!(
                "{label}: camera {} is orthographic; only perspective cameras are supported",
                cam.index()
            ));
        };
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(-Vec3::Z).normalize_or_zero();
        let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
        if forward == Vec3::ZERO || up == Vec3::ZERO {
            return Err(format!("{label}: the camera's transform is singular"));
        }
        let width = 640u32;
        let height = match p.aspect_ratio() {
            Some(a) if a.is_finite() && a > 0.0 => ((width as f32 / a).round() as u32).max(1),
            _ => 480,
        };
        self.camera = Some(CameraDesc {
            eye,
            target: eye + forward,
            up,
            fov_deg: p.yfov().to_degrees(),
            width,
            height,
            aperture_radius: 0.0,
            focus_distance: None,
        });
        Ok(())
    }

    fn light(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        world: Mat4,
        label: &str,
    ) -> Result<(), String> {
        use gltf::khr_lights_punctual::Kind;
        let power = Vec3::from(light.color()) * light.intensity();
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(-Vec3::Z).normalize_or_zero();
        if light.range().is_some() {
            self.warn(format!(
                "{label}: a light's range is ignored (light falls off as 1/r² everywhere)"
            ));
        }
        let l = match light.kind() {
            Kind::Point => LightDesc::Point {
                position,
                intensity: power,
            },
            Kind::Directional => LightDesc::Directional {
                direction,
                irradiance: power,
            },
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => LightDesc::Spot {
                position,
                target: position + direction,
                intensity: power,
                cone_deg: outer_cone_angle.to_degrees(),
                falloff_start_deg: inner_cone_angle.to_degrees(),
            },
        };
        self.desc.lights.push(l);
        Ok(())
    }

    /// The photonfarm material (created on first use) of a glTF material.
    fn material(&mut self, m: gltf::Material) -> Result<(String, Option<Vec3>, bool), String> {
        if let Some(known) = self.materials.get(&m.index()) {
            return Ok(known.clone());
        }
        let name = match (m.index(), m.name()) {
            (None, _) => "gltf-default".to_string(),
            (Some(i), Some(n)) => format!("{i}-{n}"),
            (Some(i), None) => format!("material{i}"),
        };
        let what = format!("material `{name}`");
        let pbr = m.pbr_metallic_roughness();
        let base = pbr.base_color_factor();
        let base_rgb = Vec3::new(base[0], base[1], base[2]);
        if base[3] < 1.0 || m.alpha_mode() != gltf::material::AlphaMode::Opaque {
            self.warn(format!(
                "{what}: alpha (transparency by coverage) is ignored"
            ));
        }
        let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
        let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
        if pbr.metallic_roughness_texture().is_some() {
            self.warn(format!(
                "{what}: the metallic-roughness texture is ignored (its factors are used)"
            ));
        }
        if m.normal_texture().is_some() || m.occlusion_texture().is_some() {
            self.warn(format!("{what}: normal and occlusion textures are ignored"));
        }
        if metallic > 0.0 && metallic < 1.0 {
            self.warn(format!(
                "{what}: metallic {metallic} is rounded to {}",
                if metallic >= 0.5 { 1 } else { 0 }
            ));
        }
        let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
        let ior = m.ior().unwrap_or(1.5);
        let desc = if transmission >= 0.5 {
            if roughness > 0.0 {
                self.warn(format!(
                    "{what}: rough transmission is rendered smooth (roughness {roughness})"
                ));
            }
            let thick = m.volume().is_some_and(|v| v.thickness_factor() > 0.0);
            if thick {
                MaterialDesc::Dielectric {
                    ior,
                    tint: base_rgb,
                }
            } else {
                MaterialDesc::ThinDielectric {
                    ior,
                    tint: base_rgb,
                }
            }
        } else if metallic >= 0.5 {
            if pbr.base_color_texture().is_some() {
                self.warn(format!(
                    "{what}: a metal's base colour texture is ignored (its factor is used)"
                ));
            }
            MaterialDesc::Conductor {
                f0: base_rgb,
                roughness,
            }
        } else {
            let diffuse = match pbr.base_color_texture() {
                Some(info) => Albedo::Texture(self.texture(&info, base_rgb, &what)?),
                None => Albedo::Colour(base_rgb),
            };
            MaterialDesc::Plastic {
                diffuse,
                specular: Vec3::ONE,
                ior,
                roughness,
            }
        };
        if m.emissive_texture().is_some() {
            self.warn(format!(
                "{what}: the emissive texture is ignored (its factor is used)"
            ));
        }
        let emission = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
        let emission = (emission != Vec3::ZERO).then_some(emission);
        self.desc.materials.insert(name.clone(), desc);
        let entry = (name, emission, m.double_sided());
        self.materials.insert(m.index(), entry.clone());
        Ok(entry)
    }

    fn texture(
        &mut self,
        info: &gltf::texture::Info,
        scale: Vec3,
        what: &str,
    ) -> Result<TextureRef, String> {
        use gltf::texture::WrappingMode;
        if info.tex_coord() != 0 {
            self.warn(format!(
                "{what}: the base colour texture reads TEXCOORD_{}; TEXCOORD_0 is used",
                info.tex_coord()
            ));
        }
        let t = info.texture();
        let s = t.sampler();
        if s.wrap_s() != WrappingMode::Repeat || s.wrap_t() != WrappingMode::Repeat {
            self.warn(format!(
                "{what}: the texture's wrap mode is rendered as repeat"
            ));
        }
        let image = t.source();
        Ok(match image_source(self.doc, image.index())? {
            ImageSource::Uri(uri) if !uri.starts_with("data:") => TextureRef {
                texture: sibling(self.file, uri),
                scale,
                image: None,
            },
            _ => TextureRef {
                texture: self.file.to_string(),
                scale,
                image: Some(image.index() as u32),
            },
        })
    }
}
