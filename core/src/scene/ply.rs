//! PLY meshes (Stanford polygon files): ASCII, binary little- and big-endian. Reads the
//! `vertex` element's `x y z` (and `nx ny nz` when all three are there, and texture
//! coordinates as `u v`, `s t`, `texture_u texture_v` or `texture_s texture_t`) and the `face`
//! element's `vertex_indices` (or `vertex_index`) lists, fanned into triangles; every other
//! element and property is read past. Counts are checked against the bytes left before
//! anything is allocated, so a lying header cannot make it reserve gigabytes.

use glam::Vec3;

/// A mesh as the file gives it: positions, optional normals, texture coordinates and vertex
/// colours (`r g b` or `red green blue`; integer types scaled from 0–255 to [0, 1]),
/// triangles (fanned faces).
pub struct PlyMesh {
    pub positions: Vec<Vec3>,
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<glam::Vec2>>,
    pub colours: Option<Vec<Vec3>>,
    pub triangles: Vec<[u32; 3]>,
    /// One colour per triangle, its face's (`r g b` or `red green blue` on the faces).
    pub face_colours: Option<Vec<Vec3>>,
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Format {
    Ascii,
    LittleEndian,
    BigEndian,
}

#[derive(Clone, Copy, Debug)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

struct Property {
    name: String,
    /// `Some(count type)` for a list.
    list: Option<Scalar>,
    item: Scalar,
}

struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

/// Reads values from the body in the file's format.
struct Body<'a> {
    format: Format,
    bytes: &'a [u8],
    at: usize,
}

impl Body<'_> {
    fn left(&self) -> usize {
        self.bytes.len() - self.at
    }

    fn token(&mut self) -> Result<&str, String> {
        let b = self.bytes;
        while self.at < b.len() && b[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        let start = self.at;
        while self.at < b.len() && !b[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        if start == self.at {
            return Err("the file ends early".into());
        }
        std::str::from_utf8(&b[start..self.at]).map_err(|_| "a value is not text".to_string())
    }

    fn read(&mut self, t: Scalar) -> Result<f64, String> {
        if self.format == Format::Ascii {
            let tok = self.token()?;
            return tok
                .parse::<f64>()
                .map_err(|_| format!("`{tok}` is not a number"));
        }
        let n = t.size();
        if self.left() < n {
            return Err("the file ends early".into());
        }
        let mut raw = [0u8; 8];
        raw[..n].copy_from_slice(&self.bytes[self.at..self.at + n]);
        self.at += n;
        if self.format == Format::BigEndian {
            raw[..n].reverse();
        }
        let (b2, b4) = ([raw[0], raw[1]], [raw[0], raw[1], raw[2], raw[3]]);
        let v = match t {
            Scalar::I8 => raw[0] as i8 as f64,
            Scalar::U8 => raw[0] as f64,
            Scalar::I16 => i16::from_le_bytes(b2) as f64,
            Scalar::U16 => u16::from_le_bytes(b2) as f64,
            Scalar::I32 => i32::from_le_bytes(b4) as f64,
            Scalar::U32 => u32::from_le_bytes(b4) as f64,
            Scalar::F32 => f32::from_le_bytes(b4) as f64,
            Scalar::F64 => f64::from_le_bytes(raw),
        };
        Ok(v)
    }
}

fn header(bytes: &[u8]) -> Result<(Format, Vec<Element>, usize), String> {
    const END: &[u8] = b"end_header";
    let end = bytes
        .windows(END.len())
        .position(|w| w == END)
        .ok_or("no `end_header` line: not a PLY file")?;
    let mut body = end + END.len();
    // The header ends with its line break (\n or \r\n).
    if bytes.get(body) == Some(&b'\r') {
        body += 1;
    }
    if bytes.get(body) == Some(&b'\n') {
        body += 1;
    }
    let text = std::str::from_utf8(&bytes[..end]).map_err(|_| "the header is not text")?;
    let mut lines = text.lines().enumerate();
    if lines.next().map(|(_, l)| l.trim()) != Some("ply") {
        return Err("the first line is not `ply`: not a PLY file".into());
    }
    let (mut format, mut elements) = (None, Vec::<Element>::new());
    for (i, line) in lines {
        let line_no = i + 1;
        let w: Vec<&str> = line.split_whitespace().collect();
        let bad = |what: &str| format!("header line {line_no}: {what}: `{line}`");
        match w.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _version] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::LittleEndian,
                    "binary_big_endian" => Format::BigEndian,
                    _ => return Err(bad("unknown format")),
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count
                    .parse()
                    .map_err(|_| bad("the count is not a number"))?,
                properties: Vec::new(),
            }),
            ["property", "list", count, item, name] => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| bad("property before any element"))?;
                e.properties.push(Property {
                    name: name.to_string(),
                    list: Some(Scalar::parse(count).ok_or_else(|| bad("unknown type"))?),
                    item: Scalar::parse(item).ok_or_else(|| bad("unknown type"))?,
                });
            }
            ["property", t, name] => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| bad("property before any element"))?;
                e.properties.push(Property {
                    name: name.to_string(),
                    list: None,
                    item: Scalar::parse(t).ok_or_else(|| bad("unknown type"))?,
                });
            }
            _ => return Err(bad("not a PLY header line")),
        }
    }
    let format = format.ok_or("the header has no `format` line")?;
    Ok((format, elements, body))
}

