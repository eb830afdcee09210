//! The page's side of the renderer: a canvas surface driven by the shared
//! [`SceneRenderer`], with one wgpu instance that tries WebGPU and falls back to WebGL2.
//!
//! Failure is reported, never swallowed: a panic, a lost device and an uncaptured GPU error
//! each call the page's event handler (see [`set_event_handler`]) with a kind and a message.

use crate::document;
use shadelab::gpu::shader::PHONG_WGSL;
use shadelab::gpu::timer::GpuTimer;
use shadelab::gpu::{GpuError, Overlay, Prepared, RenderOptions, SceneRenderer};
use shadelab::mesh::parts::{self, Loaded};
use shadelab::scene::{CustomShader, Mesh, Scene, Terms};
use shadelab::texture::{self as textures, AssetLookup, TextureLimits, TextureSet};
use std::cell::{Cell, RefCell};
use std::collections::HashMap;
use std::rc::Rc;
use std::sync::Arc;
use wasm_bindgen::prelude::*;

thread_local! {
    static EVENT_HANDLER: RefCell<Option<js_sys::Function>> = const { RefCell::new(None) };
    static PANICKED: Cell<bool> = const { Cell::new(false) };
    /// Wall-clock milliseconds from a submit to its work-done callback, the CPU-side timing.
    static WORK_DONE_MS: Cell<f64> = const { Cell::new(f64::NAN) };
    static DEVICE_LOST: Cell<bool> = const { Cell::new(false) };
}

/// Tells the page: `kind` is "panic", "device-lost" or "gpu-error".
fn report(kind: &str, message: &str) {
    EVENT_HANDLER.with(|h| {
        if let Some(f) = h.borrow().as_ref() {
            let _ = f.call2(&JsValue::NULL, &kind.into(), &message.into());
        }
    });
}

fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

#[wasm_bindgen(start)]
pub fn start() {
    std::panic::set_hook(Box::new(|info| {
        console_error_panic_hook::hook(info);
        PANICKED.with(|p| p.set(true));
        report("panic", &info.to_string());
    }));
}

/// Registers `handler(kind, message)`, called on a panic, a lost device or a GPU error.
#[wasm_bindgen]
pub fn set_event_handler(handler: js_sys::Function) {
    EVENT_HANDLER.with(|h| *h.borrow_mut() = Some(handler));
}

/// Whether the module has panicked (its state is then not to be trusted: reload).
#[wasm_bindgen]
pub fn has_panicked() -> bool {
    PANICKED.with(Cell::get)
}

/// Panics on purpose, so that the page's crash message can be seen and tested.
#[wasm_bindgen]
pub fn debug_panic() {
    panic!("debug_panic() was called: this is what a crash in the renderer looks like");
}

/// The built-in shader, `shaders/phong.wgsl`, as the editor starts from.
#[wasm_bindgen]
pub fn phong_wgsl() -> String {
    PHONG_WGSL.to_string()
}

/// The version of the shadelab library compiled in.
/// The diff heatmap's legend: `[[d, r, g, b], …]` for d = 0, 1, 2, 4, 8, 16 and 32 (the
/// saturation), from the one `heatmap_color` the server draws the heatmap with.
#[wasm_bindgen]
pub fn heatmap_legend() -> String {
    let stops: Vec<[u32; 4]> = [0u8, 1, 2, 4, 8, 16, shadelab::ramp::HEATMAP_SATURATION]
        .into_iter()
        .map(|d| {
            let [r, g, b] = shadelab::ramp::heatmap_color(d);
            [d.into(), r.into(), g.into(), b.into()]
        })
        .collect();
    serde_json::to_string(&stops).unwrap_or_default()
}

/// `render.error_budget` of a scene that does not give one (mean FLIP): the budget line the
/// sweep's chart draws then.
#[wasm_bindgen]
pub fn default_error_budget() -> f64 {
    shadelab::scene::DEFAULT_ERROR_BUDGET
}

#[wasm_bindgen]
pub fn version() -> String {
    env!("CARGO_PKG_VERSION").to_string()
}

/// Parses a scene: `{"ok": true, "canonical", "warnings", "auto"}` or `{"ok": false, "errors"}`
/// (`auto`: what `"auto"` chose per object, `[{"object", "method", "segments", "rings",
/// "predicted_flip"}]`).
#[wasm_bindgen]
pub fn load_scene(json: &str) -> String {
    match document::load(json) {
        Ok(l) => serde_json::json!({
            "ok": true,
            "canonical": l.canonical,
            "warnings": l.warnings,
            "auto": l.auto,
        })
        .to_string(),
        Err(e) => document::errors_json(&e),
    }
}

