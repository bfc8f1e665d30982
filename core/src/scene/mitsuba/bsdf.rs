//! Mitsuba's BSDFs into photonfarm's materials, with the named IORs and metals.

use super::*;
use crate::materials::Distribution;

impl Importer {
    /// A BSDF element: its material's name in `desc.materials` and whether it is two-sided.
    pub(super) fn bsdf(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
    ) -> R<(String, bool)> {
        let kind = self.need(file, doc, node, "type")?;
        if kind == "twosided" {
            return self.twosided(file, doc, node);
        }
        if kind == "mask" {
            return self.mask(file, doc, node);
        }
        if kind == "blendbsdf" {
            return self.blend(file, doc, node);
        }
        if kind == "normalmap" || kind == "bumpmap" {
            return self.shading_map(file, doc, node, &kind);
        }
        let mut p = self.props(file, doc, node)?;
        // Parameters read from a texture at each hit (the material's own value stays the
        // default): `textured` around the material.
        let textures = match kind.as_str() {
            "conductor" => p.take_textures(&["specular_reflectance", "eta", "k"]),
            "roughconductor" => p.take_textures(&[
                "alpha",
                "alpha_u",
                "alpha_v",
                "specular_reflectance",
                "eta",
                "k",
            ]),
            "dielectric" | "thindielectric" => {
                p.take_textures(&["specular_reflectance", "specular_transmittance"])
            }
            "roughdielectric" => p.take_textures(&[
                "alpha",
                "alpha_u",
                "alpha_v",
                "specular_reflectance",
                "specular_transmittance",
            ]),
            // Its α is a float in Mitsuba too: the coat's tables depend on it.
            "plastic" | "roughplastic" => p.take_textures(&["specular_reflectance"]),
            "principledthin" => p.take_textures(&["eta"]),
            _ => Vec::new(),
        };
        let colour = |p: &Props, im: &mut Importer, name: &str, default: f32| -> R<Vec3> {
            Ok(p.colour(im, file, doc, name)?
                .unwrap_or(Vec3::splat(default)))
        };
        let (material, used): (MaterialDesc, &[&str]) = match kind.as_str() {
            "diffuse" => (
                MaterialDesc::Diffuse {
                    albedo: match p.get("reflectance") {
                        Some(Value::Texture(t)) => crate::scene::format::Albedo::Texture((**t).clone()),
                        // The shape's vertex colours multiply a unit albedo.
                        Some(Value::MeshColour { .. }) => Vec3::ONE.into(),
                        _ => colour(&p, self, "reflectance", 0.5)?.into(),
                    },
                },
                &["reflectance"],
            ),
            "dielectric" | "thindielectric" | "roughdielectric" => {
                self.dielectric(file, doc, node, &p, &kind)?
            }
            "conductor" | "roughconductor" => self.conductor(file, doc, node, &p, &kind)?,
            "plastic" | "roughplastic" => self.plastic(file, doc, node, &p, &kind)?,
            "principled" | "principledthin" => self.principled(file, doc, node, &p, &kind)?,
            other => return Err(self.err(file, doc, node, format!("BSDF `{other}` is not supported (diffuse, dielectric, thindielectric, roughdielectric, conductor, roughconductor, plastic, roughplastic, twosided, mask, normalmap, bumpmap, blendbsdf, principled, principledthin)"))),
        };
        p.warn_unused(self, file, doc, used);
        let material = with_textures(material, textures);
        let mesh_colours = match p.get("reflectance") {
            Some(Value::MeshColour { face }) if kind == "diffuse" => Some(*face),
            _ => None,
        };
        let name = self.add_material(file, doc, node, &kind, material)?;
        if let Some(face) = mesh_colours {
            self.vertex_colour_materials.insert(name.clone(), face);
        }
        // A thin sheet has no back: Mitsuba shades both of its sides alike.
        Ok((name, kind == "principledthin"))
    }