/// Where an element's vertex properties are (indices into its properties).
struct VertexLayout {
    xyz: [Option<usize>; 3],
    nxyz: [Option<usize>; 3],
    uv: Option<(usize, usize)>,
    rgb: Option<[usize; 3]>,
    /// Colours stored as integers run over 0–255.
    rgb_scale: f64,
}

impl VertexLayout {
    fn of(e: &Element) -> VertexLayout {
        let find = |n: &str| {
            e.properties
                .iter()
                .position(|p| p.name == n && p.list.is_none())
        };
        let uv = [
            ("u", "v"),
            ("s", "t"),
            ("texture_u", "texture_v"),
            ("texture_s", "texture_t"),
        ]
        .iter()
        .find_map(|(a, b)| Some((find(a)?, find(b)?)));
        let rgb = [("r", "g", "b"), ("red", "green", "blue")]
            .iter()
            .find_map(|(r, g, b)| Some([find(r)?, find(g)?, find(b)?]));
        let rgb_scale = rgb.map_or(1.0, |c| match e.properties[c[0]].item {
            Scalar::F32 | Scalar::F64 => 1.0,
            _ => 1.0 / 255.0,
        });
        VertexLayout {
            xyz: [find("x"), find("y"), find("z")],
            nxyz: [find("nx"), find("ny"), find("nz")],
            uv,
            rgb,
            rgb_scale,
        }
    }
}

/// Parses a PLY file's bytes.
pub fn parse(bytes: &[u8]) -> Result<PlyMesh, String> {
    let (format, elements, body_start) = header(bytes)?;
    let mut body = Body {
        format,
        bytes,
        at: body_start,
    };
    let mut mesh = PlyMesh {
        positions: Vec::new(),
        normals: None,
        uvs: None,
        colours: None,
        triangles: Vec::new(),
        face_colours: None,
    };
    let (mut normals, mut face_colours) = (Vec::new(), Vec::new());
    let mut uvs = Vec::new();
    let mut colours = Vec::new();
    for e in &elements {
        // Every item takes at least one byte (binary) or two (a value and a separator).
        let min_item = e.properties.len().max(1);
        if e.count.saturating_mul(min_item) > body.left() + 1 {
            return Err(format!(
                "element `{}` announces {} items, more than the file holds",
                e.name, e.count
            ));
        }
        let is_vertex = e.name == "vertex";
        let VertexLayout {
            xyz,
            nxyz,
            uv,
            rgb,
            rgb_scale,
        } = VertexLayout::of(e);
        let with_normals = is_vertex && nxyz.iter().all(Option::is_some);
        let face_rgb = if e.name == "face" { rgb } else { None };
        let (uv, rgb) = if is_vertex { (uv, rgb) } else { (None, None) };
        if is_vertex {
            if xyz.iter().any(Option::is_none) {
                return Err("the vertex element has no x, y and z".into());
            }
            mesh.positions.reserve(e.count);
        }
        let face_list = (e.name == "face").then(|| {
            e.properties.iter().position(|p| {
                p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index")
            })
        });
        if let Some(None) = face_list {
            return Err("the face element has no vertex_indices list".into());
        }
        let mut values = vec![0.0f64; e.properties.len()];
        for item in 0..e.count {
            let at = |what: String| format!("{} {item}: {what}", e.name);
            let before = mesh.triangles.len();
            for (k, p) in e.properties.iter().enumerate() {
                match p.list {
                    None => values[k] = body.read(p.item).map_err(at)?,
                    Some(count_type) => {
                        let keep = face_list == Some(Some(k));
                        let vertices = mesh.positions.len();
                        let list = read_list(&mut body, count_type, p.item, keep, vertices);
                        mesh.triangles.extend(list.map_err(at)?);
                    }
                }
            }
            if let Some(c) = face_rgb {
                let c = Vec3::from(c.map(|k| (values[k] * rgb_scale) as f32));
                face_colours.extend(std::iter::repeat_n(c, mesh.triangles.len() - before));
            }
            if is_vertex {
                let v = |i: [Option<usize>; 3]| {
                    Vec3::new(
                        values[i[0].expect("checked")] as f32,
                        values[i[1].expect("checked")] as f32,
                        values[i[2].expect("checked")] as f32,
                    )
                };
                mesh.positions.push(v(xyz));
                if with_normals {
                    normals.push(v(nxyz));
                }
                if let Some((a, b)) = uv {
                    uvs.push(glam::Vec2::new(values[a] as f32, values[b] as f32));
                }
                if let Some(c) = rgb {
                    colours.push(Vec3::from(c.map(|k| (values[k] * rgb_scale) as f32)));
                }
            }
        }
    }
    let n = mesh.positions.len();
    mesh.normals = whole(normals, n);
    mesh.uvs = whole(uvs, n);
    mesh.colours = whole(colours, n);
    mesh.face_colours = whole(face_colours, mesh.triangles.len());
    Ok(mesh)
}

