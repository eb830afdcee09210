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

/// naga's "expected `;`, found …" points at the token after the gap: the diagnostic goes to
/// the end of the code before it (the end of the line lacking the `;` when the next token is on
/// a later line), where the `;` belongs.
fn missing_semicolon(
    user: &str,
    header_len: usize,
    message: &str,
    span: naga::Span,
) -> Option<ShaderDiagnostic> {
    let found = message.strip_prefix("expected `;`, found ")?;
    let next = span
        .to_range()?
        .start
        .checked_sub(header_len)?
        .min(user.len());
    // The last code before the next token: trailing spaces and `//` comments skipped (WGSL
    // has no strings, so `//` always starts a comment).
    let mut end = 0;
    let mut start = 0;
    for line in user[..next].split_inclusive('\n') {
        let code = line.split("//").next().unwrap_or("").trim_end();
        if !code.is_empty() {
            end = start + code.len();
        }
        start += line.len();
    }
    let (line, column) = locate(user, 0, end);
    let (next_line, _) = locate(user, 0, next);
    let message = if next_line == line {
        format!("expected `;` here, before {found}")
    } else {
        format!("expected `;` at the end of this line, found {found} on line {next_line}")
    };
    Some(ShaderDiagnostic {
        line,
        column,
        message,
    })
}

/// An error and its sources, `: `-joined: naga's whole validation message.
fn chain(e: &dyn std::error::Error) -> String {
    let mut message = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        message = format!("{message}: {s}");
        source = s.source();
    }
    message
}

/// naga's validation message (the error and its sources, `: `-joined) with the handles it
/// prints (`[106]`, the index of an expression or a type in the module's arenas) spelled out:
/// a type as WGSL writes it, an expression as its source text and its type, a named item
/// (naga quotes the name after the handle) as that name. The kind of a handle is what naga
/// calls it: a span label (`naga::ir::Expression [106]`), the word `type` before it, `Argument`
/// for an argument's index; any other handle inside a function is one of its expressions.
fn readable(
    e: &naga::WithSpan<naga::valid::ValidationError>,
    module: &naga::Module,
    source: &str,
) -> String {
    use naga::common::wgsl::TypeContext;
    use naga::valid::ValidationError;
    let message = chain(e.as_inner());
    let function = match e.as_inner() {
        ValidationError::Function { handle, .. } => Some(&module.functions[*handle]),
        ValidationError::EntryPoint { name, stage, .. } => module
            .entry_points
            .iter()
            .find(|ep| ep.name == *name && ep.stage == *stage)
            .map(|ep| &ep.function),
        _ => None,
    };
    // The kinds naga's labels give a handle ("naga::ir::Expression [106]"); the numbers of
    // different arenas overlap, so a handle can have several.
    let labelled = |index: usize, kind: &str| {
        let handle = format!("[{index}]");
        e.spans().any(|(_, label)| {
            label
                .rsplit_once(' ')
                .is_some_and(|(path, h)| h == handle && path.rsplit("::").next() == Some(kind))
        })
    };
    let is_labelled = |index: usize| {
        let handle = format!(" [{index}]");
        e.spans().any(|(_, label)| label.ends_with(&handle))
    };
    let ctx = module.to_ctx();
    let type_of = |index: usize| {
        module
            .types
            .iter()
            .nth(index)
            .map(|(h, _)| ctx.type_to_string(h))
    };
    let function_name = |index: usize| {
        let (_, f) = module.functions.iter().nth(index)?;
        Some(format!("`{}`", f.name.as_deref()?))
    };
    let mut typifier = naga::front::Typifier::new();
    let mut expression = |index: usize| {
        let f = function?;
        let (h, _) = f.expressions.iter().nth(index)?;
        let resolve =
            naga::proc::ResolveContext::with_locals(module, &f.local_variables, &f.arguments);
        let ty = typifier
            .grow(h, &f.expressions, &resolve)
            .ok()
            .map(|()| ctx.type_resolution_to_string(&typifier[h]));
        // A `let`'s name, a variable's or an argument's, else the source text.
        let name = f.named_expressions.get(&h).map(String::as_str);
        let name = name.or(match f.expressions[h] {
            naga::Expression::LocalVariable(v) => f.local_variables[v].name.as_deref(),
            naga::Expression::GlobalVariable(v) => module.global_variables[v].name.as_deref(),
            naga::Expression::FunctionArgument(i) => f.arguments.get(i as usize)?.name.as_deref(),
            _ => None,
        });
        let text = name.map(str::to_string).or_else(|| {
            let span = f.expressions.get_span(h).to_range()?;
            Some(
                source
                    .get(span)?
                    .split_whitespace()
                    .collect::<Vec<_>>()
                    .join(" "),
            )
        });
        Some(match (text, ty) {
            (Some(t), Some(ty)) => format!("`{t}` of type {ty}"),
            (Some(t), None) => format!("`{t}`"),
            (None, Some(ty)) => format!("of type {ty}"),
            (None, None) => return None,
        })
    };
    let mut out = String::with_capacity(message.len());
    let mut rest = message.as_str();
    while let Some(open) = rest.find('[') {
        let (before, from) = rest.split_at(open);
        out.push_str(before);
        let digits = from[1..]
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(from.len() - 1);
        let index = from[1..1 + digits].parse::<usize>().ok();
        let closed = from[1 + digits..].starts_with(']');
        let (Some(index), true, true) =
            (index, closed, out.ends_with(' ') || out.ends_with("Some("))
        else {
            out.push('[');
            rest = &from[1..];
            continue;
        };
        rest = &from[2 + digits..];
        // `Some([12])`: an optional handle, named the same.
        let optional = out.ends_with("Some(") && rest.starts_with(')');
        if optional {
            out.truncate(out.len() - "Some(".len());
            rest = &rest[1..];
        }
        let word = out
            .split_whitespace()
            .next_back()
            .unwrap_or("")
            .to_ascii_lowercase();
        let called = out.trim_end().to_ascii_lowercase().ends_with("call to");
        let named = if rest.starts_with(" '") {
            // "Function [3] 'power'": the name follows.
            out.truncate(out.trim_end().len());
            Some(String::new())
        } else if called {
            // "Call to [2] is invalid": a handle into the module's functions, not one of this
            // function's expressions (naga's `CallError`).
            function_name(index)
        } else if word == "argument" {
            Some(index.to_string())
        } else if word == "type" {
            type_of(index)
        } else if labelled(index, "Expression") || !is_labelled(index) {
            expression(index)
        } else if labelled(index, "Type") {
            type_of(index)
        } else {
            None
        };
        // Some messages follow an expression with its type in Rust's notation,
        // "[3] (of type Vector { size: Tri, … })": the name said it in WGSL's.
        if named.as_deref().is_some_and(|n| n.contains(" of type ")) {
            if let Some(after) = rest.strip_prefix(" (of type ") {
                let mut depth = 1;
                let close = after.find(|c| {
                    depth += match c {
                        '(' => 1,
                        ')' => -1,
                        _ => 0,
                    };
                    depth == 0
                });
                if let Some(close) = close {
                    rest = &after[close + 1..];
                }
            }
        }
        match named {
            Some(n) => out.push_str(&n),
            None if optional => out.push_str(&format!("Some([{index}])")),
            None => out.push_str(&format!("[{index}]")),
        }
    }
    out.push_str(rest);
    out
}

