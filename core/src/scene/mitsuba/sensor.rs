//! Mitsuba's sensors (`perspective`, `thinlens`) with their film and sampler into the camera.

use super::*;

impl Importer {
    pub(super) fn sensor(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<()> {
        let kind = self.need(file, doc, node, "type")?;
        if !matches!(kind.as_str(), "perspective" | "thinlens" | "orthographic") {
            return Err(self.err(
                file,
                doc,
                node,
                format!("sensor `{kind}` is not supported (perspective, thinlens, orthographic)"),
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
        // The orthographic view spans x ∈ [−1, 1] and y ∈ [−1/aspect, 1/aspect] of the
        // sensor's space, scaled by its to_world.
        let (sx, sy) = (left.length(), m.transform_vector3(Vec3::Y).length());
        if forward == Vec3::ZERO || up == Vec3::ZERO {
            return Err(self.err(file, doc, node, "the sensor's to_world is singular"));
        }
        // Mitsuba's camera looks along +z with +x to the left; a mirrored transform (often a
        // scale of −1 on x) would flip the image, which photonfarm's camera cannot.
        if left.dot(up.cross(forward)) <= 0.0 {
            return Err(self.err(file, doc, node, "the sensor's to_world mirrors the image (e.g. <scale x=\"-1\"/>); photonfarm's camera cannot: remove the mirror"));
        }
        // The film first: the field of view's axis needs the aspect ratio.
        let (width, height, spp, filter) = self.film_and_sampler(file, doc, node)?;
        let fov = p.float(self, file, doc, "fov")?.unwrap_or(90.0);
        let axis = p.string("fov_axis").unwrap_or_else(|| "x".to_string());
        let aspect = width as f32 / height as f32;
        let Some(tan_v) = vertical_tan(fov, &axis, aspect) else {
            return Err(self.err(
                file,
                doc,
                node,
                format!("fov_axis `{axis}` is not x, y, diagonal, smaller or larger"),
            ));
        };
        let c = &mut self.desc.camera;
        c.eye = eye;
        c.target = eye + forward;
        c.up = up;
        c.fov_deg = 2.0 * tan_v.atan().to_degrees();
        c.width = width;
        c.height = height;
        c.filter = filter;
        self.desc.render.spp = spp;
        if kind == "orthographic" {
            if (sx - sy).abs() > 1e-4 * sx.max(sy) {
                return Err(self.err(
                    file,
                    doc,
                    node,
                    "an orthographic to_world that scales x and y differently is not supported",
                ));
            }
            self.desc.camera.ortho_height = Some(2.0 * sy / aspect);
        }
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

    /// The sensor's film (its size and pixel filter; Mitsuba's default film is 768 × 576 with
    /// a Gaussian) and its sampler's sample count.
    fn film_and_sampler(
        &mut self,
        file: &str,
        doc: &roxmltree::Document,
        node: Node,
    ) -> R<(u32, u32, u32, FilterDesc)> {
        let (mut width, mut height) = (768u32, 576u32);
        let mut spp = 4u32;
        let mut filter = FilterDesc::Gaussian { stddev: 0.5 };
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
                    let filter_node = child
                        .children()
                        .find(|c| c.is_element() && c.tag_name().name() == "rfilter");
                    if let Some(f) = filter_node {
                        filter = self.rfilter(file, doc, f)?;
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
        Ok((width, height, spp, filter))
    }

    /// An `rfilter`: box, gaussian (`stddev`) and tent (`radius`) as Mitsuba's; the filters
    /// with negative lobes become the Gaussian (warning).
    fn rfilter(&mut self, file: &str, doc: &roxmltree::Document, node: Node) -> R<FilterDesc> {
        let kind = self.need(file, doc, node, "type")?;
        let p = self.props(file, doc, node)?;
        let filter = match kind.as_str() {
            "box" => FilterDesc::Box,
            "gaussian" => FilterDesc::Gaussian {
                stddev: p.float(self, file, doc, "stddev")?.unwrap_or(0.5),
            },
            "tent" => FilterDesc::Tent {
                radius: p.float(self, file, doc, "radius")?.unwrap_or(1.0),
            },
            other => {
                self.warn(file, doc, node, &format!("the `{other}` filter (negative lobes) is rendered with Mitsuba's Gaussian (stddev 0.5)"));
                FilterDesc::Gaussian { stddev: 0.5 }
            }
        };
        p.warn_unused(self, file, doc, &["stddev", "radius", "b", "c", "lobes"]);
        Ok(filter)
    }
}

/// tan of half the vertical field of view, from Mitsuba's `fov` along `fov_axis`.
pub(super) fn vertical_tan(fov: f32, axis: &str, aspect: f32) -> Option<f32> {
    let t = (fov.to_radians() * 0.5).tan();
    Some(match axis {
        "y" => t,
        "x" => t / aspect,
        "diagonal" => t / (1.0 + aspect * aspect).sqrt(),
        "smaller" if aspect >= 1.0 => t,
        "smaller" => t / aspect,
        "larger" if aspect >= 1.0 => t / aspect,
        "larger" => t,
        _ => return None,
    })
}
