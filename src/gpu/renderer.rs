//! The scene renderer that the browser and the server share: pipelines specialised per
//! [`ShaderKey`] and cached, mesh buffers and textures cached, uniforms uploaded, one render
//! pass recorded. It draws into views it is given; where those come from (an offscreen texture
//! read back to a PNG, or a browser canvas) is the caller's business.

use super::overlay::{self, LineVertex, Overlay};
use super::shader::{LightSet, Output, ShaderKey, SurfaceMap};
use super::uniforms::{self, ObjectUniform, FRAME_BUFFER_SIZE};
use crate::mesh::parts::{Geometry, Loaded};
use crate::mesh::{self, MeshData, MeshError};
use crate::scene::model::MAX_TRIANGLES;
use crate::scene::{Filter, Material, Projection, Scene, SceneError, Texture};
use crate::texture::{ColorSpace, MipChain, TextureSet};
use std::collections::HashMap;
use std::sync::Arc;
use wgpu::util::DeviceExt;

pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// A multisampled scene pass draws clamped linear light into this format; the hardware resolve
/// then averages linear values (the contract's rule) and `fs_encode` encodes the average.
/// Half floats hold [0, 1] to 2⁻¹¹ relative, far below an 8-bit step.
pub const MSAA_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Mesh buffers and textures kept between renders; beyond this a cache starts again.
const CACHE_ENTRIES: usize = 64;
/// Pipelines kept; beyond this the least recently used one goes (never one the scene being
/// prepared uses). A custom shader edited a hundred times leaves at most this many.
pub const MAX_PIPELINES: usize = 32;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A texture the scene names could not be loaded (bad input: each error has its path).
    #[error("{}", .0.iter().map(|e| format!("{}: {}", e.path, e.message)).collect::<Vec<_>>().join("; "))]
    Texture(Vec<SceneError>),
    #[error("no suitable GPU adapter: {0}")]
    NoAdapter(String),
    #[error("could not open the GPU device: {0}")]
    Device(String),
    #[error("GPU error: {0}")]
    Wgpu(String),
    #[error("the GPU readback failed: {0}")]
    Readback(String),
    /// A mesh whose vertex or index buffer is larger than the device allows.
    #[error("{0}")]
    MeshTooLarge(String),
}

impl GpuError {
    /// Whether the scene, not the machine, is at fault.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            GpuError::Mesh(_) | GpuError::Texture(_) | GpuError::MeshTooLarge(_)
        )
    }
}

/// The largest vertex buffer a scene within the triangle budget can need: every triangle with
/// its own three vertices (an unindexed or un-welded glTF primitive), 48 bytes each — 576 MB.
pub const MAX_MESH_BUFFER_BYTES: u64 = MAX_TRIANGLES * 3 * std::mem::size_of::<Vertex>() as u64;

/// The limits every device is opened with, native and in the browser: WebGL2's downlevel
/// defaults (what every target has, so a scene that draws in one place draws in the other), at
/// the adapter's texture resolution, with buffers as large as the triangle budget can need
/// where the adapter allows it (lavapipe: 2 GiB; the defaults' 256 MiB holds only 5.6 million
/// vertices).
pub fn device_limits(adapter: &wgpu::Limits) -> wgpu::Limits {
    wgpu::Limits {
        max_buffer_size: adapter.max_buffer_size.min(MAX_MESH_BUFFER_BYTES),
        ..wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.clone())
    }
}

/// The device every renderer opens, the server's and the browser's alike: `features` (those the
/// adapter has of them) and [`device_limits`], so that a scene that draws in one draws in the
/// other.
pub fn device_descriptor(
    label: &'static str,
    adapter: &wgpu::Adapter,
    features: wgpu::Features,
) -> wgpu::DeviceDescriptor<'static> {
    wgpu::DeviceDescriptor {
        label: Some(label),
        required_features: adapter.features() & features,
        required_limits: device_limits(&adapter.limits()),
        ..Default::default()
    }
}

/// `Ok` if a buffer of `bytes` fits under the device's `limit`; else an error that says what
/// the mesh holds and what would fit.
fn check_buffer(what: &str, count: usize, stride: usize, limit: u64) -> Result<(), GpuError> {
    let bytes = count as u64 * stride as u64;
    if bytes <= limit {
        return Ok(());
    }
    Err(GpuError::MeshTooLarge(format!(
        "a mesh has {count} {what} ({:.0} MiB), more than this GPU device's largest buffer \
         holds ({:.0} MiB, {} {what}); use fewer triangles (an unindexed mesh, or a glTF \
         primitive without NORMAL, has three vertices a triangle)",
        bytes as f64 / 1048576.0,
        limit as f64 / 1048576.0,
        limit / stride as u64
    )))
}

/// Choices that are not part of the scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Draw with the unspecialised sixteen-slot shader (for measuring specialisation).
    pub general_shader: bool,
    /// Write the linear result before the clamp (into a float target, to check it for NaN and
    /// Inf); single-sampled scenes only.
    pub unclamped: bool,
    /// Draw every object with the built-in `fs_floor` (a constant colour) instead of its
    /// shading, custom shaders included: the floor a frame of the scene cannot go below.
    pub floor: bool,
    /// Lines drawn over the scene ([`super::overlay`]): the playground's view, never a
    /// measured frame's. Not with `unclamped`.
    pub overlay: Overlay,
}

/// The depth buffer and, when multisampled, the float colour target and its resolve, sized to
/// the scene's image; kept until the size or the sample count changes.
struct Attachments {
    width: u32,
    height: u32,
    samples: u32,
    depth: wgpu::TextureView,
    /// The multisampled float target, its single-sample resolve, and the bind group that
    /// hands the resolve to `fs_encode`.
    msaa: Option<(wgpu::TextureView, wgpu::TextureView, wgpu::BindGroup)>,
}

