//! A projector (Mitsuba 3's `projector`): a pinhole that projects an image. Its image plane
//! lies at distance 1 along the axis, spanning x ∈ [−tan_x, tan_x] and y ∈ [−tan_y, tan_y]
//! (area A = 4 tan_x tan_y); the plane point of direction ω is (x, y, 1) = ω / cos θ, and
//! the texel there is E(uv). Mitsuba's `sample_direction` returns π s E / (z² cos θ) with
//! z = d cos θ, so the radiant intensity is
//!
//!   I(ω) = π s E(uv) / cos³θ,
//!
//! and since dω = cos³θ dA on the plane, Φ = ∫ I dω = π s A mean(E) (the bilinear texture's
//! mean over [0, 1]² is its texels' mean). Emission picks a texel by the largest luminance
//! in its 3 × 3 neighbourhood (nonzero wherever bilinear filtering is), uniform inside, so
//! the direction density is p_uv / (A cos³θ) and a photon's flux π s E A / p_uv carries no
//! cosine.

use crate::math::{luminance, Distribution1D, Frame};
use crate::texture::Texture;
use crate::Rgb;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Debug)]
pub struct Projector {
    pub p: Vec3,
    /// z along the axis, x toward the image's right (+u), y toward its top (−v in
    /// Mitsuba's image coordinates, whose v runs down).
    pub frame: Frame,
    pub tan_x: f32,
    pub tan_y: f32,
    pub scale: Rgb,
    /// The image (photonfarm's texture convention: v = 0 at the bottom row); None: E = 1.
    pub image: Option<Texture>,
    /// Rows (top first) by weight, and within each row its columns.
    rows: Distribution1D,
    columns: Vec<Distribution1D>,
    size: (usize, usize),
    mean: Rgb,
}

impl Projector {
    pub fn new(p: Vec3, frame: Frame, (tan_x, tan_y): (f32, f32), scale: Rgb) -> Projector {
        Projector {
            p,
            frame,
            tan_x,
            tan_y,
            scale,
            image: None,
            rows: Distribution1D::new(&[1.0]),
            columns: vec![Distribution1D::new(&[1.0])],
            size: (1, 1),
            mean: Rgb::ONE,
        }
    }

    /// With an image of `width × height` linear texels, row 0 at the top.
    pub fn with_image(mut self, width: usize, height: usize, texels: Vec<Rgb>) -> Projector {
        let lum: Vec<f32> = texels.iter().map(|&t| luminance(t)).collect();
        let mut weights = vec![0.0f32; width * height];
        for j in 0..height {
            for i in 0..width {
                let mut m = 0.0f32;
                for jj in j.saturating_sub(1)..(j + 2).min(height) {
                    for ii in i.saturating_sub(1)..(i + 2).min(width) {
                        m = m.max(lum[jj * width + ii]);
                    }
                }
                weights[j * width + i] = m;
            }
        }
        self.columns = weights.chunks(width).map(Distribution1D::new).collect();
        let row_weights: Vec<f32> = self.columns.iter().map(|c| c.total() as f32).collect();
        self.rows = Distribution1D::new(&row_weights);
        self.mean = texels.iter().copied().sum::<Rgb>() / texels.len() as f32;
        self.size = (width, height);
        self.image = Some(Texture::new(width, height, texels));
        self
    }

    fn area(&self) -> f32 {
        4.0 * self.tan_x * self.tan_y
    }

    pub fn phi(&self) -> Rgb {
        self.scale * self.mean * (PI * self.area())
    }

    /// Mitsuba's image coordinates (v down) of world direction `w` leaving the pinhole, and
    /// cos θ; None outside the frustum.
    fn uv(&self, w: Vec3) -> Option<(Vec2, f32)> {
        let l = self.frame.to_local(w);
        if l.z <= 0.0 {
            return None;
        }
        let (x, y) = (l.x / l.z, l.y / l.z);
        let uv = Vec2::new(0.5 + 0.5 * x / self.tan_x, 0.5 - 0.5 * y / self.tan_y);
        let inside = (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y);
        inside.then(|| (uv, l.z / l.length()))
    }

    fn texel(&self, uv: Vec2) -> Rgb {
        match &self.image {
            Some(t) => t.lookup(Vec2::new(uv.x, 1.0 - uv.y)),
            None => Rgb::ONE,
        }
    }

    /// Density of the emitted texel position over [0, 1]².
    fn pdf_uv(&self, uv: Vec2) -> f32 {
        let (w, h) = self.size;
        let i = ((uv.x * w as f32) as usize).min(w - 1);
        let j = ((uv.y * h as f32) as usize).min(h - 1);
        self.rows.pmf(j) * self.columns[j].pmf(i) * (w * h) as f32
    }

    /// Radiant intensity toward world direction `w`: π s E(uv) / cos³θ.
    pub fn intensity(&self, w: Vec3) -> Rgb {
        match self.uv(w) {
            Some((uv, cos)) => self.scale * self.texel(uv) * (PI / (cos * cos * cos)),
            None => Rgb::ZERO,
        }
    }

    /// Solid-angle density of `sample_dir` choosing `w`.
    pub fn pdf_dir(&self, w: Vec3) -> f32 {
        match self.uv(w) {
            Some((uv, cos)) => self.pdf_uv(uv) / (self.area() * cos * cos * cos),
            None => 0.0,
        }
    }

    /// An emitted direction, its photon weight I / pdf and its solid-angle density.
    pub fn sample_dir(&self, u: Vec2) -> Option<(Vec3, Rgb, f32)> {
        let (j, _, u_row) = self.rows.sample(u.y)?;
        let (i, _, u_col) = self.columns[j].sample(u.x)?;
        let (width, height) = self.size;
        let uv = Vec2::new(
            (i as f32 + u_col) / width as f32,
            (j as f32 + u_row) / height as f32,
        );
        let local = Vec3::new(
            (2.0 * uv.x - 1.0) * self.tan_x,
            (1.0 - 2.0 * uv.y) * self.tan_y,
            1.0,
        );
        let w = self.frame.to_world(local.normalize());
        // Densities as `pdf_dir` finds them, so MIS sees one density per direction.
        let pdf = self.pdf_dir(w);
        let i = self.intensity(w);
        (pdf > 0.0 && i != Rgb::ZERO).then(|| (w, i / pdf, pdf))
    }

    /// The frustum's solid angle, 4 asin(sin α sin β) with α, β its half-angles.
    pub fn solid_angle(&self) -> f32 {
        4.0 * (self.tan_x.atan().sin() * self.tan_y.atan().sin()).asin()
    }
}
