//! The scene renderer that the browser and the server share: pipelines specialised per
//! [`ShaderKey`] and cached, mesh buffers cached, uniforms uploaded, one render pass recorded.
//! It draws into views it is given; where those come from (an offscreen texture read back to
//! a PNG, or a browser canvas) is the caller's business.

use super::shader::{LightSet, ShaderKey};
use super::uniforms::{self, ObjectUniform, FRAME_BUFFER_SIZE};
use crate::mesh::{self, MeshData, MeshError};
use crate::scene::{Encoding, Scene};
use std::collections::HashMap;
use wgpu::util::DeviceExt;

pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Mesh buffers kept between renders; beyond this the cache starts again.
const MESH_CACHE_ENTRIES: usize = 64;

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("no suitable GPU adapter: {0}")]
    NoAdapter(String),
    #[error("could not open the GPU device: {0}")]
    Device(String),
    #[error("GPU error: {0}")]
    Wgpu(String),
    #[error("the GPU readback failed: {0}")]
    Readback(String),
}

/// Choices that are not part of the scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Draw with the unspecialised sixteen-slot shader (for measuring specialisation).
    pub general_shader: bool,
}

struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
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
        .map(|o| {
            ShaderKey::new(
                lights,
                scene,
                scene.shading_of(o),
                scene.material_of(o).double_sided,
            )
        })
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

pub struct SceneRenderer {
    color_format: wgpu::TextureFormat,
    frame_layout: wgpu::BindGroupLayout,
    object_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipelines: HashMap<PipelineKey, wgpu::RenderPipeline>,
    meshes: HashMap<String, GpuMesh>,
    frame_buffer: wgpu::Buffer,
    frame_bind_group: wgpu::BindGroup,
    object_buffer: wgpu::Buffer,
    object_bind_group: wgpu::BindGroup,
    object_stride: u64,
    object_capacity: u64,
}

