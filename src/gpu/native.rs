//! The native, headless side: choosing the software adapter (lavapipe through Vulkan first,
//! llvmpipe through GL as the fallback), an offscreen target, and readback to an RGBA8 image.
//! One [`NativeRenderer`] keeps its device, pipelines, meshes and targets across renders.

use super::renderer::{GpuError, Prepared, RenderOptions, SceneRenderer};
use super::timer::GpuTimer;
use crate::mesh::parts::Loaded;
use crate::scene::Scene;
use crate::texture::{AssetLookup, NoAssets, TextureLimits};
use image::RgbaImage;
use std::time::{Duration, Instant};

/// Environment variable naming the adapter to use, like `--adapter`.
pub const ADAPTER_ENV: &str = "SHADELAB_ADAPTER";
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const FLOAT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The image the scene renderer draws into (single-sampled: it multisamples into its own
/// target and resolves into this one) and the buffer it is read back through.
struct Targets {
    format: wgpu::TextureFormat,
    width: u32,
    height: u32,
    color: wgpu::Texture,
    readback: wgpu::Buffer,
    padded_row: u32,
}

/// Wall-clock split of one render, for `--timings` and the server's headers, and the warnings
/// the render met on the way (a glTF's skipped primitives, ignored extensions).
#[derive(Clone, Debug, Default)]
pub struct RenderTimings {
    pub encode: Duration,
    pub gpu_and_readback: Duration,
    pub warnings: Vec<crate::scene::SceneError>,
}

pub struct NativeRenderer {
    pub(super) device: wgpu::Device,
    pub(super) queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    scene_renderer: SceneRenderer,
    /// The same renderer into an `Rgba32Float` target with the clamp left out, for checking
    /// the shader's linear result for NaN/Inf.
    float_renderer: Option<SceneRenderer>,
    targets: Option<Targets>,
    /// Timestamp queries around the scene pass, where the adapter has them.
    timer: Option<GpuTimer>,
    last_gpu_ms: Option<f64>,
    /// Whether the device has pipeline-statistics queries (for [`Self::work`]; only a work
    /// count writes them).
    pub(super) statistics: bool,
}

/// Maps the timer's readback once the submission has finished: the scene pass's GPU time, ms.
fn read_timer(timer: &GpuTimer, device: &wgpu::Device) -> Option<f64> {
    let slice = timer.readback().slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely()).ok()?;
    rx.recv().ok()?.ok()?;
    let ms = {
        let data = slice.get_mapped_range().ok()?;
        GpuTimer::span_ms(&data, timer.period_ns())
    };
    timer.readback().unmap();
    ms
}

/// A short human description of an adapter: "llvmpipe (LLVM 15.0.6) (Vulkan, Cpu)".
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
}

fn matches(info: &wgpu::AdapterInfo, wanted: &str) -> bool {
    let wanted = wanted.to_ascii_lowercase();
    info.name.to_ascii_lowercase().contains(&wanted)
        || format!("{:?}", info.backend).to_ascii_lowercase() == wanted
        || format!("{:?}", info.device_type).to_ascii_lowercase() == wanted
}

/// Picks the adapter: the one `wanted` names (part of its name, a backend such as `vulkan` or
/// `gl`, or a device type such as `cpu`), else the first software (Cpu) adapter, Vulkan before GL.
pub async fn choose_adapter(wanted: Option<&str>) -> Result<wgpu::Adapter, GpuError> {
    // Vulkan alone first: probing GL starts EGL, which is slow and noisy, and is only the
    // fallback (or what `wanted` asks for).
    let mut names = Vec::new();
    for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapters = instance.enumerate_adapters(backends).await;
        names.extend(adapters.iter().map(|a| describe(&a.get_info())));
        let chosen = match wanted {
            Some(w) => adapters.into_iter().find(|a| matches(&a.get_info(), w)),
            None => adapters
                .into_iter()
                .find(|a| a.get_info().device_type == wgpu::DeviceType::Cpu),
        };
        if let Some(adapter) = chosen {
            return Ok(adapter);
        }
    }
    let what = match wanted {
        Some(w) => format!("no adapter matches {w:?}"),
        None => "no software (Cpu) adapter; install mesa-vulkan-drivers for lavapipe, \
                 or name another adapter with --adapter"
            .to_string(),
    };
    Err(GpuError::NoAdapter(format!(
        "{what}; available: [{}]",
        names.join(", ")
    )))
}

impl NativeRenderer {
    /// Opens the adapter named by `wanted`, else by `SHADELAB_ADAPTER`, else the software one.
    pub fn new(wanted: Option<&str>) -> Result<Self, GpuError> {
        let env = std::env::var(ADAPTER_ENV).ok().filter(|s| !s.is_empty());
        let wanted = wanted.map(str::to_string).or(env);
        pollster::block_on(Self::open(wanted.as_deref()))
    }