/// Whether `text` holds a naga arena handle, `[` digits `]` (as in "value [106]"): what
/// [`validate`]'s messages never show (they name the expression or type instead). Written
/// apart from the rewriter, so the tests that check its messages (here and in the browser
/// suite) do not judge it by its own matching.
pub fn holds_handle(text: &str) -> bool {
    text.split('[').skip(1).any(|s| {
        let digits = s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len());
        digits > 0 && s[digits..].starts_with(']')
    })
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
                if let Some(d) = missing_semicolon(user, header.len(), e.message(), span) {
                    return d;
                }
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
        // The narrowest of naga's spans: the expression at fault rather than its function.
        let span = e
            .spans()
            .filter_map(|(s, _)| s.to_range().map(|r| (r.len(), *s)))
            .min_by_key(|&(len, _)| len)
            .map(|(_, s)| s);
        let message = readable(&e, &module, &source);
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
        // A type error inside `power` (naga 30's front end refuses it already: its message names
        // the argument and the types).
        let broken = PHONG_WGSL.replace("pow(base, a), 1.0", "pow(base, vec3<f32>(a)).x, 1.0");
        assert_ne!(broken, PHONG_WGSL, "the line to break is in the shader");
        let line = PHONG_WGSL
            .lines()
            .position(|l| l.contains("pow(base, a), 1.0"));
        let line = line.unwrap() as u32 + 1;
        let errs = validate(&broken, key()).unwrap_err();
        assert!(
            errs.iter().any(|e| e.line == line),
            "expected line {line}: {errs:?}"
        );
    }

    /// `PHONG_WGSL` with `from` replaced by `to`, and the 1-based line `from` was on.
    fn broken(from: &str, to: &str) -> (String, u32) {
        let line = PHONG_WGSL.lines().position(|l| l.contains(from));
        let line = line.expect("the text to break is in the shader") as u32 + 1;
        (PHONG_WGSL.replacen(from, to, 1), line)
    }

    /// naga's own message for `user`: the unrewritten chain `validate` starts from.
    fn raw_validation_message(user: &str) -> String {
        let module = naga::front::wgsl::parse_str(&format!("{}{user}", key().header())).unwrap();
        let e = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_err();
        chain(e.as_inner())
    }

    #[test]
    fn validation_errors_name_expressions_and_types_instead_of_handles() {
        // (the edit, and what the message must then say)
        let cases = [
            (
                // A `return` of the wrong type: both handles are named.
                (
                    "return 1.0 / max(denominator, MIN_ATTENUATION_DENOMINATOR);",
                    "return vec2<f32>(denominator);",
                ),
                "return vec2<f32>(denominator);",
                &[
                    "'attenuation_factor'",
                    "`vec2<f32>(denominator)` of type vec2<f32>",
                    "declared return type f32",
                ][..],
            ),
            (
                // A binary operator on mismatched vectors.
                (
                    "let to_light = light.position.xyz - p;",
                    "let to_light = vec3<f32>(1.0) + vec2<f32>(1.0);",
                ),
                "let to_light = vec3<f32>(1.0) + vec2<f32>(1.0);",
                &[
                    "Add can't work with `vec3<f32>(1.0)` of type vec3<f32> and `vec2<f32>(1.0)` of type vec2<f32>",
                ][..],
            ),
            (
                // An `if` on a float: the `let` is named.
                // It is placed at the `let`'s value, naga's span of it.
                ("if m <= 1e-9 {", "if m {"),
                "let m = 2.0 * sqrt(",
                &["The `if` condition `m` of type f32 is not a boolean scalar"][..],
            ),
            (
                // A store of the wrong type: the value and the variable (placed at the
                // argument `v`, naga's span of it).
                ("let len_sq = dot(v, v);", "var q = 1.0;\n    q = v;\n    let len_sq = dot(v, v);"),
                "fn safe_normalize(v: vec3<f32>",
                &["The type of `v` of type vec3<f32> doesn't match the type stored in `q` of type ptr<function, f32>"][..],
            ),
            (
                // A call with an argument of the wrong type (issue 24, item 4): the call is
                // named as the function called, not as whichever expression of the caller has
                // the function's index.
                ("    return encode(color);", "    return encode(color.xy);"),
                "    return encode(color.xy);",
                &["Call to `encode` is invalid", "`color.xy` of type vec2<f32>", "type vec3<f32>"][..],
            ),
        ];
        for ((from, to), at, expected) in cases {
            let (user, _) = broken(from, to);
            let line = user.lines().position(|l| l.contains(at)).unwrap() as u32 + 1;
            let raw = raw_validation_message(&user);
            // The control: naga itself names them by handle; the rewriting removes those.
            assert!(holds_handle(&raw), "naga's message has a handle: {raw}");
            let errs = validate(&user, key()).unwrap_err();
            assert_eq!(errs.len(), 1, "{errs:?}");
            let e = &errs[0];
            assert!(
                !holds_handle(&e.message),
                "no handle left: {e:?}\nnaga: {raw}"
            );
            for want in expected {
                assert!(e.message.contains(want), "{want:?} in {e:?}\nnaga: {raw}");
            }
            assert_eq!(e.line, line, "at {at:?}: {e:?}");
        }
    }

    #[test]
    fn a_missing_semicolon_is_placed_at_the_end_of_its_line() {
        let line_text = "    let len_sq = dot(v, v);";
        let (user, line) = broken(line_text, "    let len_sq = dot(v, v)  // no semicolon");
        // naga points at the next token, on the next line.
        let module = naga::front::wgsl::parse_str(&format!("{}{user}", key().header()));
        let naga_err = module.unwrap_err();
        assert!(
            naga_err.message().starts_with("expected `;`"),
            "{}",
            naga_err.message()
        );
        let errs = validate(&user, key()).unwrap_err();
        assert_eq!(errs.len(), 1, "{errs:?}");
        let e = &errs[0];
        assert_eq!(e.line, line, "{e:?}");
        assert_eq!(
            e.column as usize,
            "    let len_sq = dot(v, v)".len() + 1,
            "{e:?}"
        );
        assert!(
            e.message.contains("expected `;` at the end of this line"),
            "{e:?}"
        );
        // On one line, it goes just after the code before the next token.
        let (user, line) = broken(line_text, "    let len_sq = dot(v, v) let w = 1;");
        let e = &validate(&user, key()).unwrap_err()[0];
        assert_eq!(
            (e.line, e.column as usize),
            (line, "    let len_sq = dot(v, v)".len() + 1),
            "{e:?}"
        );
        // Other parse errors stay where naga puts them.
        let (user, line) = broken(line_text, "    let len_sq = dot(v, v) +;");
        let e = &validate(&user, key()).unwrap_err()[0];
        assert_eq!(e.line, line, "{e:?}");
        assert!(
            e.column as usize > "    let len_sq = dot(v, v)".len(),
            "{e:?}"
        );
        assert!(!e.message.contains("end of this line"), "{e:?}");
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
