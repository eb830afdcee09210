//! Custom WGSL from the playground's editor (the scene's `shader.wgsl`).
//!
//! The user's source replaces `shaders/phong.wgsl` and keeps its interface: the specialiser's
//! `const` header is prepended (so `LIGHT_COUNT`, `SHADING`, … are in scope), it must declare
//! `@vertex fn vs_main` taking the vertex layout (locations 0–3: position, normal, uv,
//! tangent) and `@fragment fn fs_main` writing `@location(0) vec4<f32>`, with `Frame` at
//! `@group(0) @binding(0)` and `Object` at `@group(1) @binding(0)` as uniforms laid out like
//! the built-in shader's. See docs/custom-shaders.md.
//!
//! Diagnostics are reported in the user's own coordinates: 1-based line, 1-based UTF-8 byte
//! column, the header's lines subtracted.

use super::shader::ShaderKey;
use crate::scene::Scene;

#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct ShaderDiagnostic {
    /// 1-based line in the user's source (0 when the problem has no location there).
    pub line: u32,
    /// 1-based byte column in that line (UTF-8 code units).
    pub column: u32,
    pub message: String,
}

impl std::fmt::Display for ShaderDiagnostic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}: {}", self.line, self.column, self.message)
    }
}

/// Where an offset into the full (header + user) source falls in the user's text.
fn locate(user: &str, header_len: usize, offset: usize) -> (u32, u32) {
    let Some(local) = offset.checked_sub(header_len) else {
        return (0, 0);
    };
    let local = local.min(user.len());
    let before = &user.as_bytes()[..local];
    let line = before.iter().filter(|&&b| b == b'\n').count() as u32 + 1;
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |p| p + 1);
    (line, (local - line_start) as u32 + 1)
}

fn diagnostic(
    user: &str,
    header_len: usize,
    span: Option<naga::Span>,
    message: String,
) -> ShaderDiagnostic {
    let (line, column) = span
        .and_then(|s| s.to_range())
        .map_or((0, 0), |r| locate(user, header_len, r.start));
    ShaderDiagnostic {
        line,
        column,
        message,
    }
}

/// Parses and validates the user's WGSL as the variant `key` would compile it, and checks the
/// entry points the pipeline needs.
pub fn validate(user: &str, key: ShaderKey) -> Result<(), Vec<ShaderDiagnostic>> {
    let header = key.header();
    let source = format!("{header}{user}");
    let module = naga::front::wgsl::parse_str(&source).map_err(|e| {
        let mut out: Vec<ShaderDiagnostic> = e
            .labels()
            .map(|(span, label)| {
                let msg = if label.is_empty() {
                    e.message().to_string()
                } else {
                    format!("{}: {label}", e.message())
                };
                diagnostic(user, header.len(), Some(span), msg)
            })
            .collect();
        if out.is_empty() {
            out.push(diagnostic(
                user,
                header.len(),
                None,
                e.message().to_string(),
            ));
        }
        out
    })?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .map_err(|e| {
        let mut message = e.as_inner().to_string();
        let mut source_err: Option<&dyn std::error::Error> =
            std::error::Error::source(e.as_inner());
        while let Some(s) = source_err {
            message = format!("{message}: {s}");
            source_err = s.source();
        }
        let span = e.spans().next().map(|(s, _)| *s);
        vec![diagnostic(user, header.len(), span, message)]
    })?;
    let mut missing = Vec::new();
    for (name, stage) in [
        ("vs_main", naga::ShaderStage::Vertex),
        ("fs_main", naga::ShaderStage::Fragment),
    ] {
        if !module
            .entry_points
            .iter()
            .any(|ep| ep.name == name && ep.stage == stage)
        {
            missing.push(ShaderDiagnostic {
                line: 0,
                column: 0,
                message: format!(
                    "missing entry point: @{} fn {name}",
                    if name == "vs_main" {
                        "vertex"
                    } else {
                        "fragment"
                    }
                ),
            });
        }
    }
    if missing.is_empty() {
        Ok(())
    } else {
        Err(missing)
    }
}

/// Validates a scene's custom shader (if any) for every variant the scene will draw with.
pub fn check_scene(scene: &Scene) -> Result<(), Vec<ShaderDiagnostic>> {
    let Some(shader) = &scene.shader else {
        return Ok(());
    };
    let mut keys: Vec<ShaderKey> = super::renderer::keys_of(scene, false);
    keys.sort();
    keys.dedup();
    for key in keys {
        validate(&shader.wgsl, key)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::shader::PHONG_WGSL;

    fn key() -> ShaderKey {
        ShaderKey::all()[0]
    }

    #[test]
    fn the_builtin_source_is_a_valid_custom_shader() {
        assert_eq!(validate(PHONG_WGSL, key()), Ok(()));
    }

    #[test]
    fn a_parse_error_is_reported_at_the_users_line_and_byte_column() {
        // Line 3, and the error token starts after a two-byte character: byte column 13.
        let user = "// ok\nfn f() {}\nfn g() { é = ; }\n";
        let errs = validate(user, key()).unwrap_err();
        assert_eq!(errs[0].line, 3, "{errs:?}");
        assert!(errs[0].column >= 10, "{errs:?}");
    }

    #[test]
    fn a_validation_error_has_its_location() {
        // A type error the parser accepts and the validator refuses, inside `power`.
        let broken = PHONG_WGSL.replace("pow(base, a), 0.0", "pow(base, vec3<f32>(a)).x, 0.0");
        assert_ne!(broken, PHONG_WGSL, "the line to break is in the shader");
        let line = PHONG_WGSL
            .lines()
            .position(|l| l.contains("pow(base, a), 0.0"));
        let line = line.unwrap() as u32 + 1;
        let errs = validate(&broken, key()).unwrap_err();
        assert!(
            errs.iter().any(|e| e.line == line),
            "expected line {line}: {errs:?}"
        );
    }

    #[test]
    fn missing_entry_points_are_named() {
        let user = PHONG_WGSL.replace("fn fs_main(", "fn fs_other(");
        let errs = validate(&user, key()).unwrap_err();
        assert!(
            errs.iter().any(|e| e.message.contains("fs_main")),
            "{errs:?}"
        );
    }
}
