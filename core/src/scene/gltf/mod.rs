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
    Albedo, AlphaDesc, CameraDesc, LightDesc, MaterialDesc, ObjectDesc, PbrDesc, SceneDesc,
    ShapeDesc, TextureRef, TransformDesc,
};
use super::{AssetSource, SceneError};
use base64::Engine;
use glam::{Mat4, Vec3};
use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::rc::Rc;

mod import;
mod read;

use import::*;
pub use import::{default_sky, framing_camera, DEFAULT_SKY};
use read::*;

/// Extensions this importer reads (a file that requires any other is refused).
const SUPPORTED: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_volume",
    "KHR_materials_emissive_strength",
    "KHR_materials_specular",
    "KHR_materials_clearcoat",
    "KHR_texture_transform",
];

/// Deepest node tree accepted (a cycle is invalid glTF; this stops one).
const MAX_NODE_DEPTH: usize = 256;

/// `uri` (percent-encoded, relative to `file`'s folder) as a path relative to the scene's
/// folder, with `/` separators: the key a bundle stores it under.
pub fn sibling(file: &str, uri: &str) -> String {
    let uri = percent_encoding::percent_decode_str(uri).decode_utf8_lossy();
    match file.rfind('/') {
        Some(i) => format!("{}/{}", &file[..i], uri),
        None => uri.into_owned(),
    }
}

/// The files besides `file` itself that a glTF file reads (external buffers and images), as
/// paths relative to the scene's folder: what a farm bundle must carry for it.
pub fn external_files(file: &str, bytes: &[u8]) -> Result<Vec<String>, String> {
    guarded(|| external_files_unguarded(file, bytes))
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
                filter: Default::default(),
                ortho_height: None,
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
            groups: BTreeMap::new(),
            instances: Vec::new(),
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
