//! The environment: radiance arriving from infinitely far away, constant or an
//! equirectangular (latitude-longitude) image, and its importance sampling.
//!
//! Mapping (Mitsuba 3's, so that imported scenes see the same sky): a world direction `w`
//! (toward the environment) is turned into the map's frame by `to_local`; there, +Y is up and
//! `u = atan2(x, −z) / 2π` (wrapped to [0, 1)), `v = acos(y) / π`, so row 0 is the zenith and
//! the image's centre column looks along +Z. Lookups are bilinear, as Mitsuba's: column i's
//! value sits at u = (i + ½) / W (wrapping), row j's at v = j / (H − 1), so the first row is
//! the zenith's value and the last the nadir's.
//!
//! Sampling: a piecewise-constant density over the texel grid, each cell weighted by the
//! largest luminance that the bilinear lookup can reach inside it (its 3 × 3 neighbourhood) times
//! sin θ at its centre, so every direction with radiance has density. A cell `(i, j)` of `W × H`
//! has density `p_uv = W H weight / Σ weight` in (u, v), and a direction's solid-angle density
//! is `p_uv / (2π² sin θ)` (dω = 2π² sin θ du dv).

use crate::math::{luminance, sample_uniform_sphere, Distribution1D};
use crate::Rgb;
use glam::{Mat3, Vec2, Vec3};
use std::f32::consts::PI;

#[derive(Clone, Debug)]
pub struct EnvMap {
    /// World → map frame (a rotation).
    to_local: Mat3,
    to_world: Mat3,
    image: Option<Image>,
    /// The radiance of a constant environment; the image's scale otherwise.
    scale: Rgb,
    /// ∫ Le dω, computed once (light selection and every emitted ray's power need it).
    integral: Rgb,
}

#[derive(Clone, Debug)]
struct Image {
    width: usize,
    height: usize,
    texels: Vec<Rgb>,
    /// Rows by their total weight; within row j, `columns[j]`.
    rows: Distribution1D,
    columns: Vec<Distribution1D>,
}

impl EnvMap {
    /// A constant environment of radiance `radiance`.
    pub fn constant(radiance: Rgb) -> EnvMap {
        EnvMap {
            to_local: Mat3::IDENTITY,
            to_world: Mat3::IDENTITY,
            image: None,
            scale: radiance,
            integral: radiance * (4.0 * PI),
        }
    }

    /// An equirectangular map of `width × height` linear texels (row 0 at the zenith), times
    /// `scale`, oriented by the rotation `to_world` (map frame → world). Callers check that
    /// texels are finite and non-negative and that the size is at least 1 × 1.
    pub fn image(
        width: usize,
        height: usize,
        texels: Vec<Rgb>,
        scale: Rgb,
        to_world: Mat3,
    ) -> EnvMap {
        assert_eq!(texels.len(), width * height);
        let lum: Vec<f32> = texels.iter().map(|&t| luminance(t * scale)).collect();
        let mut weights = vec![0.0f32; width * height];
        for j in 0..height {
            let sin_theta = ((j as f32 + 0.5) / height as f32 * PI).sin();
            for i in 0..width {
                let mut m = 0.0f32;
                for dj in [-1i64, 0, 1] {
                    let jj = (j as i64 + dj).clamp(0, height as i64 - 1) as usize;
                    for di in [-1i64, 0, 1] {
                        let ii = (i as i64 + di).rem_euclid(width as i64) as usize;
                        m = m.max(lum[jj * width + ii]);
                    }
                }
                weights[j * width + i] = m * sin_theta;
            }
        }
        let columns: Vec<Distribution1D> = weights.chunks(width).map(Distribution1D::new).collect();
        let row_weights: Vec<f32> = columns.iter().map(|c| c.total() as f32).collect();
        let image = Image {
            width,
            height,
            texels,
            rows: Distribution1D::new(&row_weights),
            columns,
        };
        EnvMap {
            to_local: to_world.transpose(),
            to_world,
            integral: image.integral() * scale,
            image: Some(image),
            scale,
        }
    }

    /// Radiance arriving from world direction `w` (unit, pointing toward the environment).
    pub fn le(&self, w: Vec3) -> Rgb {
        let Some(img) = &self.image else {
            return self.scale;
        };
        let uv = direction_to_uv(self.to_local * w);
        img.lookup(uv) * self.scale
    }

