//! A plugin element's properties (float, integer, boolean, string, colour, vector,
//! transform) and the transform elements, each type-checked where it is read.

use super::*;
use crate::scene::format::TextureRef;

impl Importer {
    /// The named properties of a plugin element (its nested plugins are read by the caller).
    pub(super) fn props(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<Props> {
        let mut values = Vec::new();
        for child in node.children().filter(Node::is_element) {
            let tag = child.tag_name().name();
            if matches!(
                tag,
                "bsdf" | "emitter" | "ref" | "film" | "sampler" | "rfilter" | "shape"
            ) {
                continue;
            }
            // A nested texture may go unnamed (a `bumpmap`'s height map), as in Mitsuba.
            let name = match tag {
                "texture" => self.attr(file, doc, child, "name")?.unwrap_or_default(),
                _ => self.need(file, doc, child, "name")?,
            };
            let v = match tag {
                "float" => Value::Float(self.number(file, doc, child)?),
                "integer" => {
                    let s = self.need(file, doc, child, "value")?;
                    Value::Int(s.trim().parse().map_err(|_| self.err(file, doc, child, format!("`{s}` is not an integer")))?)
                }
                "boolean" => {
                    let s = self.need(file, doc, child, "value")?;
                    Value::Bool(match s.trim() {
                        "true" => true,
                        "false" => false,
                        _ => return Err(self.err(file, doc, child, format!("`{s}` is not true or false"))),
                    })
                }
                "string" => Value::Str(self.need(file, doc, child, "value")?),
                "rgb" => Value::Colour(self.triple(file, doc, child, "value", true)?),
                "spectrum" => Value::Colour(self.spectrum(file, doc, child, &name)?),
                "point" | "vector" => Value::Vector(self.xyz(file, doc, child)?),
                "transform" => Value::Transform(self.transform(file, doc, child)?),
                "texture" => {
                    let kind = self.need(file, doc, child, "type")?;
                    if kind == "mesh_attribute" {
                        let tp = self.props(file, doc, child)?;
                        let attribute = tp.string("name").unwrap_or_default();
                        let face = match attribute.as_str() {
                            "vertex_color" => false,
                            "face_color" => true,
                            _ => return Err(self.err(file, doc, child, format!("mesh attribute `{attribute}` is not supported (vertex_color or face_color: a PLY mesh's r g b per vertex or per face)"))),
                        };
                        tp.warn_unused(self, file, doc, &["name"]);
                        values.push((name, Value::MeshColour { face }, child.id()));
                        continue;
                    }
                    if kind == "rawconstant" {
                        // A constant read as it is (a float or a vector): a plain colour.
                        let tp = self.props(file, doc, child)?;
                        let v = match tp.get("value") {
                            Some(Value::Float(x)) => Vec3::splat(*x),
                            Some(Value::Vector(v)) => *v,
                            _ => return Err(self.err(file, doc, child, "rawconstant needs a `value`: a float or a vector")),
                        };
                        tp.warn_unused(self, file, doc, &["value"]);
                        values.push((name, Value::Colour(v), child.id()));
                        continue;
                    }
                    Value::Texture(Box::new(self.texture(file, doc, child, &kind)?))
                }
                other => return Err(self.err(file, doc, child, format!("<{other}> is not a property type (float, integer, boolean, string, rgb, spectrum, point, vector, transform)"))),
            };
            values.push((name, v, child.id()));
        }
        Ok(Props {
            values,
            used: Default::default(),
            taken: Vec::new(),
        })
    }

    /// A `bitmap` (filename; `raw`, `filter_type`, `wrap_mode`, `to_uv`) or `checkerboard`
    /// (`color0`, `color1`, `to_uv`) texture.
    fn texture(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        kind: &str,
    ) -> R<TextureRef> {
        use crate::scene::format::{TexFilter, TexWrap};
        let tp = self.props(file, doc, node)?;
        let mut t = match kind {
            "bitmap" => {
                let filename = tp
                    .string("filename")
                    .ok_or_else(|| self.err(file, doc, node, "needs a `filename` string"))?;
                let mut t = TextureRef::file(self.find(&filename));
                t.raw = tp.bool(self, file, doc, "raw")?.unwrap_or(false);
                t.filter = match tp.string("filter_type").as_deref() {
                    None | Some("bilinear") => TexFilter::Bilinear,
                    Some("nearest") => TexFilter::Nearest,
                    Some(other) => return Err(self.err(file, doc, node, format!("filter_type `{other}` is not bilinear or nearest"))),
                };
                t.wrap = match tp.string("wrap_mode").as_deref() {
                    None | Some("repeat") => TexWrap::Repeat,
                    Some("mirror") => TexWrap::Mirror,
                    Some("clamp") => TexWrap::Clamp,
                    Some(other) => return Err(self.err(file, doc, node, format!("wrap_mode `{other}` is not repeat, mirror or clamp"))),
                };
                t
            }
            "checkerboard" => {
                let c0 = tp.colour(self, file, doc, "color0")?.unwrap_or(Vec3::splat(0.4));
                let c1 = tp.colour(self, file, doc, "color1")?.unwrap_or(Vec3::splat(0.2));
                // Mitsuba's (u, v) is photonfarm's (u, 1 − v) (see `transform` below), which
                // swaps the checkerboard's parity.
                TextureRef {
                    checkerboard: Some([c1, c0]),
                    ..TextureRef::file("")
                }
            }
            other => return Err(self.err(file, doc, node, format!("texture `{other}` is not supported (bitmap, checkerboard, rawconstant, mesh_attribute)"))),
        };
        if let Some(m) = tp.transform("to_uv") {
            // Mitsuba's to_uv is an affine map T of its (u, v): u′ = a u + b v + c,
            // v′ = d u + e v + f. Its v runs down the image where photonfarm's runs up (the
            // importer gives shapes photonfarm's (u, 1 − v) = F(u, v)), so the map in
            // photonfarm's coordinates is F ∘ T ∘ F.
            let (a, b, c) = (m.x_axis.x, m.y_axis.x, m.w_axis.x);
            let (d, e, f) = (m.x_axis.y, m.y_axis.y, m.w_axis.y);
            t.transform = Some([[a, -b, b + c], [-d, e, 1.0 - e - f]]);
        }
        tp.warn_unused(
            self,
            file,
            doc,
            &[
                "filename",
                "raw",
                "filter_type",
                "wrap_mode",
                "to_uv",
                "color0",
                "color1",
                "format",
            ],
        );
        Ok(t)
    }

    /// A `<spectrum>` as Mitsuba's rgb variants reduce it: a uniform `value`, wavelength:value
    /// pairs, or a `filename` of an `.spd` file (see `spectrum.rs` for the rules).
    fn spectrum(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        name: &str,
    ) -> R<Vec3> {
        use super::spectrum::{list_to_srgb, parse_pairs, parse_spd, uniform_to_srgb, Role};
        let role = if node.ancestors().any(|a| a.tag_name().name() == "emitter") {
            Role::Emission
        } else if matches!(name, "eta" | "k") {
            Role::Index
        } else {
            Role::Reflectance
        };
        let pairs = match (
            self.attr(file, doc, node, "value")?,
            self.attr(file, doc, node, "filename")?,
        ) {
            (Some(s), None) => {
                if let Ok(v) = s.trim().parse::<f32>() {
                    if !v.is_finite() {
                        return Err(self.err(
                            file,
                            doc,
                            node,
                            format!("`{s}` is not a finite number"),
                        ));
                    }
                    return Ok(uniform_to_srgb(v, role));
                }
                parse_pairs(&s).map_err(|e| self.err(file, doc, node, e))?
            }
            (None, Some(f)) => {
                let path = self.dir.join(self.find(&f));
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    self.err(
                        file,
                        doc,
                        node,
                        format!("cannot read spectrum file {}: {e}", path.display()),
                    )
                })?;
                parse_spd(&text)
                    .map_err(|e| self.err(file, doc, node, format!("{}: {e}", path.display())))?
            }
            _ => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    "a spectrum needs either `value` or `filename`",
                ))
            }
        };
        let (rgb, clamped) = list_to_srgb(&pairs, role);
        if clamped {
            self.warn(
                file,
                doc,
                node,
                &format!("the spectrum's RGB is clamped into [0, 1] ({rgb}), as Mitsuba does"),
            );
        }
        Ok(rgb)
    }

    pub(super) fn number(&self, file: &str, doc: &roxmltree::Document, node: Node) -> R<f32> {
        let s = self.need(file, doc, node, "value")?;
        s.trim()
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.err(file, doc, node, format!("`{s}` is not a finite number")))
    }

    /// Three numbers in one attribute ("1 2 3" or "1, 2, 3"); one number means all three if
    /// `splat`.
    pub(super) fn triple(
        &self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        attr: &str,
        splat: bool,
    ) -> R<Vec3> {
        let s = self.need(file, doc, node, attr)?;
        let nums: Result<Vec<f32>, _> = s
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .map(str::parse::<f32>)
            .collect();
        match nums.as_deref() {
            Ok([x]) if splat && x.is_finite() => Ok(Vec3::splat(*x)),
            Ok([x, y, z]) if x.is_finite() && y.is_finite() && z.is_finite() => {
                Ok(Vec3::new(*x, *y, *z))
            }
            _ => Err(self.err(
                file,
                doc,
                node,
                format!("`{attr}=\"{s}\"` is not three numbers"),
            )),
        }
    }

    /// A point or vector: `x`, `y`, `z` attributes or a `value` of three numbers.
    pub(super) fn xyz(&self, file: &str, doc: &roxmltree::Document, node: Node) -> R<Vec3> {
        if node.attribute("value").is_some() {
            return self.triple(file, doc, node, "value", false);
        }
        let c = |a: &str| -> R<f32> {
            match self.attr(file, doc, node, a)? {
                None => Ok(0.0),
                Some(s) => s
                    .trim()
                    .parse::<f32>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        self.err(file, doc, node, format!("`{a}=\"{s}\"` is not a number"))
                    }),
            }
        };
        Ok(Vec3::new(c("x")?, c("y")?, c("z")?))
    }

    /// `<lookat origin target up>`: Mitsuba's camera frame (+z along the view, +x to the left).
    fn lookat(&self, file: &str, doc: &roxmltree::Document, op: Node) -> R<Mat4> {
        let origin = self.triple(file, doc, op, "origin", false)?;
        let target = self.triple(file, doc, op, "target", false)?;
        let up = if op.attribute("up").is_some() {
            self.triple(file, doc, op, "up", false)?
        } else {
            Vec3::Y
        };
        let dir = (target - origin).normalize_or_zero();
        let left = up.cross(dir).normalize_or_zero();
        if dir == Vec3::ZERO || left == Vec3::ZERO {
            return Err(self.err(
                file,
                doc,
                op,
                "lookat: target equals origin, or up is parallel to the view",
            ));
        }
        let new_up = dir.cross(left);
        Ok(Mat4::from_cols(
            left.extend(0.0),
            new_up.extend(0.0),
            dir.extend(0.0),
            origin.extend(1.0),
        ))
    }

    /// One operation of a `<transform>` as a matrix.
    fn transform_op(&self, file: &str, doc: &roxmltree::Document, op: Node) -> R<Mat4> {
        Ok(match op.tag_name().name() {
            "translate" => Mat4::from_translation(self.xyz(file, doc, op)?),
            "scale" => {
                let v = if op.attribute("value").is_some() {
                    self.triple(file, doc, op, "value", true)?
                } else {
                    let c = |a: &str| -> R<f32> {
                        match self.attr(file, doc, op, a)? {
                            None => Ok(1.0),
                            Some(s) => s
                                .trim()
                                .parse::<f32>()
                                .ok()
                                .filter(|x| x.is_finite())
                                .ok_or_else(|| {
                                    self.err(
                                        file,
                                        doc,
                                        op,
                                        format!("`{a}=\"{s}\"` is not a number"),
                                    )
                                }),
                        }
                    };
                    Vec3::new(c("x")?, c("y")?, c("z")?)
                };
                Mat4::from_scale(v)
            }
            "rotate" => {
                let axis = if op.attribute("value").is_some() {
                    self.triple(file, doc, op, "value", false)?
                } else {
                    self.xyz(file, doc, op)?
                };
                let angle = match self.attr(file, doc, op, "angle")? {
                    Some(s) => s.trim().parse::<f32>().map_err(|_| {
                        self.err(file, doc, op, format!("angle `{s}` is not a number"))
                    })?,
                    None => return Err(self.err(file, doc, op, "needs an `angle` in degrees")),
                };
                let axis = axis.normalize_or_zero();
                if axis == Vec3::ZERO {
                    return Err(self.err(file, doc, op, "the rotation axis is zero"));
                }
                Mat4::from_axis_angle(axis, angle.to_radians())
            }
            "matrix" => {
                let s = self.need(file, doc, op, "value")?;
                let nums: Vec<f32> = s
                    .split(|c: char| c == ',' || c.is_whitespace())
                    .filter(|t| !t.is_empty())
                    .map(str::parse::<f32>)
                    .collect::<Result<_, _>>()
                    .map_err(|_| {
                        self.err(file, doc, op, "the matrix has a value that is not a number")
                    })?;
                match nums.len() {
                    16 => Mat4::from_cols_slice(&nums).transpose(),
                    9 => Mat4::from_mat3(Mat3::from_cols_slice(&nums).transpose()),
                    n => {
                        return Err(self.err(
                            file,
                            doc,
                            op,
                            format!("a matrix has 16 (or 9) numbers, not {n}"),
                        ))
                    }
                }
            }
            "lookat" => self.lookat(file, doc, op)?,
            other => {
                return Err(self.err(
                    file,
                    doc,
                    op,
                    format!(
                        "<{other}> is not a transform (translate, rotate, scale, matrix, lookat)"
                    ),
                ))
            }
        })
    }

    /// A `<transform>`: its operations applied in order (each after the previous).
    pub(super) fn transform(&self, file: &str, doc: &roxmltree::Document, node: Node) -> R<Mat4> {
        let mut m = Mat4::IDENTITY;
        for op in node.children().filter(Node::is_element) {
            m = self.transform_op(file, doc, op)? * m;
        }
        if !m.is_finite() {
            return Err(self.err(file, doc, node, "the transform is not finite"));
        }
        Ok(m)
    }
}

