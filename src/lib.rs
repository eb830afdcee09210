//! shadelab: a shading playground with one WGSL Phong source, a wgpu renderer shared by the
//! browser and the server's software adapter, and an f64 CPU ground truth that says what the
//! right answer is.
//!
//! Data flows one way: JSON → [`scene::Scene`] (validated) → [`mesh`] → [`gpu`] or
//! [`reference`] → an RGBA8 image → [`metrics`].

#![forbid(unsafe_code)]

pub mod auto;
pub mod color;
pub mod fixtures;
pub mod gpu;
pub mod image_header;
pub mod mesh;
pub mod ramp;
pub mod scene;
pub mod texture;
pub mod timing;

#[cfg(test)]
mod tidy;

#[cfg(not(target_arch = "wasm32"))]
pub mod accuracy;
#[cfg(not(target_arch = "wasm32"))]
pub mod bench;
#[cfg(not(target_arch = "wasm32"))]
pub mod lab;
#[cfg(not(target_arch = "wasm32"))]
pub mod metrics;
#[cfg(not(target_arch = "wasm32"))]
pub mod reference;
#[cfg(not(target_arch = "wasm32"))]
pub mod server;
