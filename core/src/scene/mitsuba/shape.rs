//! Mitsuba's shapes and emitters into objects and lights.

use super::*;

impl Importer {
    pub(super) fn shape(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let kind = self.need(file, doc, node, "type")?;
        match kind.as_str() {
            "shapegroup" => return self.shapegroup(file, doc, node),
            "instance" => return self.instance(file, doc, node),
            _ => {}
        }
        let p = self.props(file, doc, node)?;
        let mut transform = p.transform("to_world");
        let (mut shape, used) = self.shape_desc(file, doc, node, &kind, &p)?;
        if let ShapeDesc::Sphere { center, .. } = &mut shape {
            // Mitsuba's sphere lays its texture out about its own axes, v = θ / π down from
            // +z; photonfarm's v runs up (v ↦ 1 − v on import): the sphere's z is mirrored,
            // its centre moved into the transform first.
            transform = Some(
                transform.unwrap_or(Mat4::IDENTITY)
                    * Mat4::from_translation(*center)
                    * Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0)),
            );
            *center = Vec3::ZERO;
        }
        if matches!(kind.as_str(), "rectangle" | "disk")
            && p.bool(self, file, doc, "flip_normals")?.unwrap_or(false)
        {
            // A flipped one-sided surface faces −z: mirror it through its plane.
            transform = Some(
                transform.unwrap_or(Mat4::IDENTITY) * Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0)),
            );
        }
        p.warn_unused(self, file, doc, used);
        let mut material = None;
        let mut emission = None;
        let mut emission_texture = None;
        for child in node.children().filter(Node::is_element) {
            match child.tag_name().name() {
                "bsdf" => material = Some(self.bsdf(file, doc, child)?),
                "ref" => material = Some(self.reference(file, doc, child)?),
                "emitter" => {
                    let ek = self.need(file, doc, child, "type")?;
                    if ek != "area" {
                        return Err(self.err(
                            file,
                            doc,
                            child,
                            format!("a shape's emitter must be `area`, not `{ek}`"),
                        ));
                    }
                    let ep = self.props(file, doc, child)?;
                    // A bitmap radiance (sRGB-decoded, as Mitsuba reads an emitter's bitmap)
                    // multiplies a unit emission.
                    if let Some(Value::Texture(t)) = ep.get("radiance") {
                        emission_texture = Some((**t).clone());
                        emission = Some(Vec3::ONE);
                    } else {
                        emission =
                            Some(ep.colour(self, file, doc, "radiance")?.unwrap_or(Vec3::ONE));
                    }
                    ep.warn_unused(self, file, doc, &["radiance"]);
                }
                _ => {}
            }
        }
        let (material, two_sided) = match material {
            Some(m) => m,
            None => {
                // Mitsuba's default BSDF: diffuse 0.5, but black on an emitter (measured: a
                // light without a BSDF reflects nothing in Mitsuba 3.9).
                let albedo = Vec3::splat(if emission.is_some() { 0.0 } else { 0.5 });
                let name = format!("default{}", self.desc.materials.len());
                self.desc.materials.insert(
                    name.clone(),
                    MaterialDesc::Diffuse {
                        albedo: albedo.into(),
                    },
                );
                (name, false)
            }
        };
        if let Some(&face) = self.vertex_colour_materials.get(&material) {
            self.read_vertex_colours(file, doc, node, &mut shape, face)?;
        }
        self.desc.objects.push(ObjectDesc {
            name: self.attr(file, doc, node, "id")?,
            shape,
            back_material: self.back_of.get(&material).cloned(),
            material,
            emission,
            emission_texture,
            two_sided,
            transform: transform.map(matrix_desc),
        });
        Ok(())
    }

    /// `projector`: Mitsuba's pinhole projector, its `irradiance` a bitmap or a colour.
    fn projector(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
        m: Mat4,
    ) -> R<LightDesc> {
        let position = m.transform_point3(Vec3::ZERO);
        let (mut image, mut raw, mut colour) = (None, false, Vec3::ONE);
        match p.get("irradiance") {
            Some(Value::Texture(t)) if t.checkerboard.is_none() && t.transform.is_none() => {
                image = Some(t.texture.clone());
                raw = t.raw;
            }
            Some(Value::Texture(_)) => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    "a projector's irradiance must be a bitmap without `to_uv`, or a colour",
                ))
            }
            _ => {
                colour = p
                    .colour(self, file, doc, "irradiance")?
                    .unwrap_or(Vec3::ONE)
            }
        }
        let axis = p.string("fov_axis").unwrap_or_else(|| "x".into());
        // The image's width over height: Mitsuba's film for the projector is the bitmap.
        let aspect = match (&image, axis.as_str()) {
            (Some(name), a) if a != "x" => {
                let path = self.dir.join(name);
                let size = std::fs::read(&path)
                    .map_err(|e| e.to_string())
                    .and_then(|bytes| crate::image_io::decode(&bytes, false))
                    .map_err(|e| self.err(file, doc, node, format!("{}: {e}", path.display())))?;
                size.0 as f32 / size.1.max(1) as f32
            }
            _ => 1.0,
        };
        let fov = match (p.float(self, file, doc, "fov")?, p.string("focal_length")) {
            // photonfarm's `fov_deg` spans the image's x.
            (Some(f), _) => super::sensor::vertical_tan(f, &axis, aspect)
                .map(|t| 2.0 * (t * aspect).atan().to_degrees())
                .ok_or_else(|| {
                    self.err(
                        file,
                        doc,
                        node,
                        format!("fov_axis `{axis}` is not x, y, diagonal, smaller or larger"),
                    )
                })?,
            (None, f) => {
                // Mitsuba's default focal length, 50 mm on a 36 mm wide film.
                let mm = f.unwrap_or_else(|| "50mm".into());
                let v: f32 = mm.trim_end_matches("mm").parse().map_err(|_| {
                    self.err(
                        file,
                        doc,
                        node,
                        format!("focal_length `{mm}` is not a length in mm"),
                    )
                })?;
                2.0 * (18.0 / v).atan().to_degrees()
            }
        };
        let scale = p.float(self, file, doc, "scale")?.unwrap_or(1.0);
        Ok(LightDesc::Projector {
            position,
            target: position + m.transform_vector3(Vec3::Z),
            up: m.transform_vector3(Vec3::Y),
            fov_deg: fov,
            image,
            raw,
            scale: colour * scale,
        })
    }

    /// `shapegroup`: its shapes become a group (built once, placed by instances), under the
    /// group's `id`. No emitters and no nested groups, as in Mitsuba.
    fn shapegroup(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let id = self.need(file, doc, node, "id")?;
        let outside = std::mem::take(&mut self.desc.objects);
        let mut result = Ok(());
        for child in node.children().filter(Node::is_element) {
            let kind = child.attribute("type").unwrap_or_default();
            result = match child.tag_name().name() {
                "shape" if matches!(kind, "shapegroup" | "instance") => Err(self.err(
                    file,
                    doc,
                    child,
                    format!("a `{kind}` inside a shapegroup is not supported (nor by Mitsuba)"),
                )),
                "shape" => {
                    self.shape(file, doc, child)
                        .and_then(|()| match self.desc.objects.last() {
                            Some(o) if o.emission.is_some() => Err(self.err(
                                file,
                                doc,
                                child,
                                "a shapegroup cannot hold emitters (Mitsuba refuses them too)",
                            )),
                            _ => Ok(()),
                        })
                }
                other => Err(self.err(
                    file,
                    doc,
                    child,
                    format!("a shapegroup holds shapes, not `{other}`"),
                )),
            };
            if result.is_err() {
                break;
            }
        }
        let members = std::mem::replace(&mut self.desc.objects, outside);
        result?;
        self.desc.groups.insert(id, members);
        Ok(())
    }

    /// `instance`: the referenced shapegroup placed by `to_world`.
    fn instance(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let p = self.props(file, doc, node)?;
        p.warn_unused(self, file, doc, &["to_world"]);
        let group = node
            .children()
            .find(|c| c.is_element() && c.tag_name().name() == "ref")
            .and_then(|c| c.attribute("id"))
            .ok_or_else(|| {
                self.err(
                    file,
                    doc,
                    node,
                    "an instance needs a `<ref id>` to a shapegroup",
                )
            })?;
        if !self.desc.groups.contains_key(group) {
            return Err(self.err(
                file,
                doc,
                node,
                format!("no shapegroup with id `{group}` is defined before this instance"),
            ));
        }
        self.desc
            .instances
            .push(crate::scene::format::InstanceDesc {
                group: group.to_string(),
                transform: p.transform("to_world").map(matrix_desc),
            });
        Ok(())
    }

    /// Makes a mesh read its PLY file's vertex colours, or with `face` its face colours (its
    /// material's reflectance is the `vertex_color` or `face_color` mesh attribute).
    fn read_vertex_colours(
        &self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        shape: &mut ShapeDesc,
        face: bool,
    ) -> R<()> {
        match shape {
            ShapeDesc::Mesh {
                file: f,
                vertex_colours,
                face_colours,
                ..
            } if f.to_ascii_lowercase().ends_with(".ply") => {
                *if face { face_colours } else { vertex_colours } = true;
                Ok(())
            }
            _ => Err(self.err(
                file,
                doc,
                node,
                "a `vertex_color` or `face_color` mesh attribute needs a PLY mesh with r g b per vertex or per face",
            )),
        }
    }

    /// Mitsuba's open `cylinder` (p0, p1, radius, flip_normals).
    fn cylinder(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        p: &Props,
    ) -> R<(ShapeDesc, &'static [&'static str])> {
        Ok((
            ShapeDesc::Cylinder {
                p0: p.vector(self, file, doc, "p0")?.unwrap_or(Vec3::ZERO),
                p1: p.vector(self, file, doc, "p1")?.unwrap_or(Vec3::Z),
                radius: p.float(self, file, doc, "radius")?.unwrap_or(1.0),
                segments: 256,
                flip_normals: p.bool(self, file, doc, "flip_normals")?.unwrap_or(false),
            },
            &["p0", "p1", "radius", "flip_normals", "to_world"],
        ))
    }

    /// A shape plugin's geometry, and the properties it reads.
    fn shape_desc(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        kind: &str,
        p: &Props,
    ) -> R<(ShapeDesc, &'static [&'static str])> {
        Ok(match kind {
            "obj" | "ply" | "serialized" => {
                let f = p
                    .string("filename")
                    .ok_or_else(|| self.err(file, doc, node, "needs a `filename` string"))?;
                let f = self.find(&f);
                // Without normals in the file, the builder computes Mitsuba's smooth ones.
                let face_normals = p.bool(self, file, doc, "face_normals")?.unwrap_or(false);
                if p.bool(self, file, doc, "flip_normals")?.unwrap_or(false) {
                    return Err(self.err(
                        file,
                        doc,
                        node,
                        "flip_normals is not supported: flip the mesh's faces instead",
                    ));
                }
                (
                    ShapeDesc::Mesh {
                        file: f,
                        smooth: !face_normals,
                        vertex_colours: false,
                        face_colours: false,
                        shape_index: match kind {
                            "serialized" => p
                                .int(self, file, doc, "shape_index")?
                                .map(|i| i.clamp(0, u32::MAX as i64) as u32),
                            _ => None,
                        },
                    },
                    &["filename", "face_normals", "flip_normals", "to_world", "shape_index"],
                )
            }
            "rectangle" => (
                ShapeDesc::Quad {
                    corners: [
                        Vec3::new(-1.0, -1.0, 0.0),
                        Vec3::new(1.0, -1.0, 0.0),
                        Vec3::new(1.0, 1.0, 0.0),
                        Vec3::new(-1.0, 1.0, 0.0),
                    ],
                    // Mitsuba's (u, v) at the corners, v flipped: its bitmaps put v = 0 at the
                    // image's top row, photonfarm's textures at the bottom (measured).
                    uvs: Some([
                        glam::Vec2::Y,
                        glam::Vec2::ONE,
                        glam::Vec2::X,
                        glam::Vec2::ZERO,
                    ]),
                },
                &["to_world", "flip_normals"],
            ),
            "cube" => (
                ShapeDesc::Box {
                    min: -Vec3::ONE,
                    max: Vec3::ONE,
                },
                &["to_world"],
            ),
            "sphere" => {
                let center = p.vector(self, file, doc, "center")?.unwrap_or(Vec3::ZERO);
                let radius = p.float(self, file, doc, "radius")?.unwrap_or(1.0);
                (
                    ShapeDesc::Sphere { center, radius },
                    &["center", "radius", "to_world"],
                )
            }
            "cylinder" => self.cylinder(file, doc, p)?,
            "disk" => (
                ShapeDesc::Disk {
                    center: Vec3::ZERO,
                    normal: Vec3::Z,
                    radius: 1.0,
                    segments: 256,
                },
                &["to_world", "flip_normals"],
            ),
            other => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!(
                    "shape `{other}` is not supported (obj, ply, serialized, rectangle, cube, sphere, disk, cylinder)"
                ),
                ))
            }
        })
    }

    pub(super) fn emitter(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let kind = self.need(file, doc, node, "type")?;
        let p = self.props(file, doc, node)?;
        let m = p.transform("to_world").unwrap_or(Mat4::IDENTITY);
        let (light, used): (LightDesc, &[&str]) = match kind.as_str() {
            "point" => {
                let position = match p.vector(self, file, doc, "position")? {
                    Some(v) => v,
                    None => m.transform_point3(Vec3::ZERO),
                };
                (
                    LightDesc::Point { position, intensity: p.colour(self, file, doc, "intensity")?.unwrap_or(Vec3::ONE) },
                    &["position", "intensity", "to_world"],
                )
            }
            "spot" => {
                let cutoff = p.float(self, file, doc, "cutoff_angle")?.unwrap_or(20.0);
                let beam = p.float(self, file, doc, "beam_width")?.unwrap_or(cutoff * 0.75);
                let position = m.transform_point3(Vec3::ZERO);
                // Mitsuba's spot `texture` has u along its local x and v (down) along its
                // local y: the image's top is toward −y.
                let (image, raw) = match p.get("texture") {
                    Some(Value::Texture(t)) if t.checkerboard.is_none() && t.transform.is_none() => {
                        (Some(t.texture.clone()), t.raw)
                    }
                    Some(_) => {
                        return Err(self.err(file, doc, node, "a spot's texture must be a bitmap without `to_uv`"))
                    }
                    None => (None, false),
                };
                (
                    LightDesc::Spot {
                        position,
                        target: position + m.transform_vector3(Vec3::Z),
                        intensity: p.colour(self, file, doc, "intensity")?.unwrap_or(Vec3::ONE),
                        cone_deg: cutoff,
                        falloff_start_deg: beam.min(cutoff),
                        falloff: crate::scene::format::SpotFalloff::Linear,
                        image,
                        raw,
                        up: -m.transform_vector3(Vec3::Y),
                    },
                    &["to_world", "intensity", "cutoff_angle", "beam_width", "texture"],
                )
            }
            "directional" => {
                let direction = match p.vector(self, file, doc, "direction")? {
                    Some(d) => d,
                    None => m.transform_vector3(Vec3::Z),
                };
                (
                    LightDesc::Directional { direction, irradiance: p.colour(self, file, doc, "irradiance")?.unwrap_or(Vec3::ONE) },
                    &["direction", "irradiance", "to_world"],
                )
            }
            "constant" => (
                LightDesc::Environment {
                    radiance: Some(p.colour(self, file, doc, "radiance")?.unwrap_or(Vec3::ONE)),
                    map: None,
                    scale: Vec3::ONE,
                    transform: None,
                },
                &["radiance"],
            ),
            "envmap" => {
                let f = p.string("filename").ok_or_else(|| self.err(file, doc, node, "needs a `filename` string"))?;
                let f = self.find(&f);
                let s = p.float(self, file, doc, "scale")?.unwrap_or(1.0);
                (
                    LightDesc::Environment {
                        radiance: None,
                        map: Some(f),
                        scale: Vec3::splat(s),
                        transform: p.transform("to_world").map(matrix_desc),
                    },
                    &["filename", "scale", "to_world"],
                )
            }
            "projector" => (self.projector(file, doc, node, &p, m)?, &["to_world", "irradiance", "scale", "fov", "fov_axis", "focal_length"]),
            "area" => return Err(self.err(file, doc, node, "an area emitter belongs inside a <shape>")),
            other => return Err(self.err(file, doc, node, format!("emitter `{other}` is not supported (area, point, spot, directional, constant, envmap, projector)"))),
        };
        p.warn_unused(self, file, doc, used);
        self.desc.lights.push(light);
        Ok(())
    }
}
