//! Reading a glTF file: parsing (guarded against the crate's panics), its buffers (files,
//! data URIs, the GLB chunk), accessors checked against their views, primitives as meshes.

use super::*;

/// A parsed, validated glTF file with its buffers' bytes.
pub(crate) struct Opened {
    pub(super) doc: gltf::Document,
    pub(super) buffers: Vec<Vec<u8>>,
    /// The file's name as the scene names it, for its siblings' paths.
    pub(super) file: String,
}

pub(super) fn data_uri(uri: &str) -> Option<Result<Vec<u8>, String>> {
    let rest = uri.strip_prefix("data:")?;
    let Some((_, data)) = rest.split_once(";base64,") else {
        return Some(Err("a data: URI that is not base64".into()));
    };
    Some(
        base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| format!("a data: URI is not valid base64: {e}")),
    )
}

/// Where an image's bytes are, read from the JSON: the crate's `Image::source` unwraps a
/// `mimeType` or `uri` that a malformed file may lack.
pub(super) enum ImageSource<'a> {
    View(gltf::buffer::View<'a>),
    Uri(&'a str),
}

pub(super) fn image_source<'a>(
    doc: &'a gltf::Document,
    index: usize,
) -> Result<ImageSource<'a>, String> {
    let json = doc
        .as_json()
        .images
        .get(index)
        .ok_or_else(|| format!("there is no image {index}"))?;
    match (&json.buffer_view, &json.uri) {
        (Some(v), _) => doc
            .views()
            .nth(v.value())
            .map(ImageSource::View)
            .ok_or_else(|| format!("image {index} names a missing bufferView")),
        (None, Some(uri)) => Ok(ImageSource::Uri(uri)),
        (None, None) => Err(format!("image {index} has neither a uri nor a bufferView")),
    }
}

/// Runs `f`, turning a panic inside the gltf crate (whose accessors unwrap what its
/// validator may not have checked in a malformed file) into an error.
pub(super) fn guarded<T>(f: impl FnOnce() -> Result<T, String>) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .unwrap_or_else(|_| Err("malformed glTF (the gltf reader failed on it)".into()))
}

/// A binary glTF whose header or chunks announce more bytes than the file holds: a copy or
/// download cut short (the gltf crate says only "could not completely read the object").
fn truncation(bytes: &[u8]) -> Option<String> {
    let word = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    if !bytes.starts_with(b"glTF") {
        // JSON glTF: serde's "EOF while parsing" is the sign.
        let text = std::str::from_utf8(bytes).ok()?;
        let trimmed = text.trim_end();
        return (trimmed.starts_with('{') && !trimmed.ends_with('}')).then(|| {
            format!(
                "the file is cut short: its JSON ends after {} bytes without closing (an incomplete copy or download?)",
                bytes.len()
            )
        });
    }
    let cut = |what: &str, need: usize| {
        format!(
            "the file is cut short: {what} needs {need} bytes but the file has {} (an incomplete copy or download?)",
            bytes.len()
        )
    };
    // Only a file that starts as a real GLB does (its first chunk is the JSON) is called cut
    // short; anything else is left to the reader's own message.
    if bytes.get(16..20) != Some(b"JSON".as_slice()) {
        return None;
    }
    let total = word(8)?;
    if total > bytes.len() {
        return Some(cut("its header", total));
    }
    let mut at = 12;
    while at < total {
        let Some(len) = word(at) else {
            return Some(cut("a chunk header", at + 8));
        };
        if at + 8 + len > bytes.len() {
            return Some(cut("a chunk", at + 8 + len));
        }
        at += 8 + len;
    }
    None
}

