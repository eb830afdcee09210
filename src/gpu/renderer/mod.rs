//! The scene renderer that the browser and the server share: pipelines specialised per
//! [`ShaderKey`] and cached, mesh buffers and textures cached, uniforms uploaded, one render
//! pass recorded. It draws into views it is given; where those come from (an offscreen texture
//! read back to a PNG, or a browser canvas) is the caller's business.
//!
//! This file holds the renderer, its options and errors and `prepare` (a scene to its draws);
//! [`pipelines`] compiles and caches the pipelines, [`resources`] keeps buffers, textures and
//! attachments on the device, [`prepared`] records a prepared scene's pass.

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

mod pipelines;
mod prepared;
mod resources;

use prepared::{Draw, Msaa, OverlayDraw};
pub use prepared::{DrawQueries, DrawStages, Prepared};
use resources::{sampler_binding, sampler_entry, texture_binding, texture_entry, uniform_entry};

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
pub const OVERLAY_WGSL: &str = include_str!("../../../shaders/overlay.wgsl");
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
