//! The scene file's lights (other than emitting objects).

use super::SpotFalloff;
use super::TransformDesc;
use glam::Vec3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum LightDesc {
    /// Isotropic point light; `intensity` in W·sr⁻¹.
    Point { position: Vec3, intensity: Vec3 },
    /// Spot light: `intensity` (W·sr⁻¹) on its axis, smooth falloff from `falloff_start_deg` to `cone_deg` (half-angles).
    Spot {
        position: Vec3,
        target: Vec3,
        intensity: Vec3,
        cone_deg: f32,
        falloff_start_deg: f32,
        /// How intensity falls from `falloff_start_deg` to `cone_deg`: `"smoothstep"` in
        /// cos θ (the default, pbrt's) or `"linear"` in θ (Mitsuba's).
        #[serde(default, skip_serializing_if = "SpotFalloff::is_smoothstep")]
        falloff: SpotFalloff,
        /// An image that multiplies the intensity, spread over the square of half-width
        /// tan(cone_deg) on the plane at distance 1 (cone_deg < 90), its top toward `up`
        /// (Mitsuba's spot `texture`); sRGB-decoded unless `raw`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        image: Option<String>,
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        raw: bool,
        #[serde(default = "up_y")]
        up: Vec3,
    },
    /// Distant light travelling along `direction`; `irradiance` in W·m⁻² on a surface facing it.
    Directional { direction: Vec3, irradiance: Vec3 },
    /// A pinhole at `position` aimed at `target` (`up` the image's top) projecting `image`
    /// (PNG sRGB-decoded unless `raw`, or OpenEXR/HDR; none: white) over `fov_deg`
    /// horizontally, its height from the image's aspect; radiant intensity
    /// π × `scale` × texel / cos³θ, so a plane facing it at distance 1 receives π × scale ×
    /// texel (Mitsuba's `projector`).
    Projector {
        position: Vec3,
        target: Vec3,
        #[serde(default = "up_y")]
        up: Vec3,
        fov_deg: f32,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        image: Option<String>,
        #[serde(default)]
        raw: bool,
        #[serde(default = "one_vec")]
        scale: Vec3,
    },
    /// Light from every direction, infinitely far away: a constant `radiance`, or an
    /// equirectangular `map` (OpenEXR, or Radiance `.hdr`; linear) times `scale`, turned by
    /// the rotation `transform`. At most one per scene.
    Environment {
        #[serde(default)]
        radiance: Option<Vec3>,
        #[serde(default)]
        map: Option<String>,
        #[serde(default = "one_vec")]
        scale: Vec3,
        #[serde(default)]
        transform: Option<TransformDesc>,
    },
}

fn one_vec() -> Vec3 {
    Vec3::ONE
}

fn up_y() -> Vec3 {
    Vec3::Y
}