pub(super) enum Value {
    Float(f32),
    Int(i64),
    Bool(bool),
    Str(String),
    Colour(Vec3),
    Vector(Vec3),
    Transform(Mat4),
    /// A bitmap or checkerboard texture.
    Texture(Box<TextureRef>),
    /// A `mesh_attribute` texture reading the shape's `vertex_color` or `face_color`.
    MeshColour {
        face: bool,
    },
}

/// A plugin's named properties, and which of them the importer read.
pub(super) struct Props {
    values: Vec<(String, Value, roxmltree::NodeId)>,
    used: std::cell::RefCell<Vec<String>>,
    /// Names whose textures `take_textures` took out (read at hits, not as numbers).
    taken: Vec<String>,
}

impl Props {
    pub(super) fn get(&self, name: &str) -> Option<&Value> {
        self.used.borrow_mut().push(name.to_string());
        self.values
            .iter()
            .rev()
            .find(|(n, _, _)| n == name)
            .map(|(_, v, _)| v)
    }
    /// Removes the named properties that are textures and returns them with their names:
    /// a plugin that reads them as textures, whose other readers then see the default.
    pub(super) fn take_textures(&mut self, names: &[&str]) -> Vec<(String, TextureRef)> {
        let mut out = Vec::new();
        self.values.retain(|(n, v, _)| match v {
            Value::Texture(t) if names.contains(&n.as_str()) => {
                out.push((n.clone(), (**t).clone()));
                false
            }
            _ => true,
        });
        self.taken.extend(out.iter().map(|(n, _)| n.clone()));
        out
    }

