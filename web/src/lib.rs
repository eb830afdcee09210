//! The browser glue around the shared renderer: the playground's wasm crate.
//! Everything that could be shared lives in `shadelab` itself.

pub use shadelab::scene;
