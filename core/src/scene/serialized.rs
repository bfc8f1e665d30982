//! Mitsuba's `.serialized` meshes (its documented format, little-endian): each mesh is
//! u16 0x041C, u16 version (3 or 4), then a zlib stream holding u32 flags (0x0001 vertex
//! normals, 0x0002 texture coordinates, 0x0008 vertex colours, 0x0010 face normals, 0x1000
//! single or 0x2000 double precision), in version 4 a NUL-terminated name, u64 vertex and u64
//! triangle counts, the positions, normals, texture coordinates and colours, and the indices
//! (u32; u64 only past 2³² vertices, beyond the size this reader accepts). A file of several meshes ends with their offsets (u64 in
//! version 4, u32 in version 3) and a u32 count, which `shape_index` reads.

use std::io::Read;

/// One mesh of a serialized file, as flat arrays (texture coordinates as stored).
#[derive(Debug)]
pub struct SerializedMesh {
    pub positions: Vec<f32>,
    pub normals: Vec<f32>,
    pub uvs: Vec<f32>,
    pub indices: Vec<u32>,
    /// The file asks for flat shading.
    pub face_normals: bool,
}

const MAGIC: u16 = 0x041C;
/// Decompressed bytes one mesh may take (a bound on what a file can make us allocate).
const MAX_BYTES: u64 = 1 << 31;

fn u16_at(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

/// Where mesh `index` starts: 0 for the first, else from the table at the file's end.
fn offset_of(bytes: &[u8], index: u32) -> Result<usize, String> {
    if index == 0 {
        return Ok(0);
    }
    let n = bytes.len();
    let count = n
        .checked_sub(4)
        .map(|at| u32::from_le_bytes(bytes[at..].try_into().unwrap()))
        .ok_or("the file is too short for its mesh table")?;
    if index >= count {
        return Err(format!(
            "shape_index {index}: the file holds {count} meshes"
        ));
    }
    let version = u16_at(bytes, 2).ok_or("the file is too short")?;
    let width = if version >= 4 { 8 } else { 4 };
    let at = (count as usize)
        .checked_mul(width)
        .and_then(|t| n.checked_sub(4 + t))
        .ok_or("the mesh table does not fit the file")?
        + index as usize * width;
    let raw = &bytes[at..at + width];
    let off = if width == 8 {
        u64::from_le_bytes(raw.try_into().unwrap()) as usize
    } else {
        u32::from_le_bytes(raw.try_into().unwrap()) as usize
    };
    (off < n)
        .then_some(off)
        .ok_or_else(|| format!("mesh {index}'s offset {off} is past the file's end"))
}

/// Reads little-endian values off the decompressed body.
struct Body<'a> {
    b: &'a [u8],
    at: usize,
}

impl Body<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let end = end.ok_or("the mesh data ends early")?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    /// `n` reals, each f32 or f64, as f32.
    fn reals(&mut self, n: usize, double: bool) -> Result<Vec<f32>, String> {
        let w = if double { 8 } else { 4 };
        let raw = self.take(n.checked_mul(w).ok_or("the mesh is too large")?)?;
        Ok(raw
            .chunks_exact(w)
            .map(|c| {
                if double {
                    f64::from_le_bytes(c.try_into().unwrap()) as f32
                } else {
                    f32::from_le_bytes(c.try_into().unwrap())
                }
            })
            .collect())
    }
}

