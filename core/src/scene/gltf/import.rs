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
        // Viewers light a file with their environment unless it brings lights of its own;
        // emissive materials (a helmet's glowing visor) do not light a model by themselves.
        if self.desc.lights.is_empty() {
            self.desc.lights.push(default_sky());
            self.warnings.push(format!(
                "{label}: the scene has no lights (KHR_lights_punctual); it is lit by the default \
                 sky (uniform radiance {DEFAULT_SKY}; --sky and --sun choose others, --sky 0 removes it)"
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
    /// glTF material index (None: the default material) → what the importer made of it.
    pub(super) materials: HashMap<Option<usize>, MaterialEntry>,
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
                let MaterialEntry {
                    name: material,
                    emission,
                    emission_texture,
                    two_sided,
                } = self.material(p.material())?;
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
                    back_material: None,
                    emission,
                    emission_texture,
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
        // glTF's orthographic camera: xmag and ymag are half the view's width and height.
        let (yfov, aspect, ortho_height) = match cam.projection() {
            gltf::camera::Projection::Perspective(p) => (p.yfov(), p.aspect_ratio(), None),
            gltf::camera::Projection::Orthographic(o) => {
                let (x, y) = (o.xmag(), o.ymag());
                if !(x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0) {
                    return Err(format!(
                        "{label}: orthographic camera {}: xmag and ymag must be > 0",
                        cam.index()
                    ));
                }
                (1.0, Some(x / y), Some(2.0 * y))
            }
        };
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(-Vec3::Z).normalize_or_zero();
        let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
        if forward == Vec3::ZERO || up == Vec3::ZERO {
            return Err(format!("{label}: the camera's transform is singular"));
        }
        let width = 640u32;
        let height = match aspect {
            Some(a) if a.is_finite() && a > 0.0 => ((width as f32 / a).round() as u32).max(1),
            _ => 480,
        };
        self.camera = Some(CameraDesc {
            eye,
            target: eye + forward,
            up,
            fov_deg: yfov.to_degrees(),
            width,
            height,
            aperture_radius: 0.0,
            focus_distance: None,
            filter: Default::default(),
            ortho_height,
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
                falloff: Default::default(),
                image: None,
                raw: false,
                up: Vec3::Y,
            },
        };
        self.desc.lights.push(l);
        Ok(())
    }

    /// The photonfarm material (created on first use) of a glTF material, its emission and
    /// emission texture, and its two-sidedness.
    pub(super) fn material(&mut self, m: gltf::Material) -> Result<MaterialEntry, String> {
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
        let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
        let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
        let ior = m.ior().unwrap_or(1.5);
        if m.occlusion_texture().is_some() {
            self.warn(format!(
                "{what}: the occlusion texture is not used (the renderer computes occlusion itself)"
            ));
        }
        let ext = |key: &str| m.extensions().and_then(|e| e.get(key)).cloned();
        if ext("KHR_materials_sheen").is_some() {
            self.warn(format!("{what}: KHR_materials_sheen is ignored"));
        }
        if transmission > 0.0 && transmission < 1.0 {
            self.warn(format!(
                "{what}: transmission {transmission} is rounded to {}",
                if transmission >= 0.5 { 1 } else { 0 }
            ));
        }
        let desc = if transmission >= 0.5 {
            self.glass(&m, &what, base_rgb, roughness, ior)
        } else {
            self.pbr(
                &m,
                &what,
                base,
                roughness,
                ior,
                ext("KHR_materials_clearcoat"),
            )?
        };
        let emission = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
        let emission = (emission != Vec3::ZERO).then_some(emission);
        let emission_texture = match (m.emissive_texture(), emission) {
            (Some(info), Some(_)) => Some(self.texture(
                &info.texture(),
                info.tex_coord(),
                info.extensions(),
                Vec3::ONE,
                &what,
            )?),
            _ => None,
        };
        self.desc.materials.insert(name.clone(), desc);
        let entry = MaterialEntry {
            name,
            emission,
            emission_texture,
            two_sided: m.double_sided(),
        };
        self.materials.insert(m.index(), entry.clone());
        Ok(entry)
    }

    /// A transmissive material: glass, thick (`KHR_materials_volume`) or thin-walled.
    fn glass(
        &mut self,
        m: &gltf::Material,
        what: &str,
        tint: Vec3,
        roughness: f32,
        ior: f32,
    ) -> MaterialDesc {
        if roughness > 0.0 {
            self.warn(format!(
                "{what}: rough transmission is rendered smooth (roughness {roughness})"
            ));
        }
        if m.pbr_metallic_roughness().base_color_texture().is_some() {
            self.warn(format!(
                "{what}: a transmissive material's base colour texture is ignored (its factor tints)"
            ));
        }
        let volume = m.volume();
        if volume
            .as_ref()
            .is_some_and(|v| v.attenuation_distance().is_finite())
        {
            self.warn(format!(
                "{what}: KHR_materials_volume's attenuation is ignored (the glass is clear inside)"
            ));
        }
        if volume.is_some_and(|v| v.thickness_factor() > 0.0) {
            MaterialDesc::Dielectric {
                ior,
                tint,
                reflect_tint: None,
            }
        } else {
            MaterialDesc::ThinDielectric {
                ior,
                tint,
                reflect_tint: None,
            }
        }
    }

    /// The metallic-roughness material with its textures and extensions.
    fn pbr(
        &mut self,
        m: &gltf::Material,
        what: &str,
        base: [f32; 4],
        roughness: f32,
        ior: f32,
        clearcoat: Option<serde_json::Value>,
    ) -> Result<MaterialDesc, String> {
        let pbr = m.pbr_metallic_roughness();
        let base_rgb = Vec3::new(base[0], base[1], base[2]);
        let base_tex = match pbr.base_color_texture() {
            Some(info) => Some(self.texture(
                &info.texture(),
                info.tex_coord(),
                info.extensions(),
                base_rgb,
                what,
            )?),
            None => None,
        };
        let alpha = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => None,
            mode => {
                let cutoff = if mode == gltf::material::AlphaMode::Mask {
                    m.alpha_cutoff().unwrap_or(0.5)
                } else {
                    self.warn(format!(
                        "{what}: alpha BLEND is rendered as a cutout at alpha ½ (no partial coverage)"
                    ));
                    0.5
                };
                Some(AlphaDesc {
                    factor: base[3].clamp(0.0, 1.0),
                    texture: base_tex.clone(),
                    cutoff: cutoff.clamp(0.0, 1.0),
                    channel: Default::default(),
                })
            }
        };
        let metallic_roughness = match pbr.metallic_roughness_texture() {
            Some(info) => Some(self.texture(
                &info.texture(),
                info.tex_coord(),
                info.extensions(),
                Vec3::ONE,
                what,
            )?),
            None => None,
        };
        let (normal_map, normal_scale) = match m.normal_texture() {
            Some(n) => (
                Some(self.texture(&n.texture(), n.tex_coord(), n.extensions(), Vec3::ONE, what)?),
                n.scale(),
            ),
            None => (None, 1.0),
        };
        let (specular, specular_colour) = self.specular(m, what);
        let (clearcoat, clearcoat_roughness) = self.clearcoat(clearcoat.as_ref(), what);
        Ok(MaterialDesc::Pbr(Box::new(PbrDesc {
            base_colour: match base_tex {
                Some(t) => Albedo::Texture(t),
                None => Albedo::Colour(base_rgb),
            },
            metallic: pbr.metallic_factor().clamp(0.0, 1.0),
            roughness,
            metallic_roughness,
            normal_map,
            normal_scale,
            ior,
            specular: specular.clamp(0.0, 1.0),
            specular_colour: specular_colour.clamp(Vec3::ZERO, Vec3::ONE),
            clearcoat,
            clearcoat_roughness,
            alpha,
        })))
    }

    /// KHR_materials_specular's factors (its textures are warned about and ignored).
    fn specular(&mut self, m: &gltf::Material, what: &str) -> (f32, Vec3) {
        match m.specular() {
            Some(s) => {
                if s.specular_texture().is_some() || s.specular_color_texture().is_some() {
                    self.warn(format!(
                        "{what}: KHR_materials_specular's textures are ignored (its factors are used)"
                    ));
                }
                (s.specular_factor(), Vec3::from(s.specular_color_factor()))
            }
            None => (1.0, Vec3::ONE),
        }
    }

    /// KHR_materials_clearcoat's factor and roughness (its textures are warned about and
    /// ignored).
    fn clearcoat(&mut self, clearcoat: Option<&serde_json::Value>, what: &str) -> (f32, f32) {
        let number = |v: &serde_json::Value, key: &str, default: f64| {
            v.get(key).and_then(|x| x.as_f64()).unwrap_or(default) as f32
        };
        let Some(c) = clearcoat else {
            return (0.0, 0.0);
        };
        if [
            "clearcoatTexture",
            "clearcoatRoughnessTexture",
            "clearcoatNormalTexture",
        ]
        .iter()
        .any(|k| c.get(k).is_some())
        {
            self.warn(format!(
                "{what}: KHR_materials_clearcoat's textures are ignored (its factors are used)"
            ));
        }
        (
            number(c, "clearcoatFactor", 0.0).clamp(0.0, 1.0),
            number(c, "clearcoatRoughnessFactor", 0.0).clamp(0.0, 1.0),
        )
    }

    /// A texture reference: the image (by file, or inside the glTF file), its scale, and
    /// KHR_texture_transform converted to photonfarm's v-up coordinates.
    pub(super) fn texture(
        &mut self,
        t: &gltf::Texture,
        tex_coord: u32,
        extensions: Option<&serde_json::Map<String, serde_json::Value>>,
        scale: Vec3,
        what: &str,
    ) -> Result<TextureRef, String> {
        use gltf::texture::WrappingMode;
        let transform = extensions.and_then(|e| e.get("KHR_texture_transform"));
        let tex_coord = transform
            .and_then(|t| t.get("texCoord"))
            .and_then(|v| v.as_u64())
            .map_or(tex_coord, |k| k as u32);
        if tex_coord != 0 {
            self.warn(format!(
                "{what}: a texture reads TEXCOORD_{tex_coord}; TEXCOORD_0 is used"
            ));
        }
        let s = t.sampler();
        if s.wrap_s() != WrappingMode::Repeat || s.wrap_t() != WrappingMode::Repeat {
            self.warn(format!(
                "{what}: the texture's wrap mode is rendered as repeat"
            ));
        }
        let image = t.source();
        let mut r = match image_source(self.doc, image.index())? {
            ImageSource::Uri(uri) if !uri.starts_with("data:") => {
                TextureRef::file(sibling(self.file, uri))
            }
            _ => TextureRef {
                image: Some(image.index() as u32),
                ..TextureRef::file(self.file)
            },
        };
        r.scale = scale;
        r.transform = transform.map(uv_transform);
        Ok(r)
    }
}

