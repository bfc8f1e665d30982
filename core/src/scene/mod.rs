//! Scenes: the file format (`format`), parsing (this module) and validation (`build`)
//! into the render-ready [`Scene`].

mod build;
mod check;
pub mod format;
mod hit;
pub use hit::Intersection;
pub mod gltf;
mod mesh;
pub mod mitsuba;
pub mod params;
pub mod ply;
pub mod serialized;

pub use build::build;
use build::transform;
use check::Ctx;
pub use params::ScalarParam;

use crate::accel::Bvh;
use crate::camera::Camera;
use crate::light::Light;
use crate::materials::Material;
use crate::math::Distribution1D;
use crate::texture::TexSlot;
use crate::Rgb;
use format::*;
use glam::{Mat4, Vec3};
use std::fmt;
use std::path::{Path, PathBuf};

/// A scene error: where (file, line/column when the parser knows it, field path) and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct SceneError {
    pub file: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Path of the offending field, like `objects[2].shape.sphere.radius`.
    pub field: String,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        if !self.field.is_empty() {
            write!(f, ": field `{}`", self.field)?;
        }
        write!(f, ": {}", self.message)
    }
}

/// Where a scene's assets (meshes) come from: the filesystem next to the scene
/// file, or an uploaded bundle on the farm.
pub trait AssetSource {
    fn read(&self, path: &str) -> Result<Vec<u8>, String>;
}

/// Reads assets relative to a folder.
pub struct DirAssets(pub PathBuf);

