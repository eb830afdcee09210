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
use crate::mesh::gltf::GltfLimits;
use crate::scene::{parse_scene, Scene};
use crate::texture::{AssetLookup, ImageFormat, TextureLimits};
use image::RgbaImage;
use std::collections::HashMap;
use std::io::{BufReader, BufWriter};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The largest request a worker reads (header and blobs together).
pub const MAX_REQUEST_BYTES: u64 = 1 << 30;

#[derive(Clone, Debug, clap::Args)]
pub struct WorkerArgs {
    /// Adapter to open (as `shadelab render --adapter`).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Exit if one request runs longer than this many milliseconds (the server's deadline plus
    /// a grace period; the server normally kills the worker first).
    #[arg(long, default_value_t = 60_000)]
    pub hard_deadline_ms: u64,
    /// The longest auto's check of the model's choice runs (`shadelab serve --auto-check`).
    #[arg(long, default_value_t = 4_000)]
    pub auto_check_ms: u64,
}

/// The worker's main loop. Returns when stdin closes (the server is done with it).
pub fn run(args: WorkerArgs) -> anyhow::Result<()> {
    let started_job = Arc::new(AtomicU64::new(0));
    let auto_check = Duration::from_millis(args.auto_check_ms.max(1));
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
            handle(&mut renderer, request, message.blobs, auto_check)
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

/// The bytes of the uploaded assets a request carries, by id (without `asset:`).
struct RequestAssets(HashMap<String, Arc<[u8]>>);

impl RequestAssets {
    fn new(names: Vec<String>, blobs: Vec<Vec<u8>>) -> Self {
        let map = names
            .into_iter()
            .zip(blobs)
            .map(|(name, bytes)| {
                let id = name.strip_prefix("asset:").unwrap_or(&name).to_string();
                (id, Arc::from(bytes))
            })
            .collect();
        Self(map)
    }
}

impl AssetLookup for RequestAssets {
    fn asset(&self, id: &str) -> Option<Arc<[u8]>> {
        self.0.get(id).cloned()
    }
}

fn handle(
    renderer: &mut NativeRenderer,
    request: Request,
    mut blobs: Vec<Vec<u8>>,
    auto_check: Duration,
) -> Message {
    match request {
        Request::Render { scene, assets } => {
            let assets = RequestAssets::new(assets, blobs);
            match parse(&scene) {
                Ok(scene) => {
                    let start = Instant::now();
                    let (scene, auto, checked) = auto_checked(renderer, scene, &assets, auto_check);
                    match render(renderer, &scene, &assets) {
                        Ok((image, _, warnings)) => {
                            image_reply(&image, ms_since(start), warnings, auto, !checked)
                        }
                        Err(e) => e,
                    }
                }
                Err(e) => e,
            }
        }
        Request::Reference { scene, assets } => {
            // The scene's uploaded assets too (`asset:ID` textures and models), as the GPU
            // render and the explanation read them.
            let assets = RequestAssets::new(assets, blobs);
            match parse(&scene) {
                Ok(scene) => {
                    let start = Instant::now();
                    match crate::reference::render_with(&scene, &assets, &TextureLimits::default())
                    {
                        Ok(image) => {
                            image_reply(&image, ms_since(start), Vec::new(), String::new(), false)
                        }
                        Err(e) => {
                            bad_input("the reference cannot render this scene", "$", e.to_string())
                        }
                    }
                }
                Err(e) => e,
            }
        }
        Request::Compare { scene, assets } => {
            let Some(png) = blobs.pop() else {
                return bad_input("no image to compare", "png", "the request carried no PNG");
            };
            let assets = RequestAssets::new(assets, blobs);
            match parse(&scene) {
                Ok(scene) => compare(renderer, &scene, &assets, &png),
                Err(e) => e,
            }
        }
        Request::Explain {
            scene,
            assets,
            x,
            y,
        } => {
            let assets = RequestAssets::new(assets, blobs);
            match parse(&scene) {
                Ok(scene) => explain(&scene, &assets, x, y),
                Err(e) => e,
            }
        }
        Request::CheckAsset { kind } => {
            let bytes = blobs.first().map(Vec::as_slice).unwrap_or_default();
            match check_asset(kind, bytes) {
                Ok((summary, warnings)) => {
                    Message::new(&Reply::AssetChecked { summary, warnings }, vec![])
                }
                Err(message) => bad_input("the asset is not usable", "$", message),
            }
        }
    }
}

/// `POST /api/explain`: the reference's pixel (x, y), term by term.
fn explain(scene: &Scene, assets: &RequestAssets, x: u32, y: u32) -> Message {
    let start = Instant::now();
    match crate::reference::explain::explain(scene, assets, &TextureLimits::default(), x, y) {
        Ok(explained) => Message::new(
            &Reply::Explained {
                render_ms: ms_since(start),
                explanation: explained.to_json(scene),
            },
            vec![],
        ),
        Err(e @ crate::reference::ReferenceError::OutsideImage { .. }) => {
            bad_input("the pixel is outside the image", "x", e.to_string())
        }
        Err(e) => bad_input("the reference cannot render this scene", "$", e.to_string()),
    }
}

fn ms_since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

/// The server sends canonical JSON of a scene it validated; a failure here is a server bug,
/// reported as bad input rather than trusted blindly.
fn parse(scene: &str) -> Result<Scene, Message> {
    parse_scene(scene).map_err(|errors| scene_errors("invalid scene", errors.0))
}

fn scene_errors(error: &str, errors: Vec<crate::scene::SceneError>) -> Message {
    let reply = Reply::Failed {
        bad_input: true,
        error: error.into(),
        details: errors
            .into_iter()
            .map(|e| Detail::new(e.path, e.message))
            .collect(),
        fatal: false,
    };
    Message::new(&reply, vec![])
}

/// `"auto"` resolved as `shadelab render` resolves it: the model's proposal checked against the
/// f64 ground truth on this worker's adapter (`lab::auto_fit::checked`); the scene to draw, the
/// `x-auto` JSON of what it chose, and whether that was checked. A scene without auto comes back
/// as it is (checked: nothing to check). Where the check cannot run (the truth or the GPU cannot
/// draw the scene, or it takes longer than `budget`, `--auto-check`), the model's choice goes on
/// to the render, which names what is wrong, unchecked: the server does not cache it.
fn auto_checked(
    renderer: &mut NativeRenderer,
    scene: Scene,
    assets: &RequestAssets,
    budget: Duration,
) -> (Scene, String, bool) {
    use crate::auto;
    use crate::lab::auto_fit;
    if !scene.uses_auto() {
        return (scene, String::new(), true);
    }
    let model = auto::AutoModel::builtin();
    // Within the render's deadline (10 s by default) whatever the scene.
    let checked = auto_fit::checked_on(renderer, &scene, model, assets, Some(budget));
    let (resolved, choices, checked) = match checked {
        Ok(c) => (c.scene, c.choices, true),
        Err(e) => {
            log::warn!("auto: the model's choice could not be checked ({e:#}); drawn unchecked");
            let (scene, choices) = auto::resolve(&scene, model);
            (scene, choices, false)
        }
    };
    let json = serde_json::to_string(&choices).unwrap_or_default();
    (resolved, json, checked)
}

fn render(
    renderer: &mut NativeRenderer,
    scene: &Scene,
    assets: &RequestAssets,
) -> Result<(RgbaImage, f64, Vec<crate::scene::SceneError>), Message> {
    let start = Instant::now();
    match renderer.render_with_assets(scene, Default::default(), assets) {
        Ok((image, timings)) => Ok((image, ms_since(start), timings.warnings)),
        Err(GpuError::Texture(errors)) => Err(scene_errors("a texture cannot be used", errors)),
        Err(e @ (GpuError::Mesh(_) | GpuError::MeshTooLarge(_))) => Err(bad_input(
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

/// PNG bytes at the API's settings: fast compression, the adaptive filter (the server's renders
/// are sent at once, not archived; `shadelab bench --path` times the alternatives).
pub fn encode_png(image: &RgbaImage) -> Vec<u8> {
    use image::codecs::png::{CompressionType, FilterType};
    encode_png_with(image, CompressionType::Fast, FilterType::Adaptive)
}

/// PNG bytes with the given compression and filter.
pub fn encode_png_with(
    image: &RgbaImage,
    compression: image::codecs::png::CompressionType,
    filter: image::codecs::png::FilterType,
) -> Vec<u8> {
    use image::codecs::png::PngEncoder;
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    let encoder = PngEncoder::new_with_quality(&mut out, compression, filter);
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

fn image_reply(
    image: &RgbaImage,
    render_ms: f64,
    warnings: Vec<crate::scene::SceneError>,
    auto: String,
    unchecked: bool,
) -> Message {
    Message::new(
        &Reply::Image {
            render_ms,
            warnings,
            auto,
            unchecked,
        },
        vec![encode_png(image)],
    )
}

/// Decodes an untrusted PNG of exactly `width`×`height` with the textures' decoder: the header
/// is checked before anything is allocated.
pub fn decode_frame(bytes: &[u8], width: u32, height: u32) -> Result<RgbaImage, String> {
    let limits = TextureLimits {
        max_side: width.max(height),
        max_pixels: width as u64 * height as u64,
        max_bytes: usize::MAX,
    };
    let level = crate::texture::decode_png(bytes, &limits).map_err(|e| e.to_string())?;
    if (level.width, level.height) != (width, height) {
        return Err(format!(
            "the PNG is {}×{}; the scene renders at {width}×{height}",
            level.width, level.height
        ));
    }
    let raw = level.texels.into_iter().flatten().collect();
    RgbaImage::from_raw(width, height, raw).ok_or_else(|| "the decoded PNG is short".into())
}

fn compare(
    renderer: &mut NativeRenderer,
    scene: &Scene,
    assets: &RequestAssets,
    png: &[u8],
) -> Message {
    let (w, h) = (scene.image.width, scene.image.height);
    let test = match decode_frame(png, w, h) {
        Ok(t) => t,
        Err(e) => return bad_input("the image to compare is not usable", "png", e),
    };
    let (server, render_ms, _) = match render(renderer, scene, assets) {
        Ok(r) => r,
        Err(e) => return e,
    };
    let compared = crate::metrics::compare(&server, &test)
        .and_then(|m| Ok((m, crate::metrics::diff_heatmap(&server, &test)?)));
    match compared {
        Ok((metrics, heatmap)) => Message::new(
            &Reply::Compared { render_ms, metrics },
            vec![encode_png(&server), encode_png(&heatmap)],
        ),
        Err(e) => bad_input("the images cannot be compared", "png", e.to_string()),
    }
}

/// Fully checks an upload with the decoders rendering will use: a PNG decodes within the
/// texture limits, a JPEG too; a glTF imports (which refuses external URIs: nothing is read or fetched).
pub fn check_asset(kind: AssetKind, bytes: &[u8]) -> Result<(String, Vec<String>), String> {
    match kind {
        AssetKind::Png | AssetKind::Jpeg => {
            let format = ImageFormat::from_mime(kind.mime()).unwrap_or(ImageFormat::Png);
            let level = crate::texture::decode_as(format, bytes, &TextureLimits::default())
                .map_err(|e| e.to_string())?;
            Ok((
                format!("{} {}×{}", format.name(), level.width, level.height),
                vec![],
            ))
        }
        AssetKind::GltfJson | AssetKind::GltfBinary => {
            let binary = bytes.starts_with(b"glTF");
            if binary != (kind == AssetKind::GltfBinary) {
                return Err(format!(
                    "the bytes are {}, but the Content-Type says {}",
                    if binary {
                        "binary glTF"
                    } else {
                        "not binary glTF"
                    },
                    kind.mime()
                ));
            }
            let model = crate::mesh::gltf::import(bytes, &GltfLimits::default())
                .map_err(|e| e.to_string())?;
            Ok((
                format!(
                    "glTF: {} primitives, {} triangles",
                    model.primitives.len(),
                    model.triangle_count()
                ),
                model.warnings,
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gltf_with_external_uris_is_refused() {
        let bad =
            br#"{"asset":{"version":"2.0"},"buffers":[{"uri":"../../etc/passwd","byteLength":3}]}"#;
        let err = check_asset(AssetKind::GltfJson, bad).unwrap_err();
        assert!(err.contains("external URIs are refused"), "{err}");
        let url = br#"{"asset":{"version":"2.0"},"images":[{"uri":"http://example.com/a.png"}]}"#;
        assert!(check_asset(AssetKind::GltfJson, url).is_err());
        assert!(
            check_asset(AssetKind::GltfBinary, b"{}").is_err(),
            "mislabelled"
        );
    }

    #[test]
    fn frames_decode_at_exactly_the_scene_size() {
        let image = RgbaImage::from_pixel(4, 3, image::Rgba([1, 2, 3, 255]));
        let png = encode_png(&image);
        assert_eq!(decode_frame(&png, 4, 3).unwrap(), image);
        assert!(decode_frame(&png, 3, 3).is_err(), "wider than the scene");
        assert!(decode_frame(&png, 8, 8).is_err(), "smaller than the scene");
        assert!(
            decode_frame(&png[..png.len() / 2], 4, 3).is_err(),
            "truncated"
        );
        assert!(decode_frame(b"GIF89a", 4, 3).is_err());
        assert!(check_asset(AssetKind::Png, &png).is_ok());
        assert!(check_asset(AssetKind::Png, b"GIF89a").is_err());
    }
}
