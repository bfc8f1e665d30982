//! Mitsuba 3 XML scenes, imported into photonfarm's own scene description (`SceneDesc`), so
//! that everything after loading — validation, the farm's bundles, every integrator — is the
//! same as for a JSON scene.
//!
//! The subset (docs/scene-format.md has the table): `scene`, `default` and `$name`
//! substitution, `include`, `transform` (`translate`, `rotate`, `scale`, `matrix`, `lookat`,
//! composed in order), `ref`/`id`; shapes `obj`, `ply`, `rectangle`, `cube`, `sphere`, `disk`;
//! BSDFs `diffuse`, `dielectric`, `thindielectric`, `conductor`, `roughconductor`, `plastic`,
//! `roughplastic`, `twosided`; emitters `area`, `point`, `spot`, `directional`, `constant`, `envmap`; sensors
//! `perspective` and `thinlens` with `hdrfilm` and a sampler's `sample_count`; an integrator's
//! `max_depth`. Anything else is an error naming the element and its line; where a safe
//! substitute exists (a Gaussian pixel filter, a Beckmann distribution, a spot's falloff) the
//! import goes on with a warning that says what was substituted.

use super::format::{
    CameraDesc, LightDesc, MaterialDesc, ObjectDesc, SceneDesc, ShapeDesc, TransformDesc,
};
use super::SceneError;
use glam::{Mat3, Mat4, Vec3};
use roxmltree::Node;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// An imported scene and what was substituted on the way.
pub struct Imported {
    pub desc: SceneDesc,
    pub warnings: Vec<String>,
}

/// Imports the Mitsuba scene in `path`; `params` set `$name` values (as Mitsuba's `-D`),
/// overriding the file's `default`s. Files it names (meshes, maps) stay relative to the
/// folder of `path`, as Mitsuba resolves them.
pub fn import_file(path: &Path, params: &[(String, String)]) -> Result<Imported, SceneError> {
    let label = path.display().to_string();
    let src = std::fs::read_to_string(path).map_err(|e| SceneError {
        file: label.clone(),
        line: None,
        column: None,
        field: String::new(),
        message: format!("cannot read: {e}"),
    })?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    import_str(&src, &label, &dir, params)
}

/// `import_file` of the text `src`, named `label` in messages; includes are read from `dir`.
pub fn import_str(
    src: &str,
    label: &str,
    dir: &Path,
    params: &[(String, String)],
) -> Result<Imported, SceneError> {
    let label = label.to_string();
    let mut im = Importer {
        dir: dir.to_path_buf(),
        params: params.iter().cloned().collect(),
        cli_params: params.iter().map(|(k, _)| k.clone()).collect(),
        desc: SceneDesc {
            camera: CameraDesc {
                eye: Vec3::ZERO,
                target: -Vec3::Z,
                up: Vec3::Y,
                fov_deg: 40.0,
                width: 768,
                height: 576,
                aperture_radius: 0.0,
                focus_distance: None,
            },
            render: Default::default(),
            materials: BTreeMap::new(),
            objects: Vec::new(),
            lights: Vec::new(),
            background: None,
        },
        bsdfs: HashMap::new(),
        warnings: Vec::new(),
        have_sensor: false,
        depth: 0,
    };
    im.desc.render.max_depth = 64;
    im.document(src, &label)?;
    if !im.have_sensor {
        return Err(SceneError {
            file: label,
            line: None,
            column: None,
            field: "scene".into(),
            message: "the scene has no <sensor>; photonfarm needs a camera".into(),
        });
    }
    Ok(Imported {
        desc: im.desc,
        warnings: im.warnings,
    })
}

struct Importer {
    dir: PathBuf,
    params: HashMap<String, String>,
    /// Parameters set by the caller: a file's `default` does not replace them.
    cli_params: Vec<String>,
    desc: SceneDesc,
    /// BSDF ids → (material name, two-sided).
    bsdfs: HashMap<String, (String, bool)>,
    warnings: Vec<String>,
    have_sensor: bool,
    /// Include depth, against include cycles.
    depth: u32,
}

/// Where an element is, for messages.
struct At<'a> {
    file: &'a str,
    line: u32,
    column: u32,
}

type R<T> = Result<T, SceneError>;

