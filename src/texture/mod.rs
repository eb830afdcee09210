//! Textures: the built-in images (generated in code), PNG and JPEG decoding under limits, mip chains, and
//! the one Rust statement of how every map is sampled. The WGSL shaders are the other statement
//! of the same rules (`docs/textures.md`); the f64 ground truth samples through [`sample`].
//!
//! Pure data in, pure data out: no file system, no threads, no wgpu (this compiles for wasm32).
//! Texels are stored as 8-bit RGBA, row 0 = the top of the image (v = 0), exactly as the GPU
//! uploads them; [`sample`] decodes sRGB texels to linear light *before* filtering, as the GPU's
//! `*Srgb` formats do.

pub mod builtin;
mod decode;
mod mip;
mod sample;
mod set;

pub use builtin::{builtin, builtin_ref, normal_map_from_height, sky_radiance, SUN_DIRECTION};
pub use decode::{decode_as, decode_image, decode_jpeg, decode_png, image_size, load, ImageFormat};
pub use mip::mip_chain;
pub use sample::{env_direction_to_uv, lod, sample, sample_level, texel_linear};
pub use set::{load_textures, material_maps, TextureSet};

use std::sync::Arc;

/// How a texture's 8-bit values are to be read. Diffuse maps and environments are sRGB-encoded
/// colour; bump (height) and normal maps are linear data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ColorSpace {
    Srgb,
    Linear,
}

/// One image level: 8-bit RGBA, row-major, row 0 = the top (v = 0).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Level {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 4]>,
}

impl Level {
    /// The texel at column `x`, row `y` (both in range: callers address first).
    pub fn texel(&self, x: u32, y: u32) -> [u8; 4] {
        self.texels
            .get(y as usize * self.width as usize + x as usize)
            .copied()
            .unwrap_or([0; 4])
    }
}

/// A texture ready to sample: `levels[0]` at full size, then each level half the one before
/// (floor, at least 1) down to 1×1 — or only `levels[0]` when mipmaps are off.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MipChain {
    pub space: ColorSpace,
    pub levels: Vec<Level>,
}

/// Decode limits for every image a scene brings (uploaded or `data:`): the header is checked
/// against these before a single texel is allocated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextureLimits {
    /// Largest width or height, in texels.
    pub max_side: u32,
    /// Largest width × height.
    pub max_pixels: u64,
    /// Largest encoded (PNG or JPEG) file, in bytes.
    pub max_bytes: usize,
}

impl Default for TextureLimits {
    fn default() -> Self {
        Self {
            max_side: 4096,
            max_pixels: 16 * 1024 * 1024,
            max_bytes: 16 * 1024 * 1024,
        }
    }
}

/// Where uploaded assets come from, by the id after `asset:` (the server's store; tests).
pub trait AssetLookup {
    fn asset(&self, id: &str) -> Option<Arc<[u8]>>;
}

/// No uploaded assets at all (the CLI, the browser's self-contained links).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoAssets;

impl AssetLookup for NoAssets {
    fn asset(&self, _id: &str) -> Option<Arc<[u8]>> {
        None
    }
}

/// Texture coordinate addressing, per axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Address {
    Repeat,
    ClampToEdge,
}

/// Why an image could not be had. Messages are whole sentences for the user.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TextureError {
    #[error("not a PNG image (the PNG signature is missing)")]
    NotPng,
    #[error("not a PNG or JPEG image (neither signature is there)")]
    NotAnImage,
    #[error("the image is truncated or corrupt: {0}")]
    Corrupt(String),
    #[error("the image is {width}×{height}: {why}")]
    TooLarge {
        width: u32,
        height: u32,
        why: String,
    },
    #[error("the image file is {bytes} bytes; at most {max} are allowed")]
    FileTooLarge { bytes: usize, max: usize },
    #[error("unknown builtin texture `{0}`")]
    UnknownBuiltin(String),
    #[error("no uploaded asset has the id `{0}`")]
    UnknownAsset(String),
    #[error("`{0}` is not a texture source (expected builtin:NAME, asset:ID, data:image/png;base64,… or data:image/jpeg;base64,…)")]
    NotASource(String),
    #[error("bad data URI: {0}")]
    BadDataUri(String),
}

impl From<crate::image_header::HeaderError> for TextureError {
    fn from(e: crate::image_header::HeaderError) -> Self {
        use crate::image_header::HeaderError;
        match e {
            HeaderError::NotPng => TextureError::NotPng,
            HeaderError::NotAnImage => TextureError::NotAnImage,
            HeaderError::Corrupt(why) => TextureError::Corrupt(why),
        }
    }
}
