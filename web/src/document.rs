//! What the page asks of a scene or a shader, as JSON it can read: loading a scene into its
//! canonical form (every default explicit, so the panels always find every field), and the
//! custom shader's naga diagnostics placed at editor offsets.
//!
//! Nothing here touches the GPU or the browser, so it is tested natively.

use serde::Serialize;
use shadelab::auto::{self, AutoChoice, AutoModel};
use shadelab::gpu::custom::{self, ShaderDiagnostic};
use shadelab::gpu::renderer::keys_of;
use shadelab::gpu::shader::{LightSet, ShaderKey};
use shadelab::scene::{self, CustomShader, Scene, SceneError, Shading, DEFAULT_MATERIAL};

/// A scene the page can use: the model to draw (with `"auto"` resolved), the canonical JSON
/// text of what was asked, its warnings, and auto's choice for each auto object.
#[derive(Debug)]
pub struct Loaded {
    pub scene: Scene,
    pub canonical: String,
    pub warnings: Vec<SceneError>,
    pub auto: Vec<AutoChoice>,
}

/// Parses and validates `json`; every error carries its JSON path.
pub fn load(json: &str) -> Result<Loaded, Vec<SceneError>> {
    let asked = scene::parse_scene(json).map_err(|e| e.0)?;
    let (scene, auto) = auto::resolve(&asked, AutoModel::builtin());
    Ok(Loaded {
        canonical: asked.canonical_json(),
        warnings: scene::warnings(&asked),
        scene,
        auto,
    })
}

/// A diagnostic where the editor needs it: besides naga's 1-based line and UTF-8 byte column,
/// `from`..`to` in UTF-16 code units from the start of the text (CodeMirror's positions).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct EditorDiagnostic {
    pub line: u32,
    pub column: u32,
    pub from: u32,
    pub to: u32,
    pub message: String,
}

/// The UTF-16 offset of 1-based `line` and UTF-8 byte `column` in `text`, clamped into the
/// line (a column inside a multi-byte character maps to that character's start).
pub fn utf16_offset(text: &str, line: u32, column: u32) -> u32 {
    let mut offset = 0u32;
    for (i, l) in text.split('\n').enumerate() {
        if i + 1 == line.max(1) as usize {
            let byte = (column.max(1) as usize - 1).min(l.len());
            let mut units = 0u32;
            for (at, ch) in l.char_indices() {
                if at >= byte || at + ch.len_utf8() > byte {
                    break;
                }
                units += ch.len_utf16() as u32;
            }
            return offset + units;
        }
        offset += l.encode_utf16().count() as u32 + 1;
    }
    text.encode_utf16().count() as u32
}

/// The end of the token starting at UTF-16 offset `from`: the identifier or number there, or
/// one character, never past the end of its line.
fn token_end(text: &str, from: u32) -> u32 {
    let mut units = 0u32;
    let mut end = None;
    for ch in text.chars() {
        let len = ch.len_utf16() as u32;
        if units >= from {
            let word = ch.is_alphanumeric() || ch == '_';
            match end {
                None if ch == '\n' => return from,
                None => end = Some((units + len, word)),
                Some((_, true)) if word => end = Some((units + len, true)),
                Some((e, _)) => return e,
            }
        }
        units += len;
    }
    end.map_or(from, |(e, _)| e)
}

/// Places naga's diagnostics in `user`'s text. One with no location (line 0) covers the start.
pub fn editor_diagnostics(user: &str, diagnostics: &[ShaderDiagnostic]) -> Vec<EditorDiagnostic> {
    diagnostics
        .iter()
        .map(|d| {
            let (from, to) = if d.line == 0 {
                (0, token_end(user, 0))
            } else {
                let from = utf16_offset(user, d.line, d.column);
                (from, token_end(user, from))
            };
            EditorDiagnostic {
                line: d.line,
                column: d.column,
                from,
                to,
                message: d.message.clone(),
            }
        })
        .collect()
}

/// Checks `wgsl` as the scene's custom shader, for every variant `scene` draws with (or the
/// scene-wide variant when it has no objects yet).
pub fn check_shader(wgsl: &str, scene: &Scene) -> Result<(), Vec<ShaderDiagnostic>> {
    let mut keys = keys_of(scene, false);
    if keys.is_empty() {
        keys.push(ShaderKey::new(
            LightSet::of(scene),
            scene,
            scene.render.shading.method().unwrap_or(Shading::Phong),
            &DEFAULT_MATERIAL,
        ));
    }
    keys.sort();
    keys.dedup();
    for key in keys {
        custom::validate(wgsl, key)?;
    }
    Ok(())
}

/// The shader a scene can be drawn with: its own custom WGSL when that validates; else the
/// last good custom source when that still validates for this scene; else the built-in one.
/// Returns the scene to draw and the custom source's diagnostics (empty when it was good).
pub fn with_good_shader(
    mut scene: Scene,
    last_good: Option<&CustomShader>,
) -> (Scene, Vec<ShaderDiagnostic>) {
    let Some(shader) = scene.shader.take() else {
        return (scene, Vec::new());
    };
    match check_shader(&shader.wgsl, &scene) {
        Ok(()) => {
            scene.shader = Some(shader);
            (scene, Vec::new())
        }
        Err(diagnostics) => {
            scene.shader = last_good
                .filter(|good| check_shader(&good.wgsl, &scene).is_ok())
                .cloned();
            (scene, diagnostics)
        }
    }
}

