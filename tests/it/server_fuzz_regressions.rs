//! Replays what fuzzing found (`fuzz/regressions/TARGET/`) and the fuzz seeds through the same
//! checks the fuzz targets run (`fuzz/harness.rs`), so a fixed crash stays fixed without
//! nightly or cargo-fuzz. Fuzzing itself is `scripts/fuzz`, not part of the test run.

#[path = "../../fuzz/harness.rs"]
mod harness;

use std::path::{Path, PathBuf};

fn inputs(dirs: &[&str]) -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    let mut stack: Vec<PathBuf> = dirs.iter().map(|d| root.join(d)).collect();
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if path.file_name().is_none_or(|n| n != ".gitkeep") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

fn replay(target: &str, seeds: &str, check: fn(&[u8])) {
    let files = inputs(&[&format!("fuzz/regressions/{target}"), seeds]);
    assert!(!files.is_empty(), "{target}: no inputs to replay");
    for file in &files {
        let data = std::fs::read(file).unwrap();
        let outcome = std::panic::catch_unwind(|| check(&data));
        assert!(outcome.is_ok(), "{target}: {} fails again", file.display());
    }
}

#[test]
fn scene_json_inputs_stay_fixed() {
    replay("scene_json", "tests/scenes", harness::scene_json);
}

#[test]
fn png_inputs_stay_fixed() {
    replay("png_decode", "tests/golden", harness::png_decode);
}

#[test]
fn gltf_inputs_stay_fixed() {
    replay(
        "gltf_import",
        "fuzz/seeds/gltf_import",
        harness::gltf_import,
    );
}

#[test]
fn wgsl_inputs_stay_fixed() {
    replay("wgsl_validate", "shaders", harness::wgsl_validate);
}

#[test]
fn worker_message_inputs_stay_fixed() {
    replay(
        "worker_message",
        "fuzz/seeds/worker_message",
        harness::worker_message,
    );
}