    async fn open(wanted: Option<&str>) -> Result<Self, GpuError> {
        let adapter = choose_adapter(wanted).await?;
        let info = adapter.get_info();
        log::info!(
            "adapter: {} driver {} {}",
            describe(&info),
            info.driver,
            info.driver_info
        );
        // Timestamps time the scene pass; pipeline statistics count its work (`gpu::work`).
        let wanted = wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::PIPELINE_STATISTICS_QUERY;
        let features = adapter.features() & wanted;
        let timestamps = features.contains(wgpu::Features::TIMESTAMP_QUERY);
        let statistics = features.contains(wgpu::Features::PIPELINE_STATISTICS_QUERY);
        let (device, queue) = adapter
            .request_device(&crate::gpu::renderer::device_descriptor(
                "shadelab", &adapter, features,
            ))
            .await
            .map_err(|e| GpuError::Device(e.to_string()))?;
        let scene_renderer = SceneRenderer::new(&device, COLOR_FORMAT);
        let timer = timestamps.then(|| GpuTimer::new(&device, &queue));
        Ok(Self {
            device,
            queue,
            info,
            scene_renderer,
            float_renderer: None,
            targets: None,
            timer,
            last_gpu_ms: None,
            statistics,
        })
    }

    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    pub fn pipeline_count(&self) -> usize {
        self.scene_renderer.pipeline_count()
    }

    /// Whether renders are timed on the GPU (the adapter has timestamp queries).
    pub fn has_timestamps(&self) -> bool {
        self.timer.is_some()
    }

    /// The last render's scene pass as the GPU's timestamps measured it, ms; `None` without
    /// timestamp queries or when they were not written.
    pub fn last_gpu_ms(&self) -> Option<f64> {
        self.last_gpu_ms
    }

    pub fn render(&mut self, scene: &Scene) -> Result<RgbaImage, GpuError> {
        self.render_with(scene, RenderOptions::default())
            .map(|(img, _)| img)
    }

    pub fn render_with(
        &mut self,
        scene: &Scene,
        options: RenderOptions,
    ) -> Result<(RgbaImage, RenderTimings), GpuError> {
        self.render_with_assets(scene, options, &NoAssets)
    }

    /// Renders with uploaded assets (`asset:` textures) looked up in `assets`.
    pub fn render_with_assets(
        &mut self,
        scene: &Scene,
        options: RenderOptions,
        assets: &dyn AssetLookup,
    ) -> Result<(RgbaImage, RenderTimings), GpuError> {
        let (bytes, timings) = self.render_raw(scene, options, COLOR_FORMAT, assets)?;
        let image = opaque_image(scene.image.width, scene.image.height, bytes)?;
        Ok((image, timings))
    }

    /// Renders into an `Rgba32Float` target and returns its raw values (RGBA per pixel, row 0
    /// at the top): the shader's linear result before the clamp and the encode, so a NaN or
    /// an Inf anywhere in the equation shows. Always one sample (each sample is shaded alike).
    pub fn render_float(&mut self, scene: &Scene) -> Result<Vec<[f32; 4]>, GpuError> {
        let mut single = scene.clone();
        single.render.msaa = 1;
        let options = RenderOptions {
            unclamped: true,
            ..RenderOptions::default()
        };
        let (bytes, _) = self.render_raw(&single, options, FLOAT_FORMAT, &NoAssets)?;
        Ok(bytes
            .chunks_exact(16)
            .map(|p| {
                let f = |i: usize| f32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
                [f(0), f(4), f(8), f(12)]
            })
            .collect())
    }

    /// Makes `scene` ready to draw into the renderer's sRGB (`Rgba8Unorm`) target: what a
    /// frame of it needs is created once, and [`Self::draw`] then only records and reads back.
    pub fn prepare(&mut self, scene: &Scene) -> Result<Prepared, GpuError> {
        self.prepare_with(scene, RenderOptions::default())
    }

    /// [`Self::prepare`] with `options` (say, the floor's).
    pub fn prepare_with(
        &mut self,
        scene: &Scene,
        options: RenderOptions,
    ) -> Result<Prepared, GpuError> {
        self.prepare_for(scene, options, COLOR_FORMAT, &NoAssets)
    }

    /// Draws a scene made ready by [`Self::prepare`], at its own size.
    pub fn draw(&mut self, prepared: &Prepared) -> Result<RgbaImage, GpuError> {
        let (bytes, _) = self.draw_timed(prepared, COLOR_FORMAT, Instant::now())?;
        let (width, height) = prepared.size();
        opaque_image(width, height, bytes)
    }

