//! The scene format v1: the typed model, parsing with JSON-path errors (all reported together),
//! validation of every range, warnings for legal but surprising scenes, and the canonical JSON
//! form that gives content ids. The user-facing reference is `docs/scene-format.md`.

mod canonical;
mod error;
pub mod link;
pub mod model;
mod parse;
mod reader;
pub mod source;
mod terms;
mod warnings;

pub use canonical::{canonical_value, CONTENT_ID_BYTES};
pub use model::*;
pub use parse::{parse_scene, parse_value, SceneError, SceneErrors};
pub use reader::truncate;
pub use source::AssetSource;
pub use terms::Terms;
pub use warnings::warnings;
