//! The wgpu renderer that the browser and the server share. [`shader`] specialises the one
//! WGSL source per scene, [`uniforms`] lays out its uniform blocks, [`renderer`] records a
//! scene's render pass into any views; [`custom`] validates a scene's own WGSL and names its
//! errors; [`overlay`] builds the view's lines (wireframe, normals, light markers); [`timer`]
//! reads GPU timestamps where there are any; [`native`] adds the headless software adapter,
//! offscreen targets and readback; [`work`] counts what a frame asks of the GPU.

pub mod custom;
pub mod overlay;
pub mod renderer;
pub mod shader;
pub mod timer;
pub mod uniforms;
pub mod work;

#[cfg(not(target_arch = "wasm32"))]
pub mod native;

pub use overlay::Overlay;
pub use renderer::{DrawQueries, DrawStages, GpuError, Prepared, RenderOptions, SceneRenderer};
pub use shader::{LightSet, ShaderKey};
pub use work::Work;
