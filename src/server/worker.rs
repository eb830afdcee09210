//! The render worker: `shadelab worker` (hidden), started by the server's [`super::pool`].
//!
//! It opens the software adapter once, says [`Reply::Ready`], then answers one request at a time
//! on stdin/stdout ([`super::protocol`]) with its device, pipelines and meshes kept warm. It
//! reads no file and fetches nothing: the server sends every asset's bytes with the request.
//! Anything untrusted that needs decoding (PNG uploads, the browser's frame) is decoded here,
//! so a hostile input costs at most this process. A watchdog thread exits the process if the
//! server goes away or a request runs far past its deadline (the server kills it first; this
//! is the second line).

use super::protocol::{self, AssetKind, Detail, Message, Reply, Request};
use crate::gpu::native::{describe, NativeRenderer};
use crate::gpu::GpuError;
use crate::scene::{parse_scene, Scene, MAX_TEXTURE_SIDE};
use image::RgbaImage;
use std::io::{BufReader, BufWriter};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The largest request a worker reads (header and blobs together).
pub const MAX_REQUEST_BYTES: u64 = 1 << 30;
/// The memory a single image decode may allocate (an 8192² RGBA16 PNG is 512 MiB).
const DECODE_ALLOC_BYTES: u64 = 512 << 20;

#[derive(Clone, Debug, clap::Args)]
pub struct WorkerArgs {
    /// Adapter to open (as `shadelab render --adapter`).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Exit if one request runs longer than this many milliseconds (the server's deadline plus
    /// a grace period; the server normally kills the worker first).
    #[arg(long, default_value_t = 60_000)]
    pub hard_deadline_ms: u64,
}

/// The worker's main loop. Returns when stdin closes (the server is done with it).
pub fn run(args: WorkerArgs) -> anyhow::Result<()> {
    let started_job = Arc::new(AtomicU64::new(0));
    spawn_watchdog(started_job.clone(), args.hard_deadline_ms);
    let stdin = std::io::stdin();
    let stdout = std::io::stdout();
    let mut input = BufReader::new(stdin.lock());
    let mut output = BufWriter::new(stdout.lock());

    let mut renderer = match NativeRenderer::new(args.adapter.as_deref()) {
        Ok(r) => r,
        Err(e) => {
            let reply = failed(false, "the worker could not open the GPU adapter", &e, true);
            protocol::write_message(&mut output, &Message::new(&reply, vec![]))?;
            anyhow::bail!("opening the adapter: {e}");
        }
    };
    let ready = Reply::Ready {
        adapter: describe(renderer.adapter_info()),
        pid: std::process::id(),
    };
    protocol::write_message(&mut output, &Message::new(&ready, vec![]))?;

    let epoch = Instant::now();
    while let Some(message) = protocol::read_message(&mut input, MAX_REQUEST_BYTES)? {
        let request: Request = message.header()?;
        started_job.store(epoch.elapsed().as_millis() as u64 + 1, Ordering::SeqCst);
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            handle(&mut renderer, request, message.blobs)
        }));
        started_job.store(0, Ordering::SeqCst);
        let (reply, fatal) = match outcome {
            Ok(reply) => (reply, false),
            Err(panic) => {
                let what = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "unknown panic".into());
                let reply = failed(false, "the renderer panicked", &what, true);
                (Message::new(&reply, vec![]), true)
            }
        };
        protocol::write_message(&mut output, &reply)?;
        if fatal {
            // The device may be in any state after a panic: let the server start a fresh one.
            anyhow::bail!("exiting after a panic");
        }
    }
    Ok(())
}

fn spawn_watchdog(started_job: Arc<AtomicU64>, hard_deadline_ms: u64) {
    let parent = std::os::unix::process::parent_id();
    let epoch = Instant::now();
    std::thread::spawn(move || loop {
        std::thread::sleep(Duration::from_millis(250));
        if std::os::unix::process::parent_id() != parent {
            log::error!("worker: the server has gone; exiting");
            std::process::exit(3);
        }
        let started = started_job.load(Ordering::SeqCst);
        let now = epoch.elapsed().as_millis() as u64 + 1;
        if started != 0 && now.saturating_sub(started) > hard_deadline_ms {
            log::error!("worker: a request ran past {hard_deadline_ms} ms; exiting");
            std::process::exit(4);
        }
    });
}

fn failed(bad_input: bool, error: &str, cause: &dyn std::fmt::Display, fatal: bool) -> Reply {
    Reply::Failed {
        bad_input,
        error: error.into(),
        details: vec![Detail::new("$", cause.to_string())],
        fatal,
    }
}

fn bad_input(error: &str, path: &str, message: impl Into<String>) -> Message {
    let reply = Reply::Failed {
        bad_input: true,
        error: error.into(),
        details: vec![Detail::new(path, message)],
        fatal: false,
    };
    Message::new(&reply, vec![])
}

