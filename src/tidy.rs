//! The layers of ARCHITECTURE.md, kept honest: every `crate::` path in `src/` points down the
//! declared order, never up or sideways. A test, not a library module.

use std::collections::BTreeSet;
use std::path::Path;

/// The layers, lowest first; a module may use only modules of lower layers (the same layer's
/// modules are peers and do not use each other). ARCHITECTURE.md states the same order.
pub const LAYERS: &[&[&str]] = &[
    &["color", "image_header", "timing"],
    &["ramp", "scene"],
    &["texture", "fixtures"],
    &["mesh"],
    &["auto"],
    &["gpu", "reference"],
    &["metrics"],
    &["lab"],
    &["accuracy", "server"],
    &["bench"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The top-level modules `text` (one file of `src/`, with line numbers from 1) names through
/// `crate::`, with their lines: `crate::gpu::…`, and each of `crate::{gpu::…, scene}`.
fn crate_paths(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        // Comments name modules freely (a doc link may point anywhere).
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(at) = rest.find("crate::") {
            let after = &rest[at + "crate::".len()..];
            if let Some(group) = after.strip_prefix('{') {
                let inner = group.split('}').next().unwrap_or("");
                for item in inner.split(',') {
                    let name: String = item
                        .trim()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !name.is_empty() {
                        out.push((i + 1, name));
                    }
                }
            } else {
                let name: String = after
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    out.push((i + 1, name));
                }
            }
            rest = after;
        }
    }
    out
}

/// Every use in `file` (a path under `src/`, e.g. `scene/source.rs`) of a module that is not
/// below its own, as `file:line: from → to (why)`.
pub fn violations(file: &str, text: &str) -> Vec<String> {
    let from = file
        .split('/')
        .next()
        .unwrap_or(file)
        .trim_end_matches(".rs");
    let Some(from_layer) = layer_of(from) else {
        return vec![format!(
            "{file}: module `{from}` has no layer in tidy::LAYERS"
        )];
    };
    let mut out = Vec::new();
    for (line, to) in crate_paths(text) {
        if to == from || to == "self" || to == "super" {
            continue;
        }
        match layer_of(&to) {
            None => out.push(format!(
                "{file}:{line}: {from} → {to} (`{to}` has no layer)"
            )),
            Some(l) if l == from_layer => {
                out.push(format!("{file}:{line}: {from} → {to} (peers in one layer)"))
            }
            Some(l) if l > from_layer => out.push(format!(
                "{file}:{line}: {from} → {to} (points up the layers)"
            )),
            Some(_) => {}
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_crate_path_in_src_points_down_the_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut problems = Vec::new();
    let mut modules = BTreeSet::new();
    for path in &files {
        let rel = path
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        // The crate roots declare the modules; the CLI (main.rs) uses the library by name.
        if rel == "lib.rs" || rel == "main.rs" || rel == "tidy.rs" {
            continue;
        }
        modules.insert(
            rel.split('/')
                .next()
                .unwrap()
                .trim_end_matches(".rs")
                .to_string(),
        );
        problems.extend(violations(&rel, &std::fs::read_to_string(path).unwrap()));
    }
    assert!(
        problems.is_empty(),
        "imports against ARCHITECTURE.md's layers:\n{}",
        problems.join("\n")
    );
    // Every module of lib.rs has its layer, and every layer's module exists.
    let declared: BTreeSet<String> = LAYERS
        .iter()
        .flat_map(|l| l.iter().map(|m| m.to_string()))
        .collect();
    assert_eq!(modules, declared, "src/'s modules against tidy::LAYERS");
}

#[test]
fn the_layer_check_catches_an_upward_a_sideways_and_an_unplaced_import() {
    // The control: each of these must be caught, and the downward ones must not.
    let up = violations("scene/x.rs", "use crate::gpu::Prepared;\n");
    assert_eq!(up, ["scene/x.rs:1: scene → gpu (points up the layers)"]);
    let grouped = violations(
        "mesh/y.rs",
        "use crate::{scene::Scene, lab::run};\n// crate::server in a comment\n",
    );
    assert_eq!(grouped, ["mesh/y.rs:1: mesh → lab (points up the layers)"]);
    let peer = violations("gpu/z.rs", "let s = crate::reference::render(&scene);");
    assert_eq!(peer, ["gpu/z.rs:1: gpu → reference (peers in one layer)"]);
    let unplaced = violations("lab/w.rs", "use crate::nowhere::Thing;");
    assert_eq!(
        unplaced,
        ["lab/w.rs:1: lab → nowhere (`nowhere` has no layer)"]
    );
    assert!(violations(
        "server/v.rs",
        "use crate::{gpu, scene::Scene};\nuse crate::lab::run;"
    )
    .is_empty());
    assert_eq!(violations("newmod.rs", "").len(), 1);
}
