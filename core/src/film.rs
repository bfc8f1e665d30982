//! Tiles and the film. A tile holds per-pixel sums of radiance samples and
//! their filter weights (box filter: one sample, weight one, in its own pixel),
//! so tiles rendered anywhere merge by addition. The film is the one place
//! where non-finite or negative samples are rejected and counted.

use crate::Rgb;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TileRect {
    pub x0: u32,
    pub y0: u32,
    pub width: u32,
    pub height: u32,
}

impl TileRect {
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Cuts a `width`×`height` image into row-major tiles of at most `size`×`size`.
pub fn tiles(width: u32, height: u32, size: u32) -> Vec<TileRect> {
    let size = size.max(1);
    let mut out = Vec::new();
    for y0 in (0..height).step_by(size as usize) {
        for x0 in (0..width).step_by(size as usize) {
            out.push(TileRect {
                x0,
                y0,
                width: size.min(width - x0),
                height: size.min(height - y0),
            });
        }
    }
    out
}

/// Counters a tile reports; they add up across tiles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TileStats {
    pub camera_rays: u64,
    pub shadow_rays: u64,
    pub bounce_rays: u64,
    pub samples: u64,
    /// Samples that were NaN, infinite or negative and were dropped.
    pub rejected_samples: u64,
    pub photon_lookups: u64,
    /// Lambertian camera hits no irradiance record covered (gathered afresh).
    pub ic_misses: u64,
    /// Time spent in final gathering (included in `seconds`).
    pub gather_seconds: f64,
    pub seconds: f64,
}

impl TileStats {
    pub fn rays(&self) -> u64 {
        self.camera_rays + self.shadow_rays + self.bounce_rays
    }
    pub fn add(&mut self, o: &TileStats) {
        self.camera_rays += o.camera_rays;
        self.shadow_rays += o.shadow_rays;
        self.bounce_rays += o.bounce_rays;
        self.samples += o.samples;
        self.rejected_samples += o.rejected_samples;
        self.photon_lookups += o.photon_lookups;
        self.ic_misses += o.ic_misses;
        self.gather_seconds += o.gather_seconds;
        self.seconds += o.seconds;
    }
}

/// A rendered tile: sums and weights per pixel, row-major within the rect.
#[derive(Clone, Debug, PartialEq)]
pub struct Tile {
    pub rect: TileRect,
    pub sums: Vec<[f32; 3]>,
    pub weights: Vec<f32>,
    pub stats: TileStats,
}

/// Accumulates one pixel's samples in f64 so the sum is exact enough and order-fixed.
#[derive(Clone, Copy, Default)]
pub struct PixelAccumulator {
    sum: glam::DVec3,
    weight: f64,
}

impl PixelAccumulator {
    /// Adds one sample; returns false (and adds only its weight) if the sample is not finite and non-negative.
    pub fn add(&mut self, l: Rgb) -> bool {
        self.weight += 1.0;
        if l.is_finite() && l.min_element() >= 0.0 {
            self.sum += l.as_dvec3();
            true
        } else {
            false
        }
    }
    pub fn sum(&self) -> [f32; 3] {
        self.sum.as_vec3().to_array()
    }
    pub fn weight(&self) -> f32 {
        self.weight as f32
    }
}

