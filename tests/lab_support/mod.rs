//! A real lab output directory for the playground's tests: `shadelab lab --suite quick --only
//! sphere --out DIR`, run once per test binary (or, with `SHADELAB_LAB_OUT=DIR`, a directory an
//! earlier `shadelab lab` run wrote — the tests check that it parses as one).
#![allow(dead_code)]

use shadelab::lab::results::LabResults;
use std::path::{Path, PathBuf};

// The chart pixel checks, and the names they take from the module that holds them.
pub mod chart_pixels;
use shadelab::lab::chart::{method_colour, Chart, Marker, BACKGROUND, MARKER_RADIUS};
use shadelab::lab::results::method_name;
use shadelab::scene::Shading;
use std::process::Command;
use std::sync::OnceLock;

/// The scenes of the quick suite the tests run (`--only`).
pub const ONLY: &str = "sphere";

fn run(name: &str) -> Result<PathBuf, String> {
    if let Some(dir) = std::env::var_os("SHADELAB_LAB_OUT") {
        return Ok(PathBuf::from(dir));
    }
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("lab-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args(["lab", "--suite", "quick", "--only", ONLY, "--out"])
        .arg(&dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .map_err(|e| format!("could not run `shadelab lab`: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "`shadelab lab --suite quick --only {ONLY}` failed ({}):\n{}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    Ok(dir)
}

/// The lab output directory (made once; `name` keeps test binaries apart).
pub fn lab_output(name: &str) -> Result<&'static Path, String> {
    static DIR: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    DIR.get_or_init(|| run(name))
        .as_ref()
        .map(PathBuf::as_path)
        .map_err(Clone::clone)
}

/// `DIR/results.json`, parsed.
pub fn results(dir: &Path) -> LabResults {
    let text = std::fs::read_to_string(dir.join("results.json"))
        .unwrap_or_else(|e| panic!("{}/results.json: {e}", dir.display()));
    serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{}/results.json is not LabResults: {e}", dir.display()))
}
