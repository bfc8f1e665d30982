//! Image textures: a colour per surface point from the point's (u, v), bilinear over the
//! image's texels, repeating outside [0, 1]².
//!
//! Convention (OBJ's, glTF's is its mirror): (0, 0) is the image's bottom-left corner and
//! v grows upward, so texel row 0 (the top row of the file) is at v = 1. Texel centres sit at
//! ((i + ½) / W, 1 − (j + ½) / H). Images are decoded to linear RGB when loaded
//! (`image_io::decode_linear`: sRGB PNG/JPEG decoded, EXR/HDR as stored).

use crate::scene::format::{TexFilter, TexWrap};
use crate::Rgb;
use glam::Vec2;

#[derive(Clone, Debug)]
pub struct Texture {
    width: usize,
    height: usize,
    texels: Vec<Rgb>,
    filter: TexFilter,
    wrap: TexWrap,
}

impl Texture {
    /// A `width × height` texture, row 0 at the top, bilinear and repeating. Callers check
    /// the size is at least 1 × 1.
    pub fn new(width: usize, height: usize, texels: Vec<Rgb>) -> Texture {
        assert_eq!(texels.len(), width * height);
        Texture {
            width,
            height,
            texels,
            filter: TexFilter::Bilinear,
            wrap: TexWrap::Repeat,
        }
    }

    /// The same texels looked up with another filter and wrap mode (Mitsuba's bitmap
    /// `filter_type` and `wrap_mode`).
    pub fn with_sampling(mut self, filter: TexFilter, wrap: TexWrap) -> Texture {
        self.filter = filter;
        self.wrap = wrap;
        self
    }

    /// Mitsuba's checkerboard as a 2 × 2 nearest-neighbour texture: `c0` where u mod 1 and
    /// v mod 1 are both below ½ or both above, `c1` elsewhere.
    pub fn checkerboard(c0: Rgb, c1: Rgb) -> Texture {
        // Row 0 is v ∈ (½, 1): (u < ½, v > ½) is c1, (u > ½, v > ½) is c0.
        Texture::new(2, 2, vec![c1, c0, c0, c1]).with_sampling(TexFilter::Nearest, TexWrap::Repeat)
    }

    fn wrap_index(&self, i: i64, n: usize) -> usize {
        let n = n as i64;
        (match self.wrap {
            TexWrap::Repeat => i.rem_euclid(n),
            TexWrap::Clamp => i.clamp(0, n - 1),
            TexWrap::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m < n {
                    m
                } else {
                    2 * n - 1 - m
                }
            }
        }) as usize
    }

    fn texel(&self, i: i64, j: i64) -> Rgb {
        let i = self.wrap_index(i, self.width);
        let j = self.wrap_index(j, self.height);
        self.texels[j * self.width + i]
    }

    /// The lookup at `uv`: bilinear between texel centres, or the texel `uv` falls in.
    pub fn lookup(&self, uv: Vec2) -> Rgb {
        if !uv.is_finite() {
            return self.texels[0];
        }
        let x = uv.x * self.width as f32;
        let y = (1.0 - uv.y) * self.height as f32;
        match self.filter {
            TexFilter::Bilinear => bilinear(x - 0.5, y - 0.5, |i, j| self.texel(i, j)),
            TexFilter::Nearest => self.texel(x.floor() as i64, y.floor() as i64),
        }
    }

    /// ∂/∂u and ∂/∂v of the first component of `lookup`: the bilinear patch's slope
    /// (Mitsuba's `eval_1_grad`), zero for nearest-neighbour lookups (piecewise constant).
    pub fn gradient(&self, uv: Vec2) -> Vec2 {
        if !uv.is_finite() || self.filter == TexFilter::Nearest {
            return Vec2::ZERO;
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let (x, y) = (uv.x * w - 0.5, (1.0 - uv.y) * h - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (i, j) = (x0 as i64, y0 as i64);
        let t = |a, b| self.texel(i + a, j + b).x;
        let d_dx = (1.0 - fy) * (t(1, 0) - t(0, 0)) + fy * (t(1, 1) - t(0, 1));
        let d_dy = (1.0 - fx) * (t(0, 1) - t(0, 0)) + fx * (t(1, 1) - t(1, 0));
        // x = u W − ½ and y = (1 − v) H − ½.
        Vec2::new(d_dx * w, -d_dy * h)
    }

    /// The largest component of any texel (a bound on every lookup).
    pub fn max(&self) -> f32 {
        self.texels
            .iter()
            .map(|t| t.max_element())
            .fold(0.0, f32::max)
    }
}

/// How a material or a light reads a texture: which of the scene's images, after which
/// affine map of the texture coordinates (`TextureRef::transform`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexSlot {
    pub texture: u32,
    pub transform: Option<[[f32; 3]; 2]>,
}

impl TexSlot {
    pub fn uv(&self, uv: Vec2) -> Vec2 {
        transform_uv(self.transform, uv)
    }
    pub fn lookup(&self, textures: &[Texture], uv: Vec2) -> Rgb {
        textures[self.texture as usize].lookup(self.uv(uv))
    }
    /// `Texture::gradient` with respect to the surface's (u, v): through the affine map's
    /// transpose.
    pub fn gradient(&self, textures: &[Texture], uv: Vec2) -> Vec2 {
        let g = textures[self.texture as usize].gradient(self.uv(uv));
        match self.transform {
            None => g,
            Some([a, b]) => Vec2::new(a[0] * g.x + b[0] * g.y, a[1] * g.x + b[1] * g.y),
        }
    }
}