pub(super) fn parse(bytes: &[u8]) -> Result<gltf::Gltf, String> {
    if let Some(e) = truncation(bytes) {
        return Err(e);
    }
    let unchecked = gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| format!("not a glTF 2.0 file: {e}"))?;
    if let Some(ext) = unchecked
        .extensions_required()
        .find(|e| !SUPPORTED.contains(e))
    {
        return Err(format!(
            "requires the extension {ext}, which photonfarm does not support (supported: {})",
            SUPPORTED.join(", ")
        ));
    }
    // gltf-json 1.4.1's validator indexes a primitive's POSITION accessor before checking
    // that it exists; check every attribute's accessor first.
    let root = unchecked.document.as_json();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let bad = prim
                .attributes
                .values()
                .chain(prim.indices.as_ref())
                .find(|a| a.value() >= root.accessors.len());
            if let Some(a) = bad {
                return Err(format!(
                    "invalid glTF: meshes[{m}].primitives[{p}] names accessor {}, of {}",
                    a.value(),
                    root.accessors.len()
                ));
            }
        }
    }
    // The crate's validator refuses a required extension it does not parse itself (the
    // ones photonfarm reads from the raw JSON); they were checked above.
    let gltf::Gltf { document, blob } = unchecked;
    let mut json = document.into_json();
    json.extensions_required.clear();
    // Any other panic of the validator on a malformed file is an error too.
    match std::panic::catch_unwind(move || gltf::Document::from_json(json)) {
        Ok(r) => r
            .map(|document| gltf::Gltf { document, blob })
            .map_err(|e| format!("invalid glTF: {e}")),
        Err(_) => Err("invalid glTF (the glTF validator failed on it)".into()),
    }
}

pub(super) fn external_files_unguarded(file: &str, bytes: &[u8]) -> Result<Vec<String>, String> {
    let g = parse(bytes)?;
    let mut out = Vec::new();
    for b in g.buffers() {
        if let gltf::buffer::Source::Uri(u) = b.source() {
            if !u.starts_with("data:") {
                out.push(sibling(file, u));
            }
        }
    }
    for im in g.images() {
        if let Ok(ImageSource::Uri(uri)) = image_source(&g, im.index()) {
            if !uri.starts_with("data:") {
                out.push(sibling(file, uri));
            }
        }
    }
    out.dedup();
    Ok(out)
}

pub(super) fn open(file: &str, assets: &dyn AssetSource) -> Result<Opened, String> {
    let bytes = assets.read(file)?;
    let g = parse(&bytes).map_err(|e| format!("{file}: {e}"))?;
    let mut buffers = Vec::new();
    for b in g.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => g
                .blob
                .clone()
                .ok_or_else(|| format!("{file}: buffer {} has no GLB chunk", b.index()))?,
            gltf::buffer::Source::Uri(u) => match data_uri(u) {
                Some(d) => d.map_err(|e| format!("{file}: buffer {}: {e}", b.index()))?,
                None => assets.read(&sibling(file, u))?,
            },
        };
        if data.len() < b.length() {
            return Err(format!(
                "{file}: buffer {} holds {} bytes, fewer than its byteLength {}",
                b.index(),
                data.len(),
                b.length()
            ));
        }
        buffers.push(data);
    }
    for v in g.views() {
        if v.offset()
            .checked_add(v.length())
            .is_none_or(|end| end > v.buffer().length())
        {
            return Err(format!(
                "{file}: bufferView {} reaches past the end of its buffer",
                v.index()
            ));
        }
    }
    Ok(Opened {
        doc: g.document,
        buffers,
        file: file.to_string(),
    })
}

pub(super) fn view_bytes<'o>(o: &'o Opened, v: &gltf::buffer::View) -> &'o [u8] {
    // `open` checked every view against its buffer's length, and every buffer's data is at
    // least that long.
    &o.buffers[v.buffer().index()][v.offset()..v.offset() + v.length()]
}

