//! PNG and JPEG decoding under limits, and loading a texture source.
//!
//! The header is read and checked before any pixel is allocated, so a file that claims
//! 30000×30000 is refused after reading its header (24 bytes of a PNG; the markers up to the
//! frame header of a JPEG); the decoder itself runs with the same limits (`image::Limits`) as a
//! second fence. Colour management (PNG's gAMA, iCCP, sRGB chunks; a JPEG's ICC profile) and a
//! JPEG's EXIF orientation are ignored: the bytes are taken as sRGB colour or as linear data,
//! as the map's use says, row 0 at the top as stored. A JPEG (baseline or progressive; grey,
//! YCbCr or CMYK) decodes through the `image` crate's decoder (`zune-jpeg`) on the server, in
//! the browser's wasm and for the f64 reference alike, so all three sample the same texels.

use super::{builtin, AssetLookup, Level, TextureError, TextureLimits};
use crate::scene::AssetSource;
use image::ImageDecoder as _;
use std::io::Cursor;

pub use crate::image_header::ImageFormat;
use crate::image_header::{self, image_error, JPEG_MIME, JPEG_SIGNATURE, PNG_MIME};

/// Decodes `bytes` as `format`, under `limits` ([`decode_png`], [`decode_jpeg`]).
pub fn decode_as(
    format: ImageFormat,
    bytes: &[u8],
    limits: &TextureLimits,
) -> Result<Level, TextureError> {
    match format {
        ImageFormat::Png => decode_png(bytes, limits),
        ImageFormat::Jpeg => decode_jpeg(bytes, limits),
    }
}

/// The format and the width and height a PNG or JPEG declares in its header, read without
/// decoding a pixel ([`image_header::image_size`]).
pub fn image_size(bytes: &[u8]) -> Result<(ImageFormat, u32, u32), TextureError> {
    Ok(image_header::image_size(bytes)?)
}

/// Decodes a PNG or a JPEG, told apart by signature, to 8-bit RGBA under `limits`.
pub fn decode_image(bytes: &[u8], limits: &TextureLimits) -> Result<Level, TextureError> {
    match ImageFormat::sniff(bytes) {
        Some(format) => decode_as(format, bytes, limits),
        None => Err(TextureError::NotAnImage),
    }
}

fn check_size(width: u32, height: u32, limits: &TextureLimits) -> Result<(), TextureError> {
    let too_large = |why: String| TextureError::TooLarge { width, height, why };
    if width == 0 || height == 0 {
        return Err(too_large("an image needs at least one pixel".into()));
    }
    if width > limits.max_side || height > limits.max_side {
        return Err(too_large(format!(
            "each side may be at most {} pixels",
            limits.max_side
        )));
    }
    let pixels = u64::from(width) * u64::from(height);
    if pixels > limits.max_pixels {
        return Err(too_large(format!(
            "{pixels} pixels; at most {} are allowed",
            limits.max_pixels
        )));
    }
    Ok(())
}

/// Decodes a PNG (any bit depth and colour type) to 8-bit RGBA, row 0 at the top. The file size
/// and the header's width and height are checked against `limits` before anything is decoded;
/// bytes that are not a PNG, and truncated or corrupt files, are errors that say so.
pub fn decode_png(bytes: &[u8], limits: &TextureLimits) -> Result<Level, TextureError> {
    if bytes.len() > limits.max_bytes {
        return Err(TextureError::FileTooLarge {
            bytes: bytes.len(),
            max: limits.max_bytes,
        });
    }
    let (width, height) = image_header::png_header_size(bytes)?;
    check_size(width, height, limits)?;

    let decoder = image::codecs::png::PngDecoder::with_limits(
        Cursor::new(bytes),
        decoder_limits(width, height, limits),
    )
    .map_err(|e| TextureError::from(image_error(e)))?;
    let image = image::DynamicImage::from_decoder(decoder)
        .map_err(|e| TextureError::from(image_error(e)))?;
    level(image, width, height)
}

