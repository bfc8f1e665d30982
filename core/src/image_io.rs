//! Image files: linear float OpenEXR (via `exr`) and a tone-mapped sRGB PNG preview.

use crate::Rgb;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> ImageError {
    ImageError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The output formats, chosen by a file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// Linear 32-bit float OpenEXR.
    Exr,
    /// Tone-mapped 8-bit sRGB preview.
    Png,
}

impl ImageFormat {
    /// `.exr` or `.png` (any case); anything else is refused, so that no file gets bytes of
    /// another format than its name says.
    pub fn from_path(path: &Path) -> Result<ImageFormat, ImageError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("exr") => Ok(ImageFormat::Exr),
            Some("png") => Ok(ImageFormat::Png),
            _ => Err(io_err(
                path,
                "unknown image format: the file name must end in .exr or .png",
            )),
        }
    }
}

/// Writes an image in the format its extension names (PNG with `exposure` in stops).
pub fn write_image(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Rgb],
    exposure: f32,
) -> Result<(), ImageError> {
    match ImageFormat::from_path(path)? {
        ImageFormat::Exr => write_exr(path, width, height, pixels),
        ImageFormat::Png => write_png(path, width, height, pixels, exposure),
    }
}

/// Writes linear RGB as 32-bit float EXR (RLE, 64² tiles); row 0 is the top of the image.
/// Tiles are written in increasing order: the exr crate's default order is whichever
/// parallel compression finishes first, so equal images would give unequal files.
pub fn write_exr(path: &Path, width: u32, height: u32, pixels: &[Rgb]) -> Result<(), ImageError> {
    use exr::prelude::*;
    assert_eq!(pixels.len(), width as usize * height as usize);
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p = pixels[y * width as usize + x];
        (p.x, p.y, p.z)
    });
    let encoding = Encoding {
        line_order: LineOrder::Increasing,
        ..Encoding::FAST_LOSSLESS
    };
    Image::from_encoded_channels((width as usize, height as usize), encoding, channels)
        .write()
        .to_file(path)
        .map_err(|e| io_err(path, e))
}

/// Reads the first RGB(A) layer of an EXR as linear RGB.
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<Rgb>), ImageError> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| {
            (
                res.width(),
                res.height(),
                vec![Rgb::ZERO; res.width() * res.height()],
            )
        },
        |(w, _, px): &mut (usize, usize, Vec<Rgb>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = Rgb::new(r, g, b);
        },
    )
    .map_err(|e| io_err(path, e))?;
    let (w, h, px) = img.layer_data.channel_data.pixels;
    Ok((w as u32, h as u32, px))
}

/// Decodes an image file's bytes to linear RGB, row 0 at the top: OpenEXR and Radiance HDR
/// as stored (linear), PNG and JPEG as sRGB-encoded (decoded to linear). Alpha is dropped.
pub fn decode_linear(bytes: &[u8]) -> Result<(u32, u32, Vec<Rgb>), String> {
    decode(bytes, true).map(|(w, h, px, _)| (w, h, px))
}

