//! Pixel reconstruction filters, separable, as Mitsuba 3's film applies them: a pixel's value
//! is ∫ f(x − c) L(x) dx / ∫ f(x − c) dx over the image (c its centre, f = fx · fy), which
//! Mitsuba estimates by splatting every sample onto the pixels within the filter's radius and
//! dividing by the weights' sum. The image's edge cuts the filter short, so an edge pixel
//! normalises over the part inside.
//!
//! photonfarm estimates the same integral per pixel by filter importance sampling, so that a
//! pixel stays a function of its own samples (tiles stay independent): the offset per axis
//! is drawn from a tabulated density p ≈ f/Z restricted to the image, with the weight
//! f(x) / (p(x) Z) (Z the filter's integral over that part), which is ≈ 1 and exact in
//! expectation. Light-traced contributions, which land at a raster point q, go to every pixel
//! c within the radius with weight f(q − c) / Z_c: the same pixel function, so camera and
//! light strategies estimate the same image.
//!
//! Mitsuba's Gaussian: f(x) = max(0, exp(−x² / 2σ²) − exp(−r² / 2σ²)), r = 4σ (σ = 0.5 by
//! default: Mitsuba's default film filter). Its tent: f(x) = max(0, 1 − |x| / r).

use glam::Vec2;
use std::sync::Arc;

/// Intervals of the tabulated density per filter.
const BINS: usize = 256;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FilterKind {
    Gaussian { stddev: f32 },
    Tent { radius: f32 },
}

impl FilterKind {
    pub fn radius(self) -> f32 {
        match self {
            FilterKind::Gaussian { stddev } => 4.0 * stddev,
            FilterKind::Tent { radius } => radius,
        }
    }

    /// f(x) of one axis.
    pub fn eval(self, x: f32) -> f32 {
        match self {
            FilterKind::Gaussian { stddev } => {
                let alpha = -1.0 / (2.0 * stddev * stddev);
                let r = self.radius();
                ((alpha * x * x).exp() - (alpha * r * r).exp()).max(0.0)
            }
            FilterKind::Tent { radius } => (1.0 - x.abs() / radius).max(0.0),
        }
    }
}

/// One axis of a separable filter: its piecewise-constant sampling density and the running
/// integral of f, both over [−r, r] in `BINS` intervals.
#[derive(Debug)]
pub struct Table {
    kind: FilterKind,
    radius: f32,
    /// cdf[k]: the density's mass below −r + k·h (cdf[0] = 0, cdf[BINS] = 1).
    cdf: Vec<f64>,
    /// integral[k]: ∫ f from −r to −r + k·h (Simpson per interval).
    integral: Vec<f64>,
}

impl Table {
    fn new(kind: FilterKind) -> Table {
        let radius = kind.radius();
        let h = 2.0 * radius as f64 / BINS as f64;
        let f = |x: f64| kind.eval(x as f32) as f64;
        let mut integral = vec![0.0; BINS + 1];
        for k in 0..BINS {
            let a = -radius as f64 + k as f64 * h;
            integral[k + 1] = integral[k] + h / 6.0 * (f(a) + 4.0 * f(a + h / 2.0) + f(a + h));
        }
        let total = integral[BINS];
        let cdf = integral.iter().map(|i| i / total).collect();
        Table {
            kind,
            radius,
            cdf,
            integral,
        }
    }

    /// Position of x in bins (continuous), clamped to the table.
    fn bin_position(&self, x: f32) -> f64 {
        ((x as f64 + self.radius as f64) / (2.0 * self.radius as f64) * BINS as f64)
            .clamp(0.0, BINS as f64)
    }

    /// A running table's value at x, linear within its interval.
    fn at(&self, table: &[f64], x: f32) -> f64 {
        let t = self.bin_position(x);
        let k = (t as usize).min(BINS - 1);
        table[k] + (table[k + 1] - table[k]) * (t - k as f64)
    }

