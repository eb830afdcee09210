//! Every integration test but the browser suite, as one crate (one link of wgpu, axum and
//! rusqlite instead of one a file): each file of this folder is a module, named as its file was
//! when it was a crate of its own (`cargo test --test it golden::` runs what `--test golden`
//! ran). The support modules are shared with `tests/browser.rs`, the one other crate: it runs
//! alone, so that the browser's timeouts never meet the lavapipe suites' load.

#[path = "../assets_support/mod.rs"]
mod assets_support;
#[path = "../lab_support/mod.rs"]
mod lab_support;
#[path = "../pg_support/mod.rs"]
mod pg_support;
#[path = "../server_support/mod.rs"]
mod server_support;

mod adapters;
mod auto;
mod build_profile;
mod cli;
mod closed_form;
mod deploy;
mod explain;
mod gltf;
mod gltf_conformance;
mod gltf_render;
mod golden;
mod lab;
mod lab_chart;
mod metrics;
mod mirrored_uvs;
mod overlay;
mod pipeline_cache;
mod playground_lab;
mod prepared;
mod reference;
mod reference_maps;
mod reference_objects;
mod scene_parse;
mod server_api;
mod server_durability;
mod server_fuzz_regressions;
mod server_workers;
mod shaders;
mod stability;
mod store_suite;
mod texture;
mod work;
