//! The lab: speed against accuracy. `shadelab lab` draws each scene of a suite every way the
//! suite asks (shading method × tessellation × specular model × MSAA × map choice), times each
//! configuration's warm frames on the adapter and measures its error against the f64 ground
//! truth, then writes the rows, the charts (error against time, the Pareto front, the error
//! budget), an offline report and the bounds the suite states. `"auto"` ([`auto`]) is the
//! model fitted to these measurements that picks the cheapest configuration within a budget;
//! it is the one part the browser needs too.
//!
//! See `docs/lab.md`.

pub mod auto;
pub mod features;

#[cfg(not(target_arch = "wasm32"))]
pub mod chart;
#[cfg(not(target_arch = "wasm32"))]
pub mod report;
#[cfg(not(target_arch = "wasm32"))]
pub mod results;
#[cfg(not(target_arch = "wasm32"))]
pub mod run;
#[cfg(not(target_arch = "wasm32"))]
pub mod stability;
#[cfg(not(target_arch = "wasm32"))]
pub mod suite;