fn handle(renderer: &mut NativeRenderer, request: Request, mut blobs: Vec<Vec<u8>>) -> Message {
    match request {
        Request::Render { scene, .. } => match parse(&scene) {
            Ok(scene) => match render(renderer, &scene) {
                Ok((image, ms)) => image_reply(&image, ms),
                Err(e) => e,
            },
            Err(e) => e,
        },
        Request::Reference { scene, .. } => match parse(&scene) {
            Ok(scene) => {
                let start = Instant::now();
                match crate::reference::render(&scene) {
                    Ok(image) => image_reply(&image, ms_since(start)),
                    Err(e) => {
                        bad_input("the reference cannot render this scene", "$", e.to_string())
                    }
                }
            }
            Err(e) => e,
        },
        Request::Compare { scene, .. } => {
            let Some(png) = blobs.pop() else {
                return bad_input("no image to compare", "png", "the request carried no PNG");
            };
            match parse(&scene) {
                Ok(scene) => compare(renderer, &scene, &png),
                Err(e) => e,
            }
        }
        Request::CheckAsset { kind } => {
            let bytes = blobs.first().map(Vec::as_slice).unwrap_or_default();
            match check_asset(kind, bytes) {
                Ok(summary) => Message::new(&Reply::AssetChecked { summary }, vec![]),
                Err(message) => bad_input("the asset is not usable", "$", message),
            }
        }
    }
}

fn ms_since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// The server sends canonical JSON of a scene it validated; a failure here is a server bug,
/// reported as bad input rather than trusted blindly.
fn parse(scene: &str) -> Result<Scene, Message> {
    parse_scene(scene).map_err(|errors| {
        let reply = Reply::Failed {
            bad_input: true,
            error: "invalid scene".into(),
            details: errors
                .0
                .into_iter()
                .map(|e| Detail::new(e.path, e.message))
                .collect(),
            fatal: false,
        };
        Message::new(&reply, vec![])
    })
}

fn render(renderer: &mut NativeRenderer, scene: &Scene) -> Result<(RgbaImage, f64), Message> {
    let start = Instant::now();
    match renderer.render_with(scene, Default::default()) {
        Ok((image, _)) => Ok((image, ms_since(start))),
        Err(GpuError::Mesh(e)) => Err(bad_input(
            "the scene's meshes cannot be built",
            "objects",
            e.to_string(),
        )),
        Err(GpuError::Wgpu(e)) if scene.shader.is_some() => Err(bad_input(
            "the custom shader failed on the GPU",
            "shader.wgsl",
            e,
        )),
        Err(e) => Err(Message::new(
            &failed(false, "the GPU render failed", &e, false),
            vec![],
        )),
    }
}

/// PNG bytes, fast compression: the server's renders are sent at once, not archived.
pub fn encode_png(image: &RgbaImage) -> Vec<u8> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    let encoder =
        PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive);
    // Encoding an in-memory RGBA8 image into a Vec cannot fail but for a size mismatch, which
    // `RgbaImage` rules out.
    if let Err(e) = encoder.write_image(
        image.as_raw(),
        image.width(),
        image.height(),
        image::ExtendedColorType::Rgba8,
    ) {
        log::error!("PNG encoding failed: {e}");
    }
    out
}

fn image_reply(image: &RgbaImage, render_ms: f64) -> Message {
    Message::new(&Reply::Image { render_ms }, vec![encode_png(image)])
}

/// Decodes an untrusted PNG with every side at most `max_side` and a bounded allocation.
pub fn decode_png(bytes: &[u8], max_width: u32, max_height: u32) -> Result<RgbaImage, String> {
    let mut reader =
        image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(max_width);
    limits.max_image_height = Some(max_height);
    limits.max_alloc = Some(DECODE_ALLOC_BYTES);
    reader.limits(limits);
    let image = reader
        .decode()
        .map_err(|e| format!("not a usable PNG: {e}"))?;
    Ok(image.to_rgba8())
}

fn compare(renderer: &mut NativeRenderer, scene: &Scene, png: &[u8]) -> Message {
    let (w, h) = (scene.image.width, scene.image.height);
    let test = match decode_png(png, w, h) {
        Ok(t) => t,
        Err(e) => return bad_input("the image to compare is not usable", "png", e),
    };
    let (server, render_ms) = match render(renderer, scene) {
        Ok(r) => r,
        Err(e) => return e,
    };
    let metrics = match crate::metrics::compare(&server, &test) {
        Ok(m) => m,
        Err(e) => return bad_input("the images cannot be compared", "png", e.to_string()),
    };
    let heatmap = match crate::metrics::diff_heatmap(&server, &test) {
        Ok(h) => h,
        Err(e) => return bad_input("the images cannot be compared", "png", e.to_string()),
    };
    Message::new(
        &Reply::Compared { render_ms, metrics },
        vec![encode_png(&server), encode_png(&heatmap)],
    )
}