impl AssetSource for DirAssets {
    fn read(&self, path: &str) -> Result<Vec<u8>, String> {
        let p = self.0.join(path);
        std::fs::read(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    }
}

/// Per-object data looked up at hits.
#[derive(Clone, Debug)]
pub struct Object {
    pub name: String,
    pub material: u32,
    pub light: Option<u32>,
    pub two_sided: bool,
    /// The object standing for this one's back side, when it has its own material: an
    /// object without primitives whose material is the back's (`Shading::new` switches to
    /// it, so light vertices and photons keep the side they were on).
    pub back: Option<u32>,
}

/// A render-ready scene: validated, in world space, with its BVH built.
pub struct Scene {
    pub camera: Camera,
    pub materials: Vec<Material>,
    pub material_names: Vec<String>,
    pub objects: Vec<Object>,
    pub bvh: Bvh,
    /// Groups placed by instances (the BVH's second level); empty for most scenes.
    pub instances: crate::instance::Instances,
    pub lights: Vec<Light>,
    /// Light selection by power (luminance of phi), shared by photon emission and direct lighting.
    pub light_distr: Distribution1D,
    /// A padded box around each area light (`may_hit_emitter`).
    pub emitter_bounds: Vec<(Vec3, Vec3)>,
    /// The index in `lights` of the environment light, if there is one.
    pub environment: Option<u32>,
    /// Texture coordinates of triangles that have them (`Primitive::uv` indexes this).
    pub uvs: Vec<[glam::Vec2; 3]>,
    /// Vertex colours (glTF's COLOR_0), parallel to `uvs`; empty when no mesh has any.
    pub vertex_colours: Vec<[Rgb; 3]>,
    /// Rotated (or mirrored) spheres' axes, as the columns of an orthonormal matrix: their
    /// texture coordinates and tangents follow them (`Primitive::uv` indexes this).
    pub sphere_axes: Vec<glam::Mat3>,
    pub textures: Vec<crate::texture::Texture>,
    /// Per material: the textures it reads at hits.
    pub material_maps: Vec<MaterialMaps>,
    /// Whether any material has alpha coverage (rays then test it at every candidate hit).
    pub has_cutouts: bool,
    pub background: Rgb,
    pub bounds: (Vec3, Vec3),
    pub bvh_build_seconds: f64,
    /// World position of the render-space origin (the camera's eye): render space = world − origin.
    pub world_origin: glam::DVec3,
}

/// The textures a material reads at a hit.
#[derive(Clone, Debug, Default)]
pub struct MaterialMaps {
    /// Multiplies the albedo (diffuse, plastic) or base colour (pbr).
    pub base: Option<TexSlot>,
    /// glTF's metallic (blue) and roughness (green) with the factors they multiply.
    pub metallic_roughness: Option<(TexSlot, f32, f32)>,
    /// The shading normal's map.
    pub normal: Option<NormalMap>,
    /// α from the texel's luminance (conductor, rough dielectric, plastic): along and
    /// across the tangent, along it only, across it only.
    pub alpha: Option<TexSlot>,
    pub alpha_u: Option<TexSlot>,
    pub alpha_v: Option<TexSlot>,
    /// Multiplies the specular colour (conductor, mirror, dielectrics, plastics).
    pub specular: Option<TexSlot>,
    /// Multiplies a dielectric's transmitted light.
    pub transmission: Option<TexSlot>,
    /// A conductor's η and k (colours), or a thin principled sheet's η (luminance).
    pub eta: Option<TexSlot>,
    pub k: Option<TexSlot>,
    pub cutout: Option<Cutout>,
    /// Scalar parameters from textures' luminance (the principled BSDFs' weights).
    pub params: Vec<(ScalarParam, TexSlot)>,
    /// A blend's weight texture and its two materials' maps.
    pub blend: Option<Box<BlendMaps>>,
}

impl MaterialMaps {
    /// Whether any parameter besides the base colour comes from a texture.
    fn has_parameters(&self) -> bool {
        self.alpha.is_some()
            || self.alpha_u.is_some()
            || self.alpha_v.is_some()
            || self.specular.is_some()
            || self.transmission.is_some()
            || self.eta.is_some()
            || self.k.is_some()
            || !self.params.is_empty()
    }
}

#[derive(Clone, Debug, Default)]
pub struct BlendMaps {
    /// The weight from the texel's luminance (else the material's own weight).
    pub weight: Option<TexSlot>,
    pub materials: [MaterialMaps; 2],
}

/// Where a material's shading normal comes from, besides the mesh's normals.
#[derive(Clone, Copy, Debug)]
pub enum NormalMap {
    /// A tangent-space normal map, its x, y scale, and its convention: glTF's (the
    /// bitangent's sign follows the texture coordinates) or Mitsuba's (the bitangent is
    /// n × t, and the light side is shadowed: `Shading::bump_shadowing`).
    Tangent {
        slot: TexSlot,
        scale: f32,
        gltf: bool,
    },
    /// A height map (luminance texels) times `scale` (`BumpMappedDesc`), as Mitsuba's.
    Bump { slot: TexSlot, scale: f32 },
}

impl NormalMap {
    /// Whether light arriving at the mapped normal is shadowed as in Mitsuba 3.
    pub fn shadows(&self) -> bool {
        !matches!(self, NormalMap::Tangent { gltf: true, .. })
    }
}

/// Alpha coverage: the surface is absent where factor × texture alpha < cutoff.
#[derive(Clone, Copy, Debug)]
pub struct Cutout {
    pub factor: f32,
    pub texture: Option<TexSlot>,
    pub cutoff: f32,
}

impl Scene {
    /// The environment's radiance arriving along an escaped ray's direction `w`, and light
    /// sampling's solid-angle density of that direction (the light pick included): what a
    /// BSDF-sampled ray that leaves the scene weighs against. Zero without an environment.
    pub fn escaped(&self, w: Vec3) -> (Rgb, f32) {
        match self.environment {
            Some(k) => {
                let (le, pdf) = self.lights[k as usize].environment(w.normalize());
                (le, self.light_distr.pmf(k as usize) * pdf)
            }
            None => (Rgb::ZERO, 0.0),
        }
    }

    pub fn material(&self, object: u32) -> &Material {
        &self.materials[self.objects[object as usize].material as usize]
    }

    /// The material of `object` at texture coordinates `uv` with vertex colour `colour`: its
    /// own, or a copy with its textures' texels (times the material's factors) in it.
    pub fn material_at(
        &self,
        object: u32,
        uv: glam::Vec2,
        colour: Rgb,
    ) -> std::borrow::Cow<'_, Material> {
        let k = self.objects[object as usize].material as usize;
        self.resolve(&self.materials[k], &self.material_maps[k], uv, colour)
    }

