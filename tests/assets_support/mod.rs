//! Images and glTF assets the tests generate: JPEGs (baseline with the `image` crate's encoder,
//! progressive with `jpeg-encoder`), and the glTF conformance assets (JPEG textures, texture
//! transforms, emission, unlit, extensions) as scenes that embed them as `data:` URIs. Nothing
//! here is read from disk or downloaded; every test that uses an asset makes it.
#![allow(dead_code)]

use base64::Engine as _;
#[allow(unused_imports)]
use serde_json::{json, Value};

/// A smooth RGB test picture (gradients and a soft disc: what JPEG keeps well), row 0 at the top.
pub fn picture(width: u32, height: u32) -> Vec<u8> {
    let mut rgb = Vec::with_capacity((width * height * 3) as usize);
    for y in 0..height {
        for x in 0..width {
            let u = (x as f64 + 0.5) / width as f64;
            let v = (y as f64 + 0.5) / height as f64;
            let d = ((u - 0.6).powi(2) + (v - 0.4).powi(2)).sqrt();
            let disc = (1.0 - (d / 0.3)).clamp(0.0, 1.0);
            rgb.push((40.0 + 200.0 * u) as u8);
            rgb.push((30.0 + 180.0 * v * (1.0 - 0.5 * disc)) as u8);
            rgb.push((60.0 + 170.0 * disc) as u8);
        }
    }
    rgb
}

/// Baseline (sequential) JPEG at `quality`, 4:2:0, through the `image` crate.
pub fn jpeg_baseline(width: u32, height: u32, rgb: &[u8], quality: u8) -> Vec<u8> {
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .expect("encodes a baseline JPEG");
    out
}

/// Progressive JPEG at `quality` through `jpeg-encoder`.
pub fn jpeg_progressive(width: u32, height: u32, rgb: &[u8], quality: u8) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = jpeg_encoder::Encoder::new(&mut out, quality);
    encoder.set_progressive(true);
    encoder
        .encode(
            rgb,
            width as u16,
            height as u16,
            jpeg_encoder::ColorType::Rgb,
        )
        .expect("encodes a progressive JPEG");
    out
}

/// The start-of-frame markers a JPEG holds: 0xC0 baseline, 0xC2 progressive, …
pub fn jpeg_frame_markers(bytes: &[u8]) -> Vec<u8> {
    let mut markers = Vec::new();
    let mut at = 2;
    while at + 4 <= bytes.len() && bytes[at] == 0xFF {
        let marker = bytes[at + 1];
        if marker == 0xDA {
            break; // start of scan: entropy-coded data follows
        }
        if (0xC0..=0xCF).contains(&marker) && ![0xC4, 0xC8, 0xCC].contains(&marker) {
            markers.push(marker);
        }
        let len = u16::from_be_bytes([bytes[at + 2], bytes[at + 3]]) as usize;
        at += 2 + len;
    }
    markers
}

pub fn png_rgb(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .expect("encodes a PNG");
    out
}

pub fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!(
        "data:{mime};base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}
