//! Perspective pinhole camera with look-at placement. Raster row 0 is the top
//! of the image; image right is `forward × up`.
//!
//! For light tracing the camera is also an importance emitter (Veach 1997, §8.1.3; pbrt-v3
//! §16.1.1). With the image plane at distance 1 of area `A`, the pinhole's importance toward
//! a direction at angle θ from the view axis is `We = 1 / (A cos⁴θ)` inside the frustum, and
//! its directional density `pdf_dir = 1 / (A cos³θ)` (uniform over the image plane). We is
//! normalised over the whole image, ∫ We cos θ dω = 1: a view of uniform radiance L measures
//! L. A pixel's value is the image measurement times the number of pixels.
//!
//! A thin lens (aperture radius `r > 0`, focus distance `f`) replaces the pinhole by a disk
//! of area `A_lens = π r²` facing the view axis: a ray leaves a uniform lens point toward the
//! point of the plane of focus (distance `f` along the axis) that the pinhole ray of the same
//! raster position meets. That point is uniform over the focus rectangle of area `A f²` at
//! every lens point, so the directional density from the lens point keeps the pinhole's form
//! `1 / (A cos³θ)`, the positional density is `1 / A_lens`, and `We = 1 / (A_lens A cos⁴θ)`
//! (pbrt-v3 §16.1.1). The pinhole is the same formulas with `A_lens = 1` and a delta position.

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
    /// Aperture radius; 0 is a pinhole.
    lens_radius: f32,
    /// Distance of the plane of focus along the view axis.
    focus_distance: f32,
    /// How samples make pixels (the box by default).
    pub filter: crate::filter::PixelFilter,
    /// Orthographic: half the view's height in scene units (rays parallel to the view axis
    /// from the image plane through the eye); None for the perspective camera. Its direction
    /// is a delta, so nothing connects to it: only camera-path integrators render with it.
    ortho_half_height: Option<f32>,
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
    /// The lens point, where the shadow ray ends.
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
            lens_radius: 0.0,
            focus_distance: 1.0,
            filter: crate::filter::PixelFilter::Box,
            ortho_half_height: None,
        }
    }

    /// The same camera made orthographic, the view `height` scene units high (callers check
    /// it is positive and that there is no lens).
    pub fn with_orthographic(mut self, height: Option<f32>) -> Camera {
        self.ortho_half_height = height.map(|h| 0.5 * h);
        self
    }

    pub fn is_orthographic(&self) -> bool {
        self.ortho_half_height.is_some()
    }

    /// The same camera with a pixel filter (None: the box).
    pub fn with_filter(mut self, kind: Option<crate::filter::FilterKind>) -> Camera {
        self.filter = crate::filter::PixelFilter::new(kind);
        self
    }

    /// The same camera with a thin lens of `radius` focused at `focus_distance` (callers
    /// validate both: radius ≥ 0, distance > 0). A radius of 0 keeps the pinhole.
    pub fn with_lens(mut self, radius: f32, focus_distance: f32) -> Camera {
        self.lens_radius = radius;
        self.focus_distance = focus_distance;
        self
    }

    /// Whether rays leave a lens of finite area (and `generate_ray`/`sample_wi` take a lens
    /// sample); a pinhole draws none, so its random streams are unchanged.
    pub fn has_lens(&self) -> bool {
        self.lens_radius > 0.0
    }

    /// Area of the lens; 1 for the pinhole (its position is a delta, counted with density 1).
    fn lens_area(&self) -> f32 {
        if self.has_lens() {
            std::f32::consts::PI * self.lens_radius * self.lens_radius
        } else {
            1.0
        }
    }

    /// The lens point of sample `u` (uniform on the disk); the eye for the pinhole.
    pub fn lens_point(&self, u: Vec2) -> Vec3 {
        if !self.has_lens() {
            return self.eye;
        }
        let d = crate::math::sample_uniform_disk_concentric(u) * self.lens_radius;
        self.eye + self.right * d.x + self.up * d.y
    }

    fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// The edge of a pixel's footprint at `p`, on a plane facing the camera.
    pub fn pixel_footprint(&self, p: Vec3) -> f32 {
        if let Some(h) = self.ortho_half_height {
            return 2.0 * h / self.height as f32;
        }
        let depth = (p - self.eye).dot(self.forward).abs();
        depth * 2.0 * self.tan_half_fov / self.height as f32
    }

    /// Area of the image plane at distance 1 from the pinhole.
    pub fn image_plane_area(&self) -> f32 {
        4.0 * self.aspect() * self.tan_half_fov * self.tan_half_fov
    }

    /// Primary ray through raster position (x + u.x, y + u.y), from the lens point of
    /// `lens` (ignored by the pinhole).
    pub fn generate_ray(&self, x: u32, y: u32, u: Vec2, lens: Vec2) -> Ray {
        let aspect = self.aspect();
        let sx = (2.0 * (x as f32 + u.x) / self.width as f32 - 1.0) * aspect * self.tan_half_fov;
        let sy = (1.0 - 2.0 * (y as f32 + u.y) / self.height as f32) * self.tan_half_fov;
        if let Some(h) = self.ortho_half_height {
            let s = h / self.tan_half_fov;
            return Ray::new(
                self.eye + (self.right * sx + self.up * sy) * s,
                self.forward,
            );
        }
        let through = self.forward + self.right * sx + self.up * sy;
        if !self.has_lens() {
            return Ray::new(self.eye, through.normalize());
        }
        let p_lens = self.lens_point(lens);
        let focus = self.eye + through * self.focus_distance;
        Ray::new(p_lens, (focus - p_lens).normalize())
    }

    /// The raster position a ray from lens point `p_lens` in direction `w` lands on (where it
    /// meets the plane of focus, seen from the eye), and cos θ of `w` to the view axis; None
    /// outside the image.
    pub fn raster_of_ray(&self, p_lens: Vec3, w: Vec3) -> Option<(Vec2, f32)> {
        if !self.has_lens() {
            return self.raster_of(w);
        }
        let cos = w.dot(self.forward) / w.length();
        if cos.is_nan() || cos <= 0.0 {
            return None;
        }
        let focus = p_lens + w * (self.focus_distance / w.dot(self.forward));
        let (raster, _) = self.raster_of(focus - self.eye)?;
        Some((raster, cos))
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

    /// Importance We of a ray leaving lens point `p_lens` in direction `d`, and its raster
    /// position; None outside the image.
    pub fn we(&self, p_lens: Vec3, d: Vec3) -> Option<(f32, Vec2)> {
        let (raster, cos) = self.raster_of_ray(p_lens, d)?;
        let cos2 = cos * cos;
        Some((
            1.0 / (self.lens_area() * self.image_plane_area() * cos2 * cos2),
            raster,
        ))
    }

    /// Densities `(pdf_pos, pdf_dir)` with which `generate_ray` (at a uniform raster position
    /// and lens point) emits a ray from `p_lens` with direction `d`; (pdf_pos, 0) outside the
    /// image.
    pub fn pdf_we(&self, p_lens: Vec3, d: Vec3) -> (f32, f32) {
        let pdf_pos = 1.0 / self.lens_area();
        match self.raster_of_ray(p_lens, d) {
            Some((_, cos)) => (pdf_pos, 1.0 / (self.image_plane_area() * cos * cos * cos)),
            None => (pdf_pos, 0.0),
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

    /// Connects a scene point to the lens point of sample `u` (uniform on the lens; ignored
    /// by the pinhole). None if the point is behind the lens or outside the image.
    pub fn sample_wi(&self, p: Vec3, u: Vec2) -> Option<CameraSample> {
        let p_lens = self.lens_point(u);
        let d = p_lens - p;
        let dist2 = d.length_squared();
        if dist2 <= 0.0 {
            return None;
        }
        let wi = d / dist2.sqrt();
        let (we, raster) = self.we(p_lens, -wi)?;
        let cos = (-wi).dot(self.forward);
        Some(CameraSample {
            wi,
            we,
            pdf: dist2 / (cos * self.lens_area()),
            raster,
            p_lens,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Domain, Rng};
    use std::f64::consts::PI;

    /// Two pinholes and two thin lenses.
    fn cameras() -> Vec<Camera> {
        let a = Camera::look_at(Vec3::ZERO, -Vec3::Z, Vec3::Y, 60.0, 64, 48);
        let b = Camera::look_at(
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(0.0, 0.5, -1.0),
            Vec3::Y,
            100.0,
            20,
            40,
        );
        vec![
            a.clone(),
            b.clone(),
            a.with_lens(0.3, 2.5),
            b.with_lens(0.05, 7.0),
        ]
    }

    /// Over the sphere of directions (midpoint quadrature in cos θ and φ about the view
    /// axis), ∫ We cos θ dω = 1 / A_lens and ∫ pdf_dir dω = 1 at every lens point (so over
    /// the lens ∫∫ We cos dω dA = 1). The frustum's edges cut through cells: the error is at
    /// most the edge cells' share, ~ (cells along the edge) / (cells inside) ≈ 1e-3 here.
    #[test]
    fn importance_and_its_pdf_integrate_to_one() {
        let lens_samples = [
            Vec2::new(0.5, 0.5),
            Vec2::new(0.9, 0.2),
            Vec2::new(0.05, 0.7),
        ];
        for (cam, u) in cameras()
            .into_iter()
            .flat_map(|c| lens_samples.map(|u| (c.clone(), u)))
        {
            let p_lens = cam.lens_point(u);
            let frame = crate::math::Frame::from_z(cam.forward);
            let (nt, np) = (2000, 2000);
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
                    if let Some((we, _)) = cam.we(p_lens, w) {
                        we_int += we as f64 * z * cam.lens_area() as f64;
                    }
                    pdf_int += cam.pdf_we(p_lens, w).1 as f64;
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
                let (u, lens) = (rng.vec2(), rng.vec2());
                let ray = cam.generate_ray(x, y, u, lens);
                let (_, raster) = cam
                    .we(ray.o, ray.d)
                    .expect("a primary ray is inside the image");
                let want = Vec2::new(x as f32, y as f32) + u;
                assert!((raster - want).length() < 1e-3, "{raster} vs {want}");
                // The point 3 units along it connects back to the same lens point through
                // the same raster position.
                let s = cam.sample_wi(ray.at(3.0), lens).unwrap();
                assert!((s.raster - want).length() < 2e-3 && (s.wi + ray.d).length() < 1e-4);
                assert!((s.p_lens - ray.o).length() < 1e-5);
                // Every lens point sees the plane of focus at the same raster position.
                let focus = ray.at(cam.focus_distance / ray.d.dot(cam.forward));
                let other = cam.sample_wi(focus, rng.vec2()).unwrap();
                assert!(!cam.has_lens() || (other.raster - want).length() < 2e-3);
            }
            let centre = Vec2::splat(0.5);
            assert!(
                cam.we(cam.eye, -cam.forward).is_none()
                    && cam
                        .sample_wi(cam.eye + cam.forward * -2.0, centre)
                        .is_none()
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
                let x = match cam.sample_wi(p, rng.vec2()) {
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