    /// `plastic` or `roughplastic`, and the properties read.
    fn plastic(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
        kind: &str,
    ) -> R<(MaterialDesc, &'static [&'static str])> {
        let int = self.ior(file, doc, node, p, "int_ior", 1.49)?;
        let ext = self.ior(file, doc, node, p, "ext_ior", 1.000277)?;
        let diffuse = match p.get("diffuse_reflectance") {
            Some(Value::Texture(t)) => crate::scene::format::Albedo::Texture((**t).clone()),
            _ => p
                .colour(self, file, doc, "diffuse_reflectance")?
                .unwrap_or(Vec3::splat(0.5))
                .into(),
        };
        let specular = p
            .colour(self, file, doc, "specular_reflectance")?
            .unwrap_or(Vec3::ONE);
        let nonlinear = p.bool(self, file, doc, "nonlinear")?.unwrap_or(false);
        if kind == "plastic" {
            let material = MaterialDesc::SmoothPlastic {
                diffuse,
                specular,
                ior: int / ext,
                nonlinear,
            };
            return Ok((
                material,
                &[
                    "int_ior",
                    "ext_ior",
                    "diffuse_reflectance",
                    "specular_reflectance",
                    "nonlinear",
                ],
            ));
        }
        let (alpha, alpha_v, distribution) = self.alpha(file, doc, node, p, kind)?;
        if alpha != alpha_v {
            return Err(self.err(
                file,
                doc,
                node,
                "roughplastic is isotropic in Mitsuba 3: give `alpha`",
            ));
        }
        let material = MaterialDesc::RoughPlastic {
            diffuse,
            specular,
            ior: int / ext,
            roughness: alpha.sqrt(),
            nonlinear,
            distribution,
        };
        Ok((
            material,
            &[
                "int_ior",
                "ext_ior",
                "diffuse_reflectance",
                "specular_reflectance",
                "alpha",
                "distribution",
                "nonlinear",
                "sample_visible",
            ],
        ))
    }

    /// `dielectric`, `thindielectric` or `roughdielectric`, and the properties read.
    fn dielectric(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
        kind: &str,
    ) -> R<(MaterialDesc, &'static [&'static str])> {
        let colour = |im: &mut Importer, name: &str| -> R<Vec3> {
            Ok(p.colour(im, file, doc, name)?.unwrap_or(Vec3::ONE))
        };
        Ok(match kind {
            "dielectric" | "thindielectric" => {
                let int = self.ior(file, doc, node, p, "int_ior", 1.5046)?;
                let ext = self.ior(file, doc, node, p, "ext_ior", 1.000277)?;
                let r = colour(self, "specular_reflectance")?;
                let t = colour(self, "specular_transmittance")?;
                let thin = kind == "thindielectric";
                let (ior, tint, reflect_tint) = (int / ext, t, (r != t).then_some(r));
                (
                    if thin {
                        MaterialDesc::ThinDielectric {
                            ior,
                            tint,
                            reflect_tint,
                        }
                    } else {
                        MaterialDesc::Dielectric {
                            ior,
                            tint,
                            reflect_tint,
                        }
                    },
                    &[
                        "int_ior",
                        "ext_ior",
                        "specular_reflectance",
                        "specular_transmittance",
                    ],
                )
            }
            "roughdielectric" => {
                let int = self.ior(file, doc, node, p, "int_ior", 1.5046)?;
                let ext = self.ior(file, doc, node, p, "ext_ior", 1.000277)?;
                let (alpha, alpha_v, distribution) = self.alpha(file, doc, node, p, kind)?;
                (
                    MaterialDesc::RoughDielectric {
                        ior: int / ext,
                        roughness: alpha.sqrt(),
                        roughness_v: (alpha_v != alpha).then(|| alpha_v.sqrt()),
                        tint: colour(self, "specular_transmittance")?,
                        reflect_tint: colour(self, "specular_reflectance")?,
                        distribution,
                    },
                    &[
                        "int_ior",
                        "ext_ior",
                        "specular_reflectance",
                        "specular_transmittance",
                        "alpha",
                        "alpha_u",
                        "alpha_v",
                        "distribution",
                        "sample_visible",
                    ],
                )
            }
            _ => unreachable!("the caller matched a dielectric"),
        })
    }

    /// `conductor` (a mirror) or `roughconductor` with its Fresnel, and the properties read.
    fn conductor(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
        kind: &str,
    ) -> R<(MaterialDesc, &'static [&'static str])> {
        let ior = self.conductor_ior(file, doc, node, p)?;
        let (eta, k) = (ior.map(|c| c.0), ior.map(|c| c.1));
        let tint = p
            .colour(self, file, doc, "specular_reflectance")?
            .unwrap_or(Vec3::ONE);
        if kind == "conductor" {
            return Ok((
                MaterialDesc::Mirror {
                    reflectance: tint,
                    eta,
                    k,
                },
                &["material", "eta", "k", "specular_reflectance"],
            ));
        }
        let (alpha, alpha_v, distribution) = self.alpha(file, doc, node, p, kind)?;
        // Mitsuba's `none` is η = 0, k = 1: F = 1 at every angle, times the tint.
        Ok((
            MaterialDesc::Conductor {
                f0: tint,
                roughness: alpha.sqrt(),
                roughness_v: (alpha_v != alpha).then(|| alpha_v.sqrt()),
                eta: Some(eta.unwrap_or(Vec3::ZERO)),
                k: Some(k.unwrap_or(Vec3::ONE)),
                distribution,
            },
            &[
                "material",
                "eta",
                "k",
                "specular_reflectance",
                "alpha",
                "alpha_u",
                "alpha_v",
                "distribution",
                "sample_visible",
            ],
        ))
    }

    /// Adds a material under its element's id (or its kind), numbered to stay unique.
    fn add_material(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        kind: &str,
        material: MaterialDesc,
    ) -> R<String> {
        let id = self.attr(file, doc, node, "id")?;
        let name = format!(
            "{}{}",
            id.as_deref().unwrap_or(kind),
            self.desc.materials.len()
        );
        self.desc.materials.insert(name.clone(), material);
        Ok(name)
    }

    /// An index of refraction: a number, or one of Mitsuba's named materials.
    fn ior(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
        name: &str,
        default: f32,
    ) -> R<f32> {
        match p.get(name) {
            None => Ok(default),
            Some(Value::Float(x)) => Ok(*x),
            Some(Value::Str(s)) => named_ior(s).ok_or_else(|| self.err(file, doc, node, format!("`{name}`: unknown material `{s}` (a number, or one of vacuum, air, water, acrylic glass, bk7, polypropylene, diamond)"))),
            Some(_) => Err(self.err(file, doc, node, format!("`{name}` must be a float or a material name"))),
        }
    }

    /// `twosided`: its nested BSDF (or reference) seen from both sides, or two: the first on
    /// the front (the side the normal faces), the second on the back.
    fn twosided(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<(String, bool)> {
        let inner: Vec<Node> = node
            .children()
            .filter(|c| c.is_element() && matches!(c.tag_name().name(), "bsdf" | "ref"))
            .collect();
        let mut names = Vec::new();
        for &c in &inner {
            let (name, _) = if c.tag_name().name() == "ref" {
                self.reference(file, doc, c)?
            } else {
                self.bsdf(file, doc, c)?
            };
            names.push(name);
        }
        match &names[..] {
            [one] => Ok((one.clone(), true)),
            [front, back] => {
                // The front's own copy carries the back, so other uses of a referenced
                // front BSDF stay one material.
                let material = self.desc.materials[front].clone();
                let copy = self.add_material(file, doc, node, "twosided", material)?;
                self.inherit_colours(front, &copy);
                self.back_of.insert(copy.clone(), back.clone());
                Ok((copy, true))
            }
            _ => Err(self.err(
                file,
                doc,
                node,
                "twosided needs one nested BSDF (both sides) or two (front, back)",
            )),
        }
    }

    /// The one BSDF (or `ref`) a wrapper BSDF holds; `err` when it holds none or several.
    fn nested_bsdf(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        err: &str,
    ) -> R<(String, bool)> {
        let inner: Vec<Node> = node
            .children()
            .filter(|c| c.is_element() && matches!(c.tag_name().name(), "bsdf" | "ref"))
            .collect();
        let [inner] = inner[..] else {
            return Err(self.err(file, doc, node, err));
        };
        if inner.tag_name().name() == "ref" {
            self.reference(file, doc, inner)
        } else {
            self.bsdf(file, doc, inner)
        }
    }

    /// `blendbsdf`: two nested BSDFs (or references) mixed by `weight` (a number, default ½,
    /// or a texture read as a scalar), the first where the weight is 0; two-sided if either is.
    fn blend(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<(String, bool)> {
        use crate::scene::format::{BlendDesc, Weight};
        let p = self.props(file, doc, node)?;
        let inner: Vec<Node> = node
            .children()
            .filter(|c| c.is_element() && matches!(c.tag_name().name(), "bsdf" | "ref"))
            .collect();
        if inner.len() != 2 {
            return Err(self.err(file, doc, node, "blendbsdf needs exactly two nested BSDFs"));
        }
        let mut two_sided = false;
        let mut materials = Vec::new();
        for c in inner {
            let (name, sides) = if c.tag_name().name() == "ref" {
                self.reference(file, doc, c)?
            } else {
                self.bsdf(file, doc, c)?
            };
            two_sided |= sides;
            materials.push(self.desc.materials[&name].clone());
        }
        let weight = match p.get("weight") {
            Some(Value::Texture(t)) => Weight::Texture(scalar((**t).clone())),
            _ => Weight::Value(p.float(self, file, doc, "weight")?.unwrap_or(0.5)),
        };
        p.warn_unused(self, file, doc, &["weight"]);
        let materials: [MaterialDesc; 2] = materials.try_into().expect("two BSDFs");
        let blend = MaterialDesc::Blend(Box::new(BlendDesc { weight, materials }));
        Ok((
            self.add_material(file, doc, node, "blendbsdf", blend)?,
            two_sided,
        ))
    }

    /// `mask`: the nested BSDF with alpha coverage from `opacity` (a number or a bitmap,
    /// read as its luminance) against ½. Mitsuba passes light with probability 1 − opacity,
    /// so the two agree exactly where the opacity is 0 or 1 (cut-out masks); grey values are
    /// rendered all-or-nothing.
    fn mask(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<(String, bool)> {
        let p = self.props(file, doc, node)?;
        let (name, two_sided) =
            self.nested_bsdf(file, doc, node, "mask needs exactly one nested BSDF")?;
        use crate::scene::format::{AlphaChannel, AlphaDesc, CutoutDesc};
        let alpha = match p.get("opacity") {
            Some(Value::Texture(t)) => AlphaDesc {
                factor: 1.0,
                texture: Some(scalar((**t).clone())),
                cutoff: 0.5,
                channel: AlphaChannel::Luminance,
            },
            _ => {
                let o = p.float(self, file, doc, "opacity")?.unwrap_or(0.5);
                if o > 0.0 && o < 1.0 {
                    self.warn(file, doc, node, "a uniform opacity strictly between 0 and 1 is rendered as fully opaque (≥ ½) or absent");
                }
                AlphaDesc {
                    factor: o.clamp(0.0, 1.0),
                    texture: None,
                    cutoff: 0.5,
                    channel: AlphaChannel::Alpha,
                }
            }
        };
        p.warn_unused(self, file, doc, &["opacity"]);
        let material = self
            .desc
            .materials
            .get(&name)
            .cloned()
            .expect("the nested BSDF was added");
        let cutout = MaterialDesc::Cutout(Box::new(CutoutDesc { alpha, material }));
        let masked = self.add_material(file, doc, node, "mask", cutout)?;
        self.inherit_colours(&name, &masked);
        Ok((masked, two_sided))
    }

    /// `normalmap` (its `normalmap` texture) or `bumpmap` (its one texture, a height map, and
    /// `scale`): the nested BSDF with the shading normal the map gives (its `raw` as given:
    /// Mitsuba decodes a non-raw map's texels as sRGB, and so does photonfarm).
    fn shading_map(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        kind: &str,
    ) -> R<(String, bool)> {
        use crate::scene::format::{BumpMappedDesc, NormalMappedDesc};
        let p = self.props(file, doc, node)?;
        let (name, two_sided) = self.nested_bsdf(
            file,
            doc,
            node,
            &format!("{kind} needs exactly one nested BSDF"),
        )?;
        let material = self.desc.materials[&name].clone();
        let textures = p.textures();
        let wrapped = if kind == "normalmap" {
            let Some((_, t)) = textures.iter().find(|(n, _)| n == "normalmap") else {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    "normalmap needs a `normalmap` texture (a bitmap, usually raw=\"true\")",
                ));
            };
            MaterialDesc::NormalMapped(Box::new(NormalMappedDesc {
                normal_map: t.clone(),
                material,
            }))
        } else {
            let [(_, t)] = &textures[..] else {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    "bumpmap needs exactly one texture: the height map",
                ));
            };
            MaterialDesc::BumpMapped(Box::new(BumpMappedDesc {
                height: scalar(t.clone()),
                scale: p.float(self, file, doc, "scale")?.unwrap_or(1.0),
                material,
            }))
        };
        let mut known: Vec<&str> = textures.iter().map(|(n, _)| n.as_str()).collect();
        known.push("scale");
        p.warn_unused(self, file, doc, &known);
        let mapped = self.add_material(file, doc, node, kind, wrapped)?;
        self.inherit_colours(&name, &mapped);
        if let Some(back) = self.back_of.get(&name).cloned() {
            self.back_of.insert(mapped.clone(), back);
        }
        Ok((mapped, two_sided))
    }

    /// A wrapper's copy `to` of material `from` reads the mesh colours `from` reads.
    fn inherit_colours(&mut self, from: &str, to: &str) {
        if let Some(&face) = self.vertex_colour_materials.get(from) {
            self.vertex_colour_materials.insert(to.to_string(), face);
        }
    }

    pub(super) fn reference(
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

    /// A rough microfacet's α along the tangent and across it, and its distribution:
    /// `alpha`, or both of `alpha_u` and `alpha_v` as Mitsuba requires. A textured α (read at
    /// hits) stands in here as the other's number, or Mitsuba's default 0.1.
    pub(super) fn alpha(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
        kind: &str,
    ) -> R<(f32, f32, Distribution)> {
        let distribution = match p.string("distribution").as_deref() {
            None | Some("beckmann") => Distribution::Beckmann,
            Some("ggx") => Distribution::Ggx,
            Some(other) => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!("{kind}: unknown distribution `{other}` (beckmann, ggx)"),
                ))
            }
        };
        let textured = |name: &str| p.is_textured(name).then_some(f32::NAN);
        let value = |im: &mut Importer, name: &str| -> R<Option<f32>> {
            Ok(textured(name).or(p.float(im, file, doc, name)?))
        };
        let a = value(self, "alpha")?;
        let (au, av) = (value(self, "alpha_u")?, value(self, "alpha_v")?);
        let (u, v) = match (a, au, av) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!("{kind}: give either `alpha` or `alpha_u` and `alpha_v`"),
                ))
            }
            (Some(a), None, None) => (a, a),
            (None, Some(u), Some(v)) => (u, v),
            (None, None, None) => (0.1, 0.1),
            (None, _, _) => {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    format!("{kind}: `alpha_u` and `alpha_v` go together"),
                ))
            }
        };
        // A texture's stand-in (NaN): the other α's number, else 0.1.
        let stand_in = |x: f32, other: f32| match (x.is_nan(), other.is_nan()) {
            (false, _) => x,
            (true, false) => other,
            (true, true) => 0.1,
        };
        let (u, v) = (stand_in(u, v), stand_in(v, u));
        for alpha in [u, v] {
            if !(alpha.is_finite() && (0.0..=1.0).contains(&alpha)) {
                return Err(self.err(file, doc, node, format!("alpha {alpha} must be in [0, 1]")));
            }
        }
        Ok((u, v, distribution))
    }

    /// A conductor's reflectance at normal incidence, from its named metal or `eta`/`k`.
    /// A conductor's complex index (η, k): given, or Mitsuba's named material as its rgb
    /// variants reduce it (`materials::metals`); None for `none` (reflectance 1).
    pub(super) fn conductor_ior(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
        p: &Props,
    ) -> R<Option<(Vec3, Vec3)>> {
        let eta = p.colour(self, file, doc, "eta")?;
        let k = p.colour(self, file, doc, "k")?;
        let name = p.string("material");
        if eta.is_some() || k.is_some() || p.is_textured("eta") || p.is_textured("k") {
            if name.as_deref().is_some_and(|n| n != "none") {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    "give either `eta` and `k` or a `material`, not both (as Mitsuba)",
                ));
            }
            // Mitsuba's defaults when either is given: η = 0, k = 1.
            return Ok(Some((eta.unwrap_or(Vec3::ZERO), k.unwrap_or(Vec3::ONE))));
        }
        let name = name.unwrap_or_else(|| "none".into());
        if name == "none" {
            return Ok(None);
        }
        let metals = crate::materials::metals::METALS;
        match metals.iter().find(|m| m.0 == name) {
            Some((_, eta, k)) => Ok(Some((Vec3::from(*eta), Vec3::from(*k)))),
            None => {
                let known: Vec<&str> = metals.iter().map(|m| m.0).collect();
                Err(self.err(
                    file,
                    doc,
                    node,
                    format!(
                        "conductor material `{name}` is not one of Mitsuba's (none, {}); give `eta` and `k` instead",
                        known.join(", ")
                    ),
                ))
            }
        }
    }
}

