//! What is wrong with a scene: each problem at its JSON path. Below the parser and its reader,
//! which both report them.

use std::fmt;

/// One problem with a scene, at a JSON path such as `lights[2].attenuation.linear` (`$` for the
/// document as a whole). The message says what was expected and what was found.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SceneError {
    pub path: String,
    pub message: String,
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

/// Every problem found in a scene (the first 100), in the order the format lists the fields.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid scene: {}", .0.iter().map(|e| format!("{}: {}", e.path, e.message)).collect::<Vec<_>>().join("; "))]
pub struct SceneErrors(pub Vec<SceneError>);
