//! Running jobs' images as they build, for the dashboard: tiles appear as they finish in a
//! job's first iteration, and each later iteration replaces the whole image. Every change
//! bumps a version the dashboard's event stream waits on, so the page is pushed, not polling.

use crate::*;

struct Preview {
    width: u32,
    height: u32,
    /// Shared with the job's latest image after an iteration; copied only if a tile is
    /// written into it then (never: tiles go in during the first iteration only).
    pixels: Arc<Vec<Rgb>>,
    version: u64,
}

/// Previews are at most this wide (and as tall), box-filtered down: a browser does not need
/// an 8K image per tile, and encoding one per update would cost the coordinator seconds.
const MAX_SIDE: u32 = 1024;

#[derive(Default)]
pub(crate) struct Previews {
    map: Mutex<HashMap<i64, Preview>>,
    changes: tokio::sync::watch::Sender<u64>,
}

impl Previews {
    fn bump(&self) -> u64 {
        let mut v = 0;
        self.changes.send_modify(|c| {
            *c += 1;
            v = *c;
        });
        v
    }

    /// A tile of job `id`'s first iteration, in an image of `extent`; later iterations'
    /// tiles are left to [`Previews::iteration`], which shows them averaged.
    pub fn tile(&self, id: i64, iteration: u32, extent: (u32, u32), tile: &Tile) {
        if iteration > 0 {
            return;
        }
        let version = self.bump();
        let mut map = lock(&self.map);
        let p = map.entry(id).or_insert_with(|| Preview {
            width: extent.0,
            height: extent.1,
            pixels: Arc::new(vec![Rgb::ZERO; extent.0 as usize * extent.1 as usize]),
            version,
        });
        let width = p.width;
        let pixels = Arc::make_mut(&mut p.pixels);
        let r = tile.rect;
        if r.x0 + r.width > width || (r.y0 + r.height) as usize * width as usize > pixels.len() {
            return;
        }
        for y in 0..r.height {
            for x in 0..r.width {
                let i = (y * r.width + x) as usize;
                let w = tile.weights[i];
                let s = tile.sums[i];
                let v = if w > 0.0 { Rgb::from(s) / w } else { Rgb::ZERO };
                let at = ((r.y0 + y) * width + r.x0 + x) as usize;
                pixels[at] = if v.is_finite() { v } else { Rgb::ZERO };
            }
        }
        p.version = version;
    }

    /// The image after a completed iteration.
    pub fn iteration(&self, id: i64, width: u32, height: u32, pixels: Arc<Vec<Rgb>>) {
        let version = self.bump();
        lock(&self.map).insert(
            id,
            Preview {
                width,
                height,
                pixels,
                version,
            },
        );
    }

    /// A job ended: its image is its output file now.
    pub fn remove(&self, id: i64) {
        if lock(&self.map).remove(&id).is_some() {
            self.bump();
        }
    }

    /// Every job with a preview, and its version.
    pub fn versions(&self) -> Vec<(i64, u64)> {
        lock(&self.map)
            .iter()
            .map(|(id, p)| (*id, p.version))
            .collect()
    }

    pub fn version(&self, id: i64) -> Option<u64> {
        lock(&self.map).get(&id).map(|p| p.version)
    }

    /// The preview as PNG (at most [`MAX_SIDE`] on a side), with its version.
    pub fn png(&self, id: i64) -> Option<Result<(u64, Vec<u8>), String>> {
        let (w, h, pixels, v) = {
            let map = lock(&self.map);
            let p = map.get(&id)?;
            (p.width, p.height, p.pixels.clone(), p.version)
        };
        let (w, h, small) = shrink(w, h, &pixels);
        Some(image_io::encode_png(w, h, &small, 0.0).map(|b| (v, b)))
    }

    pub fn subscribe(&self) -> tokio::sync::watch::Receiver<u64> {
        self.changes.subscribe()
    }
}

/// The image box-filtered by the smallest integer factor that brings it within [`MAX_SIDE`].
fn shrink(w: u32, h: u32, pixels: &[Rgb]) -> (u32, u32, Vec<Rgb>) {
    let f = w.max(h).div_ceil(MAX_SIDE).max(1);
    if f == 1 {
        return (w, h, pixels.to_vec());
    }
    let (sw, sh) = (w.div_ceil(f), h.div_ceil(f));
    let mut out = Vec::with_capacity((sw * sh) as usize);
    for sy in 0..sh {
        for sx in 0..sw {
            let (mut sum, mut n) = (Rgb::ZERO, 0.0);
            for y in sy * f..((sy + 1) * f).min(h) {
                for x in sx * f..((sx + 1) * f).min(w) {
                    sum += pixels[(y * w + x) as usize];
                    n += 1.0;
                }
            }
            out.push(sum / n);
        }
    }
    (sw, sh, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_large_preview_is_the_box_filtered_mean() {
        // 2050 wide: factor 3 (2050/3 → 684 wide), the last column of blocks partial.
        let (w, h) = (2050u32, 4u32);
        let px: Vec<Rgb> = (0..w * h).map(|i| Rgb::splat((i % w) as f32)).collect();
        let (sw, sh, small) = shrink(w, h, &px);
        assert_eq!((sw, sh), (684, 2));
        assert_eq!(small[0], Rgb::splat(1.0)); // columns 0, 1, 2
        assert_eq!(small[683], Rgb::splat(2049.0)); // column 2049 alone
        let (w2, h2, same) = shrink(16, 16, &px[..256]);
        assert_eq!((w2, h2), (16, 16));
        assert_eq!(same, px[..256]);
    }
}