/// The scene `json` with the Phong terms that are off darkened at their light ([`Terms`]), as
/// canonical JSON: the Methods tab's terms one at a time. Throws the errors of a scene that
/// does not parse.
#[wasm_bindgen]
pub fn with_terms(
    json: &str,
    ambient: bool,
    diffuse: bool,
    specular: bool,
) -> Result<String, JsValue> {
    let mut scene =
        shadelab::scene::parse_scene(json).map_err(|e| js_error(document::errors_json(&e.0)))?;
    Terms {
        ambient,
        diffuse,
        specular,
    }
    .apply(&mut scene);
    Ok(scene.canonical_json())
}

/// The diagnostics of `wgsl` as the custom shader of `scene_json` (a JSON array, empty when
/// it validates), placed at editor offsets.
#[wasm_bindgen]
pub fn check_shader(wgsl: &str, scene_json: &str) -> String {
    let diagnostics = match document::load(scene_json) {
        Ok(l) => document::check_shader(wgsl, &l.scene)
            .err()
            .unwrap_or_default(),
        Err(_) => Vec::new(),
    };
    serde_json::to_string(&document::editor_diagnostics(wgsl, &diagnostics))
        .unwrap_or_else(|_| "[]".into())
}

/// What a scene's decoded textures depend on: every map and the environment, in order. Two
/// scenes with the same key share their [`TextureSet`] (so dragging the camera of a textured
/// scene does not decode or generate its textures again). `None` for scenes with glTF objects,
/// whose embedded images are loaded with the parts.
fn texture_key(scene: &Scene) -> Option<String> {
    let mut key = serde_json::to_string(&scene.environment).ok()?;
    for object in &scene.objects {
        if matches!(object.mesh, Mesh::Gltf(_)) {
            return None;
        }
        let m = scene.material_of(object);
        key.push('|');
        key.push_str(
            &serde_json::to_string(&(&m.diffuse_map, &m.bump_map, &m.normal_map, &m.emission_map))
                .ok()?,
        );
    }
    Some(key)
}

/// Uploaded assets the page fetched from the server (`/api/assets/{id}`), by id.
#[derive(Default)]
struct BrowserAssets(HashMap<String, Arc<[u8]>>);

impl AssetLookup for BrowserAssets {
    fn asset(&self, id: &str) -> Option<Arc<[u8]>> {
        self.0.get(id).cloned()
    }
}

/// The shared GPU timer (`shadelab::gpu::timer`), read asynchronously: a frame is timed only
/// while the previous frame's readback is not being mapped.
struct FrameTimer {
    timer: GpuTimer,
    /// The readback buffer is being mapped: skip timing until it is free again.
    busy: Rc<Cell<bool>>,
    last_ms: Rc<Cell<f64>>,
    /// The number ([`Playground::frames_drawn`]) of the frame `last_ms` timed (0: none yet).
    last_frame: Rc<Cell<u32>>,
}

impl FrameTimer {
    fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        Self {
            timer: GpuTimer::new(device, queue),
            busy: Rc::new(Cell::new(false)),
            last_ms: Rc::new(Cell::new(f64::NAN)),
            last_frame: Rc::new(Cell::new(0)),
        }
    }

    fn read_after_submit(&self, frame: u32) {
        self.busy.set(true);
        let (busy, last, last_frame, buffer, period) = (
            self.busy.clone(),
            self.last_ms.clone(),
            self.last_frame.clone(),
            self.timer.readback().clone(),
            self.timer.period_ns(),
        );
        self.timer
            .readback()
            .map_async(wgpu::MapMode::Read, .., move |result| {
                if result.is_ok() {
                    let ms = buffer
                        .get_mapped_range(..)
                        .ok()
                        .and_then(|data| GpuTimer::span_ms(&data, period));
                    buffer.unmap();
                    last.set(ms.unwrap_or(f64::NAN));
                    last_frame.set(frame);
                }
                busy.set(false);
            });
    }
}