    /// Whether `name` was a texture that `take_textures` took.
    pub(super) fn is_textured(&self, name: &str) -> bool {
        self.taken.iter().any(|n| n == name)
    }

    /// Every texture among the properties, with its name (marked read).
    pub(super) fn textures(&self) -> Vec<(String, TextureRef)> {
        let found: Vec<(String, TextureRef)> = self
            .values
            .iter()
            .filter_map(|(n, v, _)| match v {
                Value::Texture(t) => Some((n.clone(), (**t).clone())),
                _ => None,
            })
            .collect();
        let mut used = self.used.borrow_mut();
        used.extend(found.iter().map(|(n, _)| n.clone()));
        found
    }

    pub(super) fn float(
        &self,
        im: &Importer,
        file: &str,
        doc: &roxmltree::Document,
        name: &str,
    ) -> R<Option<f32>> {
        match self.get(name) {
            None => Ok(None),
            Some(Value::Float(x)) => Ok(Some(*x)),
            Some(Value::Int(i)) => Ok(Some(*i as f32)),
            Some(_) => Err(self.type_err(im, file, doc, name, "a float")),
        }
    }
    pub(super) fn int(
        &self,
        im: &Importer,
        file: &str,
        doc: &roxmltree::Document,
        name: &str,
    ) -> R<Option<i64>> {
        match self.get(name) {
            None => Ok(None),
            Some(Value::Int(i)) => Ok(Some(*i)),
            Some(_) => Err(self.type_err(im, file, doc, name, "an integer")),
        }
    }
    pub(super) fn bool(
        &self,
        im: &Importer,
        file: &str,
        doc: &roxmltree::Document,
        name: &str,
    ) -> R<Option<bool>> {
        match self.get(name) {
            None => Ok(None),
            Some(Value::Bool(b)) => Ok(Some(*b)),
            Some(_) => Err(self.type_err(im, file, doc, name, "a boolean")),
        }
    }
    pub(super) fn string(&self, name: &str) -> Option<String> {
        match self.get(name) {
            Some(Value::Str(s)) => Some(s.clone()),
            _ => None,
        }
    }
    pub(super) fn colour(
        &self,
        im: &Importer,
        file: &str,
        doc: &roxmltree::Document,
        name: &str,
    ) -> R<Option<Vec3>> {
        match self.get(name) {
            None => Ok(None),
            Some(Value::Colour(c)) => Ok(Some(*c)),
            Some(Value::Float(x)) => Ok(Some(Vec3::splat(*x))),
            Some(Value::Texture(_)) => Err(self.type_err(
                im,
                file,
                doc,
                name,
                "a colour here (photonfarm reads textures as a diffuse reflectance only)",
            )),
            Some(_) => Err(self.type_err(
                im,
                file,
                doc,
                name,
                "a colour (<rgb>, <spectrum> or <float>)",
            )),
        }
    }
    pub(super) fn vector(
        &self,
        im: &Importer,
        file: &str,
        doc: &roxmltree::Document,
        name: &str,
    ) -> R<Option<Vec3>> {
        match self.get(name) {
            None => Ok(None),
            Some(Value::Vector(v)) => Ok(Some(*v)),
            Some(_) => Err(self.type_err(im, file, doc, name, "a <point> or <vector>")),
        }
    }
    pub(super) fn transform(&self, name: &str) -> Option<Mat4> {
        match self.get(name) {
            Some(Value::Transform(m)) => Some(*m),
            _ => None,
        }
    }
    pub(super) fn type_err(
        &self,
        im: &Importer,
        file: &str,
        doc: &roxmltree::Document,
        name: &str,
        want: &str,
    ) -> SceneError {
        let id = self
            .values
            .iter()
            .rev()
            .find(|(n, _, _)| n == name)
            .map(|(_, _, id)| *id);
        let node = id
            .and_then(|id| doc.get_node(id))
            .unwrap_or_else(|| doc.root_element());
        im.err(file, doc, node, format!("`{name}` must be {want}"))
    }
    /// Warns of properties none of `known` names, which the import leaves out.
    pub(super) fn warn_unused(
        &self,
        im: &mut Importer,
        file: &str,
        doc: &roxmltree::Document,
        known: &[&str],
    ) {
        for (name, _, id) in &self.values {
            if !known.contains(&name.as_str()) {
                if let Some(node) = doc.get_node(*id) {
                    im.warn(
                        file,
                        doc,
                        node,
                        &format!("property `{name}` is not read by photonfarm; ignored"),
                    );
                }
            }
        }
    }
}