    /// An offset in [lo, hi] ⊂ [−r, r] with its weight f / (p Z), Z = ∫_lo^hi f.
    fn sample(&self, u: f32, lo: f32, hi: f32) -> (f32, f32) {
        let (c0, c1) = (self.at(&self.cdf, lo), self.at(&self.cdf, hi));
        let z = self.at(&self.integral, hi) - self.at(&self.integral, lo);
        if c1 <= c0 || z <= 0.0 {
            return (0.0, 1.0);
        }
        let target = c0 + u as f64 * (c1 - c0);
        let k = self.cdf.partition_point(|&c| c <= target).clamp(1, BINS) - 1;
        let mass = self.cdf[k + 1] - self.cdf[k];
        let h = 2.0 * self.radius as f64 / BINS as f64;
        let frac = if mass > 0.0 {
            (target - self.cdf[k]) / mass
        } else {
            0.5
        };
        let x = (-self.radius as f64 + (k as f64 + frac) * h).clamp(lo as f64, hi as f64);
        // The restricted density: the bin's mass over its width, over the kept mass.
        let p = mass / h / (c1 - c0);
        let w = self.kind.eval(x as f32) as f64 / (p * z);
        (x as f32, w as f32)
    }

    /// The weights f(q − c) / Z_c of the pixels c along an axis of `n` pixels that a raster
    /// coordinate q reaches.
    fn weights(&self, q: f32, n: u32, mut each: impl FnMut(u32, f32)) {
        let lo = ((q - self.radius - 0.5).ceil().max(0.0)) as u32;
        let hi = ((q + self.radius - 0.5).floor()).min(n as f32 - 1.0);
        if hi < 0.0 {
            return;
        }
        for i in lo..=hi as u32 {
            let c = i as f32 + 0.5;
            let (a, b) = self.domain(c, n);
            let z = self.at(&self.integral, b) - self.at(&self.integral, a);
            let f = self.kind.eval(q - c);
            if f > 0.0 && z > 0.0 {
                each(i, (f as f64 / z) as f32);
            }
        }
    }

    /// The offsets around centre c that stay on an axis of n pixels.
    fn domain(&self, c: f32, n: u32) -> (f32, f32) {
        ((-c).max(-self.radius), (n as f32 - c).min(self.radius))
    }
}

/// A camera's pixel filter: the box (a pixel's own area, weight 1) or a separable filter.
#[derive(Clone, Debug, Default)]
pub enum PixelFilter {
    #[default]
    Box,
    /// One table for both axes.
    Separable(Arc<Table>),
}

impl PixelFilter {
    pub fn new(kind: Option<FilterKind>) -> PixelFilter {
        match kind {
            None => PixelFilter::Box,
            Some(k) => PixelFilter::Separable(Arc::new(Table::new(k))),
        }
    }

    pub fn kind(&self) -> Option<FilterKind> {
        match self {
            PixelFilter::Box => None,
            PixelFilter::Separable(t) => Some(t.kind),
        }
    }

    /// The sample position for pixel (x, y) of a `width × height` image from `u` ∈ [0, 1)²,
    /// as an offset from the pixel's corner (the box's `u` itself), and the sample's weight.
    pub fn sample(&self, x: u32, y: u32, width: u32, height: u32, u: Vec2) -> (Vec2, f32) {
        match self {
            PixelFilter::Box => (u, 1.0),
            PixelFilter::Separable(t) => {
                let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
                let (ax, bx) = t.domain(cx, width);
                let (ay, by) = t.domain(cy, height);
                let (dx, wx) = t.sample(u.x, ax, bx);
                let (dy, wy) = t.sample(u.y, ay, by);
                (Vec2::new(0.5 + dx, 0.5 + dy), wx * wy)
            }
        }
    }