/// The playground's renderer on one canvas.
#[wasm_bindgen]
pub struct Playground {
    // Kept alive with the device: Chrome loses a device whose instance is collected
    // ("A valid external Instance reference no longer exists").
    _instance: wgpu::Instance,
    _adapter: wgpu::Adapter,
    canvas: web_sys::HtmlCanvasElement,
    device: wgpu::Device,
    queue: wgpu::Queue,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    info: wgpu::AdapterInfo,
    renderer: SceneRenderer,
    timer: Option<FrameTimer>,
    /// The scene as drawn: the last one that loaded, with a shader that validated, made ready
    /// to draw once per scene (its textures, parts, pipelines, bind groups and uniforms), so
    /// that a frame only records it.
    scene: Option<Prepared>,
    assets: BrowserAssets,
    /// The last scene's textures, by [`texture_key`].
    texture_cache: Option<(String, TextureSet)>,
    last_good_shader: Option<CustomShader>,
    /// Draw the floor (`fs_floor`, a constant colour) instead of the shading: the bench's.
    floor: bool,
    /// What the page's view shows besides the scene ([`Playground::set_view`]): the overlay's
    /// lines and the Phong terms drawn. Never applied to the scenes prepared for timing.
    overlay: Overlay,
    terms: Terms,
    /// The canvas's pixels per scene pixel ([`Playground::set_display_scale`]).
    display_scale: f64,
    /// The last scene's objects' world-space bounds ([`Playground::bounds`]).
    bounds: Vec<Option<[[f64; 3]; 2]>>,
    /// Scenes prepared for interleaved timing ([`Playground::timed_add`]), drawn by index
    /// without preparing anything again: only the frame is timed.
    timed: Vec<Prepared>,
    /// Frames submitted so far ([`Playground::frames_drawn`]).
    frames: u32,
    /// WebGL2: the canvas's own framebuffer as the frame's target (see [`CanvasTarget`]).
    #[cfg(feature = "webgl")]
    canvas_target: Option<CanvasTarget>,
}

/// The WebGL2 path's frame target: the canvas's default framebuffer, wrapped as a wgpu
/// texture, instead of the surface's texture. wgpu's GL surface draws into a texture of its
/// own and blits it into the canvas on present; drawing into the canvas's framebuffer itself
/// skips that copy (docs/performance.md#the-webgl2-canvas). wgpu's GL backend draws every
/// target upside down (its shaders flip y, and the present blit flips back), so the canvas
/// holds the frame bottom row first and the page shows it with `transform: scaleY(-1)`;
/// whatever reads the canvas's pixels flips them back ([`Playground::flipped`]).
#[cfg(feature = "webgl")]
struct CanvasTarget {
    size: (u32, u32),
    view: wgpu::TextureView,
    // Kept with its view.
    _texture: wgpu::Texture,
}

#[cfg(feature = "webgl")]
impl CanvasTarget {
    fn new(device: &wgpu::Device, format: wgpu::TextureFormat, size: (u32, u32)) -> Self {
        let hal = wgpu::hal::gles::Texture::default_framebuffer(format);
        let desc = wgpu::TextureDescriptor {
            label: Some("shadelab canvas framebuffer"),
            size: wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        };
        // SAFETY: the hal texture is the default framebuffer of the GL context this device
        // was opened on (the canvas's), which always exists; `desc` is its size (the canvas's,
        // set by `ensure_size` before) and the surface's format, a render attachment only; it
        // starts uninitialised and every pass into it clears it first.
        #[allow(unsafe_code)]
        let texture = unsafe {
            device.create_texture_from_hal::<wgpu::hal::api::Gles>(
                hal,
                &desc,
                wgpu::TextureUses::UNINITIALIZED,
            )
        };
        let view = texture.create_view(&Default::default());
        CanvasTarget {
            size,
            view,
            _texture: texture,
        }
    }

    /// wgpu's GL backend selects `COLOR_ATTACHMENT0` as the draw buffer of every pass, which
    /// the default framebuffer refuses (WebGL: "drawBuffers: BACK or NONE", INVALID_OPERATION,
    /// the call ignored, so the frame is right but the console fills with warnings). The
    /// context's `drawBuffers` is wrapped once: while the default framebuffer is bound it
    /// selects `BACK`, the same buffer, by its valid name.
    fn draw_buffers_to_back(canvas: &web_sys::HtmlCanvasElement) {
        use wasm_bindgen::JsCast;
        use web_sys::WebGl2RenderingContext as Gl;
        let Ok(Some(context)) = canvas.get_context("webgl2") else {
            return;
        };
        let gl: Gl = context.unchecked_into();
        let Ok(original) = js_sys::Reflect::get(&gl, &"drawBuffers".into()) else {
            return;
        };
        let Ok(original) = original.dyn_into::<js_sys::Function>() else {
            return;
        };
        let this = gl.clone();
        let shim = Closure::<dyn Fn(JsValue)>::new(move |buffers: JsValue| {
            let default_bound = this
                .get_parameter(Gl::DRAW_FRAMEBUFFER_BINDING)
                .map(|b| b.is_null())
                .unwrap_or(false);
            let buffers = if default_bound {
                js_sys::Array::of1(&Gl::BACK.into()).into()
            } else {
                buffers
            };
            let _ = original.call1(&this, &buffers);
        });
        let _ = js_sys::Reflect::set(&gl, &"drawBuffers".into(), shim.as_ref());
        // It lives as long as the context.
        shim.forget();
    }
}

fn js_error(message: impl std::fmt::Display) -> JsValue {
    js_sys::Error::new(&message.to_string()).into()
}

