//! photonfarm's renderer: scenes, geometry, BVH, materials, lights, films and
//! integrators. No networking and no wire types live here; the service crates
//! convert at their edge.

pub mod accel;
pub mod camera;
pub mod effects;
pub mod envmap;
pub mod film;
pub mod filter;
pub mod geometry;
pub mod image_io;
pub mod instance;
pub mod integrators;
pub mod light;
pub mod materials;
pub mod math;
pub mod path;
pub mod photon;
pub mod rng;
pub mod scene;
pub mod shading;
pub mod texture;

pub use glam::Vec3;

/// Linear RGB radiometric quantity (radiance, flux, reflectance).
pub type Rgb = glam::Vec3;