/// `{"ok": false, "errors": [{"path", "message"}]}` for a scene that did not load.
pub fn errors_json(errors: &[SceneError]) -> String {
    serde_json::json!({ "ok": false, "errors": errors }).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;
    use shadelab::gpu::shader::PHONG_WGSL;

    #[test]
    fn a_scene_loads_into_its_canonical_form_which_loads_back_the_same() {
        let loaded = load(r#"{"lights":[{"type":"point","position":[2,2,3]}],"objects":[{"mesh":{"sphere":{}}}]}"#).unwrap();
        assert!(
            loaded.canonical.contains("\"segments\":64"),
            "{}",
            loaded.canonical
        );
        let again = load(&loaded.canonical).unwrap();
        assert_eq!(again.scene, loaded.scene);
        assert_eq!(again.canonical, loaded.canonical);
    }

    #[test]
    fn auto_is_resolved_for_drawing_and_its_choice_reported_while_the_text_keeps_auto() {
        let loaded = load(
            r#"{"render": {"shading": "auto"}, "lights": [{"type": "point", "position": [2, 2, 3]}],
                "objects": [{"mesh": {"sphere": {}}}, {"mesh": {"cube": {}}, "shading": "flat"}]}"#,
        )
        .unwrap();
        assert!(!loaded.scene.uses_auto(), "the drawn scene is resolved");
        assert_eq!(loaded.auto.len(), 1);
        assert_eq!(loaded.auto[0].object, "objects[0]");
        assert!(loaded.canonical.contains(r#""shading":"auto""#));
        // Checking a shader against it does not meet an unresolved auto.
        assert!(check_shader(PHONG_WGSL, &loaded.scene).is_ok());
        let plain = load(r#"{"objects": [{"mesh": {"sphere": {}}}]}"#).unwrap();
        assert!(plain.auto.is_empty());
    }

    #[test]
    fn errors_name_their_json_path() {
        let errors =
            load(r#"{"lights":[{"type":"point","position":[0,0,0],"attenuation":{"linear":-1}}]}"#)
                .unwrap_err();
        assert!(
            errors
                .iter()
                .any(|e| e.path == "lights[0].attenuation.linear"),
            "{errors:?}"
        );
        assert!(errors_json(&errors).contains("lights[0].attenuation.linear"));
    }

    #[test]
    fn byte_columns_map_to_utf16_offsets() {
        // "é" is 2 UTF-8 bytes and 1 UTF-16 unit; "𝄞" is 4 bytes and 2 units.
        let text = "ab\né = 1;\n𝄞x y\n";
        assert_eq!(utf16_offset(text, 1, 1), 0);
        assert_eq!(utf16_offset(text, 2, 1), 3);
        // byte column 4 on line 2 is the space after "é " → "é" (1 unit) + " " → offset 3 + 2.
        assert_eq!(utf16_offset(text, 2, 4), 5);
        // line 3 starts at 3 + 9 = 12 ("é = 1;" is 6 units + newline… counted in UTF-16).
        let line3 = "ab\n".encode_utf16().count() + "é = 1;\n".encode_utf16().count();
        assert_eq!(utf16_offset(text, 3, 5), line3 as u32 + 2, "after 𝄞");
        assert_eq!(utf16_offset(text, 3, 7), line3 as u32 + 4, "y");
        // Past the end of a line clamps to its end; past the last line, the end of the text.
        assert_eq!(utf16_offset(text, 1, 99), 2);
        assert_eq!(
            utf16_offset(text, 99, 1),
            text.encode_utf16().count() as u32
        );
    }

    #[test]
    fn a_broken_shader_is_reported_at_its_line_and_the_last_good_one_is_kept() {
        let scene = load(r#"{"lights":[{"type":"point","position":[2,2,3]}],"objects":[{"mesh":{"sphere":{}}}]}"#)
            .unwrap()
            .scene;
        let good = CustomShader {
            wgsl: PHONG_WGSL.to_string(),
        };
        // Line 3 of a text with a non-ASCII comment before the error.
        let broken = format!("// ünïcode\n{}\nlet = ;\n", "// fine");
        let mut s = scene.clone();
        s.shader = Some(CustomShader {
            wgsl: broken.clone(),
        });
        let (drawn, diagnostics) = with_good_shader(s, Some(&good));
        assert_eq!(drawn.shader.as_ref(), Some(&good));
        assert!(!diagnostics.is_empty());
        let placed = editor_diagnostics(&broken, &diagnostics);
        assert_eq!(placed[0].line, 3, "{placed:?}");
        let line3_start = broken
            .lines()
            .take(2)
            .map(|l| l.encode_utf16().count() + 1)
            .sum::<usize>();
        assert!(placed[0].from as usize >= line3_start, "{placed:?}");

        let mut ok = scene;
        ok.shader = Some(good.clone());
        let (drawn, diagnostics) = with_good_shader(ok, None);
        assert!(diagnostics.is_empty(), "{diagnostics:?}");
        assert_eq!(drawn.shader, Some(good));
    }

    #[test]
    fn tokens_end_at_word_boundaries_and_line_ends() {
        let text = "let foo_1 = 2;\nx";
        assert_eq!(token_end(text, 4), 9);
        assert_eq!(token_end(text, 10), 11);
        assert_eq!(
            token_end(text, 14),
            14,
            "the newline itself is an empty range"
        );
    }
}
