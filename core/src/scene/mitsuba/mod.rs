//! Mitsuba 3 XML scenes, imported into photonfarm's own scene description (`SceneDesc`), so
//! that everything after loading — validation, the farm's bundles, every integrator — is the
//! same as for a JSON scene.
//!
//! The subset (docs/scene-format.md has the table): `scene`, `default` and `$name`
//! substitution (in `type` too), `include`, `path` search folders, `transform` (`translate`, `rotate`, `scale`, `matrix`, `lookat`,
//! composed in order), `ref`/`id`; spectra (`spectrum.rs`); textures `bitmap`, `checkerboard`,
//! `rawconstant`, `mesh_attribute`; shapes `obj`, `ply`, `serialized`, `rectangle`, `cube`, `sphere`, `disk`,
//! `cylinder`; BSDFs `diffuse`, `dielectric`, `thindielectric`, `conductor`, `roughconductor`,
//! `plastic`, `roughplastic`, `twosided` (one or two sides), `mask`; emitters `area`, `point`, `spot`, `directional`, `constant`, `envmap`; sensors
//! `perspective`, `thinlens` and `orthographic` with `hdrfilm` (its `rfilter`: box, gaussian, tent) and a sampler's `sample_count`; an integrator's
//! type (mapped to photonfarm's counterpart) and `max_depth`, `moment`/`aov` unwrapped. Anything else is an error naming the element and its line; where a safe
//! substitute exists (a Mitchell pixel filter, a Beckmann distribution) the
//! import goes on with a warning that says what was substituted.

mod bsdf;
mod cie;
mod principled;
mod props;
mod sensor;
mod shape;
mod spectrum;

use props::{Props, Value};

use super::format::{
    CameraDesc, FilterDesc, LightDesc, MaterialDesc, ObjectDesc, SceneDesc, ShapeDesc,
    TransformDesc,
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
                filter: Default::default(),
                ortho_height: None,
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
            groups: BTreeMap::new(),
            instances: Vec::new(),
            objects: Vec::new(),
            lights: Vec::new(),
            background: None,
        },
        bsdfs: HashMap::new(),
        back_of: HashMap::new(),
        warnings: Vec::new(),
        have_sensor: false,
        depth: 0,
        search: Vec::new(),
        vertex_colour_materials: Default::default(),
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
    /// The back material of a `twosided` with two BSDFs, by its front material's name.
    back_of: HashMap<String, String>,
    warnings: Vec<String>,
    have_sensor: bool,
    /// Include depth, against include cycles.
    depth: u32,
    /// `<path value>` folders (relative to `dir`), searched in order for the files named.
    search: Vec<String>,
    /// Materials whose reflectance is the shape's `vertex_color` mesh attribute (false) or
    /// its `face_color` (true).
    vertex_colour_materials: std::collections::HashMap<String, bool>,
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
                let f = self.find(&self.need(file, doc, node, "filename")?);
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
            "path" => {
                let v = self.need(file, doc, node, "value")?;
                self.search.push(v);
            }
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
                    format!("<{other}> is not supported here (scene children: default, path, include, integrator, sensor, bsdf, shape, emitter)"),
                ))
            }
        }
        Ok(())
    }

    /// A file name as Mitsuba's file resolver finds it: next to the scene file, else in the
    /// `<path>` folders in order (a name found nowhere stays as given, for the error).
    fn find(&self, name: &str) -> String {
        if self.dir.join(name).exists() {
            return name.to_string();
        }
        for p in &self.search {
            let candidate = format!("{}/{name}", p.trim_end_matches('/'));
            if self.dir.join(&candidate).exists() {
                return candidate;
            }
        }
        name.to_string()
    }

    fn integrator(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let kind = self.need(file, doc, node, "type")?;
        if matches!(kind.as_str(), "moment" | "aov") {
            let nested: Vec<Node> = node
                .children()
                .filter(|c| c.is_element() && c.tag_name().name() == "integrator")
                .collect();
            let [inner] = nested[..] else {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!(
                        "a `{kind}` wrapper needs exactly one nested <integrator> (it has {})",
                        nested.len()
                    ),
                ));
            };
            self.warn(file, doc, node, &format!(
                "the `{kind}` wrapper is unwrapped: its nested integrator renders the image, without the wrapper's extra channels"
            ));
            return self.integrator(file, doc, inner);
        }
        let p = self.props(file, doc, node)?;
        // Mitsuba's integrators with a photonfarm counterpart select it (--integrator
        // overrides); `direct` is the path tracer limited to emission and direct light.
        let ours = match kind.as_str() {
            "path" | "volpath" | "volpathmis" | "direct" => Some("pt"),
            "ptracer" => Some("lt"),
            "bdpt" => Some("bpt"),
            "photonmapper" => Some("pm"),
            "sppm" => Some("ppm"),
            _ => None,
        };
        match ours {
            Some(name) => {
                self.desc.render.integrator = super::format::IntegratorDesc::named(name)
                    .expect("a registered integrator")
            }
            None => self.warn(file, doc, node, &format!(
                "photonfarm has no counterpart of the `{kind}` integrator: its default renders (--integrator chooses another); only max_depth is read"
            )),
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
        if ours == Some("pt") {
            // Mitsuba's path tracers start their roulette at depth 5 unless told.
            let rr = p.int(self, file, doc, "rr_depth")?.unwrap_or(5);
            self.desc.render.rr_depth = rr.clamp(0, 1 << 20) as u32;
        }
        p.warn_unused(self, file, doc, &["max_depth", "rr_depth", "hide_emitters"]);
        Ok(())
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