impl SceneRenderer {
    pub fn new(device: &wgpu::Device, color_format: wgpu::TextureFormat) -> Self {
        let uniform_entry = |dynamic: bool, size: u64| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: dynamic,
                min_binding_size: wgpu::BufferSize::new(size),
            },
            count: None,
        };
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadelab frame"),
            entries: &[uniform_entry(false, FRAME_BUFFER_SIZE)],
        });
        let object_size = std::mem::size_of::<ObjectUniform>() as u64;
        let object_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadelab object"),
            entries: &[uniform_entry(true, object_size)],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("shadelab"),
            bind_group_layouts: &[Some(&frame_layout), Some(&object_layout)],
            immediate_size: 0,
        });
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shadelab frame"),
            size: FRAME_BUFFER_SIZE,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadelab frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        let align = device.limits().min_uniform_buffer_offset_alignment as u64;
        let object_stride = object_size.div_ceil(align) * align;
        let (object_buffer, object_bind_group) =
            Self::object_storage(device, &object_layout, object_stride, 16);
        Self {
            color_format,
            frame_layout,
            object_layout,
            pipeline_layout,
            pipelines: HashMap::new(),
            meshes: HashMap::new(),
            frame_buffer,
            frame_bind_group,
            object_buffer,
            object_bind_group,
            object_stride,
            object_capacity: 16,
        }
    }

    fn object_storage(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        stride: u64,
        capacity: u64,
    ) -> (wgpu::Buffer, wgpu::BindGroup) {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shadelab objects"),
            size: stride * capacity,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadelab objects"),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<ObjectUniform>() as u64),
                }),
            }],
        });
        (buffer, bind_group)
    }

    /// Number of distinct pipelines compiled so far (each a specialised variant).
    pub fn pipeline_count(&self) -> usize {
        self.pipelines.len()
    }

    /// The layout the frame uniform uses (bind group 0), for custom pipelines.
    pub fn frame_layout(&self) -> &wgpu::BindGroupLayout {
        &self.frame_layout
    }

    fn pipeline(&mut self, device: &wgpu::Device, pk: PipelineKey, custom: Option<&str>) {
        if self.pipelines.contains_key(&pk) {
            return;
        }
        let key = pk.shader;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shadelab phong"),
            source: wgpu::ShaderSource::Wgsl(
                key.wgsl_with(custom.unwrap_or(super::shader::PHONG_WGSL))
                    .into(),
            ),
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("shadelab phong"),
            layout: Some(&self.pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &VERTEX_ATTRIBUTES,
                })],
            },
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
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: pk.samples,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: self.color_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        self.pipelines.insert(pk, pipeline);
    }

    fn mesh(
        &mut self,
        device: &wgpu::Device,
        mesh: &crate::scene::Mesh,
    ) -> Result<String, GpuError> {
        let cache_key = serde_json::to_string(mesh).unwrap_or_default();
        if self.meshes.contains_key(&cache_key) {
            return Ok(cache_key);
        }
        if self.meshes.len() >= MESH_CACHE_ENTRIES {
            self.meshes.clear();
        }
        let data: MeshData = mesh::build(mesh)?;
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
        };
        self.meshes.insert(cache_key.clone(), gpu);
        Ok(cache_key)
    }

    /// The background as the clear colour, encoded like the shader's output.
    pub fn clear_color(scene: &Scene) -> wgpu::Color {
        let enc = |c: f64| {
            let c = c.clamp(0.0, 1.0);
            match scene.render.encoding {
                Encoding::Srgb => crate::color::srgb_encode(c),
                Encoding::Linear => c,
            }
        };
        let [r, g, b] = scene.image.background.map(enc);
        wgpu::Color { r, g, b, a: 1.0 }
    }

    /// Uploads the scene and records its render pass into `encoder`: clears `color` (with
    /// `resolve` as the resolve target when multisampled) and `depth`, then draws every object.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        color: &wgpu::TextureView,
        resolve: Option<&wgpu::TextureView>,
        depth: &wgpu::TextureView,
        scene: &Scene,
        options: RenderOptions,
    ) -> Result<(), GpuError> {
        let samples = scene.render.msaa.max(1);
        let lights = if options.general_shader {
            LightSet::general()
        } else {
            LightSet::of(scene)
        };
        queue.write_buffer(&self.frame_buffer, 0, &uniforms::frame_bytes(scene, lights));

        let needed = scene.objects.len().max(1) as u64;
        if needed > self.object_capacity {
            let capacity = needed.next_power_of_two();
            let (b, g) =
                Self::object_storage(device, &self.object_layout, self.object_stride, capacity);
            self.object_buffer = b;
            self.object_bind_group = g;
            self.object_capacity = capacity;
        }
        let mut object_bytes = vec![0u8; (self.object_stride * needed) as usize];
        let mut draws = Vec::with_capacity(scene.objects.len());
        for (i, object) in scene.objects.iter().enumerate() {
            let material = scene.material_of(object);
            let u = uniforms::object_uniform(object, material);
            let offset = i as u64 * self.object_stride;
            object_bytes[offset as usize..offset as usize + std::mem::size_of::<ObjectUniform>()]
                .copy_from_slice(bytemuck::bytes_of(&u));
            let key = ShaderKey::new(
                lights,
                scene,
                scene.shading_of(object),
                material.double_sided,
            );
            let custom = scene.shader.as_ref().map(|s| s.wgsl.as_str());
            let pk = PipelineKey {
                shader: key,
                samples,
                source: custom.map_or(0, source_hash),
                mirrored: object.transform.matrix().determinant() < 0.0,
            };
            self.pipeline(device, pk, custom);
            let mesh = self.mesh(device, &object.mesh)?;
            draws.push((pk, mesh, offset as u32));
        }
        queue.write_buffer(&self.object_buffer, 0, &object_bytes);

        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadelab scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(Self::clear_color(scene)),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.frame_bind_group, &[]);
        for (pk, mesh, offset) in &draws {
            let (Some(pipeline), Some(mesh)) = (self.pipelines.get(pk), self.meshes.get(mesh))
            else {
                continue;
            };
            if mesh.index_count == 0 {
                continue;
            }
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, &self.object_bind_group, &[*offset]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.index_count, 0, 0..1);
        }
        Ok(())
    }
}