/// `material` with its textured parameters (by Mitsuba's names), if any.
fn with_textures(
    material: MaterialDesc,
    textures: Vec<(String, crate::scene::format::TextureRef)>,
) -> MaterialDesc {
    if textures.is_empty() {
        return material;
    }
    let get = |name: &str| {
        textures
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t.clone())
    };
    // A principled sheet's η is a scalar (`eval_1`); a conductor's is a colour (`eval`).
    let thin = matches!(material, MaterialDesc::PrincipledThin(_));
    MaterialDesc::Textured(Box::new(crate::scene::format::TexturedDesc {
        alpha: get("alpha").map(scalar),
        alpha_u: get("alpha_u").map(scalar),
        alpha_v: get("alpha_v").map(scalar),
        specular: get("specular_reflectance"),
        transmission: get("specular_transmittance"),
        eta: get("eta").map(|t| if thin { scalar(t) } else { t }),
        k: get("k"),
        material,
    }))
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

/// A texture Mitsuba reads as a scalar (`eval_1`). Its checkerboard's `eval_1` has the
/// opposite parity of its `eval` (Mitsuba 3.9.1: at uv (¼, ¼) `eval` gives color0 and
/// `eval_1` color1), so a scalar checkerboard's colours swap once more.
pub(super) fn scalar(mut t: crate::scene::format::TextureRef) -> crate::scene::format::TextureRef {
    if let Some([a, b]) = t.checkerboard {
        t.checkerboard = Some([b, a]);
    }
    t
}
