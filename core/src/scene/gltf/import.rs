//! The scene graph into a scene description: nodes with their transforms, cameras, punctual
//! lights and materials (textures by reference).

use super::*;

impl Importer<'_> {
    pub(super) fn run(&mut self) -> Result<(), String> {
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
                self.desc.camera = framing_camera(lo, hi, &self.desc.camera);
                self.warnings.push(format!(
                    "{label}: the scene has no camera; a three-quarter view from +x +y +z frames the whole model"
                ));
            }
        }
        if self.desc.lights.is_empty() && self.desc.objects.iter().all(|o| o.emission.is_none()) {
            self.desc.lights.push(default_sky());
            self.warnings.push(format!(
                "{label}: the scene has no lights (KHR_lights_punctual) and no emissive material; \
                 it is lit by the default sky (uniform radiance {DEFAULT_SKY}; --sky and --sun choose others)"
            ));
        }
        Ok(())
    }
}

/// The radiance of the default sky of a glTF file without lights: uniform and white, so a
/// Lambertian surface of albedo ρ seen in it (and not shadowed) has radiance ρ, and the image
/// needs no exposure change. glTF viewers light such files with their own environment.
pub const DEFAULT_SKY: f32 = 1.0;

pub fn default_sky() -> LightDesc {
    LightDesc::Environment {
        radiance: Some(Vec3::splat(DEFAULT_SKY)),
        map: None,
        scale: Vec3::ONE,
        transform: None,
    }
}

/// A camera that sees the whole box `lo`–`hi` from a three-quarter view (from +x, +y, +z, up
/// +y): its bounding sphere fits the narrower of the two fields of view, with a 5% margin.
pub fn framing_camera(lo: Vec3, hi: Vec3, like: &CameraDesc) -> CameraDesc {
    let c = 0.5 * (lo + hi);
    let r = (0.5 * (hi - lo).length()).max(1e-3);
    let half_v = (0.5 * like.fov_deg).to_radians();
    let aspect = like.width as f32 / like.height.max(1) as f32;
    let half_h = (half_v.tan() * aspect).atan();
    let d = 1.05 * r / half_v.min(half_h).sin();
    CameraDesc {
        eye: c + d * Vec3::new(1.0, 0.6, 1.0).normalize(),
        target: c,
        up: Vec3::Y,
        ..like.clone()
    }
}

pub(super) struct Importer<'a> {
    pub(super) doc: &'a gltf::Document,
    pub(super) file: &'a str,
    pub(super) label: &'a str,
    pub(super) desc: SceneDesc,
    /// glTF material index (None: the default material) → photonfarm material name,
    /// emission and two-sidedness.
    pub(super) materials: HashMap<Option<usize>, (String, Option<Vec3>, bool)>,
    pub(super) warnings: Vec<String>,
    pub(super) camera: Option<CameraDesc>,
    /// World bounds of every imported vertex (for a default camera).
    pub(super) bounds: (Vec3, Vec3),
}

pub(super) fn matrix_desc(m: Mat4) -> Option<TransformDesc> {
    (m != Mat4::IDENTITY).then(|| TransformDesc {
        matrix: Some(m.transpose().to_cols_array_2d()),
        ..Default::default()
    })
}

impl Importer<'_> {
    pub(super) fn warn(&mut self, what: String) {
        let w = format!("{}: {what}", self.file);
        if !self.warnings.contains(&w) {
            self.warnings.push(w);
        }
    }

    pub(super) fn node(
        &mut self,
        node: &gltf::Node,
        parent: Mat4,
        depth: usize,
    ) -> Result<(), String> {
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

    pub(super) fn camera_node(
        &mut self,
        cam: &gltf::Camera,
        world: Mat4,
        label: &str,
    ) -> Result<(), String> {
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

    pub(super) fn light(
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
    pub(super) fn material(
        &mut self,
        m: gltf::Material,
    ) -> Result<(String, Option<Vec3>, bool), String> {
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

    pub(super) fn texture(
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
