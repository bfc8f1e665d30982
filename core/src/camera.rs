//! Perspective pinhole camera with look-at placement. Raster row 0 is the top
//! of the image; image right is `forward × up`.
//!
//! For light tracing the camera is also an importance emitter (Veach 1997, §8.1.3; pbrt-v3
//! §16.1.1). With the image plane at distance 1 of area `A`, the pinhole's importance toward
//! a direction at angle θ from the view axis is `We = 1 / (A cos⁴θ)` inside the frustum, and
//! its directional density `pdf_dir = 1 / (A cos³θ)` (uniform over the image plane). We is
//! normalised over the whole image, ∫ We cos θ dω = 1: a view of uniform radiance L measures
//! L. A pixel's value is the image measurement times the number of pixels.

use crate::geometry::Ray;
use glam::{Vec2, Vec3};

#[derive(Clone, Debug)]
pub struct Camera {
    pub eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    tan_half_fov: f32,
    pub width: u32,
    pub height: u32,
}

/// A connection from a scene point to the lens, for light tracing.
#[derive(Clone, Copy, Debug)]
pub struct CameraSample {
    /// Unit direction from the point toward the lens.
    pub wi: Vec3,
    /// Importance of the ray from the lens toward the point.
    pub we: f32,
    /// Solid-angle density at the point of choosing the lens (the pinhole is a delta in
    /// position, counted with area density 1 as pbrt does): dist² / cos θ.
    pub pdf: f32,
    /// Where on the image the ray lands, in continuous raster coordinates.
    pub raster: Vec2,
    /// The lens point (the eye), where the shadow ray ends.
    pub p_lens: Vec3,
}