impl Importer {
    fn document(&mut self, src: &str, file: &str) -> R<()> {
        let doc = roxmltree::Document::parse(src).map_err(|e| {
            let p = e.pos();
            SceneError {
                file: file.to_string(),
                line: Some(p.row as usize),
                column: Some(p.col as usize),
                field: String::new(),
                message: format!("not well-formed XML: {e}"),
            }
        })?;
        let root = doc.root_element();
        if root.tag_name().name() != "scene" {
            return Err(self.err(
                file,
                &doc,
                root,
                format!(
                    "the root element is <{}>, not <scene>",
                    root.tag_name().name()
                ),
            ));
        }
        for node in root.children().filter(Node::is_element) {
            self.scene_child(file, &doc, node)?;
        }
        Ok(())
    }

    fn at<'a>(&self, file: &'a str, doc: &roxmltree::Document, node: Node) -> At<'a> {
        let p = doc.text_pos_at(node.range().start);
        At {
            file,
            line: p.row,
            column: p.col,
        }
    }

    fn err(
        &self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        message: impl Into<String>,
    ) -> SceneError {
        let at = self.at(file, doc, node);
        SceneError {
            file: at.file.to_string(),
            line: Some(at.line as usize),
            column: Some(at.column as usize),
            field: describe(node),
            message: message.into(),
        }
    }

    fn warn(&mut self, file: &str, doc: &roxmltree::Document, node: Node, message: &str) {
        let at = self.at(file, doc, node);
        self.warnings.push(format!(
            "{}:{}:{}: {}: {message}",
            at.file,
            at.line,
            at.column,
            describe(node)
        ));
    }

    /// An attribute with `$name` substituted.
    fn attr(
        &self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        name: &str,
    ) -> R<Option<String>> {
        let Some(v) = node.attribute(name) else {
            return Ok(None);
        };
        if !v.contains('$') {
            return Ok(Some(v.to_string()));
        }
        let mut out = String::new();
        let mut rest = v;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let end = after
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(after.len());
            let key = &after[..end];
            match self.params.get(key) {
                Some(val) => out.push_str(val),
                None => {
                    return Err(self.err(
                        file,
                        doc,
                        node,
                        format!(
                        "`${key}` has no value: give it a <default name=\"{key}\" value=\"…\"/>"
                    ),
                    ))
                }
            }
            rest = &after[end..];
        }
        out.push_str(rest);
        Ok(Some(out))
    }

    fn need(&self, file: &str, doc: &roxmltree::Document, node: Node, name: &str) -> R<String> {
        self.attr(file, doc, node, name)?
            .ok_or_else(|| self.err(file, doc, node, format!("needs a `{name}` attribute")))
    }

    fn scene_child(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        match node.tag_name().name() {
            "default" => {
                let name = self.need(file, doc, node, "name")?;
                let value = self.need(file, doc, node, "value")?;
                if !self.cli_params.contains(&name) {
                    self.params.insert(name, value);
                }
            }
            "include" => {
                let f = self.need(file, doc, node, "filename")?;
                if self.depth >= 16 {
                    return Err(self.err(file, doc, node, "includes nest deeper than 16 (a cycle?)"));
                }
                let path = self.dir.join(&f);
                let src = std::fs::read_to_string(&path).map_err(|e| {
                    self.err(file, doc, node, format!("cannot read {}: {e}", path.display()))
                })?;
                let label = path.display().to_string();
                self.depth += 1;
                let r = self.document(&src, &label);
                self.depth -= 1;
                r?;
            }
            "integrator" => self.integrator(file, doc, node)?,
            "sensor" => self.sensor(file, doc, node)?,
            "bsdf" => {
                let id = self.attr(file, doc, node, "id")?;
                let m = self.bsdf(file, doc, node)?;
                if let Some(id) = id {
                    self.bsdfs.insert(id, m);
                } else {
                    self.warn(file, doc, node, "a top-level BSDF without an `id` cannot be used; ignored");
                }
            }
            "shape" => self.shape(file, doc, node)?,
            "emitter" => self.emitter(file, doc, node)?,
            other => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!("<{other}> is not supported here (scene children: default, include, integrator, sensor, bsdf, shape, emitter)"),
                ))
            }
        }
        Ok(())
    }

    fn integrator(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let kind = self.need(file, doc, node, "type")?;
        let p = self.props(file, doc, node)?;
        if !matches!(
            kind.as_str(),
            "path" | "volpath" | "volpathmis" | "ptracer" | "direct"
        ) {
            self.warn(file, doc, node, "photonfarm keeps its own integrator (--integrator chooses one); only max_depth is read");
        }
        if kind == "direct" {
            // Emitted and direct light: two path segments.
            self.desc.render.max_depth = 1;
        }
        if let Some(d) = p.int(self, file, doc, "max_depth")? {
            // Mitsuba counts path segments, photonfarm scattering events (one fewer); −1 is
            // unbounded, which photonfarm's 64 comes as close to as matters.
            self.desc.render.max_depth = if d < 0 { 64 } else { (d.max(1) - 1) as u32 };
        }
        p.warn_unused(self, file, doc, &["max_depth", "rr_depth", "hide_emitters"]);
        Ok(())
    }

    fn sensor(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let kind = self.need(file, doc, node, "type")?;
        if !matches!(kind.as_str(), "perspective" | "thinlens") {
            return Err(self.err(
                file,
                doc,
                node,
                format!("sensor `{kind}` is not supported (perspective, thinlens)"),
            ));
        }
        if self.have_sensor {
            return Err(self.err(
                file,
                doc,
                node,
                "a second <sensor>: photonfarm renders one camera",
            ));
        }
        self.have_sensor = true;
        let p = self.props(file, doc, node)?;
        let m = p.transform("to_world").unwrap_or(Mat4::IDENTITY);
        let eye = m.transform_point3(Vec3::ZERO);
        let forward = m.transform_vector3(Vec3::Z).normalize_or_zero();
        let up = m.transform_vector3(Vec3::Y).normalize_or_zero();
        let left = m.transform_vector3(Vec3::X);
        if forward == Vec3::ZERO || up == Vec3::ZERO {
            return Err(self.err(file, doc, node, "the sensor's to_world is singular"));
        }
        // Mitsuba's camera looks along +z with +x to the left; a mirrored transform (often a
        // scale of −1 on x) would flip the image, which photonfarm's camera cannot.
        if left.dot(up.cross(forward)) <= 0.0 {
            return Err(self.err(file, doc, node, "the sensor's to_world mirrors the image (e.g. <scale x=\"-1\"/>); photonfarm's camera cannot: remove the mirror"));
        }
        // The film first: the field of view's axis needs the aspect ratio.
        let (mut width, mut height) = (768u32, 576u32);
        let mut spp = 4u32;
        if !node
            .children()
            .any(|c| c.is_element() && c.tag_name().name() == "film")
        {
            self.warn(file, doc, node, "no <film>: Mitsuba's default, 768 × 576; its Gaussian pixel filter becomes photonfarm's 1-pixel box");
        }
        for child in node.children().filter(Node::is_element) {
            match child.tag_name().name() {
                "film" => {
                    let fk = self.need(file, doc, child, "type")?;
                    if fk != "hdrfilm" {
                        self.warn(file, doc, child, "read as an hdrfilm (width, height)");
                    }
                    let fp = self.props(file, doc, child)?;
                    width = fp.int(self, file, doc, "width")?.unwrap_or(768).max(1) as u32;
                    height = fp.int(self, file, doc, "height")?.unwrap_or(576).max(1) as u32;
                    let filter = child
                        .children()
                        .find(|c| c.is_element() && c.tag_name().name() == "rfilter");
                    match filter {
                        Some(f) if self.attr(file, doc, f, "type")?.as_deref() == Some("box") => {}
                        Some(f) => self.warn(file, doc, f, "photonfarm filters pixels with a 1-pixel box; substituted"),
                        None => self.warn(file, doc, child, "Mitsuba's default pixel filter is a Gaussian; photonfarm's is a 1-pixel box (images are slightly sharper)"),
                    }
                    fp.warn_unused(
                        self,
                        file,
                        doc,
                        &[
                            "width",
                            "height",
                            "pixel_format",
                            "component_format",
                            "file_format",
                            "rfilter",
                        ],
                    );
                }
                "sampler" => {
                    let sp = self.props(file, doc, child)?;
                    spp = sp.int(self, file, doc, "sample_count")?.unwrap_or(4).max(1) as u32;
                }
                _ => {}
            }
        }
        let fov = p.float(self, file, doc, "fov")?.unwrap_or(90.0);
        let axis = p.string("fov_axis").unwrap_or_else(|| "x".to_string());
        let aspect = width as f32 / height as f32;
        let t = (fov.to_radians() * 0.5).tan();
        let tan_v = match axis.as_str() {
            "y" => t,
            "x" => t / aspect,
            "diagonal" => t / (1.0 + aspect * aspect).sqrt(),
            "smaller" => {
                if aspect >= 1.0 {
                    t
                } else {
                    t / aspect
                }
            }
            "larger" => {
                if aspect >= 1.0 {
                    t / aspect
                } else {
                    t
                }
            }
            other => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!("fov_axis `{other}` is not x, y, diagonal, smaller or larger"),
                ))
            }
        };
        let c = &mut self.desc.camera;
        c.eye = eye;
        c.target = eye + forward;
        c.up = up;
        c.fov_deg = 2.0 * tan_v.atan().to_degrees();
        c.width = width;
        c.height = height;
        self.desc.render.spp = spp;
        if kind == "thinlens" {
            let r = p.float(self, file, doc, "aperture_radius")?.unwrap_or(0.0);
            let f = p.float(self, file, doc, "focus_distance")?.unwrap_or(0.0);
            let c = &mut self.desc.camera;
            c.aperture_radius = r;
            c.focus_distance = Some(f);
        }
        p.warn_unused(
            self,
            file,
            doc,
            &[
                "to_world",
                "fov",
                "fov_axis",
                "aperture_radius",
                "focus_distance",
                "near_clip",
                "far_clip",
                "film",
                "sampler",
            ],
        );
        Ok(())
    }

    /// A BSDF element: its material's name in `desc.materials` and whether it is two-sided.
    fn bsdf(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<(String, bool)> {
        let kind = self.need(file, doc, node, "type")?;
        if kind == "twosided" {
            let inner: Vec<Node> = node
                .children()
                .filter(|c| c.is_element() && matches!(c.tag_name().name(), "bsdf" | "ref"))
                .collect();
            let [inner] = inner[..] else {
                return Err(self.err(file, doc, node, "twosided needs exactly one nested BSDF (two different sides are not supported)"));
            };
            let (name, _) = if inner.tag_name().name() == "ref" {
                self.reference(file, doc, inner)?
            } else {
                self.bsdf(file, doc, inner)?
            };
            return Ok((name, true));
        }
        let p = self.props(file, doc, node)?;
        let colour = |p: &Props, im: &mut Importer, name: &str, default: f32| -> R<Vec3> {
            Ok(p.colour(im, file, doc, name)?
                .unwrap_or(Vec3::splat(default)))
        };
        let ior = |p: &Props, im: &mut Importer, name: &str, default: f32| -> R<f32> {
            match p.get(name) {
                None => Ok(default),
                Some(Value::Float(x)) => Ok(*x),
                Some(Value::Str(s)) => named_ior(s).ok_or_else(|| im.err(file, doc, node, format!("`{name}`: unknown material `{s}` (a number, or one of vacuum, air, water, acrylic glass, bk7, polypropylene, diamond)"))),
                Some(_) => Err(im.err(file, doc, node, format!("`{name}` must be a float or a material name"))),
            }
        };
        let (material, used): (MaterialDesc, &[&str]) = match kind.as_str() {
            "diffuse" => (
                MaterialDesc::Diffuse {
                    albedo: match p.get("reflectance") {
                        Some(Value::Texture(f)) => super::format::Albedo::Texture(super::format::TextureRef {
                            texture: f.clone(),
                            scale: Vec3::ONE,
                            image: None,
                        }),
                        _ => colour(&p, self, "reflectance", 0.5)?.into(),
                    },
                },
                &["reflectance"],
            ),
            "dielectric" => {
                let int = ior(&p, self, "int_ior", 1.5046)?;
                let ext = ior(&p, self, "ext_ior", 1.000277)?;
                let r = colour(&p, self, "specular_reflectance", 1.0)?;
                let t = colour(&p, self, "specular_transmittance", 1.0)?;
                if r != t {
                    self.warn(file, doc, node, "photonfarm's dielectric tints reflection and transmission alike; specular_transmittance used for both");
                }
                (
                    MaterialDesc::Dielectric { ior: int / ext, tint: t },
                    &["int_ior", "ext_ior", "specular_reflectance", "specular_transmittance"],
                )
            }
            "conductor" | "roughconductor" => {
                let f0 = self.conductor_f0(file, doc, node, &p)?;
                let tint = colour(&p, self, "specular_reflectance", 1.0)?;
                if kind == "conductor" {
                    (
                        MaterialDesc::Mirror { reflectance: f0 * tint },
                        &["material", "eta", "k", "specular_reflectance"],
                    )
                } else {
                    let alpha = self.alpha(file, doc, node, &p, &kind)?;
                    (
                        MaterialDesc::Conductor {
                            f0: f0 * tint,
                            roughness: alpha.sqrt(),
                        },
                        &["material", "eta", "k", "specular_reflectance", "alpha", "alpha_u", "alpha_v", "distribution", "sample_visible"],
                    )
                }
            }
            "plastic" | "roughplastic" => {
                let int = ior(&p, self, "int_ior", 1.49)?;
                let ext = ior(&p, self, "ext_ior", 1.000277)?;
                let alpha = if kind == "roughplastic" {
                    self.alpha(file, doc, node, &p, &kind)?
                } else {
                    0.0
                };
                self.warn(file, doc, node, "photonfarm's plastic (a diffuse base under a GGX coat, no scattering inside the coat) stands in for Mitsuba's; expect small differences in the coat's colour");
                (
                    MaterialDesc::Plastic {
                        diffuse: colour(&p, self, "diffuse_reflectance", 0.5)?.into(),
                        specular: colour(&p, self, "specular_reflectance", 1.0)?,
                        ior: int / ext,
                        roughness: alpha.sqrt(),
                    },
                    &["int_ior", "ext_ior", "diffuse_reflectance", "specular_reflectance", "alpha", "distribution", "nonlinear", "sample_visible"],
                )
            }
            "thindielectric" => {
                let int = ior(&p, self, "int_ior", 1.5046)?;
                let ext = ior(&p, self, "ext_ior", 1.000277)?;
                let r = colour(&p, self, "specular_reflectance", 1.0)?;
                let t = colour(&p, self, "specular_transmittance", 1.0)?;
                if r != t {
                    self.warn(file, doc, node, "photonfarm's thin dielectric tints reflection and transmission alike; specular_transmittance used for both");
                }
                (
                    MaterialDesc::ThinDielectric { ior: int / ext, tint: t },
                    &["int_ior", "ext_ior", "specular_reflectance", "specular_transmittance"],
                )
            }
            "mask" => return Err(self.err(file, doc, node, "mask (alpha cut-outs) is not supported: remove the mask or cut the geometry")),
            other => return Err(self.err(file, doc, node, format!("BSDF `{other}` is not supported (diffuse, dielectric, thindielectric, conductor, roughconductor, plastic, roughplastic, twosided)"))),
        };
        p.warn_unused(self, file, doc, used);
        let name = format!(
            "{}{}",
            self.attr(file, doc, node, "id")?
                .unwrap_or_else(|| kind.clone()),
            self.desc.materials.len()
        );
        self.desc.materials.insert(name.clone(), material);
        Ok((name, false))
    }

    fn reference(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
    ) -> R<(String, bool)> {
        let id = self.need(file, doc, node, "id")?;
        self.bsdfs.get(&id).cloned().ok_or_else(|| {
            self.err(
                file,
                doc,
                node,
                format!("no BSDF with id `{id}` is defined before this reference"),
            )
        })
    }

    /// A rough microfacet's α (GGX; Beckmann substituted).
    fn alpha(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
        kind: &str,
    ) -> R<f32> {
        let dist = p
            .string("distribution")
            .unwrap_or_else(|| "beckmann".into());
        if dist != "ggx" {
            self.warn(
                file,
                doc,
                node,
                &format!("{kind}: the `{dist}` distribution is rendered as GGX with the same α"),
            );
        }
        let a = p.float(self, file, doc, "alpha")?;
        let (au, av) = (
            p.float(self, file, doc, "alpha_u")?,
            p.float(self, file, doc, "alpha_v")?,
        );
        let alpha = match (a, au, av) {
            (Some(a), _, _) => a,
            (None, Some(u), Some(v)) if (u - v).abs() <= 1e-6 * u.abs().max(v.abs()) => u,
            (None, Some(_), Some(_)) => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    "anisotropic roughness (alpha_u ≠ alpha_v) is not supported",
                ))
            }
            _ => 0.1,
        };
        if !(alpha.is_finite() && (0.0..=1.0).contains(&alpha)) {
            return Err(self.err(file, doc, node, format!("alpha {alpha} must be in [0, 1]")));
        }
        Ok(alpha)
    }

    /// A conductor's reflectance at normal incidence, from its named metal or `eta`/`k`.
    fn conductor_f0(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
    ) -> R<Vec3> {
        let from_eta_k = |eta: Vec3, k: Vec3| {
            let f = |n: f32, k: f32| ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
            Vec3::new(f(eta.x, k.x), f(eta.y, k.y), f(eta.z, k.z))
        };
        let f0 = match (
            p.colour(self, file, doc, "eta")?,
            p.colour(self, file, doc, "k")?,
        ) {
            (Some(eta), Some(k)) => from_eta_k(eta, k),
            (Some(_), None) | (None, Some(_)) => {
                return Err(self.err(file, doc, node, "give both `eta` and `k`, or a `material`"))
            }
            (None, None) => {
                let name = p.string("material").unwrap_or_else(|| "none".into());
                match named_metal_f0(&name) {
                    Some(f) => f,
                    None => return Err(self.err(file, doc, node, format!("conductor material `{name}` is not in photonfarm's table (none, Au, Ag, Cu, Al, Cr, Fe, Ni, Ti); give `eta` and `k` instead"))),
                }
            }
        };
        if f0 != Vec3::ONE {
            self.warn(file, doc, node, "photonfarm's conductor uses Schlick's Fresnel from the reflectance at normal incidence; Mitsuba's the full conductor Fresnel (they differ toward grazing angles)");
        }
        Ok(f0)
    }

    fn shape(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let kind = self.need(file, doc, node, "type")?;
        let p = self.props(file, doc, node)?;
        let mut transform = p.transform("to_world");
        let (shape, used): (ShapeDesc, &[&str]) = match kind.as_str() {
            "obj" | "ply" => {
                let f = p
                    .string("filename")
                    .ok_or_else(|| self.err(file, doc, node, "needs a `filename` string"))?;
                let face_normals = p.bool(self, file, doc, "face_normals")?;
                if face_normals.is_none() {
                    self.warn(file, doc, node, "Mitsuba computes smooth vertex normals for a mesh file that has none; photonfarm shades such a mesh flat (its own normals are used when it has them; face_normals=\"true\" says flat and silences this)");
                }
                let face_normals = face_normals.unwrap_or(false);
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
                    },
                    &["filename", "face_normals", "flip_normals", "to_world"],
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
            "disk" => (
                ShapeDesc::Disk {
                    center: Vec3::ZERO,
                    normal: Vec3::Z,
                    radius: 1.0,
                    segments: 256,
                },
                &["to_world", "flip_normals"],
            ),
            "serialized" => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    "serialized meshes are not supported: convert the mesh to PLY or OBJ",
                ))
            }
            other => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!(
                    "shape `{other}` is not supported (obj, ply, rectangle, cube, sphere, disk)"
                ),
                ))
            }
        };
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
                    emission = Some(ep.colour(self, file, doc, "radiance")?.unwrap_or(Vec3::ONE));
                    ep.warn_unused(self, file, doc, &["radiance"]);
                }
                _ => {}
            }
        }
        if let Some((name, _)) = &material {
            let textured = matches!(
                self.desc.materials.get(name),
                Some(MaterialDesc::Diffuse {
                    albedo: super::format::Albedo::Texture(_)
                })
            );
            if textured && !matches!(kind.as_str(), "obj" | "ply" | "rectangle") {
                self.warn(file, doc, node, "this shape's texture coordinates differ from Mitsuba's (photonfarm matches them on obj and rectangle); the texture lands elsewhere");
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
        self.desc.objects.push(ObjectDesc {
            name: self.attr(file, doc, node, "id")?,
            shape,
            material,
            emission,
            two_sided,
            transform: transform.map(matrix_desc),
        });
        Ok(())
    }

    fn emitter(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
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
                self.warn(file, doc, node, "photonfarm's spot falls off by a smoothstep in cos θ between beam_width and cutoff_angle, Mitsuba's linearly in θ");
                let position = m.transform_point3(Vec3::ZERO);
                (
                    LightDesc::Spot {
                        position,
                        target: position + m.transform_vector3(Vec3::Z),
                        intensity: p.colour(self, file, doc, "intensity")?.unwrap_or(Vec3::ONE),
                        cone_deg: cutoff,
                        falloff_start_deg: beam.min(cutoff),
                    },
                    &["to_world", "intensity", "cutoff_angle", "beam_width"],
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
            "area" => return Err(self.err(file, doc, node, "an area emitter belongs inside a <shape>")),
            other => return Err(self.err(file, doc, node, format!("emitter `{other}` is not supported (area, point, spot, directional, constant, envmap)"))),
        };
        p.warn_unused(self, file, doc, used);
        self.desc.lights.push(light);
        Ok(())
    }

    /// The named properties of a plugin element (its nested plugins are read by the caller).
    fn props(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<Props> {
        let mut values = Vec::new();
        for child in node.children().filter(Node::is_element) {
            let tag = child.tag_name().name();
            if matches!(
                tag,
                "bsdf" | "emitter" | "ref" | "film" | "sampler" | "rfilter" | "shape"
            ) {
                continue;
            }
            let name = self.need(file, doc, child, "name")?;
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
                "spectrum" => {
                    let s = self.need(file, doc, child, "value")?;
                    match s.trim().parse::<f32>() {
                        Ok(x) => Value::Colour(Vec3::splat(x)),
                        Err(_) => return Err(self.err(file, doc, child, "only a uniform spectrum (one number) is supported; give an <rgb> instead")),
                    }
                }
                "point" | "vector" => Value::Vector(self.xyz(file, doc, child)?),
                "transform" => Value::Transform(self.transform(file, doc, child)?),
                "texture" => {
                    let kind = self.need(file, doc, child, "type")?;
                    if kind != "bitmap" {
                        return Err(self.err(file, doc, child, format!("texture `{kind}` is not supported (bitmap)")));
                    }
                    let tp = self.props(file, doc, child)?;
                    let filename = tp.string("filename").ok_or_else(|| self.err(file, doc, child, "needs a `filename` string"))?;
                    if tp.bool(self, file, doc, "raw")?.unwrap_or(false) {
                        return Err(self.err(file, doc, child, "raw bitmaps are not supported: photonfarm decodes PNG and JPEG as sRGB"));
                    }
                    if tp.string("filter_type").is_some_and(|f| f != "bilinear") {
                        self.warn(file, doc, child, "photonfarm filters textures bilinearly; substituted");
                    }
                    if tp.string("wrap_mode").is_some_and(|w| w != "repeat") {
                        self.warn(file, doc, child, "photonfarm repeats textures; substituted");
                    }
                    tp.warn_unused(self, file, doc, &["filename", "raw", "filter_type", "wrap_mode"]);
                    Value::Texture(filename)
                }
                other => return Err(self.err(file, doc, child, format!("<{other}> is not a property type (float, integer, boolean, string, rgb, spectrum, point, vector, transform)"))),
            };
            values.push((name, v, child.id()));
        }
        Ok(Props {
            values,
            used: Default::default(),
        })
    }

    fn number(&self, file: &str, doc: &roxmltree::Document, node: Node) -> R<f32> {
        let s = self.need(file, doc, node, "value")?;
        s.trim()
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.err(file, doc, node, format!("`{s}` is not a finite number")))
    }

    /// Three numbers in one attribute ("1 2 3" or "1, 2, 3"); one number means all three if
    /// `splat`.
    fn triple(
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
    fn xyz(&self, file: &str, doc: &roxmltree::Document, node: Node) -> R<Vec3> {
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

    /// A `<transform>`: its operations applied in order (each after the previous).
    fn transform(&self, file: &str, doc: &roxmltree::Document, node: Node) -> R<Mat4> {
        let mut m = Mat4::IDENTITY;
        for op in node.children().filter(Node::is_element) {
            let t = match op.tag_name().name() {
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
                "lookat" => {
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
                    Mat4::from_cols(
                        left.extend(0.0),
                        new_up.extend(0.0),
                        dir.extend(0.0),
                        origin.extend(1.0),
                    )
                }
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
            };
            m = t * m;
        }
        if !m.is_finite() {
            return Err(self.err(file, doc, node, "the transform is not finite"));
        }
        Ok(m)
    }
}

enum Value {
    Float(f32),
    Int(i64),
    Bool(bool),
    Str(String),
    Colour(Vec3),
    Vector(Vec3),
    Transform(Mat4),
    /// A bitmap texture's file.
    Texture(String),
}

/// A plugin's named properties, and which of them the importer read.
struct Props {
    values: Vec<(String, Value, roxmltree::NodeId)>,
    used: std::cell::RefCell<Vec<String>>,
}

impl Props {
    fn get(&self, name: &str) -> Option<&Value> {
        self.used.borrow_mut().push(name.to_string());
        self.values
            .iter()
            .rev()
            .find(|(n, _, _)| n == name)
            .map(|(_, v, _)| v)
    }
    fn float(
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
    fn int(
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
    fn bool(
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
    fn string(&self, name: &str) -> Option<String> {
        match self.get(name) {
            Some(Value::Str(s)) => Some(s.clone()),
            _ => None,
        }
    }
    fn colour(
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
    fn vector(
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
    fn transform(&self, name: &str) -> Option<Mat4> {
        match self.get(name) {
            Some(Value::Transform(m)) => Some(*m),
            _ => None,
        }
    }
    fn type_err(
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
    fn warn_unused(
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

/// `<tag type="…" name="…">` for messages.
fn describe(node: Node) -> String {
    let mut s = format!("<{}", node.tag_name().name());
    for a in ["type", "name", "id"] {
        if let Some(v) = node.attribute(a) {
            s.push_str(&format!(" {a}=\"{v}\""));
        }
    }
    s.push('>');
    s
}

fn matrix_desc(m: Mat4) -> TransformDesc {
    TransformDesc {
        matrix: Some(m.transpose().to_cols_array_2d()),
        ..Default::default()
    }
}

/// Mitsuba's named indices of refraction (the ones its documentation lists most).
fn named_ior(name: &str) -> Option<f32> {
    Some(match name {
        "vacuum" => 1.0,
        "helium" => 1.000036,
        "hydrogen" => 1.000132,
        "air" => 1.000277,
        "carbon dioxide" => 1.00045,
        "water" => 1.333,
        "acetone" => 1.36,
        "ethanol" => 1.361,
        "carbon tetrachloride" => 1.461,
        "glycerol" => 1.4729,
        "benzene" => 1.501,
        "silicone oil" => 1.52045,
        "bromine" => 1.661,
        "water ice" => 1.31,
        "fused quartz" => 1.458,
        "pyrex" => 1.47,
        "acrylic glass" => 1.49,
        "polypropylene" => 1.49,
        "bk7" => 1.5046,
        "sodium chloride" => 1.544,
        "amber" => 1.55,
        "pet" => 1.575,
        "diamond" => 2.419,
        _ => return None,
    })
}

/// Reflectance at normal incidence of common metals, linear RGB (from their complex indices
/// of refraction at 650, 550 and 450 nm); `none` is Mitsuba's perfect conductor.
fn named_metal_f0(name: &str) -> Option<Vec3> {
    Some(match name {
        "none" => Vec3::ONE,
        "Au" => Vec3::new(0.955, 0.697, 0.365),
        "Ag" => Vec3::new(0.972, 0.960, 0.915),
        "Cu" => Vec3::new(0.955, 0.638, 0.538),
        "Al" => Vec3::new(0.913, 0.922, 0.924),
        "Cr" => Vec3::new(0.549, 0.556, 0.554),
        "Fe" => Vec3::new(0.562, 0.565, 0.578),
        "Ni" => Vec3::new(0.660, 0.609, 0.526),
        "Ti" => Vec3::new(0.542, 0.497, 0.449),
        _ => return None,
    })
}
