//! A scene made ready to draw ([`SceneRenderer::prepare`]'s answer): its draws, in order, with
//! their pipelines, buffers and bind groups, recorded into any encoder — whole, or stage by stage
//! with timestamp queries between.

use super::*;

/// One part's draw: its pipeline, its mesh's buffers, its object uniform's offset, its maps.
pub(super) struct Draw {
    pub(super) pipeline: wgpu::RenderPipeline,
    /// The variant the pipeline draws (for [`Prepared::shader_keys`]).
    pub(super) key: ShaderKey,
    /// The custom WGSL the pipeline was built from (`None`: the built-in shader) and its
    /// fragment entry point, for [`Prepared::stages`].
    pub(super) custom: Option<Arc<str>>,
    pub(super) fragment_entry: &'static str,
    pub(super) mesh: GpuMesh,
    pub(super) offset: u32,
    pub(super) maps: wgpu::BindGroup,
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
pub(super) struct OverlayDraw {
    pub(super) group: wgpu::BindGroup,
    pub(super) batches: Vec<(wgpu::RenderPipeline, wgpu::Buffer, u32)>,
}

/// A multisampled scene's float target, its resolve, and the pass that encodes the resolve.
pub(super) struct Msaa {
    pub(super) color: wgpu::TextureView,
    pub(super) resolve: wgpu::TextureView,
    /// Hands the resolve to `fs_encode`.
    pub(super) group: wgpu::BindGroup,
    pub(super) encode: wgpu::RenderPipeline,
}

/// A scene ready to draw ([`SceneRenderer::prepare`]): everything a frame binds, made once.
/// It holds its own uniform buffers and attachments, so it stays valid after the renderer has
/// prepared other scenes.
pub struct Prepared {
    /// The image size it draws at (its attachments' and its target's).
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) frame_group: wgpu::BindGroup,
    pub(super) object_group: wgpu::BindGroup,
    /// The environment background's pipeline and a maps group its layout needs.
    pub(super) background: Option<(wgpu::RenderPipeline, wgpu::BindGroup)>,
    /// The background pipeline's variant, for [`Prepared::stages`].
    pub(super) background_key: Option<ShaderKey>,
    pub(super) draws: Vec<Draw>,
    pub(super) clear: wgpu::Color,
    pub(super) depth: wgpu::TextureView,
    pub(super) msaa: Option<Msaa>,
    /// Samples per pixel of the scene pass (1, or `render.msaa`).
    pub(super) samples: u32,
    /// What importing the scene's glTF assets skipped or ignored ([`Loaded::warnings`]).
    pub(super) warnings: Vec<SceneError>,
    /// The view overlay's lines, drawn after the objects in the scene pass.
    pub(super) overlay: Option<OverlayDraw>,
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
            wgsl: d.key.wgsl_with(
                d.custom
                    .as_deref()
                    .unwrap_or(crate::gpu::shader::PHONG_WGSL),
            ),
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