/// Width, height, colour and alpha of an image: with `srgb`, PNG/JPEG colour is decoded from
/// sRGB (a colour texture); without, it is the stored value scaled to [0, 1] (data: normal
/// and metallic-roughness maps). Alpha is never sRGB-encoded; it is 1 where the file has none.
pub fn decode(bytes: &[u8], srgb: bool) -> Result<(u32, u32, Vec<Rgb>, Vec<f32>), String> {
    if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        use exr::prelude::{ReadChannels, ReadLayers};
        let img = exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .rgba_channels(
                |res, _| {
                    (
                        res.width(),
                        res.height(),
                        vec![(Rgb::ZERO, 1.0); res.width() * res.height()],
                    )
                },
                |(w, _, px): &mut (usize, usize, Vec<(Rgb, f32)>),
                 pos,
                 (r, g, b, a): (f32, f32, f32, f32)| {
                    px[pos.y() * *w + pos.x()] = (Rgb::new(r, g, b), a);
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(bytes))
            .map_err(|e| format!("not a readable OpenEXR image: {e}"))?;
        let (w, h, px) = img.layer_data.channel_data.pixels;
        let (rgb, alpha) = px.into_iter().unzip();
        return Ok((w as u32, h as u32, rgb, alpha));
    }
    let format = image::guess_format(bytes).map_err(|_| {
        "not an image this build reads (OpenEXR, Radiance HDR, PNG or JPEG)".to_string()
    })?;
    let linear = match format {
        image::ImageFormat::Hdr => true,
        image::ImageFormat::Png | image::ImageFormat::Jpeg => false,
        other => {
            return Err(format!(
                "{other:?} images are not read (OpenEXR, Radiance HDR, PNG or JPEG)"
            ))
        }
    };
    let img = image::load_from_memory_with_format(bytes, format)
        .map_err(|e| format!("cannot decode the {format:?} image: {e}"))?
        .to_rgba32f();
    let (w, h) = img.dimensions();
    let (px, alpha) = img
        .pixels()
        .map(|p| {
            let [r, g, b, a] = p.0;
            let c = Rgb::new(r, g, b);
            let c = if linear || !srgb {
                c
            } else {
                Rgb::new(srgb_decode(c.x), srgb_decode(c.y), srgb_decode(c.z))
            };
            (c, a)
        })
        .unzip();
    Ok((w, h, px, alpha))
}

/// The sRGB transfer function's inverse, for values in [0, 1].
pub fn srgb_decode(s: f32) -> f32 {
    if s <= 0.040_45 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

fn srgb_encode(v: f32) -> u8 {
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Writes an 8-bit sRGB PNG after scaling by 2^exposure and clamping.
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Rgb],
    exposure: f32,
) -> Result<(), ImageError> {
    let bytes = srgb8(pixels, exposure);
    image::save_buffer(path, &bytes, width, height, image::ColorType::Rgb8)
        .map_err(|e| io_err(path, e))
}

fn srgb8(pixels: &[Rgb], exposure: f32) -> Vec<u8> {
    let scale = 2f32.powf(exposure);
    pixels
        .iter()
        .flat_map(|p| {
            let q = *p * scale;
            [srgb_encode(q.x), srgb_encode(q.y), srgb_encode(q.z)]
        })
        .collect()
}

/// The PNG preview's bytes, as [`write_png`] would write them.
pub fn encode_png(
    width: u32,
    height: u32,
    pixels: &[Rgb],
    exposure: f32,
) -> Result<Vec<u8>, String> {
    let mut out = std::io::Cursor::new(Vec::new());
    image::write_buffer_with_format(
        &mut out,
        &srgb8(pixels, exposure),
        width,
        height,
        image::ColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// Root-mean-square difference over all pixels and channels.
pub fn rmse(a: &[Rgb], b: &[Rgb]) -> f64 {
    assert_eq!(a.len(), b.len());
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).as_dvec3().length_squared())
        .sum();
    (s / (3 * a.len()) as f64).sqrt()
}

/// Mean of all pixels.
pub fn mean(a: &[Rgb]) -> glam::DVec3 {
    a.iter().map(|p| p.as_dvec3()).sum::<glam::DVec3>() / a.len().max(1) as f64
}

/// Error of an image against a reference.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ErrorFigures {
    pub rmse: f64,
    /// Mean over pixels and channels of (a − b)² / (b² + 0.01).
    pub rel_mse: f64,
    /// Mean of (a − b) per channel.
    pub bias: [f64; 3],
    pub mean: [f64; 3],
    pub ref_mean: [f64; 3],
}

impl ErrorFigures {
    pub fn new(a: &[Rgb], reference: &[Rgb]) -> Self {
        assert_eq!(a.len(), reference.len());
        let n = a.len().max(1) as f64;
        let mut rel = 0.0;
        for (x, y) in a.iter().zip(reference) {
            let (x, y) = (x.as_dvec3(), y.as_dvec3());
            let d = x - y;
            rel += (d * d / (y * y + glam::DVec3::splat(0.01))).element_sum();
        }
        let m = mean(a);
        let r = mean(reference);
        ErrorFigures {
            rmse: rmse(a, reference),
            rel_mse: rel / (3.0 * n),
            bias: (m - r).to_array(),
            mean: m.to_array(),
            ref_mean: r.to_array(),
        }
    }
}

