//! The scene format v1: the typed model, parsing with JSON-path errors (all reported together),
//! validation of every range, and the canonical JSON form that gives content ids.

pub mod model;
mod parse;

pub use model::*;
pub use parse::{parse_scene, parse_value, SceneError, SceneErrors};