/// Fully checks an upload: a PNG decodes within the texture limits; glTF is well-formed and
/// names no external URI (the importer would refuse it; the store should not keep it).
pub fn check_asset(kind: AssetKind, bytes: &[u8]) -> Result<String, String> {
    match kind {
        AssetKind::Png => {
            let image = decode_png(bytes, MAX_TEXTURE_SIDE, MAX_TEXTURE_SIDE)?;
            Ok(format!("PNG {}×{}", image.width(), image.height()))
        }
        AssetKind::GltfJson => {
            check_gltf_json(bytes)?;
            Ok(format!("glTF JSON, {} bytes", bytes.len()))
        }
        AssetKind::GltfBinary => {
            let json = glb_json_chunk(bytes)?;
            check_gltf_json(json)?;
            Ok(format!("binary glTF, {} bytes", bytes.len()))
        }
    }
}

fn check_gltf_json(bytes: &[u8]) -> Result<(), String> {
    let value: serde_json::Value =
        serde_json::from_slice(bytes).map_err(|e| format!("not glTF JSON: {e}"))?;
    let Some(root) = value.as_object() else {
        return Err("glTF JSON must be an object".into());
    };
    if !root.get("asset").is_some_and(|a| a.is_object()) {
        return Err("glTF JSON has no `asset` object".into());
    }
    for list in ["buffers", "images"] {
        let Some(items) = root.get(list).and_then(|v| v.as_array()) else {
            continue;
        };
        for (i, item) in items.iter().enumerate() {
            if let Some(uri) = item.get("uri").and_then(|u| u.as_str()) {
                if !uri.starts_with("data:") {
                    return Err(format!(
                        "{list}[{i}].uri names an external file or URL; only data: URIs and \
                         the GLB binary chunk are allowed (nothing is ever fetched or read)"
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The JSON chunk of a GLB container, after checking its header.
fn glb_json_chunk(bytes: &[u8]) -> Result<&[u8], String> {
    let u32_at = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    if bytes.get(..4) != Some(b"glTF".as_slice()) {
        return Err("not a binary glTF (no `glTF` magic)".into());
    }
    match (u32_at(4), u32_at(8), u32_at(12), u32_at(16)) {
        (Some(2), Some(length), Some(chunk_len), Some(0x4E4F_534A)) => {
            if length as usize != bytes.len() {
                return Err(format!(
                    "the GLB header says {length} bytes, the upload has {}",
                    bytes.len()
                ));
            }
            bytes
                .get(20..20usize.saturating_add(chunk_len as usize))
                .ok_or_else(|| "the GLB JSON chunk runs past the end".to_string())
        }
        (Some(v), ..) if v != 2 => Err(format!("expected binary glTF version 2, got {v}")),
        (Some(_), Some(_), Some(_), Some(_)) => Err("the GLB's first chunk is not JSON".into()),
        _ => Err("the binary glTF is truncated".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gltf_with_external_uris_is_refused() {
        let ok = br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"data:application/octet-stream;base64,AAAA","byteLength":3}]}"#;
        assert!(check_asset(AssetKind::GltfJson, ok).is_ok());
        let bad =
            br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"../../etc/passwd","byteLength":3}]}"#;
        let err = check_asset(AssetKind::GltfJson, bad).unwrap_err();
        assert!(err.contains("buffers[0].uri"), "{err}");
        let url = br#"{"asset":{"version":"2.0"},"images":[{"uri":"http://example.com/a.png"}]}"#;
        assert!(check_asset(AssetKind::GltfJson, url).is_err());
    }

    #[test]
    fn glb_headers_are_checked() {
        let json = br#"{"asset":{"version":"2.0"}}  "#;
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&((20 + json.len()) as u32).to_le_bytes());
        glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
        glb.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
        glb.extend_from_slice(json);
        assert!(check_asset(AssetKind::GltfBinary, &glb).is_ok());
        assert!(check_asset(AssetKind::GltfBinary, &glb[..glb.len() - 1]).is_err());
        assert!(check_asset(AssetKind::GltfBinary, b"glTF").is_err());
    }

    #[test]
    fn png_decoding_is_bounded() {
        let image = RgbaImage::from_pixel(4, 3, image::Rgba([1, 2, 3, 255]));
        let png = encode_png(&image);
        assert_eq!(decode_png(&png, 4, 3).unwrap(), image);
        assert!(decode_png(&png, 3, 3).is_err(), "wider than allowed");
        assert!(
            decode_png(&png[..png.len() / 2], 4, 3).is_err(),
            "truncated"
        );
        assert!(decode_png(b"GIF89a", 4, 3).is_err());
    }
}