    /// A direction toward the environment by its radiance, and its solid-angle density.
    pub fn sample(&self, u: Vec2) -> Option<(Vec3, f32)> {
        let Some(img) = &self.image else {
            return Some((sample_uniform_sphere(u), 1.0 / (4.0 * PI)));
        };
        let (j, pmf_row, u_row) = img.rows.sample(u.y)?;
        let (i, pmf_col, u_col) = img.columns[j].sample(u.x)?;
        let uv = Vec2::new(
            (i as f32 + u_col) / img.width as f32,
            (j as f32 + u_row) / img.height as f32,
        );
        let (w_local, sin_theta) = uv_to_direction(uv);
        if sin_theta <= 0.0 || pmf_row * pmf_col <= 0.0 {
            return None;
        }
        // The density of the direction as `pdf` finds it: on a cell's edge, rounding can put
        // the direction in the neighbouring cell, and MIS must see one density per direction.
        let w = self.to_world * w_local;
        let pdf = self.pdf(w);
        (pdf > 0.0).then_some((w, pdf))
    }

    /// Solid-angle density of `sample` choosing world direction `w`.
    pub fn pdf(&self, w: Vec3) -> f32 {
        let Some(img) = &self.image else {
            return 1.0 / (4.0 * PI);
        };
        let local = self.to_local * w;
        // From x and z, not 1 − y²: precise near the poles, where y rounds to ±1.
        let sin_theta = (local.x * local.x + local.z * local.z).sqrt();
        if sin_theta <= 0.0 {
            return 0.0;
        }
        let uv = direction_to_uv(local);
        let i = ((uv.x * img.width as f32) as usize).min(img.width - 1);
        let j = ((uv.y * img.height as f32) as usize).min(img.height - 1);
        let p_uv = img.rows.pmf(j) * img.columns[j].pmf(i) * (img.width * img.height) as f32;
        p_uv / (2.0 * PI * PI * sin_theta)
    }

    /// ∫ Le(ω) dω over the sphere (the power through a unit disk facing each direction, summed).
    pub fn integral(&self) -> Rgb {
        self.integral
    }
}

impl Image {
    /// ∫ lookup dω by midpoint quadrature, 4 × 4 points per texel (the bilinear lookup varies
    /// inside a texel).
    fn integral(&self) -> Rgb {
        let img = self;
        let (nu, nv) = (img.width * 4, img.height * 4);
        let mut sum = glam::DVec3::ZERO;
        for j in 0..nv {
            let v = (j as f32 + 0.5) / nv as f32;
            let sin_theta = (v * PI).sin() as f64;
            let mut row = glam::DVec3::ZERO;
            for i in 0..nu {
                let u = (i as f32 + 0.5) / nu as f32;
                row += img.lookup(Vec2::new(u, v)).as_dvec3();
            }
            sum += row * sin_theta;
        }
        let du_dv = 1.0 / (nu * nv) as f64;
        (sum * du_dv * 2.0 * (PI as f64) * (PI as f64)).as_vec3()
    }

    fn texel(&self, i: i64, j: i64) -> Rgb {
        let i = i.rem_euclid(self.width as i64) as usize;
        let j = j.clamp(0, self.height as i64 - 1) as usize;
        self.texels[j * self.width + i]
    }

    /// Bilinear lookup at (u, v) ∈ [0, 1]², texels at ((i + ½) / W, j / (H − 1)).
    fn lookup(&self, uv: Vec2) -> Rgb {
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height.saturating_sub(1) as f32;
        crate::texture::bilinear(x, y, |i, j| self.texel(i, j))
    }
}

/// (u, v) of a unit direction in the map's frame.
fn direction_to_uv(w: Vec3) -> Vec2 {
    let mut u = w.x.atan2(-w.z) / (2.0 * PI);
    if u < 0.0 {
        u += 1.0;
    }
    Vec2::new(u.min(1.0), w.y.clamp(-1.0, 1.0).acos() / PI)
}