/// What differs between the renderer's three kinds of pipeline (an object's, the environment
/// background's, the MSAA encode pass's); everything else they share.
struct PipelineSpec<'a> {
    label: &'a str,
    layout: &'a wgpu::PipelineLayout,
    module: &'a wgpu::ShaderModule,
    vertex_entry: &'a str,
    fragment_entry: &'a str,
    buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    primitive: wgpu::PrimitiveState,
    /// Depth writes and the compare function; `None` for a pass without depth.
    depth: Option<(bool, wgpu::CompareFunction)>,
    samples: u32,
    format: wgpu::TextureFormat,
    /// Whether the fragment shader's alpha is written. Not for a custom shader: the target's
    /// alpha stays the clear's 1, so a browser canvas is opaque whatever the shader returns.
    write_alpha: bool,
}

fn render_pipeline(device: &wgpu::Device, spec: PipelineSpec) -> wgpu::RenderPipeline {
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.label),
        layout: Some(spec.layout),
        vertex: wgpu::VertexState {
            module: spec.module,
            entry_point: Some(spec.vertex_entry),
            compilation_options: Default::default(),
            buffers: spec.buffers,
        },
        primitive: spec.primitive,
        depth_stencil: spec.depth.map(|(write, compare)| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(compare),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: spec.samples,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module: spec.module,
            entry_point: Some(spec.fragment_entry),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: spec.format,
                blend: None,
                write_mask: if spec.write_alpha {
                    wgpu::ColorWrites::ALL
                } else {
                    wgpu::ColorWrites::COLOR
                },
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

#[derive(Clone)]
struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    /// [`MeshData::normals_never_vanish`], for [`ShaderKey::without_normal_guard`].
    normals_never_vanish: bool,
}

/// Everything a pipeline differs by: the shader variant, the sample count, the source (0 for
/// the built-in shader, else a hash of the custom WGSL) and the winding a mirroring transform
/// reverses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct PipelineKey {
    shader: ShaderKey,
    samples: u32,
    source: u64,
    mirrored: bool,
    /// `fs_floor` instead of `fs_main` (always the built-in source).
    floor: bool,
}

/// The fragment entry point an object's pipeline draws with: `fs_floor` for the floor, a custom
/// shader's `fs_main`, else the built-in variant's ([`ShaderKey::fragment_entry`]).
fn object_fragment_entry(key: ShaderKey, floor: bool, custom: bool) -> &'static str {
    if floor {
        "fs_floor"
    } else if custom {
        "fs_main"
    } else {
        key.fragment_entry()
    }
}

fn source_hash(source: &str) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    source.hash(&mut h);
    h.finish() | 1
}

fn lights_for(scene: &Scene, general: bool) -> LightSet {
    if general {
        LightSet::general()
    } else {
        LightSet::of(scene)
    }
}

/// The shader variants a scene draws with, one per object (duplicates included).
pub fn keys_of(scene: &Scene, general: bool) -> Vec<ShaderKey> {
    let lights = lights_for(scene, general);
    scene
        .objects
        .iter()
        .map(|o| ShaderKey::new(lights, scene, scene.shading_of(o), scene.material_of(o)))
        .collect()
}

/// One vertex: position, normal, uv, tangent (48 bytes, matching `VertexIn`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    uv: [f32; 2],
    tangent: [f32; 4],
}

const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 4] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4];

/// `shaders/overlay.wgsl`: the view overlay's lines ([`super::overlay`]).
pub const OVERLAY_WGSL: &str = include_str!("../../shaders/overlay.wgsl");
/// Its `View` uniform: one mat4x4<f32>.
const OVERLAY_UNIFORM_SIZE: u64 = 64;
/// [`LineVertex`]: position, colour (matching `LineIn`).
const LINE_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];

/// How a texture is sampled, which picks a sampler.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum SamplerKind {
    /// Diffuse, bump and normal maps: repeat, the texture's filter for texels and levels.
    Map(Filter),
    /// Environments: bilinear, repeat in u; clamp in v (equirect) or both (sphere).
    Environment(Projection),
}

type TextureKey = (String, bool, ColorSpace);

pub struct SceneRenderer {
    color_format: wgpu::TextureFormat,
    frame_layout: wgpu::BindGroupLayout,
    object_layout: wgpu::BindGroupLayout,
    maps_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    /// Group 3 only: the resolved float target that `fs_encode` reads.
    encode_layout: wgpu::BindGroupLayout,
    encode_pipeline_layout: wgpu::PipelineLayout,
    /// Each pipeline with the frame that last used it (for the least-recently-used bound).
    pipelines: HashMap<PipelineKey, (wgpu::RenderPipeline, u64)>,
    /// Counts `prepare` calls: the "time" of the pipeline cache.
    frame: u64,
    backgrounds: HashMap<(ShaderKey, u32), wgpu::RenderPipeline>,
    encoders: HashMap<Output, wgpu::RenderPipeline>,
    attachments: Option<Attachments>,
    meshes: HashMap<String, GpuMesh>,
    textures: HashMap<TextureKey, wgpu::TextureView>,
    samplers: HashMap<SamplerKind, wgpu::Sampler>,
    /// 1×1, bound where a material has no map.
    blank: wgpu::TextureView,
    object_stride: u64,
    /// The overlay's view uniform, its pipeline layout and its pipelines by (samples,
    /// depth-tested), made when first asked for.
    overlay_layout: wgpu::BindGroupLayout,
    overlay_pipeline_layout: wgpu::PipelineLayout,
    overlay_pipelines: HashMap<(u32, bool), wgpu::RenderPipeline>,
}

fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

fn texture_binding(binding: u32, view: &wgpu::TextureView) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::TextureView(view),
    }
}

fn sampler_binding(binding: u32, sampler: &wgpu::Sampler) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::Sampler(sampler),
    }
}

fn uniform_entry(dynamic: bool, size: u64) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: wgpu::BufferSize::new(size),
        },
        count: None,
    }
}

impl SceneRenderer {
    pub fn new(device: &wgpu::Device, color_format: wgpu::TextureFormat) -> Self {
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadelab frame"),
            entries: &[
                uniform_entry(false, FRAME_BUFFER_SIZE),
                texture_entry(1),
                sampler_entry(2),
            ],
        });
        let object_size = std::mem::size_of::<ObjectUniform>() as u64;
        let object_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadelab object"),
            entries: &[uniform_entry(true, object_size)],
        });
        let maps_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadelab maps"),
            entries: &[
                texture_entry(0),
                sampler_entry(1),
                texture_entry(2),
                sampler_entry(3),
                texture_entry(4),
                sampler_entry(5),
                texture_entry(6),
                sampler_entry(7),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shadelab"),
            bind_group_layouts: &[
                Some(&frame_layout),
                Some(&object_layout),
                Some(&maps_layout),
            ],
            immediate_size: 0,
        });
        let encode_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadelab encode"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let encode_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("shadelab encode"),
                bind_group_layouts: &[None, None, None, Some(&encode_layout)],
                immediate_size: 0,
            });
        let overlay_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadelab overlay"),
            entries: &[uniform_entry(false, OVERLAY_UNIFORM_SIZE)],
        });
        let overlay_pipeline_layout =
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("shadelab overlay"),
                bind_group_layouts: &[Some(&overlay_layout)],
                immediate_size: 0,
            });
        let align = device.limits().min_uniform_buffer_offset_alignment as u64;
        let object_stride = object_size.div_ceil(align) * align;
        // Never sampled: variants without a map do not read their binding.
        let blank = device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("shadelab blank"),
                size: wgpu::Extent3d {
                    width: 1,
                    height: 1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8Unorm,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
            .create_view(&Default::default());
        Self {
            color_format,
            frame_layout,
            object_layout,
            maps_layout,
            pipeline_layout,
            encode_layout,
            encode_pipeline_layout,
            pipelines: HashMap::new(),
            frame: 0,
            backgrounds: HashMap::new(),
            encoders: HashMap::new(),
            attachments: None,
            meshes: HashMap::new(),
            textures: HashMap::new(),
            samplers: HashMap::new(),
            blank,
            object_stride,
            overlay_layout,
            overlay_pipeline_layout,
            overlay_pipelines: HashMap::new(),
        }
    }

    /// Number of distinct pipelines compiled so far (each a specialised variant).
    pub fn pipeline_count(&self) -> usize {
        self.pipelines.len()
    }

    fn shader_module(
        device: &wgpu::Device,
        key: ShaderKey,
        custom: Option<&str>,
    ) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shadelab phong"),
            source: wgpu::ShaderSource::Wgsl(
                key.wgsl_with(custom.unwrap_or(super::shader::PHONG_WGSL))
                    .into(),
            ),
        })
    }

    /// The format a scene pass with `samples` draws into.
    fn pass_format(&self, samples: u32) -> wgpu::TextureFormat {
        if samples > 1 {
            MSAA_FORMAT
        } else {
            self.color_format
        }
    }

    /// The pipeline for `pk`, compiled on first use.
    fn pipeline(
        &mut self,
        device: &wgpu::Device,
        pk: PipelineKey,
        custom: Option<&str>,
    ) -> wgpu::RenderPipeline {
        let frame = self.frame;
        if let Some((pipeline, used)) = self.pipelines.get_mut(&pk) {
            *used = frame;
            return pipeline.clone();
        }
        if self.pipelines.len() >= MAX_PIPELINES {
            let oldest = self
                .pipelines
                .iter()
                .filter(|(_, (_, used))| *used < frame)
                .min_by_key(|(_, (_, used))| *used)
                .map(|(k, _)| *k);
            if let Some(oldest) = oldest {
                self.pipelines.remove(&oldest);
            }
        }
        let key = pk.shader;
        let module = Self::shader_module(device, key, custom);
        let pipeline = render_pipeline(
            device,
            PipelineSpec {
                label: "shadelab phong",
                layout: &self.pipeline_layout,
                module: &module,
                vertex_entry: "vs_main",
                fragment_entry: object_fragment_entry(key, pk.floor, custom.is_some()),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &VERTEX_ATTRIBUTES,
                })],
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    // A mirroring transform (det < 0) reverses the winding seen on screen.
                    front_face: if pk.mirrored {
                        wgpu::FrontFace::Cw
                    } else {
                        wgpu::FrontFace::Ccw
                    },
                    cull_mode: if key.double_sided {
                        None
                    } else {
                        Some(wgpu::Face::Back)
                    },
                    ..Default::default()
                },
                depth: Some((true, wgpu::CompareFunction::Less)),
                samples: pk.samples,
                format: self.pass_format(pk.samples),
                write_alpha: custom.is_none(),
            },
        );
        self.pipelines.insert(pk, (pipeline.clone(), frame));
        pipeline
    }

    /// The environment background's pipeline: a screen-covering triangle, no depth test.
    fn background(
        &mut self,
        device: &wgpu::Device,
        key: ShaderKey,
        samples: u32,
    ) -> wgpu::RenderPipeline {
        if let Some(pipeline) = self.backgrounds.get(&(key, samples)) {
            return pipeline.clone();
        }
        let module = Self::shader_module(device, key, None);
        let pipeline = render_pipeline(
            device,
            PipelineSpec {
                label: "shadelab background",
                layout: &self.pipeline_layout,
                module: &module,
                vertex_entry: "vs_background",
                fragment_entry: "fs_background",
                buffers: &[],
                primitive: wgpu::PrimitiveState::default(),
                depth: Some((false, wgpu::CompareFunction::Always)),
                samples,
                format: self.pass_format(samples),
                write_alpha: true,
            },
        );
        self.backgrounds.insert((key, samples), pipeline.clone());
        pipeline
    }

    /// The overlay's line pipeline for a pass of `samples`: depth-tested (edges and normals) or
    /// drawn over everything (light markers); neither writes depth.
    fn overlay_pipeline(
        &mut self,
        device: &wgpu::Device,
        samples: u32,
        tested: bool,
    ) -> wgpu::RenderPipeline {
        if let Some(pipeline) = self.overlay_pipelines.get(&(samples, tested)) {
            return pipeline.clone();
        }
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shadelab overlay"),
            source: wgpu::ShaderSource::Wgsl(OVERLAY_WGSL.into()),
        });
        let compare = if tested {
            wgpu::CompareFunction::LessEqual
        } else {
            wgpu::CompareFunction::Always
        };
        let pipeline = render_pipeline(
            device,
            PipelineSpec {
                label: "shadelab overlay",
                layout: &self.overlay_pipeline_layout,
                module: &module,
                vertex_entry: "vs_line",
                fragment_entry: "fs_line",
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: size_of::<LineVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &LINE_ATTRIBUTES,
                })],
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::LineList,
                    ..Default::default()
                },
                depth: Some((false, compare)),
                samples,
                format: self.pass_format(samples),
                write_alpha: true,
            },
        );
        self.overlay_pipelines
            .insert((samples, tested), pipeline.clone());
        pipeline
    }

    /// The overlay's lines for `scene`, ready to draw in its pass; `None` when nothing is
    /// asked for or nothing is there to draw.
    fn overlay(
        &mut self,
        device: &wgpu::Device,
        scene: &Scene,
        resolved: &Loaded,
        overlay: Overlay,
        samples: u32,
    ) -> Result<Option<OverlayDraw>, GpuError> {
        if !overlay.any() {
            return Ok(None);
        }
        let lines = overlay::lines(scene, &resolved.parts, overlay)?;
        let view_proj = uniforms::view_projection(scene)
            .as_mat4()
            .to_cols_array_2d();
        let view = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("shadelab overlay view"),
            contents: bytemuck::bytes_of(&view_proj),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadelab overlay"),
            layout: &self.overlay_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: view.as_entire_binding(),
            }],
        });
        let mut batches = Vec::new();
        for (tested, vertices) in [(true, &lines.tested), (false, &lines.on_top)] {
            if vertices.is_empty() {
                continue;
            }
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("shadelab overlay lines"),
                contents: bytemuck::cast_slice(vertices),
                usage: wgpu::BufferUsages::VERTEX,
            });
            let pipeline = self.overlay_pipeline(device, samples, tested);
            batches.push((pipeline, buffer, vertices.len() as u32));
        }
        Ok((!batches.is_empty()).then_some(OverlayDraw { group, batches }))
    }

    /// The MSAA encode pass's pipeline for `output` (always the built-in shader: a custom one
    /// replaces the lighting, not the resolve). Any key's module has `fs_encode`; only its
    /// output constants matter.
    fn encoder(&mut self, device: &wgpu::Device, scene: &Scene) -> wgpu::RenderPipeline {
        let output = Output::from(scene.render.encoding);
        if let Some(pipeline) = self.encoders.get(&output) {
            return pipeline.clone();
        }
        let key = ShaderKey {
            output,
            ..ShaderKey::background(scene, Projection::Equirect)
        };
        let module = Self::shader_module(device, key, None);
        let pipeline = render_pipeline(
            device,
            PipelineSpec {
                label: "shadelab encode",
                layout: &self.encode_pipeline_layout,
                module: &module,
                vertex_entry: "vs_background",
                fragment_entry: "fs_encode",
                buffers: &[],
                primitive: wgpu::PrimitiveState::default(),
                depth: None,
                samples: 1,
                format: self.color_format,
                write_alpha: true,
            },
        );
        self.encoders.insert(output, pipeline.clone());
        pipeline
    }

    /// The depth buffer and (multisampled) the float target and its resolve for a
    /// `width`×`height` image with `samples`, made when the size or sample count changes.
    fn attachments(&mut self, device: &wgpu::Device, width: u32, height: u32, samples: u32) {
        let fits = self
            .attachments
            .as_ref()
            .is_some_and(|a| (a.width, a.height, a.samples) == (width, height, samples));
        if fits {
            return;
        }
        let texture = |label, format, samples, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width,
                        height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let depth = texture("shadelab depth", DEPTH_FORMAT, samples, attach);
        let msaa = (samples > 1).then(|| {
            let color = texture("shadelab msaa", MSAA_FORMAT, samples, attach);
            let resolve = texture(
                "shadelab msaa resolve",
                MSAA_FORMAT,
                1,
                attach | wgpu::TextureUsages::TEXTURE_BINDING,
            );
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("shadelab encode"),
                layout: &self.encode_layout,
                entries: &[texture_binding(0, &resolve)],
            });
            (color, resolve, group)
        });
        self.attachments = Some(Attachments {
            width,
            height,
            samples,
            depth,
            msaa,
        });
    }

    /// Makes sure `geometry`'s buffers are on the device (cached by [`Geometry::key`]).
    fn mesh(&mut self, device: &wgpu::Device, geometry: &Geometry) -> Result<GpuMesh, GpuError> {
        if let Some(mesh) = self.meshes.get(geometry.key()) {
            return Ok(mesh.clone());
        }
        let built;
        let data: &MeshData = match geometry {
            Geometry::Primitive { mesh, .. } => {
                built = mesh::build(mesh)?;
                &built
            }
            Geometry::Imported { data, .. } => data,
        };
        let limit = device.limits().max_buffer_size;
        check_buffer("vertices", data.positions.len(), size_of::<Vertex>(), limit)?;
        check_buffer("indices", data.indices.len(), size_of::<u32>(), limit)?;
        let vertices: Vec<Vertex> = (0..data.positions.len())
            .map(|i| Vertex {
                position: data.positions[i],
                normal: data.normals[i],
                uv: data.uvs[i],
                tangent: data.tangents[i],
            })
            .collect();
        let gpu = GpuMesh {
            vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("shadelab vertices"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("shadelab indices"),
                contents: bytemuck::cast_slice(&data.indices),
                usage: wgpu::BufferUsages::INDEX,
            }),
            index_count: data.indices.len() as u32,
            normals_never_vanish: data.normals_never_vanish(),
        };
        self.meshes.insert(geometry.key().to_string(), gpu.clone());
        Ok(gpu)
    }

    /// Uploads a mip chain once (sRGB chains into an `*Srgb` format, so the GPU decodes before
    /// filtering, as [`crate::texture::sample`] does) and returns its view.
    fn texture(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        key: TextureKey,
        chain: &MipChain,
    ) -> wgpu::TextureView {
        if let Some(view) = self.textures.get(&key) {
            return view.clone();
        }
        let Some(base) = chain.levels.first() else {
            return self.blank.clone();
        };
        let format = match chain.space {
            ColorSpace::Srgb => wgpu::TextureFormat::Rgba8UnormSrgb,
            ColorSpace::Linear => wgpu::TextureFormat::Rgba8Unorm,
        };
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("shadelab map"),
            size: wgpu::Extent3d {
                width: base.width,
                height: base.height,
                depth_or_array_layers: 1,
            },
            mip_level_count: chain.levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (mip, level) in chain.levels.iter().enumerate() {
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: mip as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(&level.texels),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * level.width),
                    rows_per_image: Some(level.height),
                },
                wgpu::Extent3d {
                    width: level.width,
                    height: level.height,
                    depth_or_array_layers: 1,
                },
            );
        }
        let view = texture.create_view(&Default::default());
        self.textures.insert(key, view.clone());
        view
    }

    fn sampler(&mut self, device: &wgpu::Device, kind: SamplerKind) -> wgpu::Sampler {
        self.samplers
            .entry(kind)
            .or_insert_with(|| {
                let (filter, mip, v_address, u_address) = match kind {
                    SamplerKind::Map(Filter::Linear) => (
                        wgpu::FilterMode::Linear,
                        wgpu::MipmapFilterMode::Linear,
                        wgpu::AddressMode::Repeat,
                        wgpu::AddressMode::Repeat,
                    ),
                    SamplerKind::Map(Filter::Nearest) => (
                        wgpu::FilterMode::Nearest,
                        wgpu::MipmapFilterMode::Nearest,
                        wgpu::AddressMode::Repeat,
                        wgpu::AddressMode::Repeat,
                    ),
                    SamplerKind::Environment(Projection::Equirect) => (
                        wgpu::FilterMode::Linear,
                        wgpu::MipmapFilterMode::Nearest,
                        wgpu::AddressMode::ClampToEdge,
                        wgpu::AddressMode::Repeat,
                    ),
                    SamplerKind::Environment(Projection::Sphere) => (
                        wgpu::FilterMode::Linear,
                        wgpu::MipmapFilterMode::Nearest,
                        wgpu::AddressMode::ClampToEdge,
                        wgpu::AddressMode::ClampToEdge,
                    ),
                };
                device.create_sampler(&wgpu::SamplerDescriptor {
                    label: Some("shadelab sampler"),
                    address_mode_u: u_address,
                    address_mode_v: v_address,
                    address_mode_w: wgpu::AddressMode::Repeat,
                    mag_filter: filter,
                    min_filter: filter,
                    mipmap_filter: mip,
                    ..Default::default()
                })
            })
            .clone()
    }

    /// A texture of the scene and its sampler, or the blank one.
    fn bound_texture(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        textures: &TextureSet,
        tex: Option<&Texture>,
        space: ColorSpace,
        kind: impl Fn(&Texture) -> SamplerKind,
    ) -> Result<(wgpu::TextureView, wgpu::Sampler), GpuError> {
        let Some(tex) = tex else {
            return Ok((
                self.blank.clone(),
                self.sampler(device, SamplerKind::Map(Filter::Linear)),
            ));
        };
        let chain: &Arc<MipChain> = textures.get(tex, space).ok_or_else(|| {
            GpuError::Texture(vec![SceneError {
                path: "$".into(),
                message: format!("texture `{}` was not resolved", tex.src),
            }])
        })?;
        let view = self.texture(device, queue, (tex.src.clone(), tex.mipmaps, space), chain);
        Ok((view, self.sampler(device, kind(tex))))
    }

    fn maps_bind_group(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        textures: &TextureSet,
        material: &Material,
        surface: SurfaceMap,
        emission_map: bool,
    ) -> Result<wgpu::BindGroup, GpuError> {
        let map = |t: &Texture| SamplerKind::Map(t.filter);
        let (diffuse, diffuse_s) = self.bound_texture(
            device,
            queue,
            textures,
            material.diffuse_map.as_ref(),
            ColorSpace::Srgb,
            map,
        )?;
        let bump_tex = material
            .bump_map
            .as_ref()
            .filter(|_| surface == SurfaceMap::Bump);
        let (bump, bump_s) =
            self.bound_texture(device, queue, textures, bump_tex, ColorSpace::Linear, map)?;
        let normal_tex = material
            .normal_map
            .as_ref()
            .filter(|_| surface == SurfaceMap::Normal);
        let (normal, normal_s) =
            self.bound_texture(device, queue, textures, normal_tex, ColorSpace::Linear, map)?;
        let emission_tex = material.emission_map.as_ref().filter(|_| emission_map);
        let (emission, emission_s) =
            self.bound_texture(device, queue, textures, emission_tex, ColorSpace::Srgb, map)?;
        Ok(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadelab maps"),
            layout: &self.maps_layout,
            entries: &[
                texture_binding(0, &diffuse),
                sampler_binding(1, &diffuse_s),
                texture_binding(2, &bump),
                sampler_binding(3, &bump_s),
                texture_binding(4, &normal),
                sampler_binding(5, &normal_s),
                texture_binding(6, &emission),
                sampler_binding(7, &emission_s),
            ],
        }))
    }

    /// The background as the clear colour, written as the scene pass's `output` writes.
    fn clear_color(scene: &Scene, output: Output) -> wgpu::Color {
        let enc = |c: f64| match output {
            Output::Srgb => crate::color::srgb_encode(c.clamp(0.0, 1.0)),
            Output::Linear => c.clamp(0.0, 1.0),
            Output::Unclamped => c,
        };
        let [r, g, b] = scene.image.background.map(enc);
        wgpu::Color { r, g, b, a: 1.0 }
    }

    /// Makes `scene` ready to draw: compiles (or finds) its pipelines, uploads its meshes and
    /// textures, makes its bind groups and writes its uniforms into buffers of its own.
    /// `resolved` holds the scene's textures and parts ([`Loaded::new`]). Drawing the result
    /// ([`Prepared::record`]) needs no device, so a frame of an unchanged scene creates,
    /// uploads and allocates nothing.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &Scene,
        resolved: &Loaded,
        options: RenderOptions,
    ) -> Result<Prepared, GpuError> {
        let textures = &resolved.textures;
        // Caches start again between scenes (a prepared scene holds its own meshes, pipelines
        // and textures, so clearing never takes one from under it).
        if self.meshes.len() > CACHE_ENTRIES {
            self.meshes.clear();
        }
        if self.textures.len() > CACHE_ENTRIES {
            self.textures.clear();
        }
        self.frame += 1;
        let samples = scene.render.msaa.max(1);
        // What the scene pass writes: a multisampled pass writes linear light for the resolve
        // to average; the float check, the value before the clamp.
        let output = if samples > 1 {
            Output::Linear
        } else if options.unclamped {
            Output::Unclamped
        } else {
            Output::from(scene.render.encoding)
        };
        let with_output = |key: ShaderKey| ShaderKey { output, ..key };
        self.attachments(device, scene.image.width, scene.image.height, samples);
        let lights = lights_for(scene, options.general_shader);
        let frame_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("shadelab frame"),
            contents: &uniforms::frame_bytes(scene, lights),
            usage: wgpu::BufferUsages::UNIFORM,
        });

        let (env_view, env_sampler) = match &scene.environment {
            Some(env) => self.bound_texture(
                device,
                queue,
                textures,
                Some(&env.map),
                ColorSpace::Srgb,
                |_| SamplerKind::Environment(env.projection),
            )?,
            None => (
                self.blank.clone(),
                self.sampler(device, SamplerKind::Map(Filter::Linear)),
            ),
        };
        let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadelab frame"),
            layout: &self.frame_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame_buffer.as_entire_binding(),
                },
                texture_binding(1, &env_view),
                sampler_binding(2, &env_sampler),
            ],
        });
        let background_key = scene
            .environment
            .as_ref()
            .filter(|e| e.background)
            .map(|e| with_output(ShaderKey::background(scene, e.projection)));
        let background = background_key.map(|key| self.background(device, key, samples));

        let parts = resolved.parts.iter().map(Vec::len).sum::<usize>();
        let mut object_bytes = vec![0u8; (self.object_stride as usize) * parts.max(1)];
        let mut draws = Vec::with_capacity(parts);
        // The floor is the built-in shader's `fs_floor`, whatever shader the scene has.
        let custom = (!options.floor)
            .then(|| scene.shader.as_ref().map(|s| s.wgsl.as_str()))
            .flatten();
        // Kept (shared by its draws) for the work count's stage sizes ([`Prepared::stages`]).
        let custom_source: Arc<str> = Arc::from(custom.unwrap_or(""));
        for (object, parts) in scene.objects.iter().zip(&resolved.parts) {
            for part in parts {
                let material = &part.material;
                let u = uniforms::object_uniform(object, material, part.normal_scale);
                let offset = draws.len() * self.object_stride as usize;
                object_bytes[offset..offset + std::mem::size_of::<ObjectUniform>()]
                    .copy_from_slice(bytemuck::bytes_of(&u));
                let mesh = self.mesh(device, &part.geometry)?;
                let key = with_output(ShaderKey::new(
                    lights,
                    scene,
                    scene.shading_of(object),
                    material,
                ))
                .without_normal_guard(
                    samples,
                    mesh.normals_never_vanish,
                    object.transform.normal_matrix(),
                );
                let pk = PipelineKey {
                    shader: key,
                    samples,
                    source: custom.map_or(0, source_hash),
                    mirrored: object.transform.matrix().determinant() < 0.0,
                    floor: options.floor,
                };
                let pipeline = self.pipeline(device, pk, custom);
                let maps = self.maps_bind_group(
                    device,
                    queue,
                    textures,
                    material,
                    key.surface,
                    key.emission_map,
                )?;
                draws.push(Draw {
                    pipeline,
                    key,
                    custom: custom.map(|_| Arc::clone(&custom_source)),
                    fragment_entry: object_fragment_entry(key, options.floor, custom.is_some()),
                    mesh,
                    offset: offset as u32,
                    maps,
                });
            }
        }
        let object_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("shadelab objects"),
            contents: &object_bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let object_group = self.object_group(device, &object_buffer);
        // The background's pipeline layout has the object and map groups too: bind any valid
        // ones (the first draw's, or the default material's when nothing else is drawn).
        let background = match (background, draws.first()) {
            (Some(pipeline), Some(first)) => Some((pipeline, first.maps.clone())),
            (Some(pipeline), None) => {
                let default = Material::default();
                let maps = self.maps_bind_group(
                    device,
                    queue,
                    textures,
                    &default,
                    SurfaceMap::None,
                    false,
                )?;
                Some((pipeline, maps))
            }
            (None, _) => None,
        };
        let overlay = if options.unclamped {
            None
        } else {
            self.overlay(device, scene, resolved, options.overlay, samples)?
        };
        let Some(attachments) = self.attachments.as_ref() else {
            return Err(GpuError::Wgpu("no depth attachment".into()));
        };
        let depth = attachments.depth.clone();
        let msaa = attachments
            .msaa
            .clone()
            .map(|(color, resolve, group)| Msaa {
                color,
                resolve,
                group,
                encode: self.encoder(device, scene),
            });
        Ok(Prepared {
            width: scene.image.width,
            height: scene.image.height,
            frame_group,
            object_group,
            background,
            background_key,
            draws,
            clear: Self::clear_color(scene, output),
            depth,
            msaa,
            samples,
            warnings: resolved.warnings.clone(),
            overlay,
        })
    }

    /// A bind group that hands `buffer`'s objects, one `object_stride` apart, to the shader
    /// through a dynamic offset.
    fn object_group(&self, device: &wgpu::Device, buffer: &wgpu::Buffer) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadelab objects"),
            layout: &self.object_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<ObjectUniform>() as u64),
                }),
            }],
        })
    }
}

