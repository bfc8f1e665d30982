//! Conversions between wire types and core types, and the byte formats that ride in
//! `bytes` fields: scene bundles, zstd-compressed prepared data (photon arrays), tile sums.

use crate::v1;
use photonfarm_core::film::{Tile, TileRect, TileStats};
use photonfarm_core::integrators::Prepared;
use photonfarm_core::scene::AssetSource;
use prost::Message;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;

#[derive(Debug, thiserror::Error)]
pub enum WireError {
    #[error("bundle: {0}")]
    Bundle(String),
    #[error("prepared data: {0}")]
    Prepared(String),
    #[error("tile: {0}")]
    Tile(String),
}

pub fn sha256_hex(data: &[u8]) -> String {
    let d = Sha256::digest(data);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Limits applied to an untrusted bundle.
#[derive(Clone, Copy, Debug)]
pub struct BundleLimits {
    pub max_bytes: usize,
    pub max_assets: usize,
}

impl Default for BundleLimits {
    fn default() -> Self {
        BundleLimits {
            max_bytes: 256 << 20,
            max_assets: 1024,
        }
    }
}

/// Checks that an asset path stays inside the bundle: relative, no `..`, no root or drive.
pub fn check_asset_path(path: &str) -> Result<(), WireError> {
    let p = std::path::Path::new(path);
    let bad = path.is_empty()
        || path.contains('\\')
        || path.contains('\0')
        || p.is_absolute()
        || p.components().any(|c| {
            !matches!(
                c,
                std::path::Component::Normal(_) | std::path::Component::CurDir
            )
        });
    if bad {
        return Err(WireError::Bundle(format!(
            "asset path `{path}` must be relative and stay inside the bundle"
        )));
    }
    Ok(())
}

/// A decoded bundle: the scene text and its assets by normalised path.
#[derive(Clone, Debug)]
pub struct SceneBundle {
    pub scene_name: String,
    pub scene_json: String,
    pub assets: BTreeMap<String, Vec<u8>>,
}

fn normalise(path: &str) -> String {
    path.split('/')
        .filter(|c| !c.is_empty() && *c != ".")
        .collect::<Vec<_>>()
        .join("/")
}

impl SceneBundle {
    pub fn decode(bytes: &[u8], limits: &BundleLimits) -> Result<SceneBundle, WireError> {
        if bytes.len() > limits.max_bytes {
            return Err(WireError::Bundle(format!(
                "bundle is {} bytes, the limit is {}",
                bytes.len(),
                limits.max_bytes
            )));
        }
        let b = v1::Bundle::decode(bytes)
            .map_err(|e| WireError::Bundle(format!("not a bundle: {e}")))?;
        if b.assets.len() > limits.max_assets {
            return Err(WireError::Bundle(format!(
                "{} assets, the limit is {}",
                b.assets.len(),
                limits.max_assets
            )));
        }
        let scene_json = String::from_utf8(b.scene_json.to_vec())
            .map_err(|_| WireError::Bundle("the scene file is not UTF-8".into()))?;
        let mut assets = BTreeMap::new();
        for a in b.assets {
            check_asset_path(&a.path)?;
            assets.insert(normalise(&a.path), a.data.to_vec());
        }
        Ok(SceneBundle {
            scene_name: b.scene_name,
            scene_json,
            assets,
        })
    }

    pub fn encode(&self) -> Vec<u8> {
        v1::Bundle {
            scene_name: self.scene_name.clone(),
            scene_json: self.scene_json.clone().into_bytes().into(),
            assets: self
                .assets
                .iter()
                .map(|(p, d)| v1::Asset {
                    path: p.clone(),
                    data: d.clone().into(),
                })
                .collect(),
        }
        .encode_to_vec()
    }
}

impl AssetSource for SceneBundle {
    fn read(&self, path: &str) -> Result<Vec<u8>, String> {
        check_asset_path(path).map_err(|e| e.to_string())?;
        self.assets
            .get(&normalise(path))
            .cloned()
            .ok_or_else(|| format!("asset `{path}` is not in the bundle"))
    }
}

/// A job's prepared data on the wire: core's byte image of what tiles need (the light image
/// stays with the coordinator, which adds it), zstd level 1 (level 3 made vcm light vertices
/// only 3% smaller for 25% more encoding time: docs/PERFORMANCE.md).
pub fn encode_prepared(p: &Prepared) -> (Vec<u8>, u64) {
    let raw = p.to_tile_bytes();
    let compressed =
        zstd::bulk::compress(&raw, 1).expect("zstd compression of an in-memory buffer");
    (compressed, raw.len() as u64)
}

/// Largest prepared-data image a worker accepts.
pub const MAX_PREPARED_BYTES: u64 = 4 << 30;

/// Most bytes one received byte may decompress to. Prepared data (photons, light vertices,
/// cache records: floats, mostly) compresses 1.1–3× at zstd level 1 (every integrator's is
/// measured by `every_prepared_image_compresses_within_the_bound` below); a frame announcing
/// more is refused before any decompression, and decompression streams into a buffer that
/// grows with what actually comes out, so a small message cannot make a worker allocate what
/// its header announces (a 128 KiB frame of zeros announcing 4 GiB is refused outright).
pub const MAX_EXPANSION: u64 = 32;
/// Below this, any expansion is accepted (a settings-only image of a few hundred bytes).
const EXPANSION_FLOOR: u64 = 1 << 20;

/// The most raw bytes `compressed` bytes on the wire may announce.
pub fn raw_bound(compressed: u64) -> u64 {
    compressed
        .saturating_mul(MAX_EXPANSION)
        .max(EXPANSION_FLOOR)
        .min(MAX_PREPARED_BYTES)
}

/// Decodes and rebuilds prepared data (search structures included).
pub fn decode_prepared(data: &[u8], raw_bytes: u64) -> Result<Prepared, WireError> {
    let bound = raw_bound(data.len() as u64);
    if raw_bytes > bound {
        return Err(WireError::Prepared(format!(
            "{raw_bytes} bytes announced from {} on the wire: more than the {MAX_EXPANSION}× prepared data can expand by (at most {bound})",
            data.len()
        )));
    }
    use std::io::Read;
    let mut raw = Vec::new();
    zstd::stream::read::Decoder::new(data)
        .and_then(|d| d.take(raw_bytes + 1).read_to_end(&mut raw))
        .map_err(|e| WireError::Prepared(format!("zstd: {e}")))?;
    if raw.len() as u64 != raw_bytes {
        return Err(WireError::Prepared(format!(
            "{} bytes decoded, {raw_bytes} announced",
            raw.len()
        )));
    }
    Prepared::from_bytes(&raw).map_err(|e| WireError::Prepared(e.to_string()))
}

pub fn stats_to_wire(s: &TileStats) -> v1::TileStats {
    v1::TileStats {
        camera_rays: s.camera_rays,
        shadow_rays: s.shadow_rays,
        bounce_rays: s.bounce_rays,
        samples: s.samples,
        rejected_samples: s.rejected_samples,
        photon_lookups: s.photon_lookups,
        ic_misses: s.ic_misses,
        gather_seconds: s.gather_seconds,
        seconds: s.seconds,
    }
}

pub fn stats_from_wire(w: &v1::TileStats) -> TileStats {
    TileStats {
        camera_rays: w.camera_rays,
        shadow_rays: w.shadow_rays,
        bounce_rays: w.bounce_rays,
        samples: w.samples,
        rejected_samples: w.rejected_samples,
        photon_lookups: w.photon_lookups,
        ic_misses: w.ic_misses,
        gather_seconds: w.gather_seconds,
        seconds: w.seconds,
    }
}

pub fn tile_to_wire(t: &Tile) -> v1::TileReply {
    let sums: Vec<u8> = t
        .sums
        .iter()
        .flat_map(|s| s.iter().flat_map(|v| v.to_le_bytes()))
        .collect();
    let weights: Vec<u8> = t.weights.iter().flat_map(|w| w.to_le_bytes()).collect();
    v1::TileReply {
        sums: sums.into(),
        weights: weights.into(),
        stats: Some(stats_to_wire(&t.stats)),
    }
}

pub fn tile_from_wire(rect: TileRect, r: &v1::TileReply) -> Result<Tile, WireError> {
    let n = rect.pixel_count();
    if r.sums.len() != n * 12 || r.weights.len() != n * 4 {
        return Err(WireError::Tile(format!(
            "{} sum bytes and {} weight bytes for {n} pixels",
            r.sums.len(),
            r.weights.len()
        )));
    }
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let sums: Vec<[f32; 3]> = r
        .sums
        .chunks_exact(12)
        .map(|c| [f(&c[0..4]), f(&c[4..8]), f(&c[8..12])])
        .collect();
    let weights: Vec<f32> = r.weights.chunks_exact(4).map(f).collect();
    if sums
        .iter()
        .flatten()
        .chain(&weights)
        .any(|v| !v.is_finite() || *v < 0.0)
    {
        return Err(WireError::Tile(
            "tile holds a non-finite or negative value".into(),
        ));
    }
    Ok(Tile {
        rect,
        sums,
        weights,
        stats: r.stats.as_ref().map(stats_from_wire).unwrap_or_default(),
    })
}

/// Splits bytes into chunks of at most `CHUNK_BYTES`.
pub fn chunks(data: &[u8]) -> impl Iterator<Item = &[u8]> {
    data.chunks(crate::CHUNK_BYTES.max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asset_paths_are_confined() {
        for ok in ["a.obj", "meshes/a.obj", "./a.obj"] {
            assert!(check_asset_path(ok).is_ok(), "{ok}");
        }
        for bad in [
            "",
            "/etc/passwd",
            "../a.obj",
            "meshes/../../a.obj",
            "C:\\x.obj",
            "a\\..\\b",
        ] {
            assert!(check_asset_path(bad).is_err(), "{bad}");
        }
    }

    /// Every integrator's prepared data expands from the wire by well under
    /// [`MAX_EXPANSION`] (a quarter of it, so the bound has room), and a frame announcing more
    /// than the bound is refused before decompression.
    #[test]
    fn every_prepared_image_compresses_within_the_bound() {
        use photonfarm_core::integrators::{prepare, RenderSettings};
        let src = r#"{ "camera": { "eye": [0, 0, 0.9], "target": [0, 0, 0], "fov_deg": 60, "width": 32, "height": 32 },
            "render": { "spp": 1 },
            "materials": { "w": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } }, "g": { "dielectric": { "ior": 1.5 } } },
            "objects": [ { "shape": { "box": {} }, "material": "w", "transform": { "scale": [-1, 1, 1] } },
                         { "shape": { "sphere": { "radius": 0.3 } }, "material": "g" } ],
            "lights": [ { "point": { "position": [0, 0.5, 0], "intensity": [1, 1, 1] } } ] }"#;
        for name in ["pm", "pt", "lt", "ppm", "bpt", "bpm", "vcm"] {
            let mut desc = photonfarm_core::scene::parse(src, "t").unwrap();
            desc.render.integrator.switch_to(name).unwrap();
            let dir = photonfarm_core::scene::DirAssets(".".into());
            let scene = photonfarm_core::scene::build(&desc, "t", &dir).unwrap();
            let settings = RenderSettings::from_desc(&desc.render, &scene, "t").unwrap();
            let (p, _) = prepare(&scene, &settings, 0);
            let (blob, raw) = encode_prepared(&p);
            let ratio = raw as f64 / blob.len() as f64;
            eprintln!(
                "{name}: {raw} bytes raw, {} on the wire: {ratio:.2}×",
                blob.len()
            );
            if raw > EXPANSION_FLOOR {
                assert!(
                    ratio <= MAX_EXPANSION as f64 / 4.0,
                    "{name}: {ratio:.2}× leaves the bound no room"
                );
            }
            assert!(decode_prepared(&blob, raw).is_ok());
        }
        let zeros = zstd::bulk::compress(&vec![0u8; 8 << 20], 1).unwrap();
        let e = decode_prepared(&zeros, 8 << 20)
            .err()
            .expect("refused")
            .to_string();
        assert!(e.contains("can expand by"), "{e}");
    }

    /// Compressed prepared data decodes to the same tiles; damaged bytes are refused.
    #[test]
    fn prepared_round_trips_losslessly() {
        use photonfarm_core::integrators::{prepare, render_tile, RenderSettings};
        let src = r#"{ "camera": { "eye": [0, 0, 0.9], "target": [0, 0, 0], "fov_deg": 60, "width": 8, "height": 8 },
            "render": { "spp": 2, "integrator": { "pm": { "photons": 2000, "caustic_photons": 500, "gather_rays": 2 } } },
            "materials": { "w": { "diffuse": { "albedo": [0.5, 0.5, 0.5] } }, "g": { "dielectric": { "ior": 1.5 } } },
            "objects": [ { "shape": { "box": {} }, "material": "w", "transform": { "scale": [-1, 1, 1] } },
                         { "shape": { "sphere": { "radius": 0.3 } }, "material": "g" } ],
            "lights": [ { "point": { "position": [0, 0.5, 0], "intensity": [1, 1, 1] } } ] }"#;
        let desc = photonfarm_core::scene::parse(src, "t").unwrap();
        let dir = photonfarm_core::scene::DirAssets(".".into());
        let scene = photonfarm_core::scene::build(&desc, "t", &dir).unwrap();
        let settings = RenderSettings::from_desc(&desc.render, &scene, "t").unwrap();
        let (p, _) = prepare(&scene, &settings, 0);
        let (blob, raw) = encode_prepared(&p);
        let q = decode_prepared(&blob, raw).unwrap();
        assert_eq!(q.settings, p.settings);
        assert_eq!(q.to_bytes(), p.to_bytes());
        let rect = TileRect {
            x0: 0,
            y0: 0,
            width: 8,
            height: 8,
        };
        assert_eq!(
            render_tile(&scene, &q, rect).sums,
            render_tile(&scene, &p, rect).sums
        );
        assert!(decode_prepared(&blob, raw + 1).is_err());
        assert!(decode_prepared(b"garbage", 10).is_err());
        let mut raw_bytes = p.to_bytes();
        raw_bytes.pop();
        assert!(Prepared::from_bytes(&raw_bytes).is_err());
    }
}

/// The scene and its resolved render settings from bundle bytes.
pub fn job_from_bundle(
    bytes: &[u8],
    limits: &BundleLimits,
) -> Result<
    (
        photonfarm_core::scene::Scene,
        photonfarm_core::integrators::RenderSettings,
    ),
    String,
> {
    let b = SceneBundle::decode(bytes, limits).map_err(|e| e.to_string())?;
    let desc =
        photonfarm_core::scene::parse(&b.scene_json, &b.scene_name).map_err(|e| e.to_string())?;
    photonfarm_core::integrators::job(&desc, &b.scene_name, &b).map_err(|e| e.to_string())
}
