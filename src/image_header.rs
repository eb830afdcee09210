//! What an image file is and how large it says it is, from its first bytes: the PNG and JPEG
//! signatures and headers. A leaf below the scene (which checks a `data:` image's header as it
//! parses) and the texture loader (which decodes): neither imports the other for it.

use image::ImageDecoder as _;
use std::io::Cursor;

pub const PNG_MIME: &str = "image/png";
pub const JPEG_MIME: &str = "image/jpeg";

/// Why a header could not be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum HeaderError {
    #[error("not a PNG image (the PNG signature is missing)")]
    NotPng,
    #[error("not a PNG or JPEG image (neither signature is there)")]
    NotAnImage,
    #[error("the image is truncated or corrupt: {0}")]
    Corrupt(String),
}

pub const PNG_SIGNATURE: &[u8; 8] = b"\x89PNG\r\n\x1a\n";
/// SOI and the first byte of the next marker.
pub const JPEG_SIGNATURE: &[u8; 3] = &[0xFF, 0xD8, 0xFF];

/// The encodings a texture may come in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Jpeg,
}

impl ImageFormat {
    /// By signature: the first bytes of the file, never a name or a claimed type.
    pub fn sniff(bytes: &[u8]) -> Option<Self> {
        if bytes.starts_with(PNG_SIGNATURE) {
            Some(ImageFormat::Png)
        } else if bytes.starts_with(JPEG_SIGNATURE) {
            Some(ImageFormat::Jpeg)
        } else {
            None
        }
    }

    /// By a claimed type (`image/png`, `image/jpeg`, any case); `None` for any other.
    pub fn from_mime(mime: &str) -> Option<Self> {
        [ImageFormat::Png, ImageFormat::Jpeg]
            .into_iter()
            .find(|f| mime.eq_ignore_ascii_case(f.mime()))
    }

    pub fn mime(self) -> &'static str {
        match self {
            ImageFormat::Png => PNG_MIME,
            ImageFormat::Jpeg => JPEG_MIME,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ImageFormat::Png => "PNG",
            ImageFormat::Jpeg => "JPEG",
        }
    }
}

/// The format and the width and height a PNG or JPEG declares in its header, read without
/// decoding a pixel (the JPEG decoder reads markers up to the frame header and stops).
pub fn image_size(bytes: &[u8]) -> Result<(ImageFormat, u32, u32), HeaderError> {
    match ImageFormat::sniff(bytes) {
        Some(ImageFormat::Png) => png_header_size(bytes).map(|(w, h)| (ImageFormat::Png, w, h)),
        Some(ImageFormat::Jpeg) => {
            let decoder =
                image::codecs::jpeg::JpegDecoder::new(Cursor::new(bytes)).map_err(image_error)?;
            let (w, h) = decoder.dimensions();
            Ok((ImageFormat::Jpeg, w, h))
        }
        None => Err(HeaderError::NotAnImage),
    }
}

/// The width and height in a PNG's IHDR chunk (which the format requires to come first).
pub fn png_header_size(bytes: &[u8]) -> Result<(u32, u32), HeaderError> {
    if bytes.len() < 8 || &bytes[..8] != PNG_SIGNATURE {
        return Err(HeaderError::NotPng);
    }
    if bytes.len() < 24 {
        return Err(HeaderError::Corrupt(
            "the file ends inside its header (IHDR)".into(),
        ));
    }
    if &bytes[12..16] != b"IHDR" {
        return Err(HeaderError::Corrupt(
            "the first chunk is not the header (IHDR)".into(),
        ));
    }
    let be =
        |at: usize| u32::from_be_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    Ok((be(16), be(20)))
}

/// An `image` crate error as the header error a person reads.
pub fn image_error(e: image::ImageError) -> HeaderError {
    match e {
        image::ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            HeaderError::Corrupt("the file ends before its image data does".into())
        }
        image::ImageError::Limits(l) => HeaderError::Corrupt(format!("over the limits: {l}")),
        other => HeaderError::Corrupt(other.to_string()),
    }
}
