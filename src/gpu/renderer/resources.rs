//! What the renderer keeps on the device between renders: the pass attachments, mesh buffers
//! (cached by geometry), textures and their samplers, the maps' bind groups — and the bind group
//! layout entries they are described by.

use super::*;

pub(super) fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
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

pub(super) fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

pub(super) fn texture_binding(binding: u32, view: &wgpu::TextureView) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::TextureView(view),
    }
}

pub(super) fn sampler_binding(binding: u32, sampler: &wgpu::Sampler) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::Sampler(sampler),
    }
}

pub(super) fn uniform_entry(dynamic: bool, size: u64) -> wgpu::BindGroupLayoutEntry {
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
    /// The depth buffer and (multisampled) the float target and its resolve for a
    /// `width`×`height` image with `samples`, made when the size or sample count changes.
    pub(super) fn attachments(
        &mut self,
        device: &wgpu::Device,
        width: u32,
        height: u32,
        samples: u32,
    ) {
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
    pub(super) fn mesh(
        &mut self,
        device: &wgpu::Device,
        geometry: &Geometry,
    ) -> Result<GpuMesh, GpuError> {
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
    pub(super) fn texture(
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

    pub(super) fn sampler(&mut self, device: &wgpu::Device, kind: SamplerKind) -> wgpu::Sampler {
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
    pub(super) fn bound_texture(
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

    pub(super) fn maps_bind_group(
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
}