    /// `m` with the texels of `maps` at `uv` and the vertex colour in it.
    fn resolve<'a>(
        &self,
        m: &'a Material,
        maps: &MaterialMaps,
        uv: glam::Vec2,
        colour: Rgb,
    ) -> std::borrow::Cow<'a, Material> {
        use std::borrow::Cow;
        if let Material::Blend(b) = m {
            if maps.blend.is_none() && colour == Rgb::ONE {
                return Cow::Borrowed(m);
            }
            let plain = [MaterialMaps::default(), MaterialMaps::default()];
            let (weight, child_maps) = match &maps.blend {
                Some(bm) => (
                    bm.weight
                        .map_or(b.weight, |s| s.lookup(&self.textures, uv).x.clamp(0.0, 1.0)),
                    &bm.materials,
                ),
                None => (b.weight, &plain),
            };
            let [m0, m1] = &b.materials;
            return Cow::Owned(Material::Blend(Box::new(crate::materials::Blend {
                weight,
                materials: [
                    self.resolve(m0, &child_maps[0], uv, colour).into_owned(),
                    self.resolve(m1, &child_maps[1], uv, colour).into_owned(),
                ],
            })));
        }
        if maps.base.is_none()
            && maps.metallic_roughness.is_none()
            && !maps.has_parameters()
            && colour == Rgb::ONE
        {
            return Cow::Borrowed(m);
        }
        let tint = match maps.base {
            Some(slot) => slot.lookup(&self.textures, uv) * colour,
            None => colour,
        };
        let tinted = self.tinted(m, maps, uv, tint);
        if !maps.has_parameters() {
            return tinted;
        }
        Cow::Owned(self.textured_parameters(tinted.into_owned(), maps, uv))
    }

    /// `m` with its base texture's texel and the vertex colour (`tint`) in it.
    fn tinted<'a>(
        &self,
        m: &'a Material,
        maps: &MaterialMaps,
        uv: glam::Vec2,
        tint: Rgb,
    ) -> std::borrow::Cow<'a, Material> {
        use std::borrow::Cow;
        match m {
            Material::Diffuse(d) => Cow::Owned(Material::Diffuse(crate::materials::Diffuse {
                albedo: d.albedo * tint,
            })),
            Material::SmoothPlastic(p) => {
                Cow::Owned(Material::SmoothPlastic(crate::materials::SmoothPlastic {
                    diffuse: p.diffuse * tint,
                    ..p.clone()
                }))
            }
            Material::PrincipledThin(p) => {
                Cow::Owned(Material::PrincipledThin(crate::materials::PrincipledThin {
                    base: p.base * tint,
                    ..p.clone()
                }))
            }
            Material::Principled(p) => {
                Cow::Owned(Material::Principled(crate::materials::Principled {
                    base: p.base * tint,
                    ..p.clone()
                }))
            }
            Material::RoughPlastic(p) => {
                Cow::Owned(Material::RoughPlastic(crate::materials::RoughPlastic {
                    diffuse: p.diffuse * tint,
                    ..p.clone()
                }))
            }
            Material::Plastic(p) => Cow::Owned(Material::Plastic(crate::materials::Plastic {
                diffuse: p.diffuse * tint,
                ..p.clone()
            })),
            Material::Pbr(p) => {
                let mut q = p.clone();
                q.base *= tint;
                if let Some((slot, metallic, roughness)) = maps.metallic_roughness {
                    let t = slot.lookup(&self.textures, uv);
                    q.metallic = (metallic * t.z).clamp(0.0, 1.0);
                    let r = (roughness * t.y).clamp(0.0, 1.0);
                    q.alpha = (r * r).max(crate::materials::MIN_ALPHA);
                }
                Cow::Owned(Material::Pbr(q))
            }
            m => Cow::Borrowed(m),
        }
    }

    /// `m` with its texture-driven parameters (α, tints, complex index, weights) at `uv`.
    fn textured_parameters(
        &self,
        mut m: Material,
        maps: &MaterialMaps,
        uv: glam::Vec2,
    ) -> Material {
        use crate::materials::MIN_ALPHA;
        let texel = |s: Option<TexSlot>| s.map(|s| s.lookup(&self.textures, uv));
        let alpha = |s: Option<TexSlot>| texel(s).map(|t| t.x.clamp(MIN_ALPHA, 1.0));
        let (a_u, a_v) = (
            alpha(maps.alpha_u).or(alpha(maps.alpha)),
            alpha(maps.alpha_v).or(alpha(maps.alpha)),
        );
        let spec = texel(maps.specular).unwrap_or(Rgb::ONE);
        let trans = texel(maps.transmission).unwrap_or(Rgb::ONE);
        let (eta, k) = (texel(maps.eta), texel(maps.k));
        // A textured η or k completes the other from the material's (Mitsuba's 0 and 1).
        let complex = |eta_k: &mut Option<(Rgb, Rgb)>| {
            if eta.is_some() || k.is_some() {
                let (e0, k0) = eta_k.unwrap_or((Rgb::ZERO, Rgb::ONE));
                *eta_k = Some((eta.unwrap_or(e0), k.unwrap_or(k0)));
            }
        };
        match &mut m {
            Material::Conductor(c) => {
                c.alpha = a_u.unwrap_or(c.alpha);
                c.alpha_v = a_v.unwrap_or(c.alpha_v);
                c.f0 *= spec;
                complex(&mut c.eta_k);
            }
            Material::Mirror(c) => {
                c.reflectance *= spec;
                complex(&mut c.eta_k);
            }
            Material::Dielectric(d) => {
                d.reflect_tint *= spec;
                d.tint *= trans;
            }
            Material::ThinDielectric(d) => {
                d.reflect_tint *= spec;
                d.tint *= trans;
            }
            Material::RoughDielectric(d) => {
                d.alpha = a_u.unwrap_or(d.alpha);
                d.alpha_v = a_v.unwrap_or(d.alpha_v);
                d.reflect_tint *= spec;
                d.transmit_tint *= trans;
            }
            Material::Plastic(p) => {
                p.alpha = a_u.unwrap_or(p.alpha);
                p.specular *= spec;
            }
            Material::SmoothPlastic(p) => p.specular *= spec,
            Material::RoughPlastic(p) => p.specular *= spec,
            // Mitsuba's principledthin reads its η as a scalar (the texel's luminance).
            Material::PrincipledThin(p) => {
                if let Some(e) = eta.filter(|e| e.x.is_finite()) {
                    p.eta = e.x.max(1e-3);
                }
            }
            _ => {}
        }
        for (param, slot) in &maps.params {
            param.apply(&mut m, slot.lookup(&self.textures, uv).x);
        }
        m
    }

    /// Centre and radius of the scene's bounding sphere.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let c = 0.5 * (self.bounds.0 + self.bounds.1);
        (
            c,
            (0.5 * (self.bounds.1 - self.bounds.0).length()).max(1e-30),
        )
    }

    /// Total power of all lights (luminance).
    pub fn total_power(&self) -> f64 {
        self.light_distr.total()
    }

    /// Reads, parses and validates a scene file of any format [`load_file`] reads; assets
    /// resolve next to it.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let desc = load_file(path)?.desc;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        build(&desc, &path.display().to_string(), &DirAssets(dir))
    }
}