/// A glTF material as the importer made it.
#[derive(Clone, Debug)]
pub(super) struct MaterialEntry {
    pub name: String,
    pub emission: Option<Vec3>,
    pub emission_texture: Option<TextureRef>,
    pub two_sided: bool,
}

/// KHR_texture_transform (uv′ = T R S uv in glTF's v-down coordinates, R as the
/// extension's GLSL writes it: columns (cos, sin), (−sin, cos)) as the affine map of
/// photonfarm's coordinates (u, 1 − v): rows [[a, −b, b + oₓ], [−c, d, 1 − d − o_y]] for
/// the linear part [[a, b], [c, d]] = R S.
pub fn uv_transform(t: &serde_json::Value) -> [[f32; 3]; 2] {
    let pair = |key: &str, default: f32| -> [f32; 2] {
        match t.get(key).and_then(|v| v.as_array()) {
            Some(a) if a.len() == 2 => [0, 1].map(|i| a[i].as_f64().map_or(default, |x| x as f32)),
            _ => [default; 2],
        }
    };
    let [ox, oy] = pair("offset", 0.0);
    let [sx, sy] = pair("scale", 1.0);
    let r = t.get("rotation").and_then(|v| v.as_f64()).unwrap_or(0.0) as f32;
    let (sin, cos) = r.sin_cos();
    let (a, b, c, d) = (cos * sx, -sin * sy, sin * sx, cos * sy);
    [[a, -b, b + ox], [-c, d, 1.0 - d - oy]]
}
