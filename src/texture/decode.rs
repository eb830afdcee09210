//! PNG decoding under limits, and loading a texture source.

use super::{AssetLookup, Level, TextureError, TextureLimits};

/// Decodes a PNG to 8-bit RGBA. The header is checked against `limits` before decoding.
pub fn decode_png(bytes: &[u8], limits: &TextureLimits) -> Result<Level, TextureError> {
    let _ = (bytes, limits);
    todo!()
}

/// The level-0 image of a texture source: `builtin:NAME`, `asset:ID` or a PNG data URI.
pub fn load(
    src: &str,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
) -> Result<Level, TextureError> {
    let _ = (src, assets, limits);
    todo!()
}