/// RMSE after clamping both images to [0, 1] per channel: display-referred error,
/// not dominated by the sampling noise of emitter edges.
pub fn rmse_clamped(a: &[Rgb], b: &[Rgb]) -> f64 {
    let c = |v: &[Rgb]| {
        v.iter()
            .map(|p| p.clamp(Rgb::ZERO, Rgb::ONE))
            .collect::<Vec<_>>()
    };
    rmse(&c(a), &c(b))
}

/// RMSE of the means of `block`×`block` pixel blocks of both images clamped to [0, 1]
/// (`width` pixels per row; partial edge blocks average what they hold): the part of the
/// error that pixel noise does not explain, where a consistent estimator's bias shows.
pub fn block_rmse_clamped(a: &[Rgb], b: &[Rgb], width: usize, block: usize) -> f64 {
    let means = |v: &[Rgb]| {
        let height = v.len() / width.max(1);
        let (nx, ny) = (width.div_ceil(block), height.div_ceil(block));
        let mut sums = vec![(glam::DVec3::ZERO, 0.0f64); nx * ny];
        for (i, p) in v.iter().enumerate() {
            let (x, y) = (i % width, i / width);
            let s = &mut sums[(y / block) * nx + x / block];
            s.0 += p.clamp(Rgb::ZERO, Rgb::ONE).as_dvec3();
            s.1 += 1.0;
        }
        sums.into_iter()
            .map(|(s, n)| (s / n.max(1.0)).as_vec3())
            .collect::<Vec<_>>()
    };
    rmse(&means(a), &means(b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_files_are_byte_identical_for_identical_pixels() {
        // 9 × 5 tiles of 64² (edge tiles partial), enough for parallel compression to finish
        // them out of order.
        let (w, h) = (520u32, 300u32);
        let mut rng = crate::rng::Rng::new(7, crate::rng::Domain::Test, 0, 0);
        let pixels: Vec<Rgb> = (0..w * h)
            .map(|_| Rgb::new(rng.f32(), rng.f32() * 4.0, rng.f32() * 0.01))
            .collect();
        let dir = std::env::temp_dir().join(format!("pf-exr-bytes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut files = Vec::new();
        for i in 0..4 {
            let path = dir.join(format!("{i}.exr"));
            write_exr(&path, w, h, &pixels).unwrap();
            files.push(std::fs::read(&path).unwrap());
        }
        assert!(files.iter().all(|f| *f == files[0]), "EXR bytes differ");
        let (rw, rh, back) = read_exr(&dir.join("0.exr")).unwrap();
        assert_eq!((rw, rh), (w, h));
        assert!(back == pixels, "pixels changed in the round trip");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn error_figures_of_a_known_perturbation() {
        let original: Vec<Rgb> = (0..100)
            .map(|i| Rgb::new(i as f32 / 100.0, 0.5, 2.0))
            .collect();
        // +0.1 on red everywhere, −0.2 on blue on every other pixel.
        let perturbed: Vec<Rgb> = original
            .iter()
            .enumerate()
            .map(|(i, p)| *p + Rgb::new(0.1, 0.0, if i % 2 == 0 { -0.2 } else { 0.0 }))
            .collect();
        let e = ErrorFigures::new(&perturbed, &original);
        assert!(
            (e.bias[0] - 0.1).abs() < 1e-6
                && e.bias[1].abs() < 1e-9
                && (e.bias[2] + 0.1).abs() < 1e-6
        );
        // MSE = (0.01 + 0 + 0.5·0.04) / 3 = 0.01
        assert!((e.rmse - 0.1).abs() < 1e-6, "{}", e.rmse);
        let rel_expect: f64 = original
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let r = p.as_dvec3();
                0.01 / (r.x * r.x + 0.01)
                    + if i % 2 == 0 {
                        0.04 / (r.z * r.z + 0.01)
                    } else {
                        0.0
                    }
            })
            .sum::<f64>()
            / 300.0;
        assert!(
            (e.rel_mse - rel_expect).abs() < 1e-6,
            "{} vs {rel_expect}",
            e.rel_mse
        );
        assert_eq!(ErrorFigures::new(&original, &original).rmse, 0.0);
    }
}
