//! The layers of ARCHITECTURE.md, kept honest: every `crate::` path in `src/` points down the
//! declared order, never up or sideways; and no two sibling modules use each other, however
//! indirectly. A test, not a library module.

use std::collections::{BTreeMap, BTreeSet};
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

/// Sibling cycles not yet cut, each sorted. The test fails on any other, and on one of these
/// once it is gone (so that the list only shrinks). None is left: the last, the server's router
/// file holding the state and helpers its route files used, was cut by resource (issue 25,
/// item 3).
const KNOWN_CYCLES: &[&[&str]] = &[];

/// A file's module path: `scene/parse.rs` → `scene::parse`, `mesh/gltf/mod.rs` → `mesh::gltf`.
fn module_of(rel: &str) -> String {
    let stem = rel.trim_end_matches(".rs");
    let stem = stem.strip_suffix("/mod").unwrap_or(stem);
    stem.replace('/', "::")
}

fn parent(module: &str) -> &str {
    module.rsplit_once("::").map_or("", |(p, _)| p)
}

/// The modules of `modules` each module uses that share its parent: through `super::x` and
/// `crate::a::x` paths (a module's use of its own parent or children is not a sibling's).
fn sibling_edges(files: &BTreeMap<String, String>) -> BTreeMap<String, BTreeSet<String>> {
    let modules: BTreeSet<&str> = files.keys().map(String::as_str).collect();
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (module, text) in files {
        let up = parent(module);
        for line in text.lines() {
            let code = line.split("//").next().unwrap_or("");
            let mut targets = Vec::new();
            for (prefix, base) in [("super::", up.to_string()), ("crate::", String::new())] {
                let mut rest = code;
                while let Some(at) = rest.find(prefix) {
                    let after = &rest[at + prefix.len()..];
                    // Not `crate::` inside a longer word (e.g. `my_crate::`).
                    let boundary = rest[..at]
                        .chars()
                        .last()
                        .is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
                    let path: String = after
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                        .collect();
                    if boundary {
                        // The longest prefix of the path that names a module.
                        let mut best = None;
                        let mut acc = base.clone();
                        for part in path.split("::").filter(|p| !p.is_empty()) {
                            acc = if acc.is_empty() {
                                part.to_string()
                            } else {
                                format!("{acc}::{part}")
                            };
                            if modules.contains(acc.as_str()) {
                                best = Some(acc.clone());
                            } else {
                                break;
                            }
                        }
                        targets.extend(best);
                    }
                    rest = after;
                }
            }
            for t in targets {
                if t != *module && parent(&t) == up && !up.is_empty() {
                    edges.entry(module.clone()).or_default().insert(t);
                }
            }
        }
    }
    edges
}

/// The strongly connected sets of more than one module (Tarjan's), each sorted.
fn cycles(edges: &BTreeMap<String, BTreeSet<String>>) -> BTreeSet<Vec<String>> {
    struct State<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: BTreeSet<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on.insert(v);
        if let Some(next) = s.edges.get(v) {
            for w in next {
                if !s.index.contains_key(w.as_str()) {
                    visit(s, w);
                    let lw = s.low[w.as_str()];
                    let lv = s.low.get_mut(v).unwrap();
                    *lv = (*lv).min(lw);
                } else if s.on.contains(w.as_str()) {
                    let iw = s.index[w.as_str()];
                    let lv = s.low.get_mut(v).unwrap();
                    *lv = (*lv).min(iw);
                }
            }
        }
        if s.low[v] == s.index[v] {
            let mut set = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                set.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if set.len() > 1 {
                set.sort();
                s.out.insert(set);
            }
        }
    }
    let mut s = State {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: BTreeSet::new(),
    };
    for v in edges.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

#[test]
fn no_two_sibling_modules_use_each_other() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    let files: BTreeMap<String, String> = paths
        .iter()
        .map(|p| {
            let rel = p
                .strip_prefix(&src)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            (module_of(&rel), std::fs::read_to_string(p).unwrap())
        })
        .filter(|(m, _)| m != "lib" && m != "main" && m != "tidy")
        .collect();
    let found = cycles(&sibling_edges(&files));
    let known: BTreeSet<Vec<String>> = KNOWN_CYCLES
        .iter()
        .map(|c| c.iter().map(|m| m.to_string()).collect())
        .collect();
    assert_eq!(
        found, known,
        "sibling cycles (each a set of modules that use each other)"
    );
    // The control: a made-up pair that use each other is one cycle; a chain is none.
    let made_up = |a: &str, b: &str| -> BTreeMap<String, String> {
        [
            ("x::a".to_string(), a.to_string()),
            ("x::b".to_string(), b.to_string()),
            ("x".to_string(), String::new()),
        ]
        .into()
    };
    let pair = cycles(&sibling_edges(&made_up(
        "use super::b::Thing;",
        "fn f() { crate::x::a::g() }",
    )));
    assert_eq!(pair, [vec!["x::a".to_string(), "x::b".to_string()]].into());
    assert!(cycles(&sibling_edges(&made_up(
        "use super::b::Thing;",
        "use super::Parent;"
    )))
    .is_empty());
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
