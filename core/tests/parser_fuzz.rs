//! The scene parser and validator return errors, never panic, on any input: random bytes,
//! random edits of a valid scene, and extreme numbers in every numeric slot. (The deeper,
//! coverage-guided run is `cargo fuzz run scene_parser`, see docs/TESTING.md.)

use photonfarm_core::scene::{build, parse, AssetSource};
use proptest::prelude::*;

struct NoAssets;
impl AssetSource for NoAssets {
    fn read(&self, path: &str) -> Result<Vec<u8>, String> {
        if path == "tri.obj" {
            Ok(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec())
        } else {
            Err(format!("no asset {path}"))
        }
    }
}

const SCENE: &str = r#"{
  "camera": { "eye": [0, 0, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov_deg": 40, "width": 8, "height": 8 },
  "render": { "spp": 2, "max_depth": 4, "integrator": { "pm": { "photons": 100, "gather_rays": 2 } } },
  "materials": { "a": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } }, "g": { "dielectric": { "ior": 1.5 } },
                 "p": { "phong": { "kd": [0.2, 0.2, 0.2], "ks": [0.3, 0.3, 0.3], "exponent": 10 } } },
  "objects": [
    { "shape": { "sphere": { "center": [0, 0, 0], "radius": 1 } }, "material": "g", "transform": { "scale": [2, 2, 2] } },
    { "shape": { "disk": { "center": [0, -1, 0], "normal": [0, 1, 0], "radius": 3, "segments": 16 } }, "material": "a" },
    { "shape": { "box": { "min": [-1, -1, -1], "max": [1, 1, 1] } }, "material": "p", "emission": [1, 1, 1] },
    { "shape": { "mesh": { "file": "tri.obj" } }, "material": "a", "transform": { "rotate": { "axis": [0, 1, 0], "angle_deg": 30 } } }
  ],
  "lights": [ { "spot": { "position": [0, 3, 0], "target": [0, 0, 0], "intensity": [5, 5, 5], "cone_deg": 30, "falloff_start_deg": 20 } } ]
}"#;

fn check(src: &str) {
    if let Ok(desc) = parse(src, "fuzz.json") {
        let _ = build(&desc, "fuzz.json", &NoAssets);
    }
}

#[test]
fn the_base_scene_is_valid() {
    build(&parse(SCENE, "fuzz.json").unwrap(), "fuzz.json", &NoAssets).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, .. ProptestConfig::default() })]

    #[test]
    fn random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        check(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_edits(start in 0usize..SCENE.len(), len in 0usize..20, insert in "[\\[\\]{}:,\"0-9a-z. -]{0,12}") {
        let mut s = SCENE.as_bytes().to_vec();
        let end = (start + len).min(s.len());
        s.splice(start..end, insert.bytes());
        check(&String::from_utf8_lossy(&s));
    }

    #[test]
    fn extreme_numbers(slot in 0usize..80, value in prop_oneof![
        Just("0".to_string()), Just("-0".to_string()), Just("1e38".to_string()), Just("-1e38".to_string()),
        Just("3e38".to_string()), Just("1e-45".to_string()), Just("4294967295".to_string()), Just("-1".to_string()),
        Just("18446744073709551615".to_string()), Just("1e308".to_string()), any::<f32>().prop_map(|f| format!("{f:e}"))]) {
        // Replace the slot-th number of the scene.
        let mut out = String::new();
        let mut n = 0;
        let mut chars = SCENE.char_indices().peekable();
        let mut last = 0;
        while let Some((i, c)) = chars.next() {
            if c.is_ascii_digit() && !SCENE[..i].ends_with(|p: char| p.is_ascii_alphanumeric() || p == '.' || p == '-') {
                let mut j = i;
                while let Some(&(k, d)) = chars.peek() {
                    if d.is_ascii_digit() || d == '.' || d == 'e' { j = k; chars.next(); } else { break; }
                }
                if n == slot {
                    out.push_str(&SCENE[last..i]);
                    out.push_str(&value);
                    last = j + 1;
                }
                n += 1;
            }
        }
        out.push_str(&SCENE[last..]);
        check(&out);
    }
}

/// A small valid PLY (two quads, binary little-endian) to damage.
fn ply_base() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    for p in [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        for c in p {
            b.extend(c.to_le_bytes());
        }
    }
    for f in [[0i32, 1, 2, 3], [3, 2, 1, 0]] {
        b.push(4);
        for i in f {
            b.extend(i.to_le_bytes());
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, .. ProptestConfig::default() })]

    /// The PLY reader returns a mesh whose indices are in range, or an error; never a panic.
    #[test]
    fn ply_edits_never_panic(at in 0usize..200, len in 0usize..8, insert in prop::collection::vec(any::<u8>(), 0..8)) {
        let mut b = ply_base();
        let at = at.min(b.len());
        let end = (at + len).min(b.len());
        b.splice(at..end, insert);
        if let Ok(m) = photonfarm_core::scene::ply::parse(&b) {
            prop_assert!(m.triangles.iter().flatten().all(|&i| (i as usize) < m.positions.len()));
        }
    }
}