/// `v` if it has an entry for each of `len` items (vertices or triangles), else None.
fn whole<T>(v: Vec<T>, len: usize) -> Option<Vec<T>> {
    (!v.is_empty() && v.len() == len).then_some(v)
}

/// One list property: its count, then its items; when `keep` (the face's vertex indices),
/// the polygon fanned into triangles, every index checked against the `vertices` read so far.
fn read_list(
    body: &mut Body,
    count_type: Scalar,
    item: Scalar,
    keep: bool,
    vertices: usize,
) -> Result<Vec<[u32; 3]>, String> {
    let n = body.read(count_type)?;
    if !(0.0..=1e6).contains(&n) || n.fract() != 0.0 {
        return Err(format!("list length {n} is not a count"));
    }
    let mut corners = Vec::new();
    for _ in 0..n as usize {
        let v = body.read(item)?;
        if keep {
            if !(0.0..vertices as f64).contains(&v) || v.fract() != 0.0 {
                return Err(format!(
                    "vertex index {v} is not one of the {vertices} vertices"
                ));
            }
            corners.push(v as u32);
        }
    }
    Ok((1..corners.len().saturating_sub(1))
        .map(|j| [corners[0], corners[j], corners[j + 1]])
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square (one quad, fanned into two triangles) with normals, in the three formats.
    fn square(format: &str) -> Vec<u8> {
        let p = [
            [0.0f32, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let mut out = format!(
            "ply\nformat {format} 1.0\ncomment made by a test\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        )
        .into_bytes();
        let be = format == "binary_big_endian";
        let f = |out: &mut Vec<u8>, v: f32| {
            out.extend_from_slice(&if be { v.to_be_bytes() } else { v.to_le_bytes() })
        };
        for q in p {
            if format == "ascii" {
                out.extend_from_slice(format!("{} {} {} 0 0 1 200\n", q[0], q[1], q[2]).as_bytes());
            } else {
                for v in q.into_iter().chain([0.0, 0.0, 1.0]) {
                    f(&mut out, v);
                }
                out.push(200);
            }
        }
        if format == "ascii" {
            out.extend_from_slice(b"4 0 1 2 3\n");
        } else {
            out.push(4);
            for i in 0..4i32 {
                out.extend_from_slice(&if be { i.to_be_bytes() } else { i.to_le_bytes() });
            }
        }
        out
    }

    #[test]
    fn the_three_formats_read_the_same_mesh() {
        for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
            let m = parse(&square(format)).unwrap_or_else(|e| panic!("{format}: {e}"));
            assert_eq!(m.positions.len(), 4, "{format}");
            assert_eq!(m.positions[2], Vec3::new(1.0, 1.0, 0.0), "{format}");
            assert_eq!(m.normals.as_ref().unwrap()[3], Vec3::Z, "{format}");
            assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]], "{format}");
        }
    }

    #[test]
    fn damaged_files_are_refused_with_a_reason() {
        let good = square("binary_little_endian");
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"not a ply".to_vec(), "end_header"),
            (
                b"plx\nformat ascii 1.0\nend_header\n".to_vec(),
                "first line",
            ),
            (good[..good.len() - 3].to_vec(), "ends early"),
            (
                String::from_utf8_lossy(&square("ascii"))
                    .replace("4 0 1 2 3", "3 0 1 9")
                    .into_bytes(),
                "vertex index 9",
            ),
            (
                String::from_utf8_lossy(&square("ascii"))
                    .replace("element vertex 4", "element vertex 4000000000")
                    .into_bytes(),
                "more than the file holds",
            ),
            (
                String::from_utf8_lossy(&square("ascii"))
                    .replace("format ascii", "format utf8")
                    .into_bytes(),
                "unknown format",
            ),
        ];
        for (bytes, want) in cases {
            let e = parse(&bytes).err().expect("refused");
            assert!(e.contains(want), "`{e}` does not say `{want}`");
        }
    }
}