/// Checks that an accessor's elements lie inside its view (the reader would silently stop
/// short otherwise).
pub(super) fn check_accessor(
    a: &gltf::Accessor,
    what: &str,
    dims: gltf::accessor::Dimensions,
    types: &[gltf::accessor::DataType],
) -> Result<(), String> {
    // The reader assumes the types the specification requires (and panics otherwise).
    if a.dimensions() != dims || !types.contains(&a.data_type()) {
        return Err(format!(
            "{what} accessor {} is {:?} of {:?}, not {dims:?} of {types:?}",
            a.index(),
            a.dimensions(),
            a.data_type()
        ));
    }
    if a.count() == 0 {
        return Err(format!("{what} accessor {} is empty", a.index()));
    }
    if a.sparse().is_some() {
        return Err(format!(
            "{what} accessor {} is sparse, which is not supported",
            a.index()
        ));
    }
    let Some(v) = a.view() else {
        return Err(format!("{what} accessor {} has no bufferView", a.index()));
    };
    let size = a.size();
    let stride = v.stride().unwrap_or(size).max(size);
    let end = (a.count() - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(a.offset()))
        .and_then(|x| x.checked_add(size));
    if end.is_none_or(|e| e > v.length()) {
        return Err(format!(
            "{what} accessor {} reaches past the end of bufferView {}",
            a.index(),
            v.index()
        ));
    }
    Ok(())
}

pub(super) fn read_primitive(
    o: &Opened,
    p: &gltf::Primitive,
) -> Result<crate::scene::mesh::OwnedMesh, String> {
    use gltf::accessor::{DataType::*, Dimensions::*};
    if p.mode() != gltf::mesh::Mode::Triangles {
        return Err(format!("mode {:?} is not triangles", p.mode()));
    }
    let get = |b: gltf::Buffer| o.buffers.get(b.index()).map(Vec::as_slice);
    let reader = p.reader(get);
    let pa = p
        .get(&gltf::Semantic::Positions)
        .ok_or("it has no POSITION")?;
    check_accessor(&pa, "POSITION", Vec3, &[F32])?;
    let positions: Vec<f32> = reader
        .read_positions()
        .ok_or("its POSITION is not readable")?
        .flatten()
        .collect();
    let n = positions.len() / 3;
    let mut normals = Vec::new();
    if let Some(a) = p.get(&gltf::Semantic::Normals) {
        check_accessor(&a, "NORMAL", Vec3, &[F32])?;
        normals = reader
            .read_normals()
            .into_iter()
            .flatten()
            .flatten()
            .collect();
        if normals.len() != positions.len() {
            normals.clear();
        }
    }
    let mut uvs = Vec::new();
    if let Some(a) = p.get(&gltf::Semantic::TexCoords(0)) {
        check_accessor(&a, "TEXCOORD_0", Vec2, &[F32, U8, U16])?;
        if let Some(t) = reader.read_tex_coords(0) {
            // glTF's v runs down the image, photonfarm's (OBJ's) up.
            uvs = t.into_f32().flat_map(|[u, v]| [u, 1.0 - v]).collect();
        }
        if uvs.len() != 2 * n {
            uvs.clear();
        }
    }
    let mut colours = Vec::new();
    if p.get(&gltf::Semantic::Colors(0)).is_some() {
        // Normalised integers or floats, linear (glTF's COLOR_0 is not sRGB-encoded); the
        // alpha of RGBA colours is dropped.
        if let Some(c) = reader.read_colors(0) {
            colours = c.into_rgb_f32().flatten().collect();
        }
        if colours.len() != 3 * n {
            colours.clear();
        }
    }
    let indices: Vec<u32> = match p.indices() {
        Some(a) => {
            check_accessor(&a, "indices", Scalar, &[U8, U16, U32])?;
            reader
                .read_indices()
                .ok_or("its indices are not readable")?
                .into_u32()
                .collect()
        }
        None => (0..n as u32).collect(),
    };
    if let Some(i) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(format!("index {i} is past its {n} vertices"));
    }
    if !indices.len().is_multiple_of(3) {
        return Err(format!(
            "{} indices do not make whole triangles",
            indices.len()
        ));
    }
    Ok((positions, normals, uvs, colours, indices))
}