/// A scene file read by its extension: photonfarm's JSON, or a Mitsuba 3 XML file imported
/// (`mitsuba.rs`), with the warnings of what the import substituted.
pub struct LoadedScene {
    pub desc: SceneDesc,
    pub warnings: Vec<String>,
}

/// Reads and parses the scene file at `path` (`.xml`: Mitsuba 3; anything else: JSON).
/// Files the scene names are relative to its folder in both.
pub fn load_file(path: &std::path::Path) -> Result<LoadedScene, SceneError> {
    load_file_with(path, &[])
}

/// `load_file` with values for a Mitsuba file's `$name` parameters (as Mitsuba's `-D`); a
/// JSON scene has no parameters, so giving any is an error.
pub fn load_file_with(
    path: &std::path::Path,
    params: &[(String, String)],
) -> Result<LoadedScene, SceneError> {
    let name = path.display().to_string();
    let is_xml = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"));
    if !is_xml && !params.is_empty() {
        return Err(SceneError {
            file: name,
            line: None,
            column: None,
            field: String::new(),
            message: "parameters (--define) are for Mitsuba XML scenes; a JSON scene has none"
                .into(),
        });
    }
    if is_xml {
        let im = mitsuba::import_file(path, params)?;
        return Ok(LoadedScene {
            desc: im.desc,
            warnings: im.warnings,
        });
    }
    let is_gltf = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
    if is_gltf {
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let file = path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let im = gltf::import(&file, &name, &DirAssets(dir))?;
        return Ok(LoadedScene {
            desc: im.desc,
            warnings: im.warnings,
        });
    }
    let src = std::fs::read_to_string(path).map_err(|e| SceneError {
        file: name.clone(),
        line: None,
        column: None,
        field: String::new(),
        message: format!("cannot read scene file: {e}"),
    })?;
    Ok(LoadedScene {
        desc: parse(&src, &name)?,
        warnings: Vec::new(),
    })
}