/// The XML scenes the edits start from: the Cornell box and every plugin scene (each
/// element the importer reads), with the folder their files are found in.
fn xml_bases() -> Vec<(String, std::path::PathBuf)> {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut files = vec![data.join("xml/cornell-box.xml")];
    let mut plugins: Vec<_> = std::fs::read_dir(data.join("xml-plugins"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "xml"))
        .collect();
    plugins.sort();
    files.extend(plugins);
    files
        .into_iter()
        .map(|f| {
            let src = std::fs::read_to_string(&f).unwrap();
            (src, f.parent().unwrap().to_path_buf())
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, .. ProptestConfig::default() })]

    /// The Mitsuba XML importer returns a scene or an error naming a line, never a panic; an
    /// imported scene builds or fails with an error, never a panic.
    #[test]
    fn xml_edits_never_panic(which in any::<prop::sample::Index>(), start in 0usize..4000, len in 0usize..16, insert in "[<>/=\" a-z0-9.,:$-]{0,12}") {
        let bases = xml_bases();
        let (src, dir) = &bases[which.index(bases.len())];
        let start = start.min(src.len());
        let end = (start + len).min(src.len());
        if !src.is_char_boundary(start) || !src.is_char_boundary(end) {
            return Ok(());
        }
        let edited = format!("{}{}{}", &src[..start], insert, &src[end..]);
        match photonfarm_core::scene::mitsuba::import_str(&edited, "fuzz.xml", dir, &[]) {
            Ok(im) => {
                let _ = build(&im.desc, "fuzz.xml", &NoAssets);
            }
            Err(e) => prop_assert!(e.file == "fuzz.xml" || e.file.ends_with(".xml"), "{e}"),
        }
    }
}

/// The glTF test scene's files, with `fuzz.gltf` / `fuzz.glb` replaced by an edited copy.
struct GltfAssets(Vec<u8>);
impl AssetSource for GltfAssets {
    fn read(&self, path: &str) -> Result<Vec<u8>, String> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gltf");
        match path {
            "fuzz.gltf" | "fuzz.glb" => Ok(self.0.clone()),
            "scene.bin" | "checker.png" => std::fs::read(dir.join(path)).map_err(|e| e.to_string()),
            _ => Err(format!("no asset {path}")),
        }
    }
}

fn gltf_base(file: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/gltf")
            .join(file),
    )
    .unwrap()
}

fn check_gltf(file: &str, bytes: Vec<u8>) -> Result<(), TestCaseError> {
    let assets = GltfAssets(bytes);
    match photonfarm_core::scene::gltf::import(file, file, &assets) {
        Ok(im) => {
            let _ = build(&im.desc, file, &assets);
        }
        Err(e) => prop_assert!(e.file == file && !e.to_string().contains('\n'), "{e}"),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, .. ProptestConfig::default() })]

    /// The glTF importer and the builder return a scene or a one-line error, never a panic,
    /// on edits of the JSON (numbers, indices, structure) ...
    #[test]
    fn gltf_edits_never_panic(start in 0usize..9400, len in 0usize..12, insert in "[\\[\\]{}:,\" a-z0-9.-]{0,10}") {
        let src = gltf_base("scene.gltf");
        let start = start.min(src.len());
        let end = (start + len).min(src.len());
        let mut b = src.clone();
        b.splice(start..end, insert.bytes());
        check_gltf("fuzz.gltf", b)?;
    }

    /// ... on any number of the JSON replaced by an index-, count- or offset-like value or
    /// an extreme one ...
    #[test]
    fn gltf_numbers_never_panic(k in 0usize..2000, value in prop::sample::select(vec![
        "-1", "0", "1", "2", "3", "5", "7", "9", "99", "4096", "65535", "4294967295",
        "18446744073709551615", "0.5", "-0.0", "1e30", "-1e30", "1e39", "5120", "5121", "5125",
    ])) {
        let src = String::from_utf8(gltf_base("scene.gltf")).unwrap();
        // Byte ranges of the number tokens.
        let b = src.as_bytes();
        let mut numbers = Vec::new();
        let mut i = 0;
        while i < b.len() {
            if b[i] == b'-' || b[i].is_ascii_digit() {
                let j = i + b[i..].iter().take_while(|c| c.is_ascii_digit() || b"-+.eE".contains(c)).count();
                numbers.push(i..j);
                i = j;
            } else if b[i] == b'"' {
                i += 1 + b[i + 1..].iter().take_while(|&&c| c != b'"').count() + 1;
            } else {
                i += 1;
            }
        }
        let r = numbers[k % numbers.len()].clone();
        let edited = format!("{}{}{}", &src[..r.start], value, &src[r.end..]);
        check_gltf("fuzz.gltf", edited.into_bytes())?;
    }

    /// ... and on byte edits of the binary file's geometry and image, or a cut anywhere.
    #[test]
    fn glb_edits_never_panic(at in 0usize..8200, bytes in proptest::collection::vec(any::<u8>(), 1..8), cut in any::<bool>()) {
        let mut b = gltf_base("scene.glb");
        let json_end = 20 + u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
        let at = if cut { at.min(b.len()) } else { json_end + at % (b.len() - json_end) };
        if cut {
            b.truncate(at);
        } else {
            let end = (at + bytes.len()).min(b.len());
            b.splice(at..end, bytes);
        }
        check_gltf("fuzz.glb", b)?;
    }
}
