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

// ---------------------------------------------------------------------------------------------
// glTF conformance assets

/// The 2 × 2 quad at y = 0 facing +Y (counter-clockwise seen from above), UVs (0, 0) at
/// (−1, −1) to (1, 1) at (1, 1).
pub const QUAD_POSITIONS: [[f32; 3]; 4] = [
    [-1.0, 0.0, -1.0],
    [1.0, 0.0, -1.0],
    [-1.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
];
pub const QUAD_UVS: [[f32; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
pub const QUAD_INDICES: [u16; 6] = [0, 2, 1, 1, 2, 3];

/// A `.gltf` (JSON, buffers and images as `data:` URIs) of the quad above; `material` is the
/// glTF material JSON, `images` its images as (MIME type, bytes), textures one per image in
/// order. `extra` is merged into the root (extensionsUsed, extensionsRequired; `"points": true`
/// adds a POINTS primitive). Returns the JSON text.
pub fn quad_gltf(material: Value, images: &[(&str, Vec<u8>)], extra: Value) -> Vec<u8> {
    let mut buffer = Vec::new();
    for p in QUAD_POSITIONS {
        p.iter()
            .for_each(|x| buffer.extend_from_slice(&x.to_le_bytes()));
    }
    for _ in 0..4 {
        [0f32, 1.0, 0.0]
            .iter()
            .for_each(|x| buffer.extend_from_slice(&x.to_le_bytes()));
    }
    for uv in QUAD_UVS {
        uv.iter()
            .for_each(|x| buffer.extend_from_slice(&x.to_le_bytes()));
    }
    for i in QUAD_INDICES {
        buffer.extend_from_slice(&i.to_le_bytes());
    }
    let mut root = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]}],
        "materials": [material],
        "textures": (0..images.len()).map(|i| json!({"source": i})).collect::<Vec<_>>(),
        "images": images.iter().map(|(mime, bytes)| json!({"uri": data_uri(mime, bytes)})).collect::<Vec<_>>(),
        "buffers": [{"byteLength": buffer.len(), "uri": data_uri("application/octet-stream", &buffer)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 32},
            {"buffer": 0, "byteOffset": 128, "byteLength": 12}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, 0, -1], "max": [1, 0, 1]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ]
    });
    if let (Some(root), Some(extra)) = (root.as_object_mut(), extra.as_object()) {
        for (k, v) in extra {
            if k == "points" {
                // A POINTS primitive beside the triangles (mode 0): skipped with a warning.
                root["meshes"][0]["primitives"]
                    .as_array_mut()
                    .expect("primitives")
                    .push(json!({"attributes": {"POSITION": 0}, "mode": 0}));
            } else {
                root.insert(k.clone(), v.clone());
            }
        }
    }
    root.to_string().into_bytes()
}

/// The scene every conformance asset is seen in: the quad straight from above, filling the
/// image (pixel (x, y) sees uv ((x + ½)/size, (y + ½)/size)), one point light, some ambient.
pub fn quad_scene(name: &str, gltf: &[u8], size: u32, lit: bool) -> Value {
    let lights = if lit {
        json!([{"type": "point", "position": [0.6, 1.2, 0.4], "attenuation": {"constant": 1, "linear": 0, "quadratic": 0.2}}])
    } else {
        json!([])
    };
    json!({
        "name": name,
        "image": {"width": size, "height": size, "background": [0, 0, 0]},
        "camera": {"eye": [0, 2, 0], "target": [0, 0, 0], "up": [0, 0, -1],
                   "fov_y_deg": 2.0 * (0.5f64).atan().to_degrees(), "near": 0.1, "far": 100},
        "ambient": [0.15, 0.15, 0.15],
        "lights": lights,
        "objects": [{
            "mesh": {"gltf": data_uri("model/gltf+json", gltf)},
            "material": {"ka": [1, 1, 1], "kd": [0.8, 0.8, 0.8], "ks": [0.3, 0.3, 0.3], "shininess": 24}
        }]
    })
}

/// The generated conformance scenes, by name: JPEG (baseline and progressive) base colours,
/// KHR_texture_transform (required), emission with KHR_materials_emissive_strength and a JPEG
/// emissive texture, KHR_materials_unlit, and an unsupported extension that is only used (and
/// a points primitive) — each drawn on the server, in the browser and by the f64 reference.
pub fn conformance_scenes(size: u32) -> Vec<(String, Value)> {
    let (w, h) = (64, 64);
    let rgb = picture(w, h);
    let baseline = jpeg_baseline(w, h, &rgb, 92);
    let progressive = jpeg_progressive(w, h, &rgb, 92);
    let glow: Vec<u8> = picture(w, h)
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[0], p[1]])
        .collect();
    let glow = jpeg_baseline(w, h, &glow, 92);
    let png = png_rgb(w, h, &rgb);
    let base =
        |index: usize| json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": index}}});
    let t = "KHR_texture_transform";
    let s = "KHR_materials_emissive_strength";
    let u = "KHR_materials_unlit";
    let assets = vec![
        (
            "gltf-jpeg-baseline",
            quad_gltf(base(0), &[("image/jpeg", baseline.clone())], json!({})),
            true,
        ),
        (
            "gltf-jpeg-progressive-transform",
            quad_gltf(
                json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0,
                    "extensions": {t: {"offset": [0.1, -0.2], "rotation": 0.4, "scale": [1.5, 2.0]}}}}}),
                &[("image/jpeg", progressive)],
                json!({"extensionsUsed": [t], "extensionsRequired": [t]}),
            ),
            true,
        ),
        (
            "gltf-emissive",
            quad_gltf(
                json!({"pbrMetallicRoughness": {"baseColorFactor": [0.3, 0.3, 0.3, 1]},
                       "emissiveFactor": [0.4, 0.3, 0.2], "emissiveTexture": {"index": 0},
                       "extensions": {s: {"emissiveStrength": 1.5}}}),
                &[("image/jpeg", glow)],
                json!({"extensionsUsed": [s]}),
            ),
            true,
        ),
        (
            "gltf-unlit",
            quad_gltf(
                json!({"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.8, 1.0, 1], "baseColorTexture": {"index": 0}},
                       "extensions": {u: {}}}),
                &[("image/png", png)],
                json!({"extensionsUsed": [u], "extensionsRequired": [u]}),
            ),
            true,
        ),
        (
            "gltf-ignored-extension",
            quad_gltf(
                json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
                       "extensions": {"KHR_materials_clearcoat": {"clearcoatFactor": 1}}}),
                &[("image/jpeg", baseline)],
                json!({"extensionsUsed": ["KHR_materials_clearcoat"], "points": true}),
            ),
            true,
        ),
    ];
    assets
        .into_iter()
        .map(|(name, gltf, lit)| {
            (
                name.to_string(),
                quad_scene(&format!("conformance: {name}"), &gltf, size, lit),
            )
        })
        .collect()
}