/// Texture coordinates after an optional affine map (`TextureRef::transform`'s two rows).
pub fn transform_uv(transform: Option<[[f32; 3]; 2]>, uv: Vec2) -> Vec2 {
    match transform {
        None => uv,
        Some([a, b]) => Vec2::new(
            a[0] * uv.x + a[1] * uv.y + a[2],
            b[0] * uv.x + b[1] * uv.y + b[2],
        ),
    }
}

/// Bilinear interpolation at continuous texel coordinates (x, y) between the texels
/// `texel(i, j)` at integer positions (the caller's function wraps or clamps).
pub(crate) fn bilinear(x: f32, y: f32, texel: impl Fn(i64, i64) -> Rgb) -> Rgb {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (i, j) = (x0 as i64, y0 as i64);
    let top = texel(i, j) * (1.0 - fx) + texel(i + 1, j) * fx;
    let bottom = texel(i, j + 1) * (1.0 - fx) + texel(i + 1, j + 1) * fx;
    top * (1.0 - fy) + bottom * fy
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Texture {
        // 2 × 2: top row red, green; bottom row blue, white.
        Texture::new(
            2,
            2,
            vec![
                Rgb::new(1.0, 0.0, 0.0),
                Rgb::new(0.0, 1.0, 0.0),
                Rgb::new(0.0, 0.0, 1.0),
                Rgb::ONE,
            ],
        )
    }

    #[test]
    fn texel_centres_read_their_texels_and_v_grows_upward() {
        let t = checker();
        assert_eq!(t.lookup(Vec2::new(0.25, 0.75)), Rgb::new(1.0, 0.0, 0.0));
        assert_eq!(t.lookup(Vec2::new(0.75, 0.75)), Rgb::new(0.0, 1.0, 0.0));
        assert_eq!(t.lookup(Vec2::new(0.25, 0.25)), Rgb::new(0.0, 0.0, 1.0));
        assert_eq!(t.lookup(Vec2::new(0.75, 0.25)), Rgb::ONE);
        // Repeats: one period over, the same value.
        assert_eq!(t.lookup(Vec2::new(1.25, -0.25)), Rgb::new(1.0, 0.0, 0.0));
        assert_eq!(t.lookup(Vec2::new(1.75, 1.25)), Rgb::ONE);
    }

    /// Mitsuba's checkerboard: colour0 where (u mod 1 > ½) == (v mod 1 > ½).
    #[test]
    fn the_checkerboard_follows_mitsubas_rule_and_wrap_modes_fold() {
        let (c0, c1) = (Rgb::new(0.4, 0.4, 0.4), Rgb::new(0.2, 0.2, 0.2));
        let t = Texture::checkerboard(c0, c1);
        for k in 0..2000 {
            let uv = Vec2::new(
                (k as f32 * 0.6180339).fract() * 6.0 - 3.0,
                (k as f32 * 0.381966).fract() * 6.0 - 3.0,
            );
            let f = uv - uv.floor();
            let near = |x: f32| (x - 0.5).abs() < 1e-4 || !(1e-4..=1.0 - 1e-4).contains(&x);
            if near(f.x) || near(f.y) {
                continue;
            }
            let want = if (f.x > 0.5) == (f.y > 0.5) { c0 } else { c1 };
            assert_eq!(t.lookup(uv), want, "{uv}");
        }
        let row = |wrap| {
            Texture::new(4, 1, (0..4).map(|i| Rgb::splat(i as f32)).collect())
                .with_sampling(TexFilter::Nearest, wrap)
        };
        let at = |t: &Texture, u: f32| t.lookup(Vec2::new(u, 0.5)).x;
        assert_eq!(at(&row(TexWrap::Repeat), 1.1), 0.0);
        assert_eq!(at(&row(TexWrap::Clamp), 1.1), 3.0);
        assert_eq!(at(&row(TexWrap::Clamp), -0.6), 0.0);
        assert_eq!(at(&row(TexWrap::Mirror), 1.1), 3.0);
        assert_eq!(at(&row(TexWrap::Mirror), -0.1), 0.0);
        assert_eq!(at(&row(TexWrap::Mirror), -0.3), 1.0);
    }

    #[test]
    fn between_centres_it_interpolates_and_stays_within_the_texels() {
        let t = checker();
        let mid = t.lookup(Vec2::new(0.5, 0.75));
        assert!((mid - Rgb::new(0.5, 0.5, 0.0)).abs().max_element() < 1e-6);
        for k in 0..1000 {
            let uv = Vec2::new(
                (k as f32 * 0.618).fract() * 3.0 - 1.0,
                (k as f32 * 0.377).fract(),
            );
            let c = t.lookup(uv);
            assert!(c.min_element() >= 0.0 && c.max_element() <= t.max() + 1e-6);
        }
        assert_eq!(t.lookup(Vec2::NAN), Rgb::new(1.0, 0.0, 0.0));
    }
}
