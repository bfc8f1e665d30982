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
//!
//! A spot with an image (Mitsuba's `spot` with a `texture`) is the same pinhole with
//! tan_x = tan_y = tan(cutoff) and I(ω) = s E(uv) f(θ), f its falloff (`Profile::Spot`): it
//! samples directions alike, rejecting those outside the cone (the density is then divided by
//! the accepted share P, and I / pdf varies with f cos³θ); Φ = ∫ I cos³θ dA over the plane
//! and P = ∫ p_uv [inside] duv are integrated once, by the midpoint rule on a 1024² grid.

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
    profile: Profile,
    /// Φ of a `Profile::Spot` (integrated when it is set).
    spot_phi: Rgb,
    /// The share of sampled directions inside a spot's cone (1 for a projector).
    accept: f32,
}

/// How the radiant intensity follows the image.
#[derive(Clone, Copy, Debug)]
pub enum Profile {
    /// π s E(uv) / cos³θ.
    Projector,
    /// s E(uv) f(cos θ), f the spot's falloff.
    Spot {
        cos_total: f32,
        cos_falloff_start: f32,
        falloff: crate::scene::format::SpotFalloff,
    },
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
            profile: Profile::Projector,
            spot_phi: Rgb::ZERO,
            accept: 1.0,
        }
    }

    /// The pinhole as a spot with `profile` (after its image is set): Φ integrated here.
    pub fn with_profile(mut self, profile: Profile) -> Projector {
        self.profile = profile;
        if matches!(profile, Profile::Spot { .. }) {
            const N: usize = 1024;
            let (dx, dy) = (2.0 * self.tan_x / N as f32, 2.0 * self.tan_y / N as f32);
            let (mut sum, mut inside) = (glam::DVec3::ZERO, 0.0f64);
            for j in 0..N {
                for i in 0..N {
                    let x = -self.tan_x + (i as f32 + 0.5) * dx;
                    let y = -self.tan_y + (j as f32 + 0.5) * dy;
                    let w = self.frame.to_world(Vec3::new(x, y, 1.0).normalize());
                    let cos = 1.0 / (1.0 + x * x + y * y).sqrt();
                    sum += (self.intensity(w) * (cos * cos * cos)).as_dvec3();
                    if self.in_cone(cos) {
                        let uv =
                            Vec2::new((i as f32 + 0.5) / N as f32, (j as f32 + 0.5) / N as f32);
                        inside += self.pdf_uv(uv) as f64;
                    }
                }
            }
            self.spot_phi = (sum * (dx * dy) as f64).as_vec3();
            self.accept = (inside / (N * N) as f64) as f32;
        }
        self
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
        match self.profile {
            Profile::Projector => self.scale * self.mean * (PI * self.area()),
            Profile::Spot { .. } => self.spot_phi,
        }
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

    /// Radiant intensity toward world direction `w`: π s E(uv) / cos³θ (a spot's s E f).
    pub fn intensity(&self, w: Vec3) -> Rgb {
        let Some((uv, cos)) = self.uv(w) else {
            return Rgb::ZERO;
        };
        let e = self.scale * self.texel(uv);
        match self.profile {
            Profile::Projector => e * (PI / (cos * cos * cos)),
            Profile::Spot {
                cos_total,
                cos_falloff_start,
                falloff,
            } => e * super::spot_falloff(falloff, cos_total, cos_falloff_start, cos),
        }
    }

    /// Whether a direction at cos θ from the axis may be emitted (a spot's cone).
    fn in_cone(&self, cos: f32) -> bool {
        match self.profile {
            Profile::Projector => true,
            Profile::Spot { cos_total, .. } => cos > cos_total,
        }
    }

    /// Solid-angle density of `sample_dir` choosing `w`.
    pub fn pdf_dir(&self, w: Vec3) -> f32 {
        match self.uv(w) {
            Some((uv, cos)) if self.in_cone(cos) && self.accept > 0.0 => {
                self.pdf_uv(uv) / (self.area() * cos * cos * cos * self.accept)
            }
            _ => 0.0,
        }
    }

    /// An emitted direction, its photon weight I / pdf and its solid-angle density; a spot
    /// draws again (from `rng`) while outside its cone.
    pub fn sample_dir(&self, u: Vec2, rng: &mut crate::rng::Rng) -> Option<(Vec3, Rgb, f32)> {
        let mut u = u;
        for _ in 0..64 {
            match self.sample_plane(u) {
                Some(w) if self.in_cone(self.frame.to_local(w).z) => {
                    // Densities as `pdf_dir` finds them, so MIS sees one density per direction.
                    let pdf = self.pdf_dir(w);
                    let i = self.intensity(w);
                    return (pdf > 0.0 && i != Rgb::ZERO).then(|| (w, i / pdf, pdf));
                }
                Some(_) => u = rng.vec2(),
                None => return None,
            }
        }
        None
    }

    /// A direction through the image plane, picked by the texels' weights.
    fn sample_plane(&self, u: Vec2) -> Option<Vec3> {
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
        Some(self.frame.to_world(local.normalize()))
    }

    /// The frustum's solid angle, 4 asin(sin α sin β) with α, β its half-angles.
    pub fn solid_angle(&self) -> f32 {
        4.0 * (self.tan_x.atan().sin() * self.tan_y.atan().sin()).asin()
    }
}