    fn prepare_for(
        &mut self,
        scene: &Scene,
        options: RenderOptions,
        format: wgpu::TextureFormat,
        assets: &dyn AssetLookup,
    ) -> Result<Prepared, GpuError> {
        // `"auto"` becomes explicit methods and tessellations before anything is built.
        let scene = &*crate::auto::resolved(scene);
        let resolved =
            Loaded::new(scene, assets, &TextureLimits::default()).map_err(GpuError::Texture)?;
        let renderer = if format == COLOR_FORMAT {
            &mut self.scene_renderer
        } else {
            self.float_renderer
                .get_or_insert_with(|| SceneRenderer::new(&self.device, format))
        };
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let prepared = renderer.prepare(&self.device, &self.queue, scene, &resolved, options);
        if let Some(err) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Wgpu(err.to_string()));
        }
        prepared
    }

    fn render_raw(
        &mut self,
        scene: &Scene,
        options: RenderOptions,
        format: wgpu::TextureFormat,
        assets: &dyn AssetLookup,
    ) -> Result<(Vec<u8>, RenderTimings), GpuError> {
        let start = Instant::now();
        let prepared = self.prepare_for(scene, options, format, assets)?;
        let (bytes, timings) = self.draw_timed(&prepared, format, start)?;
        Ok((
            bytes,
            RenderTimings {
                warnings: prepared.warnings().to_vec(),
                ..timings
            },
        ))
    }

    /// Records `prepared` into a target of `format` at its size, submits, reads back; `start`
    /// is when the render began (for the timings).
    fn draw_timed(
        &mut self,
        prepared: &Prepared,
        format: wgpu::TextureFormat,
        start: Instant,
    ) -> Result<(Vec<u8>, RenderTimings), GpuError> {
        let (w, h) = prepared.size();
        self.ensure_target(w, h, format);
        let Some(t) = self.targets.as_ref() else {
            return Err(GpuError::Wgpu("no render target".into()));
        };
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        let color_view = t.color.create_view(&Default::default());
        if let Some(timer) = &self.timer {
            timer.mark(&mut encoder, false);
        }
        prepared.record(&mut encoder, &color_view);
        if let Some(timer) = &self.timer {
            timer.mark(&mut encoder, true);
            timer.resolve(&mut encoder);
        }
        encoder.copy_texture_to_buffer(
            t.color.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &t.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(t.padded_row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        if let Some(err) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Wgpu(err.to_string()));
        }
        let encoded = start.elapsed();
        let bytes = self.read_back()?;
        self.last_gpu_ms = self
            .timer
            .as_ref()
            .and_then(|t| read_timer(t, &self.device));
        Ok((
            bytes,
            RenderTimings {
                encode: encoded,
                gpu_and_readback: start.elapsed() - encoded,
                warnings: Vec::new(),
            },
        ))
    }

    /// Makes the offscreen target `width`×`height` in `format` (anew only when those change):
    /// what [`Self::draw`] and a work count ([`Self::work`]) draw into.
    pub(super) fn ensure_target(&mut self, width: u32, height: u32, format: wgpu::TextureFormat) {
        let stale = self
            .targets
            .as_ref()
            .is_none_or(|t| (t.width, t.height, t.format) != (width, height, format));
        if stale {
            self.targets = Some(self.create_targets(width, height, format));
        }
    }

    /// The offscreen target's colour texture ([`Self::ensure_target`]).
    pub(super) fn target_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.as_ref().map(|t| &t.color)
    }

    fn create_targets(&self, width: u32, height: u32, format: wgpu::TextureFormat) -> Targets {
        let color = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadelab color"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        // Buffer rows must be multiples of 256 bytes; the image rows are unpadded on readback.
        let bytes_per_pixel = format.block_copy_size(None).unwrap_or(4);
        let padded_row = (width * bytes_per_pixel).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shadelab readback"),
            size: padded_row as u64 * height as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        Targets {
            format,
            width,
            height,
            color,
            readback,
            padded_row,
        }
    }

    /// The last render's rows, unpadded.
    fn read_back(&self) -> Result<Vec<u8>, GpuError> {
        let Some(t) = self.targets.as_ref() else {
            return Err(GpuError::Readback("no render target".into()));
        };
        let slice = t.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let row_bytes = (t.width * t.format.block_copy_size(None).unwrap_or(4)) as usize;
        let mut pixels = Vec::with_capacity(row_bytes * t.height as usize);
        {
            let data = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            for row in data.chunks(t.padded_row as usize).take(t.height as usize) {
                pixels.extend_from_slice(&row[..row_bytes]);
            }
        }
        t.readback.unmap();
        Ok(pixels)
    }
}

/// The readback as an image; the target is opaque, so alpha is made 255 whatever the driver
/// stored.
fn opaque_image(width: u32, height: u32, bytes: Vec<u8>) -> Result<RgbaImage, GpuError> {
    let mut image = RgbaImage::from_raw(width, height, bytes)
        .ok_or_else(|| GpuError::Readback("short readback".into()))?;
    for px in image.pixels_mut() {
        px.0[3] = 255;
    }
    Ok(image)
}