impl Camera {
    /// `fov_deg` is the vertical field of view. Callers validate that `up` is not parallel to the view.
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        fov_deg: f32,
        width: u32,
        height: u32,
    ) -> Camera {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let up = right.cross(forward);
        Camera {
            eye,
            forward,
            right,
            up,
            tan_half_fov: (fov_deg.to_radians() * 0.5).tan(),
            width,
            height,
        }
    }

    fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// The edge of a pixel's footprint at `p`, on a plane facing the camera.
    pub fn pixel_footprint(&self, p: Vec3) -> f32 {
        let depth = (p - self.eye).dot(self.forward).abs();
        depth * 2.0 * self.tan_half_fov / self.height as f32
    }

    /// Area of the image plane at distance 1 from the pinhole.
    pub fn image_plane_area(&self) -> f32 {
        4.0 * self.aspect() * self.tan_half_fov * self.tan_half_fov
    }

    /// Primary ray through raster position (x + u.x, y + u.y).
    pub fn generate_ray(&self, x: u32, y: u32, u: Vec2) -> Ray {
        let aspect = self.aspect();
        let sx = (2.0 * (x as f32 + u.x) / self.width as f32 - 1.0) * aspect * self.tan_half_fov;
        let sy = (1.0 - 2.0 * (y as f32 + u.y) / self.height as f32) * self.tan_half_fov;
        let d = (self.forward + self.right * sx + self.up * sy).normalize();
        Ray::new(self.eye, d)
    }

    /// The raster position a world direction from the eye lands on, and cos θ to the view
    /// axis; None outside the image.
    pub fn raster_of(&self, w: Vec3) -> Option<(Vec2, f32)> {
        let cos = w.dot(self.forward) / w.length();
        if cos.is_nan() || cos <= 0.0 {
            return None;
        }
        let q = w / w.dot(self.forward);
        let (sx, sy) = (q.dot(self.right), q.dot(self.up));
        let x = (sx / (self.aspect() * self.tan_half_fov) + 1.0) * 0.5 * self.width as f32;
        let y = (1.0 - sy / self.tan_half_fov) * 0.5 * self.height as f32;
        let inside =
            (0.0..self.width as f32).contains(&x) && (0.0..self.height as f32).contains(&y);
        inside.then_some((Vec2::new(x, y), cos))
    }

    /// Importance We of a ray leaving the eye, and its raster position; None outside the image.
    pub fn we(&self, d: Vec3) -> Option<(f32, Vec2)> {
        let (raster, cos) = self.raster_of(d)?;
        let cos2 = cos * cos;
        Some((1.0 / (self.image_plane_area() * cos2 * cos2), raster))
    }

    /// Densities `(pdf_pos, pdf_dir)` with which `generate_ray` (at a uniform raster position)
    /// emits a ray with direction `d`; (1, 0) outside the image.
    pub fn pdf_we(&self, d: Vec3) -> (f32, f32) {
        match self.raster_of(d) {
            Some((_, cos)) => (1.0, 1.0 / (self.image_plane_area() * cos * cos * cos)),
            None => (1.0, 0.0),
        }
    }

    /// The image density of direction `d` (as `pdf_we`) without the image-bounds check, for
    /// rays `generate_ray` made (whose raster position may round onto the image's edge).
    pub fn pdf_dir(&self, d: Vec3) -> f32 {
        let cos = d.dot(self.forward) / d.length();
        if cos > 0.0 {
            1.0 / (self.image_plane_area() * cos * cos * cos)
        } else {
            0.0
        }
    }

    /// Connects a scene point to the lens. None if the point is behind the camera or outside
    /// the image.
    pub fn sample_wi(&self, p: Vec3) -> Option<CameraSample> {
        let d = self.eye - p;
        let dist2 = d.length_squared();
        if dist2 <= 0.0 {
            return None;
        }
        let wi = d / dist2.sqrt();
        let (we, raster) = self.we(-wi)?;
        let cos = (-wi).dot(self.forward);
        Some(CameraSample {
            wi,
            we,
            pdf: dist2 / cos,
            raster,
            p_lens: self.eye,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Domain, Rng};
    use std::f64::consts::PI;

    fn cameras() -> Vec<Camera> {
        vec![
            Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0, 64, 48),
            Camera::look_at(
                Vec3::new(1.0, 2.0, 3.0),
                Vec3::new(0.0, 0.5, -1.0),
                Vec3::Y,
                100.0,
                20,
                40,
            ),
        ]
    }

    /// Over the sphere of directions (midpoint quadrature in cos θ and φ about the view
    /// axis), ∫ We cos θ dω = 1 and ∫ pdf_dir dω = 1. The frustum's edges cut through cells:
    /// the error is at most the edge cells' share, ~ (cells along the edge) / (cells inside)
    /// ≈ 1e-3 here.
    #[test]
    fn importance_and_its_pdf_integrate_to_one() {
        for cam in cameras() {
            let frame = crate::math::Frame::from_z(cam.forward);
            let (nt, np) = (3000, 3000);
            let (mut we_int, mut pdf_int) = (0.0f64, 0.0f64);
            for i in 0..nt {
                let z = (i as f64 + 0.5) / nt as f64; // the frustum lies in the front hemisphere
                let r = (1.0 - z * z).sqrt();
                for j in 0..np {
                    let phi = 2.0 * PI * (j as f64 + 0.5) / np as f64;
                    let w = frame.to_world(Vec3::new(
                        (r * phi.cos()) as f32,
                        (r * phi.sin()) as f32,
                        z as f32,
                    ));
                    if let Some((we, _)) = cam.we(w) {
                        we_int += we as f64 * z;
                    }
                    pdf_int += cam.pdf_we(w).1 as f64;
                }
            }
            let dw = 2.0 * PI / (nt * np) as f64;
            assert!(
                (we_int * dw - 1.0).abs() < 5e-3,
                "∫We cos = {}",
                we_int * dw
            );
            assert!(
                (pdf_int * dw - 1.0).abs() < 5e-3,
                "∫pdf_dir = {}",
                pdf_int * dw
            );
        }
    }

    #[test]
    fn raster_positions_round_trip() {
        let mut rng = Rng::new(0, Domain::Test, 6, 0);
        for cam in cameras() {
            for _ in 0..10_000 {
                let x = ((rng.f32() * cam.width as f32) as u32).min(cam.width - 1);
                let y = ((rng.f32() * cam.height as f32) as u32).min(cam.height - 1);
                let u = rng.vec2();
                let ray = cam.generate_ray(x, y, u);
                let (_, raster) = cam.we(ray.d).expect("a primary ray is inside the image");
                let want = Vec2::new(x as f32, y as f32) + u;
                assert!((raster - want).length() < 1e-3, "{raster} vs {want}");
                // The point 3 units along it connects back through the same raster position.
                let s = cam.sample_wi(ray.at(3.0)).unwrap();
                assert!((s.raster - want).length() < 1e-3 && (s.wi + ray.d).length() < 1e-5);
            }
            assert!(
                cam.we(-cam.forward).is_none()
                    && cam.sample_wi(cam.eye + cam.forward * -2.0).is_none()
            );
        }
    }

    /// Light tracing's estimator on a case with a known answer: a plane of uniform radiance
    /// L filling the view measures L. Points are drawn uniformly on the plane (density 1/S)
    /// and connected to the lens, each contributing L |cos θ_plane| We / (pdf · 1/S).
    #[test]
    fn connecting_to_the_lens_measures_a_uniform_plane() {
        for cam in cameras() {
            // A square 40 × 40 plane facing the camera, 5 units ahead (covers both frusta).
            let c = cam.eye + cam.forward * 5.0;
            let f = crate::math::Frame::from_z(cam.forward);
            let (half, l) = (20.0f32, 1.5f64);
            let s = (2.0 * half as f64).powi(2);
            let mut rng = Rng::new(1, Domain::Test, 7, 0);
            let n = 400_000;
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for _ in 0..n {
                let u = rng.vec2() * 2.0 - Vec2::ONE;
                let p = c + f.x * (u.x * half) + f.y * (u.y * half);
                let x = match cam.sample_wi(p) {
                    Some(cs) => l * cs.wi.dot(-f.z).abs() as f64 * cs.we as f64 / cs.pdf as f64 * s,
                    None => 0.0,
                };
                sum += x;
                sum2 += x * x;
            }
            let mean = sum / n as f64;
            let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
            assert!(
                (mean - l).abs() <= 4.0 * se,
                "measured {mean} ± {se}, expected {l}"
            );
        }
    }
}