/// The unit direction of (u, v) in the map's frame, and its sin θ.
fn uv_to_direction(uv: Vec2) -> (Vec3, f32) {
    let (phi, theta) = (uv.x * 2.0 * PI, uv.y * PI);
    let sin_theta = theta.sin();
    (
        Vec3::new(sin_theta * phi.sin(), theta.cos(), -sin_theta * phi.cos()),
        sin_theta,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Domain, Rng};

    /// A small map with a bright spot, a dark band and a zero region (whose bilinear edge
    /// must still have density), rotated off the axes.
    fn test_map() -> EnvMap {
        let (w, h) = (16, 8);
        let texels = (0..w * h)
            .map(|k| {
                let (i, j) = (k % w, k / w);
                if (i, j) == (11, 2) {
                    Rgb::new(40.0, 30.0, 20.0)
                } else if j >= 6 {
                    Rgb::ZERO
                } else {
                    Rgb::new(0.2 + i as f32 * 0.05, 0.5, 1.0 - j as f32 * 0.1)
                }
            })
            .collect();
        let rot = Mat3::from_axis_angle(Vec3::new(1.0, 2.0, 0.5).normalize(), 0.7);
        EnvMap::image(w, h, texels, Rgb::splat(1.5), rot)
    }

    /// Midpoint quadrature over the sphere of world directions.
    fn over_sphere(mut f: impl FnMut(Vec3) -> f64) -> f64 {
        let (nt, np) = (1200, 2400);
        let mut sum = 0.0;
        for a in 0..nt {
            let z = -1.0 + 2.0 * (a as f64 + 0.5) / nt as f64;
            let r = (1.0 - z * z).sqrt();
            for b in 0..np {
                let phi = 2.0 * std::f64::consts::PI * (b as f64 + 0.5) / np as f64;
                let w = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                sum += f(w);
            }
        }
        sum * 4.0 * std::f64::consts::PI / (nt * np) as f64
    }

    #[test]
    fn directions_and_uv_round_trip() {
        let mut rng = Rng::new(0, Domain::Test, 40, 0);
        for _ in 0..10_000 {
            let uv = Vec2::new(rng.f32(), rng.f32() * 0.998 + 0.001);
            let (w, _) = uv_to_direction(uv);
            let back = direction_to_uv(w);
            let du = (back.x - uv.x).abs();
            assert!(du.min(1.0 - du) < 1e-4 && (back.y - uv.y).abs() < 1e-4);
        }
        // The image centre looks along +Z, the zenith is +Y.
        assert!((direction_to_uv(Vec3::Z).x - 0.5).abs() < 1e-6);
        assert!(direction_to_uv(Vec3::Y).y.abs() < 1e-6);
    }

    /// ∫ pdf dω = 1 by quadrature; ∫ Le dω by quadrature over world directions matches
    /// `integral` (texel-space quadrature), also for the constant map (4π L).
    #[test]
    fn pdf_integrates_to_one_and_integral_matches_quadrature() {
        for map in [test_map(), EnvMap::constant(Rgb::new(0.5, 1.0, 2.0))] {
            let total = over_sphere(|w| map.pdf(w) as f64);
            assert!((total - 1.0).abs() < 2e-3, "∫pdf = {total}");
            let lum = over_sphere(|w| luminance(map.le(w)) as f64);
            let want = luminance(map.integral()) as f64;
            assert!((lum / want - 1.0).abs() < 2e-3, "∫Le {lum} vs {want}");
        }
    }

    /// Every direction with radiance has density (the zero band's bilinear edge included).
    #[test]
    fn density_covers_every_lit_direction() {
        let map = test_map();
        let mut rng = Rng::new(0, Domain::Test, 41, 0);
        for _ in 0..200_000 {
            let w = sample_uniform_sphere(rng.vec2());
            if map.le(w).max_element() > 0.0 {
                assert!(map.pdf(w) > 0.0, "radiance without density at {w}");
            }
        }
    }

    /// Sampled directions against `pdf`: a χ² test over a 12 × 24 grid in (cos θ, φ) of world
    /// directions, expected counts from quadrature of `pdf` per cell. Also checks that the pdf
    /// `sample` returns is `pdf` of the direction.
    #[test]
    fn samples_follow_the_pdf_chi_square() {
        let map = test_map();
        let (nt, np) = (12usize, 24usize);
        let cell = |w: Vec3| {
            let t = (((w.z + 1.0) * 0.5 * nt as f32) as usize).min(nt - 1);
            let phi = w.y.atan2(w.x).rem_euclid(2.0 * PI);
            let p = ((phi / (2.0 * PI) * np as f32) as usize).min(np - 1);
            t * np + p
        };
        let n = 400_000usize;
        let mut counts = vec![0f64; nt * np];
        let mut rng = Rng::new(2, Domain::Test, 42, 0);
        for _ in 0..n {
            let (w, pdf) = map.sample(rng.vec2()).unwrap();
            assert_eq!(pdf, map.pdf(w));
            counts[cell(w)] += 1.0;
        }
        let mut expected = vec![0f64; nt * np];
        let (qt, qp) = (nt * 40, np * 40);
        for a in 0..qt {
            let z = -1.0 + 2.0 * (a as f64 + 0.5) / qt as f64;
            let r = (1.0 - z * z).sqrt();
            for b in 0..qp {
                let phi = 2.0 * std::f64::consts::PI * (b as f64 + 0.5) / qp as f64;
                let w = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                expected[cell(w)] += map.pdf(w) as f64;
            }
        }
        let norm = 4.0 * std::f64::consts::PI / (qt * qp) as f64 * n as f64;
        let (mut chi2, mut dof) = (0.0, 0usize);
        for (c, e) in counts.iter().zip(&expected) {
            let e = e * norm;
            if e > 5.0 {
                chi2 += (c - e).powi(2) / e;
                dof += 1;
            } else {
                assert!(*c < 30.0, "{c} samples where {e} were expected");
            }
        }
        // χ² with k dof: mean k, sd √(2k); 5 sd above the mean fails.
        let k = (dof - 1) as f64;
        assert!(
            chi2 < k + 5.0 * (2.0 * k).sqrt(),
            "χ² {chi2} over {dof} cells"
        );
    }
}