/// `Err` once the module has panicked or the device is lost: nothing is drawn after either.
fn usable() -> Result<(), JsValue> {
    if has_panicked() {
        return Err(js_error("the renderer has crashed; reload the page"));
    }
    if DEVICE_LOST.with(Cell::get) {
        return Err(js_error("the GPU device was lost; reload the page"));
    }
    Ok(())
}

/// The project's one timing schedule ([`shadelab::timing::Schedule`], through
/// [`crate::timing::PageSchedule`]) for the page: configurations drawn interleaved in shuffled
/// rounds after warm-up rounds, each reporting its median and the distribution-free 95 %
/// interval of the median. The page draws what `next()` ([`TimingSchedule::next_index`])
/// names and [`TimingSchedule::record`]s its time; the statistics are never computed in JS.
#[wasm_bindgen]
pub struct TimingSchedule(crate::timing::PageSchedule);

#[wasm_bindgen]
impl TimingSchedule {
    /// `configurations` timed with the lab's warm-up (2 rounds) and total-time cap (20 s of
    /// kept frames), `min_rounds` (at least 6) to `max_rounds` kept rounds, stopping once every
    /// interval is within ±`target` of its median (0.05: ±5 %).
    #[wasm_bindgen(constructor)]
    pub fn new(
        configurations: usize,
        min_rounds: usize,
        max_rounds: usize,
        target: f64,
        seed: u32,
    ) -> TimingSchedule {
        TimingSchedule(crate::timing::PageSchedule::new(
            configurations,
            min_rounds,
            max_rounds,
            target,
            seed.into(),
        ))
    }

    /// The lab's plan (`Plan::LAB`: 2 warm-up rounds, 8 to 60 kept, ±5 %, 20 s).
    pub fn lab(configurations: usize, seed: u32) -> TimingSchedule {
        TimingSchedule(crate::timing::PageSchedule::lab(
            configurations,
            seed.into(),
        ))
    }

    /// Warm-up rounds (thrown away); only before the first `next` (else `false`).
    pub fn set_warmup_rounds(&mut self, rounds: usize) -> bool {
        self.0.set_warmup_rounds(rounds)
    }

    /// The cap on the kept frames' total time, ms (not finite or ≤ 0: none); only before
    /// the first `next`.
    pub fn set_max_total_ms(&mut self, ms: f64) -> bool {
        self.0.set_max_total_ms(ms)
    }

    /// The configuration to draw and time next; −1 when the run is over. The same index until
    /// its time is recorded.
    #[wasm_bindgen(js_name = next)]
    pub fn next_index(&mut self) -> i32 {
        self.0
            .next_index()
            .and_then(|i| i32::try_from(i).ok())
            .unwrap_or(-1)
    }

    /// The time of the configuration `next` named, ms.
    pub fn record(&mut self, ms: f64) {
        self.0.record(ms);
    }

    /// Whether the round being drawn is a warm-up round.
    pub fn warming_up(&self) -> bool {
        self.0.warming_up()
    }

    /// The round being drawn (1-based, warm-up included).
    pub fn round(&self) -> usize {
        self.0.progress().0
    }

    /// The most rounds there can be (warm-up included).
    pub fn max_round(&self) -> usize {
        self.0.progress().1
    }

    pub fn kept_rounds(&self) -> usize {
        self.0.kept_rounds()
    }

    /// JSON: `[{"median", "lo", "hi", "rounds", "converged"}]`, ms, one per configuration.
    pub fn estimates(&self) -> String {
        self.0.estimates_json()
    }

    /// JSON: every round's order so far, warm-up included.
    pub fn orders(&self) -> String {
        self.0.orders_json()
    }

    /// JSON: the A/A control of entries `a` and `b` (one scene entered twice),
    /// `{"configuration", "a", "b", "ratio", "agree"}`; `agree`: the intervals overlap.
    pub fn aa(&self, a: usize, b: usize, configuration: &str) -> String {
        self.0.aa_json(a, b, configuration)
    }
}

/// The canvas format: a non-sRGB one, because the shader writes sRGB-encoded values itself
/// (an sRGB format would encode them a second time).
fn pick_format(formats: &[wgpu::TextureFormat]) -> Option<wgpu::TextureFormat> {
    formats
        .iter()
        .copied()
        .find(|f| !f.is_srgb() && f.block_copy_size(None) == Some(4))
        .or_else(|| {
            formats
                .iter()
                .map(|f| f.remove_srgb_suffix())
                .find(|f| !f.is_srgb())
        })
}

