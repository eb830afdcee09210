//! The canonical JSON form of a scene and the content id derived from it.
//!
//! Canonical JSON is the resolved model (every default explicit, textures in object form, light
//! `color` resolved into `diffuse` and `specular`) with keys sorted, no whitespace, and numbers
//! normalised: `-0` is `0`, integral values have no fraction (`1`, never `1.0`), others the
//! shortest text that reads back exactly. Two scenes that mean the same are the same text, so
//! they share an id; [`super::parse_scene`] reads the text back to the same [`Scene`].
//!
//! Two exceptions keep the ids of scenes written before `"auto"` existed, and keep auto's
//! text honest: `render.error_budget` is left out at its default (0.005), and an object drawn
//! under `"auto"` writes its sphere's or torus's `segments` and `rings` only when its source gave
//! them (the choice replaces them; giving them warns).

use super::model::{Scene, ShadingChoice};
use super::reader::{format_number, json_string};
use base64::engine::general_purpose::URL_SAFE_NO_PAD;
use base64::Engine as _;
use serde_json::Value;
use sha2::{Digest, Sha256};

/// Bytes of the SHA-256 digest kept in a content id: 12 bytes, 16 base64url characters.
pub const CONTENT_ID_BYTES: usize = 12;

impl Scene {
    /// The canonical JSON text of this scene (see the module documentation).
    pub fn canonical_json(&self) -> String {
        // `to_value` cannot fail on the model: every map key is a string and every number a
        // finite f64 or an integer. Should that ever change, `null` is a loud, stable answer.
        let mut value = serde_json::to_value(self).unwrap_or_else(|e| {
            log::error!("scene model failed to serialise: {e}");
            Value::Null
        });
        self.drop_replaced_tessellations(&mut value);
        canonical_value(&value)
    }

    /// Removes `segments` and `rings` of the auto objects whose source did not give them.
    fn drop_replaced_tessellations(&self, value: &mut Value) {
        let Some(objects) = value.get_mut("objects").and_then(Value::as_array_mut) else {
            return;
        };
        for (i, (object, json)) in self.objects.iter().zip(objects).enumerate() {
            if self.choice_of(object) != ShadingChoice::Auto || self.tessellation_given.contains(&i)
            {
                continue;
            }
            for kind in ["sphere", "torus"] {
                if let Some(mesh) = json
                    .pointer_mut(&format!("/mesh/{kind}"))
                    .and_then(Value::as_object_mut)
                {
                    mesh.remove("segments");
                    mesh.remove("rings");
                }
            }
        }
    }

    /// base64url (no padding) of the first 12 bytes of the SHA-256 of [`Self::canonical_json`]:
    /// 16 characters, the same for every text of the same scene.
    pub fn content_id(&self) -> String {
        let digest = Sha256::digest(self.canonical_json().as_bytes());
        let kept = digest.get(..CONTENT_ID_BYTES).unwrap_or(digest.as_slice());
        URL_SAFE_NO_PAD.encode(kept)
    }
}

/// Any JSON value in canonical form: sorted keys, no whitespace, normalised numbers.
pub fn canonical_value(value: &Value) -> String {
    let mut out = String::new();
    write_value(value, &mut out);
    out
}

fn write_value(value: &Value, out: &mut String) {
    match value {
        Value::Null => out.push_str("null"),
        Value::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Value::Number(n) => out.push_str(&format_number(n)),
        Value::String(s) => out.push_str(&json_string(s)),
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_value(item, out);
            }
            out.push(']');
        }
        Value::Object(map) => {
            // serde_json's map is sorted already unless `preserve_order` is on; sort anyway.
            let mut entries: Vec<(&String, &Value)> = map.iter().collect();
            entries.sort_by(|a, b| a.0.cmp(b.0));
            out.push('{');
            for (i, (key, item)) in entries.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&json_string(key));
                out.push(':');
                write_value(item, out);
            }
            out.push('}');
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn values_are_written_canonically() {
        let v = json!({"b": [1.0, -0.0, 0.5], "a": {"z": null, "y": "q\"\n"}});
        assert_eq!(
            canonical_value(&v),
            r#"{"a":{"y":"q\"\n","z":null},"b":[1,0,0.5]}"#
        );
    }

    #[test]
    fn default_scene_has_a_stable_id() {
        let s = Scene::default();
        let id = s.content_id();
        assert_eq!(id.len(), 16);
        assert!(id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_'));
        assert_eq!(id, Scene::default().content_id());
    }
}