/// The whole image being assembled: tile sums and weights, and a splat image (light paths
/// that land on pixels outside any tile, e.g. light tracing), all in f64. Addition of floats
/// is not associative, so everything that lands on one pixel more than once (iterations,
/// splats) must be added in one fixed order: `from_tiles` sorts by (iteration, tile index).
#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    sums: Vec<glam::DVec3>,
    weights: Vec<f64>,
    splats: Vec<glam::DVec3>,
    /// Splat sums are divided by this (light paths per pixel sample, set by the integrator).
    splat_scale: f64,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Film {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            sums: vec![glam::DVec3::ZERO; n],
            weights: vec![0.0; n],
            splats: vec![glam::DVec3::ZERO; n],
            splat_scale: 1.0,
        }
    }

    /// A film from tiles keyed by (iteration, tile index), merged in key order whatever the
    /// order they arrive in.
    pub fn from_tiles<'t>(
        width: u32,
        height: u32,
        tiles: impl IntoIterator<Item = ((u32, usize), &'t Tile)>,
    ) -> Film {
        let mut keyed: Vec<_> = tiles.into_iter().collect();
        keyed.sort_by_key(|(k, _)| *k);
        let mut film = Film::new(width, height);
        for (_, t) in keyed {
            film.merge(t);
        }
        film
    }

    /// Adds a tile's sums and weights into the film (tiles may overlap; they add).
    pub fn merge(&mut self, tile: &Tile) {
        let r = tile.rect;
        for y in 0..r.height {
            for x in 0..r.width {
                let src = (y * r.width + x) as usize;
                let dst = ((r.y0 + y) * self.width + r.x0 + x) as usize;
                self.sums[dst] += Rgb::from_array(tile.sums[src]).as_dvec3();
                self.weights[dst] += tile.weights[src] as f64;
            }
        }
    }

    /// Adds one light-path contribution at raster pixel (x, y); non-finite or negative
    /// contributions are dropped and reported as false.
    pub fn splat(&mut self, x: u32, y: u32, l: Rgb) -> bool {
        if !(l.is_finite() && l.min_element() >= 0.0) || x >= self.width || y >= self.height {
            return false;
        }
        self.splats[(y * self.width + x) as usize] += l.as_dvec3();
        true
    }

    /// Adds another film of the same size (another iteration): sums, weights and splats, in
    /// pixel order. The splat scale is the caller's to set for the total.
    pub fn add_film(&mut self, o: &Film) -> bool {
        if (o.width, o.height) != (self.width, self.height) {
            return false;
        }
        for (d, s) in self.sums.iter_mut().zip(&o.sums) {
            *d += *s;
        }
        for (d, s) in self.weights.iter_mut().zip(&o.weights) {
            *d += *s;
        }
        self.add_splats(&o.splats)
    }

    /// Adds a whole splat image (row-major, the film's size), in pixel order; false (and
    /// nothing added) if its size is not the film's.
    pub fn add_splats(&mut self, splats: &[glam::DVec3]) -> bool {
        if splats.len() != self.splats.len() {
            return false;
        }
        for (d, s) in self.splats.iter_mut().zip(splats) {
            *d += *s;
        }
        true
    }

    /// Splat sums count once per `n` (the number of light paths traced per pixel sample).
    pub fn set_splat_scale(&mut self, n: f64) {
        self.splat_scale = 1.0 / n;
    }

    /// Final pixel values: sum / weight + splats, row-major, row 0 at the top. Never NaN or
    /// negative.
    pub fn pixels(&self) -> Vec<Rgb> {
        self.sums
            .iter()
            .zip(&self.weights)
            .zip(&self.splats)
            .map(|((s, &w), sp)| {
                let mut v = if w > 0.0 { *s / w } else { glam::DVec3::ZERO };
                if *sp != glam::DVec3::ZERO {
                    v += *sp * self.splat_scale;
                }
                let v = v.as_vec3();
                if v.is_finite() {
                    v.max(Rgb::ZERO)
                } else {
                    Rgb::ZERO
                }
            })
            .collect()
    }
}

/// First bytes of [`Film::to_bytes`].
const FILM_MAGIC: &[u8; 8] = b"PFFILM01";

