//! The dev profile builds what runs only at build time unoptimised (Cargo.toml,
//! `[profile.dev.package]`): `package."*" = 3` outranks `build-override`, so a proc-macro crate
//! not named there is built at opt-level 3, which cost a clean build minutes (issue 25, item 7).

use serde_json::Value;
use std::collections::BTreeSet;
use std::process::Command;

/// The host's target triple, as rustc names it.
fn host() -> String {
    let out = Command::new("rustc")
        .arg("-vV")
        .output()
        .expect("rustc -vV runs");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_string))
        .expect("rustc -vV names its host")
}

/// The proc-macro crates in the workspace's dependency graph for what is built here (the host
/// and wasm32, every feature): the packages of other platforms are never downloaded by a
/// build on this one, and `cargo metadata` would have to fetch them to list their targets.
fn proc_macro_crates() -> BTreeSet<String> {
    let out = Command::new(env!("CARGO"))
        .args(["metadata", "--format-version", "1", "--all-features"])
        .args(["--filter-platform", &host()])
        .args(["--filter-platform", "wasm32-unknown-unknown"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata's JSON");
    meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| {
            p["targets"].as_array().unwrap().iter().any(|t| {
                t["kind"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .any(|k| k == "proc-macro")
            })
        })
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect()
}

/// The crates of `manifest` that are not built at opt-level 0 in the dev profile: each must
/// have its own `NAME = { opt-level = 0 }` line under `[profile.dev.package]`.
fn unoptimised_missing<'a>(manifest: &str, crates: &'a BTreeSet<String>) -> Vec<&'a str> {
    let section = manifest
        .split("\n[profile.dev.package]\n")
        .nth(1)
        .map(|rest| rest.split("\n[").next().unwrap_or(rest))
        .unwrap_or("");
    let listed: BTreeSet<&str> = section
        .lines()
        .filter_map(|line| {
            let (name, value) = line.split_once('=')?;
            (value.trim() == "{ opt-level = 0 }").then_some(name.trim())
        })
        .collect();
    crates
        .iter()
        .map(String::as_str)
        .filter(|c| !listed.contains(c))
        .collect()
}

#[test]
fn every_proc_macro_and_its_parser_is_built_unoptimised_in_the_dev_profile() {
    let manifest = include_str!("../../Cargo.toml");
    let mut crates = proc_macro_crates();
    assert!(
        crates.len() >= 10 && crates.contains("serde_derive"),
        "cargo metadata found too few proc macros: {crates:?}"
    );
    for parser in ["proc-macro2", "quote", "syn"] {
        crates.insert(parser.to_string());
    }
    let missing = unoptimised_missing(manifest, &crates);
    assert!(
        missing.is_empty(),
        "not built at opt-level 0 in the dev profile (add each to [profile.dev.package] in \
         Cargo.toml): {missing:?}"
    );
    // The control: the same manifest without its `syn` line is caught.
    let without: String = manifest
        .lines()
        .filter(|l| !l.starts_with("syn = "))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(unoptimised_missing(&without, &crates), ["syn"]);
}
