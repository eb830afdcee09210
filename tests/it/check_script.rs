//! `scripts/check` runs the browser suite on its own, beside a build at idle priority, and then
//! the other test targets by name (`--lib`, `--test it`, `--doc`) rather than with one `cargo
//! test --workspace`: so a test target added to the workspace would run nowhere unless a line
//! names it. This test fails when one is named by no `cargo test` line of the script.

use serde_json::Value;
use std::collections::BTreeSet;
use std::process::Command;

/// A test target of the workspace as `cargo test` selects it: `lib PACKAGE`, `test NAME` or
/// `doc PACKAGE`.
fn workspace_targets() -> BTreeSet<String> {
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata's JSON");
    let mut targets = BTreeSet::new();
    for p in meta["packages"].as_array().unwrap() {
        let package = p["name"].as_str().unwrap();
        for t in p["targets"].as_array().unwrap() {
            let kinds: Vec<&str> = t["kind"]
                .as_array()
                .unwrap()
                .iter()
                .filter_map(Value::as_str)
                .collect();
            let lib = kinds.iter().any(|k| k.ends_with("lib"));
            if t["test"] == true {
                targets.insert(if lib {
                    format!("lib {package}")
                } else {
                    format!("{} {}", kinds.join(","), t["name"].as_str().unwrap())
                });
            }
            if lib && t["doctest"] == true {
                targets.insert(format!("doc {package}"));
            }
        }
    }
    targets
}

/// The targets of `targets` that no `cargo test --workspace` line of `script` runs (a line
/// with `--no-run` runs nothing).
fn unrun<'a>(script: &str, targets: &'a BTreeSet<String>) -> Vec<&'a str> {
    let mut run: Vec<String> = Vec::new();
    for line in script.lines().map(str::trim) {
        if line.starts_with('#') || !line.contains("cargo test --workspace") {
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.contains(&"--no-run") {
            continue;
        }
        for (i, w) in words.iter().enumerate() {
            match *w {
                "--lib" => run.push("lib ".into()),
                "--doc" => run.push("doc ".into()),
                "--test" => run.extend(words.get(i + 1).map(|n| format!("test {n}"))),
                _ => {}
            }
        }
    }
    targets
        .iter()
        .map(String::as_str)
        .filter(|t| {
            !run.iter().any(|r| {
                if r.ends_with(' ') {
                    t.starts_with(r.as_str())
                } else {
                    t == r
                }
            })
        })
        .collect()
}

#[test]
fn every_test_target_of_the_workspace_is_run_by_scripts_check() {
    let script = include_str!("../../scripts/check");
    let targets = workspace_targets();
    for t in ["lib shadelab", "test browser", "test it", "doc shadelab"] {
        assert!(targets.contains(t), "cargo metadata: no {t}: {targets:?}");
    }
    let missing = unrun(script, &targets);
    assert!(
        missing.is_empty(),
        "scripts/check runs no `cargo test` for {missing:?}"
    );
    // The controls: a new test target is caught, and so is the script without its doc tests.
    let mut more = targets.clone();
    more.insert("test new_suite".into());
    assert_eq!(unrun(script, &more), ["test new_suite"]);
    let without_doc: String = script
        .lines()
        .filter(|l| !l.contains("--doc"))
        .map(|l| format!("{l}\n"))
        .collect();
    let missing = unrun(&without_doc, &targets);
    assert!(
        !missing.is_empty() && missing.iter().all(|t| t.starts_with("doc ")),
        "{missing:?}"
    );
}