/// Decodes a JPEG (baseline or progressive, 8-bit; grey, YCbCr or CMYK) to 8-bit RGBA, alpha
/// 255, under the same limits as a PNG: the frame header's size is checked before the decoder
/// allocates its planes.
pub fn decode_jpeg(bytes: &[u8], limits: &TextureLimits) -> Result<Level, TextureError> {
    if bytes.len() > limits.max_bytes {
        return Err(TextureError::FileTooLarge {
            bytes: bytes.len(),
            max: limits.max_bytes,
        });
    }
    if !bytes.starts_with(JPEG_SIGNATURE) {
        return Err(TextureError::NotAnImage);
    }
    let mut decoder = image::codecs::jpeg::JpegDecoder::new(Cursor::new(bytes))
        .map_err(|e| TextureError::from(image_error(e)))?;
    let (width, height) = decoder.dimensions();
    check_size(width, height, limits)?;
    decoder
        .set_limits(decoder_limits(width, height, limits))
        .map_err(|e| TextureError::from(image_error(e)))?;
    let image = image::DynamicImage::from_decoder(decoder)
        .map_err(|e| TextureError::from(image_error(e)))?;
    level(image, width, height)
}

/// The decoder's own fence, behind the header check: the same sides, and 16 bytes a pixel plus
/// 1 MiB of allocation (16-bit RGBA is 8 bytes a pixel with rows of scratch; a JPEG's component
/// planes, at most CMYK, sit beside its 4-byte output).
fn decoder_limits(width: u32, height: u32, limits: &TextureLimits) -> image::Limits {
    let mut decoder_limits = image::Limits::default();
    decoder_limits.max_image_width = Some(limits.max_side);
    decoder_limits.max_image_height = Some(limits.max_side);
    let pixels = u64::from(width) * u64::from(height);
    decoder_limits.max_alloc = Some(pixels.saturating_mul(16).saturating_add(1 << 20));
    decoder_limits
}

fn level(image: image::DynamicImage, width: u32, height: u32) -> Result<Level, TextureError> {
    let rgba = image.into_rgba8();
    if rgba.width() != width || rgba.height() != height {
        return Err(TextureError::Corrupt(
            "the decoded size differs from the header's".into(),
        ));
    }
    let texels = rgba
        .as_raw()
        .chunks_exact(4)
        .map(|p| [p[0], p[1], p[2], p[3]])
        .collect();
    Ok(Level {
        width,
        height,
        texels,
    })
}

/// The level-0 image of a texture source: `builtin:NAME` (generated), `asset:ID` (from
/// `assets`, decoded under `limits`) or `data:image/png;base64,…` / `data:image/jpeg;base64,…`
/// (decoded under `limits`; the bytes' signature decides the decoder, and must agree with the
/// type the URI names).
/// Anything else — a path, a URL — is refused: nothing is read from disk or fetched.
pub fn load(
    src: &str,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
) -> Result<Level, TextureError> {
    match AssetSource::parse(src) {
        Some(AssetSource::Builtin(name)) => {
            builtin(name).ok_or_else(|| TextureError::UnknownBuiltin(shorten(name)))
        }
        Some(AssetSource::Asset(id)) => {
            let bytes = assets
                .asset(id)
                .ok_or_else(|| TextureError::UnknownAsset(shorten(id)))?;
            decode_image(&bytes, limits)
        }
        Some(source @ AssetSource::Data { mime, base64 }) => {
            let Some(format) = ImageFormat::from_mime(mime) else {
                return Err(TextureError::BadDataUri(format!(
                    "type `{}` is neither {PNG_MIME} nor {JPEG_MIME}",
                    shorten(mime)
                )));
            };
            // Refuse an oversized payload before decoding its base64.
            let decoded_at_least = base64.len() / 4 * 3;
            if decoded_at_least > limits.max_bytes.saturating_add(3) {
                return Err(TextureError::FileTooLarge {
                    bytes: decoded_at_least,
                    max: limits.max_bytes,
                });
            }
            let bytes = source.decode().ok_or_else(|| {
                TextureError::BadDataUri("the payload is not valid base64".into())
            })?;
            match ImageFormat::sniff(&bytes) {
                Some(found) if found != format => Err(TextureError::BadDataUri(format!(
                    "the URI says {} but the bytes are a {}",
                    format.mime(),
                    found.name()
                ))),
                _ => decode_as(format, &bytes, limits),
            }
        }
        None => Err(TextureError::NotASource(shorten(src))),
    }
}

/// At most 64 characters of user text in a message.
fn shorten(s: &str) -> String {
    const MAX: usize = 64;
    if s.chars().count() <= MAX {
        s.to_owned()
    } else {
        let mut t: String = s.chars().take(MAX).collect();
        t.push('…');
        t
    }
}