/// The matrix of a transform description, validated as the scene builder validates it.
pub fn transform_matrix(t: &Option<format::TransformDesc>) -> Result<Mat4, SceneError> {
    build::transform(&Ctx { file: "" }, "transform", t)
}

/// Parses scene JSON into its typed description; errors carry line, column and field path.
pub fn parse(src: &str, file: &str) -> Result<SceneDesc, SceneError> {
    let de = &mut serde_json::Deserializer::from_str(src);
    let result: Result<SceneDesc, _> = serde_path_to_error::deserialize(de);
    result.map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        let (line, column) = (inner.line(), inner.column());
        let mut message = inner.to_string();
        // serde_json appends " at line L column C"; we print it in front instead.
        if let Some(i) = message.rfind(" at line ") {
            message.truncate(i);
        }
        SceneError {
            file: file.to_string(),
            line: (line > 0).then_some(line),
            column: (line > 0).then_some(column),
            field: if field == "." { String::new() } else { field },
            message,
        }
    })
}

/// The files a material names (its textures, a cutout's and its inner material's), with the
/// field that names each, under `prefix`.
fn material_files<'a>(prefix: &str, m: &'a format::MaterialDesc, out: &mut Vec<(String, &'a str)>) {
    use format::{Albedo, MaterialDesc};
    // The materials whose one texture is their base colour: its field.
    let base = match m {
        MaterialDesc::Diffuse { albedo } => Some(("diffuse.albedo", albedo)),
        MaterialDesc::SmoothPlastic { diffuse, .. } => Some(("smooth_plastic.diffuse", diffuse)),
        MaterialDesc::Plastic { diffuse, .. } => Some(("plastic.diffuse", diffuse)),
        MaterialDesc::RoughPlastic { diffuse, .. } => Some(("rough_plastic.diffuse", diffuse)),
        MaterialDesc::Principled(p) => Some(("principled.base_colour", &p.base_colour)),
        MaterialDesc::PrincipledThin(p) => Some(("principled_thin.base_colour", &p.base_colour)),
        _ => None,
    };
    if let Some((field, Albedo::Texture(t))) = base {
        out.push((format!("{prefix}.{field}.texture"), t.texture.as_str()));
    }
    for (name, t) in format::principled_textures(m) {
        out.push((format!("{prefix}.{name}.texture"), t.texture.as_str()));
    }
    match m {
        MaterialDesc::Pbr(p) => {
            let f = |what: &str| format!("{prefix}.pbr.{what}.texture");
            if let Albedo::Texture(t) = &p.base_colour {
                out.push((f("base_colour"), t.texture.as_str()));
            }
            for (what, t) in [
                ("metallic_roughness", p.metallic_roughness.as_ref()),
                ("normal_map", p.normal_map.as_ref()),
                ("alpha", p.alpha.as_ref().and_then(|a| a.texture.as_ref())),
            ] {
                if let Some(t) = t {
                    out.push((f(what), t.texture.as_str()));
                }
            }
        }
        MaterialDesc::Cutout(c) => {
            if let Some(t) = &c.alpha.texture {
                out.push((format!("{prefix}.cutout.alpha.texture"), t.texture.as_str()));
            }
            material_files(&format!("{prefix}.cutout.material"), &c.material, out);
        }
        MaterialDesc::NormalMapped(n) => {
            let f = format!("{prefix}.normal_mapped");
            out.push((
                format!("{f}.normal_map.texture"),
                n.normal_map.texture.as_str(),
            ));
            material_files(&format!("{f}.material"), &n.material, out);
        }
        MaterialDesc::BumpMapped(b) => {
            let f = format!("{prefix}.bump_mapped");
            out.push((format!("{f}.height.texture"), b.height.texture.as_str()));
            material_files(&format!("{f}.material"), &b.material, out);
        }
        MaterialDesc::Textured(t) => {
            let f = format!("{prefix}.textured");
            for (what, tex) in t.slots() {
                if let Some(tex) = tex {
                    out.push((format!("{f}.{what}.texture"), tex.texture.as_str()));
                }
            }
            material_files(&format!("{f}.material"), &t.material, out);
        }
        MaterialDesc::Blend(b) => {
            let f = format!("{prefix}.blend");
            if let format::Weight::Texture(t) = &b.weight {
                out.push((format!("{f}.weight.texture"), t.texture.as_str()));
            }
            for (i, m) in b.materials.iter().enumerate() {
                material_files(&format!("{f}.materials[{i}]"), m, out);
            }
        }
        _ => {}
    }
}