#[wasm_bindgen]
impl Playground {
    /// Opens a device for `canvas`: WebGPU when the browser has it and `allow_webgpu` is set,
    /// else WebGL2, through one instance with WebGPU detection.
    pub async fn create(
        canvas: web_sys::HtmlCanvasElement,
        allow_webgpu: bool,
    ) -> Result<Playground, JsValue> {
        let backends = if allow_webgpu {
            wgpu::Backends::BROWSER_WEBGPU | wgpu::Backends::GL
        } else {
            wgpu::Backends::GL
        };
        let instance = wgpu::util::new_instance_with_webgpu_detection(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        })
        .await;
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas.clone()))
            .map_err(|e| js_error(format!("could not use the canvas: {e}")))?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::default(),
                force_fallback_adapter: false,
                compatible_surface: Some(&surface),
                apply_limit_buckets: false,
            })
            .await
            .map_err(|e| js_error(format!("no WebGPU or WebGL2 adapter: {e}")))?;
        let info = adapter.get_info();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let (device, queue) = adapter
            // The server's devices are opened alike, so a scene that draws here draws there.
            .request_device(&shadelab::gpu::renderer::device_descriptor(
                "shadelab playground",
                &adapter,
                wgpu::Features::TIMESTAMP_QUERY,
            ))
            .await
            .map_err(|e| js_error(format!("could not open the GPU device: {e}")))?;
        device.set_device_lost_callback(|reason, message| {
            DEVICE_LOST.with(|l| l.set(true));
            report("device-lost", &format!("{reason:?}: {message}"));
        });
        device.on_uncaptured_error(std::sync::Arc::new(|error| {
            report("gpu-error", &error.to_string());
        }));
        let caps = surface.get_capabilities(&adapter);
        let format = pick_format(&caps.formats)
            .ok_or_else(|| js_error(format!("no non-sRGB canvas format in {:?}", caps.formats)))?;
        // Premultiplied, not opaque, when offered: the shader writes alpha 1, so the two look
        // the same, and Chrome composites and reads back an opaque WebGPU canvas through an
        // extra copy (measured: an empty frame read back took 64 ms opaque, see
        // docs/performance.md).
        let alpha_mode = if caps
            .alpha_modes
            .contains(&wgpu::CompositeAlphaMode::PreMultiplied)
        {
            wgpu::CompositeAlphaMode::PreMultiplied
        } else if caps.alpha_modes.contains(&wgpu::CompositeAlphaMode::Opaque) {
            wgpu::CompositeAlphaMode::Opaque
        } else {
            caps.alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto)
        };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: canvas.width().max(1),
            height: canvas.height().max(1),
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode,
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&device, &config);
        let renderer = SceneRenderer::new(&device, format);
        let timer = timestamps.then(|| FrameTimer::new(&device, &queue));
        Ok(Playground {
            _instance: instance,
            _adapter: adapter,
            canvas,
            device,
            queue,
            surface,
            config,
            info,
            renderer,
            timer,
            scene: None,
            assets: BrowserAssets::default(),
            texture_cache: None,
            last_good_shader: None,
            floor: false,
            overlay: Overlay::default(),
            terms: Terms::ALL,
            display_scale: 1.0,
            bounds: Vec::new(),
            timed: Vec::new(),
            frames: 0,
            #[cfg(feature = "webgl")]
            canvas_target: None,
        })
    }

    /// "WebGPU" or "WebGL2".
    pub fn backend(&self) -> String {
        match self.info.backend {
            wgpu::Backend::BrowserWebGpu => "WebGPU".into(),
            wgpu::Backend::Gl => "WebGL2".into(),
            other => format!("{other:?}"),
        }
    }

    /// The adapter as the browser describes it.
    pub fn adapter(&self) -> String {
        let i = &self.info;
        let parts: Vec<&str> = [i.name.as_str(), i.driver.as_str(), i.driver_info.as_str()]
            .into_iter()
            .filter(|s| !s.is_empty())
            .collect();
        let name = if parts.is_empty() {
            "unnamed adapter".to_string()
        } else {
            parts.join(" · ")
        };
        format!("{name} ({:?})", i.device_type)
    }

    /// Whether the canvas holds the frame upside down (the WebGL2 path draws into the canvas's
    /// own framebuffer, [`CanvasTarget`]): the page shows it flipped and flips what it reads.
    pub fn flipped(&self) -> bool {
        self.info.backend == wgpu::Backend::Gl
    }

    /// The canvas texture format in use (never an sRGB one).
    pub fn format(&self) -> String {
        format!("{:?}", self.config.format)
    }

    /// Whether frame times come from GPU timestamps.
    pub fn timestamps(&self) -> bool {
        self.timer.is_some()
    }

    /// Loads a scene: `{"ok": true, "canonical", "drawn", "warnings", "shader_errors", "auto"}`, or
    /// `{"ok": false, "errors": [{"path", "message"}]}` leaving the current scene drawn.
    /// A custom shader that does not validate is reported in `shader_errors` (at editor
    /// offsets) and the last good shader is drawn in its place.
    pub fn set_scene(&mut self, json: &str) -> String {
        let loaded = match document::load(json) {
            Ok(l) => l,
            Err(e) => return document::errors_json(&e),
        };
        let user_wgsl = loaded.scene.shader.as_ref().map(|s| s.wgsl.clone());
        let (mut scene, diagnostics) =
            document::with_good_shader(loaded.scene, self.last_good_shader.as_ref());
        // The view's terms: applied to the scene as resolved, so turning a term off never
        // changes what `auto` chose.
        self.terms.apply(&mut scene);
        // What is drawn differs from what was asked only by a shader that did not validate, or
        // by a term the view has turned off.
        let drawn = if diagnostics.is_empty() && self.terms.all() {
            loaded.canonical.clone()
        } else {
            scene.canonical_json()
        };
        let (prepared, resolved) = match self.prepare_scene(&mut scene, self.overlay) {
            Ok(p) => p,
            Err(errors) => return errors,
        };
        if diagnostics.is_empty() {
            if let Some(s) = &scene.shader {
                self.last_good_shader = Some(s.clone());
            }
        }
        let shader_errors =
            document::editor_diagnostics(user_wgsl.as_deref().unwrap_or(""), &diagnostics);
        self.scene = Some(prepared);
        self.bounds = parts::world_bounds(&scene, &resolved.parts)
            .into_iter()
            .map(|b| b.map(|[lo, hi]| [lo.to_array(), hi.to_array()]))
            .collect();
        // The scene's own warnings, then what importing its glTF assets met.
        let mut warnings = loaded.warnings;
        warnings.extend(resolved.warnings);
        serde_json::json!({
            "ok": true,
            "canonical": loaded.canonical,
            "drawn": drawn,
            "warnings": warnings,
            "shader_errors": shader_errors,
            "auto": loaded.auto,
        })
        .to_string()
    }

    /// Makes `scene` ready to draw at the display scale: its textures and parts resolved, its
    /// image scaled, its pipelines, buffers and bind groups made. `Err`: the errors' JSON.
    fn prepare_scene(
        &mut self,
        scene: &mut Scene,
        overlay: Overlay,
    ) -> Result<(Prepared, Loaded), String> {
        // Textures and glTF assets: decoded (or generated, for `builtin:`) here, once per
        // change of the scene's maps, never per frame.
        let resolved = self.load(scene).map_err(|e| document::errors_json(&e))?;
        // The canvas may have more (or fewer) pixels than the scene's image: the same view,
        // the same aspect, drawn at the display's resolution. `auto` was resolved before, on
        // the scene as asked, so the methods drawn do not depend on the display.
        let (width, height) =
            scaled_size(scene.image.width, scene.image.height, self.display_scale);
        scene.image.width = width;
        scene.image.height = height;
        let options = RenderOptions {
            floor: self.floor,
            overlay,
            ..RenderOptions::default()
        };
        match self
            .renderer
            .prepare(&self.device, &self.queue, scene, &resolved, options)
        {
            Ok(p) => Ok((p, resolved)),
            Err(GpuError::Texture(errors)) => Err(document::errors_json(&errors)),
            Err(e) => Err(document::errors_json(&[shadelab::scene::SceneError {
                path: "$".into(),
                message: e.to_string(),
            }])),
        }
    }

    fn load(&mut self, scene: &Scene) -> Result<Loaded, Vec<shadelab::scene::SceneError>> {
        let limits = TextureLimits::default();
        let Some(key) = texture_key(scene) else {
            self.texture_cache = None;
            return Loaded::new(scene, &self.assets, &limits);
        };
        let mut set = match &self.texture_cache {
            Some((k, set)) if *k == key => set.clone(),
            _ => textures::load_textures(scene, &self.assets, &limits)?,
        };
        let mut warnings = Vec::new();
        let parts = parts::load_parts(scene, &self.assets, &mut set, &limits, &mut warnings)?;
        self.texture_cache = Some((key, set.clone()));
        Ok(Loaded {
            textures: set,
            parts,
            warnings,
        })
    }

    fn ensure_size(&mut self, width: u32, height: u32) {
        if self.canvas.width() != width {
            self.canvas.set_width(width);
        }
        if self.canvas.height() != height {
            self.canvas.set_height(height);
        }
        if self.config.width != width || self.config.height != height {
            self.config.width = width;
            self.config.height = height;
            self.surface.configure(&self.device, &self.config);
        }
    }

    /// Draws the current scene into the canvas. Returns the CPU milliseconds spent encoding
    /// and submitting (NaN when the frame was skipped: no scene, or the surface is busy).
    pub fn render(&mut self) -> Result<f64, JsValue> {
        usable()?;
        let Some(prepared) = self.scene.take() else {
            return Ok(f64::NAN);
        };
        let result = self.draw(&prepared);
        self.scene = Some(prepared);
        result
    }

    /// Prepares a scene for interleaved timing and keeps it beside the others (the page's own
    /// scene, [`Self::set_scene`], is left as it is): `{"ok": true, "index"}`, the index
    /// [`Self::timed_render`] draws it by, or `{"ok": false, "errors"}`. A custom shader that
    /// does not validate is drawn with the last good one, as `set_scene` does.
    pub fn timed_add(&mut self, json: &str) -> String {
        let loaded = match document::load(json) {
            Ok(l) => l,
            Err(e) => return document::errors_json(&e),
        };
        let (mut scene, _) =
            document::with_good_shader(loaded.scene, self.last_good_shader.as_ref());
        match self.prepare_scene(&mut scene, Overlay::default()) {
            Ok((prepared, _)) => {
                self.timed.push(prepared);
                serde_json::json!({ "ok": true, "index": self.timed.len() - 1 }).to_string()
            }
            Err(errors) => errors,
        }
    }

    /// Draws timed scene `index` ([`Self::timed_add`]) into the canvas, as [`Self::render`]
    /// draws the page's scene: nothing is prepared, the frame is only recorded and submitted.
    pub fn timed_render(&mut self, index: usize) -> Result<f64, JsValue> {
        usable()?;
        if index >= self.timed.len() {
            return Err(js_error(format!(
                "no timed scene {index} (there are {})",
                self.timed.len()
            )));
        }
        let timed = std::mem::take(&mut self.timed);
        let result = self.draw(&timed[index]);
        self.timed = timed;
        result
    }

    /// How many scenes are prepared for timing.
    pub fn timed_count(&self) -> usize {
        self.timed.len()
    }

    /// Drops the scenes prepared for timing (their buffers and attachments).
    pub fn timed_clear(&mut self) {
        self.timed.clear();
    }

    /// Frames submitted so far (each [`Self::render`] or [`Self::timed_render`] that drew).
    pub fn frames_drawn(&self) -> u32 {
        self.frames
    }

    /// The number ([`Self::frames_drawn`] just after it was submitted) of the frame whose GPU
    /// time [`Self::gpu_ms`] holds: 0 when none has been read yet. Frames are timed only while
    /// the previous readback is not being mapped, so the page attributes a GPU time to the
    /// scene it drew in that frame by this number.
    pub fn gpu_frame(&self) -> u32 {
        self.timer.as_ref().map_or(0, |t| t.last_frame.get())
    }

    /// From the next `set_scene` on, draws every object with the constant fragment shader
    /// `fs_floor` instead of its shading (the bench page's floor, docs/performance.md).
    pub fn set_floor(&mut self, floor: bool) {
        self.floor = floor;
    }

    /// From the next `set_scene` on, the page's view shows the overlay's lines asked for (the
    /// meshes' edges, their vertex normals, the lights' markers: `shadelab::gpu::overlay`) and
    /// draws only the Phong terms asked for ([`Terms`]; `set_scene`'s `drawn` is then the scene
    /// with the others off, what Validate sends).
    pub fn set_view(
        &mut self,
        wireframe: bool,
        normals: bool,
        lights: bool,
        ambient: bool,
        diffuse: bool,
        specular: bool,
    ) {
        self.overlay = Overlay {
            wireframe,
            normals,
            lights,
        };
        self.terms = Terms {
            ambient,
            diffuse,
            specular,
        };
    }

    /// From the next `set_scene` on, draws `scale` canvas pixels per scene pixel (the page
    /// fits the canvas to its column at the device pixel ratio; 1 draws the scene's own
    /// size, what Validate, Save PNG and the Lab read). Clamped so that no side exceeds
    /// [`MAX_CANVAS_SIDE`].
    pub fn set_display_scale(&mut self, scale: f64) {
        self.display_scale = if scale.is_finite() && scale > 0.0 {
            scale
        } else {
            1.0
        };
    }

    /// The current scene's objects' world-space bounds, as JSON: one `[[x, y, z], [x, y, z]]`
    /// (min, max) or `null` per object, in scene order.
    pub fn bounds(&self) -> String {
        serde_json::to_string(&self.bounds).unwrap_or_else(|_| "[]".into())
    }

    /// Makes an uploaded asset (`asset:ID` in a scene) available to the next `set_scene`.
    pub fn add_asset(&mut self, id: &str, bytes: Vec<u8>) {
        self.assets.0.insert(id.to_string(), bytes.into());
    }

    /// Whether the asset `id` has been added.
    pub fn has_asset(&self, id: &str) -> bool {
        self.assets.0.contains_key(id)
    }

    fn draw(&mut self, prepared: &Prepared) -> Result<f64, JsValue> {
        let start = now_ms();
        let (width, height) = prepared.size();
        self.ensure_size(width, height);
        // WebGL2 draws into the canvas's framebuffer (no surface texture, nothing to present);
        // WebGPU into the surface's texture, presented after the submit.
        let (view, frame) = match self.canvas_view(width, height) {
            Some(view) => (view, None),
            None => {
                let frame = match self.surface.get_current_texture() {
                    wgpu::CurrentSurfaceTexture::Success(t)
                    | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
                    wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                        self.surface.configure(&self.device, &self.config);
                        return Ok(f64::NAN);
                    }
                    wgpu::CurrentSurfaceTexture::Timeout
                    | wgpu::CurrentSurfaceTexture::Occluded => return Ok(f64::NAN),
                    wgpu::CurrentSurfaceTexture::Validation => {
                        return Err(js_error("the canvas texture could not be acquired"))
                    }
                };
                (frame.texture.create_view(&Default::default()), Some(frame))
            }
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("shadelab frame"),
            });
        let timer = self.timer.as_ref().filter(|t| !t.busy.get());
        if let Some(t) = timer {
            t.timer.mark(&mut encoder, false);
        }
        prepared.record(&mut encoder, &view);
        if let Some(t) = timer {
            t.timer.mark(&mut encoder, true);
            t.timer.resolve(&mut encoder);
        }
        self.queue.submit([encoder.finish()]);
        self.frames = self.frames.wrapping_add(1);
        if let Some(t) = timer {
            t.read_after_submit(self.frames);
        }
        if self.info.backend == wgpu::Backend::BrowserWebGpu {
            let submitted = now_ms();
            self.queue.on_submitted_work_done(move || {
                WORK_DONE_MS.with(|w| w.set(now_ms() - submitted));
            });
        }
        if let Some(frame) = frame {
            self.queue.present(frame);
        }
        Ok(now_ms() - start)
    }

    /// WebGL2: a view of the canvas's framebuffer at `width` × `height` ([`CanvasTarget`],
    /// made on the first frame and again when the size changes). `None` on WebGPU.
    #[cfg(feature = "webgl")]
    fn canvas_view(&mut self, width: u32, height: u32) -> Option<wgpu::TextureView> {
        if self.info.backend != wgpu::Backend::Gl {
            return None;
        }
        if self.canvas_target.is_none() {
            CanvasTarget::draw_buffers_to_back(&self.canvas);
        }
        if self.canvas_target.as_ref().map(|t| t.size) != Some((width, height)) {
            self.canvas_target = Some(CanvasTarget::new(
                &self.device,
                self.config.format,
                (width, height),
            ));
        }
        self.canvas_target.as_ref().map(|t| t.view.clone())
    }

    #[cfg(not(feature = "webgl"))]
    fn canvas_view(&mut self, _width: u32, _height: u32) -> Option<wgpu::TextureView> {
        None
    }

    /// The last frame's GPU time from timestamps, in milliseconds (NaN when not available).
    pub fn gpu_ms(&self) -> f64 {
        self.timer.as_ref().map_or(f64::NAN, |t| t.last_ms.get())
    }

    /// Milliseconds from the last submit to the browser reporting its work done (WebGPU
    /// only; NaN before the first report).
    pub fn work_done_ms(&self) -> f64 {
        WORK_DONE_MS.with(Cell::get)
    }

    /// Number of pipelines compiled so far.
    pub fn pipelines(&self) -> usize {
        self.renderer.pipeline_count()
    }

    /// Destroys the device on purpose, so that the lost-device message can be seen and tested.
    pub fn debug_lose_device(&self) {
        self.device.destroy();
    }
}

/// The longest canvas side the page draws (WebGL2's guaranteed texture size, 2048, keeps the
/// two backends alike).
pub const MAX_CANVAS_SIDE: u32 = 2048;

/// A `width` × `height` image drawn at `scale` canvas pixels per pixel: both sides scaled by
/// one factor (reduced so neither exceeds [`MAX_CANVAS_SIDE`]), at least 1.
fn scaled_size(width: u32, height: u32, scale: f64) -> (u32, u32) {
    if scale == 1.0 {
        return (width, height);
    }
    let longest = f64::from(width.max(height));
    let scale = scale.min(f64::from(MAX_CANVAS_SIDE) / longest);
    let side = |v: u32| ((f64::from(v) * scale).round() as u32).clamp(1, MAX_CANVAS_SIDE);
    (side(width), side(height))
}
