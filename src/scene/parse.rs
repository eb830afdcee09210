//! JSON → [`Scene`], collecting every error with its path. (Being written.)

use super::model::Scene;

/// One problem with a scene, at a JSON path such as `lights[2].attenuation.linear`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SceneError {
    pub path: String,
    pub message: String,
}

/// Every problem found in a scene, in document order.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid scene: {}", .0.iter().map(|e| format!("{}: {}", e.path, e.message)).collect::<Vec<_>>().join("; "))]
pub struct SceneErrors(pub Vec<SceneError>);

pub fn parse_scene(json: &str) -> Result<Scene, SceneErrors> {
    let value: serde_json::Value = serde_json::from_str(json).map_err(|e| {
        SceneErrors(vec![SceneError {
            path: "$".into(),
            message: format!("malformed JSON: {e}"),
        }])
    })?;
    parse_value(&value)
}

pub fn parse_value(_value: &serde_json::Value) -> Result<Scene, SceneErrors> {
    Ok(Scene::default())
}
