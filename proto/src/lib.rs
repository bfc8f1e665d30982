//! photonfarm's wire types: generated from `proto/photonfarm.proto`, plus the
//! limits every service applies. Only this crate and the service crates know them.

#![allow(clippy::all)]
pub mod v1 {
    tonic::include_proto!("photonfarm.v1");
}

/// Largest chunk of any byte stream.
pub const CHUNK_BYTES: usize = 1 << 20;
/// Decode limit for messages: above a full chunk plus headers, below tonic's 4 MiB default.
pub const MAX_MESSAGE_BYTES: usize = 2 << 20;
pub mod auth;
pub mod convert;
pub mod net;
pub mod tls;

/// The wire format's version: bumped whenever a message, the bundle, `Prepared` bytes or tile
/// bytes change meaning. Workers and coordinators of different wire versions refuse each other.
// 3: light vertices carry texture coordinates (100 bytes).
pub const WIRE_VERSION: u32 = 3;
/// The build's version, announced by workers; a coordinator refuses workers of another.
/// `+fma` marks a build that may fuse multiply-adds (x86-64-v3, `.cargo/config.toml`): it can
/// round differently from one that does not, and the two could not promise a bit-identical image.
#[cfg(target_feature = "fma")]
pub const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "+fma");
/// The build's version, announced by workers; a coordinator refuses workers of another.
#[cfg(not(target_feature = "fma"))]
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