impl Film {
    /// The film's running sums, exactly: magic, width and height (u32), the splat scale, then
    /// sums, weights and splats as little-endian f64 — the farm's checkpoint of a progressive
    /// job, from which a resumed render continues bit for bit.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(24 + self.sums.len() * 7 * 8);
        out.extend_from_slice(FILM_MAGIC);
        out.extend_from_slice(&self.width.to_le_bytes());
        out.extend_from_slice(&self.height.to_le_bytes());
        out.extend_from_slice(&self.splat_scale.to_le_bytes());
        out.extend_from_slice(bytemuck::cast_slice(&self.sums));
        out.extend_from_slice(bytemuck::cast_slice(&self.weights));
        out.extend_from_slice(bytemuck::cast_slice(&self.splats));
        out
    }

    /// The film [`Film::to_bytes`] wrote; an error for anything else (wrong magic, size).
    pub fn from_bytes(b: &[u8]) -> Result<Film, String> {
        if b.len() < 24 || &b[..8] != FILM_MAGIC {
            return Err("not a photonfarm film checkpoint".into());
        }
        let u32_at = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().expect("4 bytes"));
        let (width, height) = (u32_at(8), u32_at(12));
        let splat_scale = f64::from_le_bytes(b[16..24].try_into().expect("8 bytes"));
        let n = width as usize * height as usize;
        if b.len() != 24 + n * 7 * 8 {
            return Err(format!(
                "film checkpoint of {width}x{height} has {} bytes, not {}",
                b.len(),
                24 + n * 7 * 8
            ));
        }
        // Copies: the bytes need not be aligned for f64.
        let f64s: Vec<f64> = b[24..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        let vec3s = |s: &[f64]| -> Vec<glam::DVec3> {
            s.chunks_exact(3).map(glam::DVec3::from_slice).collect()
        };
        Ok(Film {
            width,
            height,
            sums: vec3s(&f64s[..3 * n]),
            weights: f64s[3 * n..4 * n].to_vec(),
            splats: vec3s(&f64s[4 * n..]),
            splat_scale,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn film_bytes_round_trip_exactly_and_reject_other_bytes() {
        let mut f = Film::new(3, 2);
        f.splat(1, 1, Rgb::new(0.1, 1e-30, 3.0e7));
        f.set_splat_scale(7.0);
        let mut t = Tile {
            rect: TileRect {
                x0: 1,
                y0: 0,
                width: 2,
                height: 2,
            },
            sums: vec![[0.3, 0.7, 1.0 / 3.0]; 4],
            weights: vec![1.5; 4],
            stats: TileStats::default(),
        };
        f.merge(&t);
        t.sums[2] = [f32::MIN_POSITIVE, 2.0, 5.5];
        f.merge(&t);
        let b = f.to_bytes();
        let g = Film::from_bytes(&b).unwrap();
        assert_eq!(g.to_bytes(), b);
        assert_eq!(g.pixels(), f.pixels());
        assert!(Film::from_bytes(&b[..b.len() - 8]).is_err());
        assert!(Film::from_bytes(b"PFFILM00________________").is_err());
    }

    #[test]
    fn tiles_cover_image_exactly_once() {
        for (w, h, s) in [
            (256, 256, 32),
            (100, 37, 16),
            (1, 1, 32),
            (1, 4096, 32),
            (33, 65, 32),
        ] {
            let mut cover = vec![0u8; (w * h) as usize];
            for t in tiles(w, h, s) {
                for y in t.y0..t.y0 + t.height {
                    for x in t.x0..t.x0 + t.width {
                        cover[(y * w + x) as usize] += 1;
                    }
                }
            }
            assert!(cover.iter().all(|&c| c == 1), "{w}x{h}/{s}");
        }
    }

    #[test]
    fn accumulator_rejects_bad_samples() {
        let mut a = PixelAccumulator::default();
        assert!(a.add(Rgb::splat(1.0)));
        assert!(!a.add(Rgb::new(f32::NAN, 0.0, 0.0)));
        assert!(!a.add(Rgb::new(f32::INFINITY, 0.0, 0.0)));
        assert!(!a.add(Rgb::new(-1.0, 0.0, 0.0)));
        assert_eq!(a.sum(), [1.0, 1.0, 1.0]);
        assert_eq!(a.weight(), 4.0);
    }

    /// Tiles added in any order give the same film as tiles added in key order.
    #[test]
    fn film_merges_in_key_order() {
        let rect = TileRect {
            x0: 0,
            y0: 0,
            width: 1,
            height: 1,
        };
        // In f64, 1e16 + 1 + 1 = 1e16 but 1 + 1 + 1e16 = 1e16 + 2: the order shows.
        let tiles: Vec<Tile> = [1e16f32, 1.0, 1.0]
            .iter()
            .map(|&v| Tile {
                rect,
                sums: vec![[v; 3]],
                weights: vec![1.0],
                stats: TileStats::default(),
            })
            .collect();
        let keyed = |order: &[usize]| {
            Film::from_tiles(1, 1, order.iter().map(|&i| ((0, i), &tiles[i]))).sums[0]
        };
        let in_order = keyed(&[0, 1, 2]);
        assert_eq!(in_order, keyed(&[2, 1, 0]));
        assert_eq!(in_order, keyed(&[1, 2, 0]));
        let mut unsorted = Film::new(1, 1);
        for i in [1, 2, 0] {
            unsorted.merge(&tiles[i]);
        }
        assert_ne!(in_order, unsorted.sums[0], "the test must be able to fail");
        let mut splatted = Film::new(2, 1);
        assert!(splatted.splat(1, 0, Rgb::splat(2.0)));
        assert!(!splatted.splat(0, 0, Rgb::splat(f32::NAN)));
        assert!(!splatted.splat(2, 0, Rgb::ONE));
        splatted.set_splat_scale(4.0);
        assert_eq!(splatted.pixels(), vec![Rgb::ZERO, Rgb::splat(0.5)]);
    }
}