/// One part's draw: its pipeline, its mesh's buffers, its object uniform's offset, its maps.
struct Draw {
    pipeline: wgpu::RenderPipeline,
    /// The variant the pipeline draws (for [`Prepared::shader_keys`]).
    key: ShaderKey,
    /// The custom WGSL the pipeline was built from (`None`: the built-in shader) and its
    /// fragment entry point, for [`Prepared::stages`].
    custom: Option<Arc<str>>,
    fragment_entry: &'static str,
    mesh: GpuMesh,
    offset: u32,
    maps: wgpu::BindGroup,
}

/// What one draw of the scene pass runs ([`Prepared::stages`]): the specialised WGSL its
/// pipeline was built from, its two entry points, and the vertices it submits (an indexed
/// draw's index count; 3 for the background's triangle).
#[derive(Clone, Debug)]
pub struct DrawStages {
    pub wgsl: String,
    pub vertex_entry: &'static str,
    pub fragment_entry: &'static str,
    pub vertices: u64,
}

/// The queries [`Prepared::record_queried`] writes, one per draw: pipeline statistics (the set's
/// own types) or occlusion (samples that passed the depth test).
#[derive(Clone, Copy)]
pub enum DrawQueries<'a> {
    Statistics(&'a wgpu::QuerySet),
    Occlusion(&'a wgpu::QuerySet),
}

/// The overlay's draws: its view uniform's group, and per pipeline (depth-tested, then over
/// everything) the line vertices and their count.
struct OverlayDraw {
    group: wgpu::BindGroup,
    batches: Vec<(wgpu::RenderPipeline, wgpu::Buffer, u32)>,
}

/// A multisampled scene's float target, its resolve, and the pass that encodes the resolve.
struct Msaa {
    color: wgpu::TextureView,
    resolve: wgpu::TextureView,
    /// Hands the resolve to `fs_encode`.
    group: wgpu::BindGroup,
    encode: wgpu::RenderPipeline,
}

/// A scene ready to draw ([`SceneRenderer::prepare`]): everything a frame binds, made once.
/// It holds its own uniform buffers and attachments, so it stays valid after the renderer has
/// prepared other scenes.
pub struct Prepared {
    /// The image size it draws at (its attachments' and its target's).
    width: u32,
    height: u32,
    frame_group: wgpu::BindGroup,
    object_group: wgpu::BindGroup,
    /// The environment background's pipeline and a maps group its layout needs.
    background: Option<(wgpu::RenderPipeline, wgpu::BindGroup)>,
    /// The background pipeline's variant, for [`Prepared::stages`].
    background_key: Option<ShaderKey>,
    draws: Vec<Draw>,
    clear: wgpu::Color,
    depth: wgpu::TextureView,
    msaa: Option<Msaa>,
    /// Samples per pixel of the scene pass (1, or `render.msaa`).
    samples: u32,
    /// What importing the scene's glTF assets skipped or ignored ([`Loaded::warnings`]).
    warnings: Vec<SceneError>,
    /// The view overlay's lines, drawn after the objects in the scene pass.
    overlay: Option<OverlayDraw>,
}

impl Prepared {
    /// The shader variant of each draw (one per object part), in draw order.
    pub fn shader_keys(&self) -> Vec<ShaderKey> {
        self.draws.iter().map(|d| d.key).collect()
    }

    /// What the scene's glTF import skipped or ignored: drawn anyway, to be shown to the user.
    pub fn warnings(&self) -> &[SceneError] {
        &self.warnings
    }

    /// Samples per pixel of the scene pass: 1, or the scene's `render.msaa`.
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// The image size it draws at: the size `record`'s target must have.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Records the scene's passes into `encoder`, drawing into `target` (a single-sampled view
    /// of the renderer's colour format, [`Self::size`]): clears, draws the environment
    /// background if asked, then every object's parts. A multisampled scene is drawn into its
    /// float target, resolved in linear light, and encoded into `target` by a second pass.
    /// Creates nothing and writes no buffer: it only records.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) {
        self.record_queried(encoder, target, None);
    }

    /// What each draw of the scene pass runs, in draw order (the background first when
    /// there is one, then each object part's): the one slot per draw that
    /// [`Self::record_queried`] writes. For the work count (`gpu::work`).
    pub fn stages(&self) -> Vec<DrawStages> {
        let background = self.background_key.map(|key| DrawStages {
            wgsl: key.wgsl(),
            vertex_entry: "vs_background",
            fragment_entry: "fs_background",
            vertices: 3,
        });
        let objects = self.draws.iter().map(|d| DrawStages {
            wgsl: d
                .key
                .wgsl_with(d.custom.as_deref().unwrap_or(super::shader::PHONG_WGSL)),
            vertex_entry: "vs_main",
            fragment_entry: d.fragment_entry,
            vertices: u64::from(d.mesh.index_count),
        });
        background.into_iter().chain(objects).collect()
    }

    /// [`Self::record`], with a query around each draw of the scene pass when `queries` is
    /// given: query `i` around draw `i` of [`Self::stages`] (one that draws nothing gets an
    /// empty query). Without queries it records exactly what `record` records.
    pub fn record_queried(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        queries: Option<DrawQueries>,
    ) {
        let (color, resolve) = match &self.msaa {
            Some(m) => (&m.color, Some(&m.resolve)),
            None => (target, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadelab scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(self.clear),
                    // The multisampled samples are needed only until the resolve.
                    store: if resolve.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: match queries {
                Some(DrawQueries::Occlusion(set)) => Some(set),
                _ => None,
            },
            multiview_mask: None,
        });
        let begin = |pass: &mut wgpu::RenderPass, slot: u32| match queries {
            Some(DrawQueries::Statistics(set)) => pass.begin_pipeline_statistics_query(set, slot),
            Some(DrawQueries::Occlusion(_)) => pass.begin_occlusion_query(slot),
            None => {}
        };
        let end = |pass: &mut wgpu::RenderPass| match queries {
            Some(DrawQueries::Statistics(_)) => pass.end_pipeline_statistics_query(),
            Some(DrawQueries::Occlusion(_)) => pass.end_occlusion_query(),
            None => {}
        };
        let mut slot = 0;
        pass.set_bind_group(0, &self.frame_group, &[]);
        if let Some((pipeline, maps)) = &self.background {
            begin(&mut pass, slot);
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, &self.object_group, &[0]);
            pass.set_bind_group(2, maps, &[]);
            pass.draw(0..3, 0..1);
            end(&mut pass);
            slot += 1;
        }
        for draw in &self.draws {
            begin(&mut pass, slot);
            slot += 1;
            if draw.mesh.index_count > 0 {
                pass.set_pipeline(&draw.pipeline);
                pass.set_bind_group(1, &self.object_group, &[draw.offset]);
                pass.set_bind_group(2, &draw.maps, &[]);
                pass.set_vertex_buffer(0, draw.mesh.vertices.slice(..));
                pass.set_index_buffer(draw.mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..draw.mesh.index_count, 0, 0..1);
            }
            end(&mut pass);
        }
        // Outside every query: the overlay is the view's, not part of the measured scene.
        if let Some(overlay) = &self.overlay {
            pass.set_bind_group(0, &overlay.group, &[]);
            for (pipeline, buffer, count) in &overlay.batches {
                pass.set_pipeline(pipeline);
                pass.set_vertex_buffer(0, buffer.slice(..));
                pass.draw(0..*count, 0..1);
            }
        }
        drop(pass);
        if let Some(msaa) = &self.msaa {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadelab encode"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&msaa.encode);
            pass.set_bind_group(3, &msaa.group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_triangle_budget_fits_where_the_adapter_allows_it() {
        let roomy = wgpu::Limits {
            max_buffer_size: 2 << 30,
            ..wgpu::Limits::default()
        };
        let limits = device_limits(&roomy);
        assert_eq!(limits.max_buffer_size, MAX_MESH_BUFFER_BYTES);
        assert!(MAX_MESH_BUFFER_BYTES > wgpu::Limits::downlevel_webgl2_defaults().max_buffer_size);
        // Everything else is WebGL2's, but for the texture size the adapter offers.
        let webgl2 = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(roomy.clone());
        assert_eq!(limits.max_bind_groups, webgl2.max_bind_groups);
        assert_eq!(
            limits.max_texture_dimension_2d,
            webgl2.max_texture_dimension_2d
        );
        // Never more than the adapter has.
        let tight = wgpu::Limits {
            max_buffer_size: 128 << 20,
            ..wgpu::Limits::default()
        };
        assert_eq!(device_limits(&tight).max_buffer_size, 128 << 20);
    }

    #[test]
    fn buffers_over_the_limit_are_refused_naming_the_counts() {
        assert!(check_buffer("vertices", 1000, 48, 48_000).is_ok());
        let e = check_buffer("vertices", 1001, 48, 48_000).unwrap_err();
        assert!(e.is_bad_input());
        let text = e.to_string();
        assert!(
            text.contains("1001 vertices") && text.contains("1000 vertices"),
            "{text}"
        );
    }
}