/// Mesh `index` of a serialized file.
pub fn parse(bytes: &[u8], index: u32) -> Result<SerializedMesh, String> {
    let start = offset_of(bytes, index)?;
    if u16_at(bytes, start) != Some(MAGIC) {
        return Err("not a Mitsuba serialized mesh (no 0x041C header)".into());
    }
    let version = u16_at(bytes, start + 2).ok_or("the file is too short")?;
    if !(3..=4).contains(&version) {
        return Err(format!(
            "serialized format version {version} (3 and 4 are read)"
        ));
    }
    let mut body = Vec::new();
    flate2::read::ZlibDecoder::new(&bytes[start + 4..])
        .take(MAX_BYTES)
        .read_to_end(&mut body)
        .map_err(|e| format!("the mesh's zlib stream: {e}"))?;
    let mut r = Body { b: &body, at: 0 };
    let flags = r.u32()?;
    let double = flags & 0x2000 != 0;
    if version >= 4 {
        let len = r.b[r.at..]
            .iter()
            .position(|&c| c == 0)
            .ok_or("the mesh's name is not terminated")?;
        r.take(len + 1)?;
    }
    let (nv, nt) = (r.u64()?, r.u64()?);
    // Every count must fit what was decompressed before anything is allocated for it.
    let rest = (r.b.len() - r.at) as u64;
    if nv.saturating_mul(12) > rest || nt.saturating_mul(12) > rest {
        return Err(format!(
            "{nv} vertices and {nt} triangles do not fit the mesh's {rest} bytes"
        ));
    }
    let nv = nv as usize;
    let positions = r.reals(3 * nv, double)?;
    let normals = if flags & 0x0001 != 0 {
        r.reals(3 * nv, double)?
    } else {
        Vec::new()
    };
    let uvs = if flags & 0x0002 != 0 {
        r.reals(2 * nv, double)?
    } else {
        Vec::new()
    };
    if flags & 0x0008 != 0 {
        r.reals(3 * nv, double)?;
    }
    // u32 indices: a mesh within MAX_BYTES has far fewer than 2³² vertices (the u64 ones
    // of larger files cannot occur).
    let mut indices = Vec::with_capacity(3 * nt as usize);
    for _ in 0..3 * nt {
        let i = r.u32()?;
        if i as usize >= nv {
            return Err(format!("index {i} is past the mesh's {nv} vertices"));
        }
        indices.push(i);
    }
    Ok(SerializedMesh {
        positions,
        normals,
        uvs,
        indices,
        face_normals: flags & 0x0010 != 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> Vec<u8> {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/xml-plugins/meshes/two.serialized"
        );
        std::fs::read(path).unwrap()
    }

    #[test]
    fn both_meshes_of_the_test_file_read() {
        let b = file();
        let tri = parse(&b, 0).unwrap();
        assert_eq!((tri.positions.len(), tri.indices), (9, vec![0, 1, 2]));
        assert!(tri.normals.is_empty() && tri.uvs.is_empty());
        let torus = parse(&b, 1).unwrap();
        assert_eq!(torus.positions.len(), 3 * 33 * 17);
        assert_eq!(torus.normals.len(), torus.positions.len());
        assert_eq!(torus.uvs.len(), 2 * 33 * 17);
        assert_eq!(torus.indices.len(), 3 * 2 * 32 * 16);
    }

    /// Cut, corrupted or lying files are refused with a message, never a panic or a huge
    /// allocation.
    #[test]
    fn malformed_files_are_refused() {
        let b = file();
        assert!(parse(&b, 2).unwrap_err().contains("holds 2 meshes"));
        assert!(parse(&b[..3], 0).is_err());
        assert!(parse(&b[..b.len() / 3], 0).is_err() || parse(&b[..b.len() / 3], 1).is_err());
        let mut bad = b.clone();
        bad[0] = 0;
        assert!(parse(&bad, 0).unwrap_err().contains("0x041C"));
        // A mesh announcing 2⁴⁰ vertices in a few bytes.
        let mut body = 0x1000u32.to_le_bytes().to_vec();
        body.extend(b"x\0");
        body.extend((1u64 << 40).to_le_bytes());
        body.extend(1u64.to_le_bytes());
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
        std::io::Write::write_all(&mut z, &body).unwrap();
        let mut lying = vec![0x1C, 0x04, 4, 0];
        lying.extend(z.finish().unwrap());
        assert!(parse(&lying, 0).unwrap_err().contains("do not fit"));
        for cut in (0..b.len()).step_by(97) {
            let _ = parse(&b[..cut], 0);
            let _ = parse(&b[..cut], 1);
        }
    }
}
