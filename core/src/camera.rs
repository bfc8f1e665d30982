//! Perspective pinhole camera with look-at placement. Raster row 0 is the top
//! of the image; image right is `forward × up`.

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

    /// Primary ray through raster position (x + u.x, y + u.y).
    pub fn generate_ray(&self, x: u32, y: u32, u: Vec2) -> Ray {
        let aspect = self.width as f32 / self.height as f32;
        let sx = (2.0 * (x as f32 + u.x) / self.width as f32 - 1.0) * aspect * self.tan_half_fov;
        let sy = (1.0 - 2.0 * (y as f32 + u.y) / self.height as f32) * self.tan_half_fov;
        let d = (self.forward + self.right * sx + self.up * sy).normalize();
        Ray::new(self.eye, d)
    }
}
