//! Conversions between wire types and core types, and the byte formats that ride in
//! `bytes` fields: scene bundles, zstd-compressed photon arrays, tile sums.

use crate::v1;
use photonfarm_core::film::{Tile, TileRect, TileStats};
use photonfarm_core::photon::record::Photon;
use photonfarm_core::photon::PhotonSettings;
use photonfarm_core::scene::AssetSource;
use prost::Message;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;

#[derive(Debug, thiserror::Error)]
pub enum WireError {
    #[error("bundle: {0}")]
    Bundle(String),
    #[error("photon maps: {0}")]
    Maps(String),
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

pub fn settings_to_wire(s: &PhotonSettings) -> v1::PhotonSettings {
    v1::PhotonSettings {
        global_k: s.global_k as u32,
        caustic_k: s.caustic_k as u32,
        global_radius: s.global_radius,
        caustic_radius: s.caustic_radius,
        gather_rays: s.gather_rays,
        precomputed_radiance: s.precomputed_radiance,
        gather_specular_bounces: s.gather_specular_bounces,
    }
}

pub fn settings_from_wire(w: &v1::PhotonSettings) -> PhotonSettings {
    PhotonSettings {
        global_photons: 0,
        caustic_photons: 0,
        global_k: w.global_k as usize,
        caustic_k: w.caustic_k as usize,
        global_radius: w.global_radius,
        caustic_radius: w.caustic_radius,
        gather_rays: w.gather_rays,
        precomputed_radiance: w.precomputed_radiance,
        gather_specular_bounces: w.gather_specular_bounces,
        // The photon pass runs on the coordinator; workers only look photons up.
        caustic_projection: false,
    }
}

/// Photon arrays on the wire: their 20-byte records concatenated, zstd level 3.
pub fn encode_maps(arrays: &[&[Photon]]) -> Vec<u8> {
    let n: usize = arrays.iter().map(|a| a.len()).sum();
    let mut raw = Vec::with_capacity(n * std::mem::size_of::<Photon>());
    for a in arrays {
        raw.extend_from_slice(bytemuck_bytes(a));
    }
    zstd::bulk::compress(&raw, 3).expect("zstd compression of an in-memory buffer")
}

fn bytemuck_bytes(p: &[Photon]) -> &[u8] {
    photonfarm_core::photon::record::as_bytes(p)
}

/// Decodes `counts.len()` photon arrays of the given lengths.
pub fn decode_maps(data: &[u8], counts: &[u64]) -> Result<Vec<Vec<Photon>>, WireError> {
    let n = counts
        .iter()
        .try_fold(0u64, |a, &c| a.checked_add(c))
        .ok_or_else(|| WireError::Maps("photon count overflows".into()))? as usize;
    let size = std::mem::size_of::<Photon>();
    let expect = n
        .checked_mul(size)
        .ok_or_else(|| WireError::Maps("photon count overflows".into()))?;
    if expect > 4 << 30 {
        return Err(WireError::Maps(format!(
            "{n} photons exceed the 4 GiB limit"
        )));
    }
    let raw =
        zstd::bulk::decompress(data, expect).map_err(|e| WireError::Maps(format!("zstd: {e}")))?;
    if raw.len() != expect {
        return Err(WireError::Maps(format!(
            "{} bytes decoded, {expect} expected",
            raw.len()
        )));
    }
    let all = photonfarm_core::photon::record::from_bytes(&raw);
    for p in &all {
        if !p.position().is_finite() || !p.flux().is_finite() {
            return Err(WireError::Maps("a photon is not finite".into()));
        }
    }
    let mut out = Vec::with_capacity(counts.len());
    let mut rest = &all[..];
    for &c in counts {
        let (a, b) = rest.split_at(c as usize);
        out.push(a.to_vec());
        rest = b;
    }
    Ok(out)
}

pub fn stats_to_wire(s: &TileStats) -> v1::TileStats {
    v1::TileStats {
        camera_rays: s.camera_rays,
        shadow_rays: s.shadow_rays,
        bounce_rays: s.bounce_rays,
        samples: s.samples,
        rejected_samples: s.rejected_samples,
        photon_lookups: s.photon_lookups,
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
    use glam::Vec3;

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

    #[test]
    fn maps_round_trip_losslessly() {
        let g: Vec<Photon> = (0..1000)
            .map(|i| {
                Photon::new(
                    Vec3::splat(i as f32 * 0.01),
                    Vec3::Y,
                    Vec3::ONE * 0.001,
                    Vec3::Y,
                )
                .unwrap()
            })
            .collect();
        let c = g[..10].to_vec();
        let blob = encode_maps(&[&g, &c]);
        let out = decode_maps(&blob, &[1000, 10]).unwrap();
        assert_eq!(out, vec![g, c]);
        assert!(decode_maps(&blob, &[1000, 11]).is_err());
        assert!(decode_maps(b"garbage", &[1, 0]).is_err());
    }
}
