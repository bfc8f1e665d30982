//! The validation context of a scene file: errors that name the file and the field, and the
//! checks on values (finite, non-negative colours, reflectances ≤ 1, directions).

use super::SceneError;
use glam::Vec3;

pub(crate) struct Ctx<'a> {
    pub(crate) file: &'a str,
}

impl Ctx<'_> {
    pub(crate) fn err(&self, field: impl Into<String>, message: impl Into<String>) -> SceneError {
        SceneError {
            file: self.file.to_string(),
            line: None,
            column: None,
            field: field.into(),
            message: message.into(),
        }
    }
    pub(crate) fn finite(&self, field: &str, v: Vec3) -> Result<Vec3, SceneError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, format!("vector {v} is not finite")))
        }
    }
    pub(crate) fn colour(&self, field: &str, v: Vec3) -> Result<Vec3, SceneError> {
        self.finite(field, v)?;
        if v.min_element() < 0.0 {
            return Err(self.err(field, format!("colour {v} has a negative component")));
        }
        Ok(v)
    }
    pub(crate) fn reflectance(&self, field: &str, v: Vec3) -> Result<Vec3, SceneError> {
        self.colour(field, v)?;
        if v.max_element() > 1.0 {
            return Err(self.err(
                field,
                format!("reflectance {v} exceeds 1 (the surface would create energy)"),
            ));
        }
        Ok(v)
    }
    pub(crate) fn positive(&self, field: &str, x: f32, what: &str) -> Result<f32, SceneError> {
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(
                field,
                format!("{what} must be a finite number > 0 (got {x})"),
            ))
        }
    }
    pub(crate) fn direction(&self, field: &str, v: Vec3) -> Result<Vec3, SceneError> {
        self.finite(field, v)?;
        let n = v.normalize_or_zero();
        if n == Vec3::ZERO || !n.is_finite() {
            return Err(self.err(field, "direction must be a non-zero vector"));
        }
        Ok(n)
    }
}

/// Largest coordinate accepted; beyond it f32 products overflow.
pub(crate) const MAX_COORD: f32 = 1e18;
/// Most triangles a tessellated disk may have.
pub(crate) const MAX_SEGMENTS: u32 = 1 << 16;