impl SceneDesc {
    /// Every file the scene names (textures, meshes, environment maps), with the field that
    /// names it, in scene order: what a bundle must carry.
    pub fn asset_files(&self) -> Vec<(String, &str)> {
        let mut out = Vec::new();
        for (name, m) in &self.materials {
            material_files(&format!("materials.{name}"), m, &mut out);
        }
        let grouped = self.groups.iter().flat_map(|(g, members)| {
            members
                .iter()
                .enumerate()
                .map(move |(i, o)| (format!("groups.{g}[{i}]"), o))
        });
        let own = self
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| (format!("objects[{i}]"), o));
        for (field, o) in own.chain(grouped) {
            if let Some(t) = &o.emission_texture {
                out.push((
                    format!("{field}.emission_texture.texture"),
                    t.texture.as_str(),
                ));
            }
            match &o.shape {
                format::ShapeDesc::Mesh { file, .. } => {
                    out.push((format!("{field}.shape.mesh.file"), file.as_str()))
                }
                format::ShapeDesc::Gltf { file, .. } => {
                    out.push((format!("{field}.shape.gltf.file"), file.as_str()))
                }
                _ => {}
            }
        }
        for (i, l) in self.lights.iter().enumerate() {
            match l {
                LightDesc::Environment { map: Some(m), .. } => {
                    out.push((format!("lights[{i}].environment.map"), m.as_str()))
                }
                LightDesc::Projector { image: Some(m), .. } => {
                    out.push((format!("lights[{i}].projector.image"), m.as_str()))
                }
                LightDesc::Spot { image: Some(m), .. } => {
                    out.push((format!("lights[{i}].spot.image"), m.as_str()))
                }
                _ => {}
            }
        }
        // A checkerboard names no file.
        out.retain(|(_, f)| !f.is_empty());
        out
    }

    /// The same scene with every length scaled by `s` and then moved by `t`; point and
    /// spot intensities scale by s² so that the image stays the same. For scale tests.
    pub fn scaled(&self, s: f32, t: Vec3) -> SceneDesc {
        let mut d = self.clone();
        let m = Mat4::from_scale_rotation_translation(Vec3::splat(s), glam::Quat::IDENTITY, t);
        let fix = |v: &mut Vec3| *v = m.transform_point3(*v);
        fix(&mut d.camera.eye);
        fix(&mut d.camera.target);
        let moved = |t: &Option<TransformDesc>| {
            let inner = transform(&Ctx { file: "" }, "", t).unwrap_or(Mat4::IDENTITY);
            let rows = (m * inner).transpose().to_cols_array_2d();
            Some(TransformDesc {
                matrix: Some(rows),
                ..Default::default()
            })
        };
        // Groups stay in their own space: their instances move.
        for o in &mut d.objects {
            o.transform = moved(&o.transform);
        }
        for i in &mut d.instances {
            i.transform = moved(&i.transform);
        }
        for l in &mut d.lights {
            match l {
                LightDesc::Point {
                    position,
                    intensity,
                } => {
                    fix(position);
                    *intensity *= s * s;
                }
                LightDesc::Spot {
                    position,
                    target,
                    intensity,
                    ..
                } => {
                    fix(position);
                    fix(target);
                    *intensity *= s * s;
                }
                // A projector's intensity falls as 1 / d² like a point light's; its plane's
                // irradiance π s E is at distance 1, so it scales by s² as well.
                LightDesc::Projector {
                    position,
                    target,
                    scale,
                    ..
                } => {
                    fix(position);
                    fix(target);
                    *scale *= s * s;
                }
                LightDesc::Directional { .. } | LightDesc::Environment { .. } => {}
            }
        }
        d.camera.aperture_radius *= s;
        d.camera.focus_distance = d.camera.focus_distance.map(|f| f * s);
        d
    }
}
