//! The browser glue around the shared renderer: the playground's wasm crate.
//!
//! Everything that could be shared lives in `shadelab` itself: the scene parser, the
//! [`shadelab::gpu::SceneRenderer`] and its one WGSL source, the custom-shader validator. This
//! crate adds only what a page needs around them:
//! - [`document`]: target-independent helpers the page calls through wasm (scene loading into
//!   the canonical form the panels edit, shader diagnostics mapped to editor offsets), tested
//!   natively with `cargo test`;
//! - [`timing`]: the page's handle on `shadelab::timing`'s interleaved schedule (the Methods
//!   tab and the browser sweep), tested natively too;
//! - `wasm` (wasm32 only): the canvas surface, one wgpu instance with WebGPU detection and the
//!   WebGL2 fallback, depth and MSAA targets, frame timing, and the panic / lost-device hooks
//!   that make failure visible on the page.

pub mod document;
pub mod timing;

#[cfg(target_arch = "wasm32")]
mod wasm;

pub use shadelab::scene;