    /// Calls `each(x, y, weight)` for every pixel a contribution at raster point `q` (inside
    /// the image) reaches; the box's is the pixel q lies in, with weight 1.
    pub fn splat(&self, q: Vec2, width: u32, height: u32, mut each: impl FnMut(u32, u32, f32)) {
        match self {
            PixelFilter::Box => {
                let (x, y) = (q.x as u32, q.y as u32);
                if x < width && y < height {
                    each(x, y, 1.0);
                }
            }
            PixelFilter::Separable(t) => {
                let mut xs = [(0u32, 0f32); 16];
                let mut nx = 0;
                t.weights(q.x, width, |i, w| {
                    if nx < xs.len() {
                        xs[nx] = (i, w);
                        nx += 1;
                    }
                });
                t.weights(q.y, height, |j, wy| {
                    for &(i, wx) in &xs[..nx] {
                        each(i, j, wx * wy);
                    }
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    const GAUSS: FilterKind = FilterKind::Gaussian { stddev: 0.5 };

    /// ∫ g(x) f(x − c) dx / ∫ f(x − c) dx over an axis of n pixels, by fine quadrature.
    fn filtered(kind: FilterKind, g: impl Fn(f32) -> f32, c: f32, n: u32) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        let steps = 200_000;
        for k in 0..steps {
            let x = (k as f64 + 0.5) / steps as f64 * n as f64;
            let f = kind.eval(x as f32 - c) as f64;
            num += f * g(x as f32) as f64;
            den += f;
        }
        num / den
    }

    /// Importance-sampled pixels match the filtered integral (interior and edge pixels), at
    /// 4σ of the estimate's own error.
    #[test]
    fn sampled_pixels_estimate_the_normalised_filter_integral() {
        let g = |x: f32| 1.0 + (1.3 * x).sin() + 0.1 * x * x;
        for kind in [GAUSS, FilterKind::Tent { radius: 1.5 }] {
            let filter = PixelFilter::new(Some(kind));
            for (x, n) in [(0u32, 8u32), (1, 8), (4, 8), (7, 8), (0, 1)] {
                let want = filtered(kind, g, x as f32 + 0.5, n);
                let m = 200_000;
                let (mut s, mut s2) = (0.0f64, 0.0f64);
                let mut rng = Rng::new(7, crate::rng::Domain::Test, x as u64, 0);
                for _ in 0..m {
                    let (off, w) = filter.sample(x, 0, n, 1, rng.vec2());
                    let px = x as f32 + off.x;
                    assert!((0.0..=n as f32).contains(&px), "{px} outside the image");
                    let v = w as f64 * g(px) as f64;
                    s += v;
                    s2 += v * v;
                }
                let mean = s / m as f64;
                let se = ((s2 / m as f64 - mean * mean) / m as f64).sqrt();
                assert!(
                    (mean - want).abs() < 4.0 * se + 1e-4,
                    "{kind:?} pixel {x}/{n}: {mean} vs {want} (se {se})"
                );
            }
        }
    }

    /// A splat reaches each pixel with f(q − c) / Z_c: summed over q on a fine grid it
    /// reproduces the same normalised integral as the pixel's own samples.
    #[test]
    fn splat_weights_are_the_pixel_filter() {
        let g = |x: f32| 0.5 + (0.9 * x).cos().abs();
        let filter = PixelFilter::new(Some(GAUSS));
        let n = 6;
        // The image is one pixel high: the y axis integrates to 1 over its own domain.
        let (steps, rows) = (6_000, 100);
        let mut acc = [0.0f64; 6];
        for k in 0..steps {
            let q = (k as f32 + 0.5) / steps as f32 * n as f32;
            for r in 0..rows {
                let qy = (r as f32 + 0.5) / rows as f32;
                filter.splat(Vec2::new(q, qy), n, 1, |i, j, w| {
                    assert_eq!(j, 0);
                    acc[i as usize] +=
                        w as f64 * g(q) as f64 * n as f64 / steps as f64 / rows as f64;
                });
            }
        }
        for (i, a) in acc.iter().enumerate() {
            let want = filtered(GAUSS, g, i as f32 + 0.5, n);
            assert!((a - want).abs() < 2e-3, "pixel {i}: {a} vs {want}");
        }
    }

    #[test]
    fn the_box_keeps_the_sample_and_its_pixel() {
        let b = PixelFilter::Box;
        assert_eq!(
            b.sample(3, 4, 8, 8, Vec2::new(0.25, 0.75)),
            (Vec2::new(0.25, 0.75), 1.0)
        );
        let mut hits = vec![];
        b.splat(Vec2::new(3.5, 2.25), 8, 8, |x, y, w| hits.push((x, y, w)));
        assert_eq!(hits, vec![(3, 2, 1.0)]);
    }
}
