//! The renderer's pipelines: the shader module of a scene's source, an object's pipeline per
//! [`PipelineKey`] (compiled on first use, the least recently used dropped past
//! [`MAX_PIPELINES`]), the environment background's, the overlay's lines and the MSAA encode pass.

use super::*;

impl SceneRenderer {
    pub(super) fn shader_module(
        device: &wgpu::Device,
        key: ShaderKey,
        custom: Option<&str>,
    ) -> wgpu::ShaderModule {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shadelab phong"),
            source: wgpu::ShaderSource::Wgsl(
                key.wgsl_with(custom.unwrap_or(crate::gpu::shader::PHONG_WGSL))
                    .into(),
            ),
        })
    }

    /// The format a scene pass with `samples` draws into.
    pub(super) fn pass_format(&self, samples: u32) -> wgpu::TextureFormat {
        if samples > 1 {
            MSAA_FORMAT
        } else {
            self.color_format
        }
    }

    /// The pipeline for `pk`, compiled on first use.
    pub(super) fn pipeline(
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
    pub(super) fn background(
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
    pub(super) fn overlay_pipeline(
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
    pub(super) fn overlay(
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
    pub(super) fn encoder(&mut self, device: &wgpu::Device, scene: &Scene) -> wgpu::RenderPipeline {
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
}
