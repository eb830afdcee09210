//! A real lab output directory for the playground's tests: `shadelab lab --suite quick --only
//! sphere --out DIR`, run once for both test binaries while it is current (or, with
//! `SHADELAB_LAB_OUT=DIR`, a directory an earlier `shadelab lab` run wrote — the tests check
//! that it parses as one).
#![allow(dead_code)]

use shadelab::lab::results::{LabResults, TIMING_BOUND};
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

/// The newest modification time of `path` and, for a folder, of everything below it.
fn newest(path: &Path) -> std::time::SystemTime {
    let own = std::fs::metadata(path)
        .and_then(|m| m.modified())
        .unwrap_or(std::time::SystemTime::UNIX_EPOCH);
    std::fs::read_dir(path)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| newest(&e.path()))
        .fold(own, std::cmp::max)
}

/// Whether `stamp` is newer than the binary and everything `shadelab lab --suite quick` reads at
/// run time (the suite files and the scenes they name, under `lab/`).
fn current(stamp: &Path) -> bool {
    let Ok(made) = std::fs::metadata(stamp).and_then(|m| m.modified()) else {
        return false;
    };
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR"));
    [
        Path::new(env!("CARGO_BIN_EXE_shadelab")).to_path_buf(),
        checkout.join("lab/suites"),
        checkout.join("lab/scenes"),
    ]
    .iter()
    .all(|input| newest(input) < made)
}

/// `shadelab lab --suite quick --only sphere`, run once for both test crates (the browser suite
/// runs first, tests/it after it: ~35-50 s a run on two cores): a later test binary serves the
/// output an earlier one made, when it was accepted and is newer than the binary and the lab's
/// inputs. A run writes a folder of its own and then takes the shared name, so two test
/// binaries at once never read a half-written one.
fn run() -> Result<PathBuf, String> {
    if let Some(dir) = std::env::var_os("SHADELAB_LAB_OUT") {
        return Ok(PathBuf::from(dir));
    }
    let tmp = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let shared = tmp.join(format!("lab-quick-{ONLY}"));
    const ACCEPTED: &str = ".accepted";
    if current(&shared.join(ACCEPTED)) {
        eprintln!(
            "lab: {} is newer than the binary and lab/'s inputs: served again",
            shared.display()
        );
        return Ok(shared);
    }
    let dir = tmp.join(format!("lab-quick-{ONLY}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args(["lab", "--suite", "quick", "--only", ONLY, "--out"])
        .arg(&dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .map_err(|e| format!("could not run `shadelab lab`: {e}"))?;
    if !out.status.success() && !only_timing_failed(&out, &dir) {
        return Err(format!(
            "`shadelab lab --suite quick --only {ONLY}` failed ({}):\n{}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    std::fs::write(dir.join(ACCEPTED), b"").map_err(|e| e.to_string())?;
    let _ = std::fs::remove_dir_all(&shared);
    // Another binary may have taken the name meanwhile: then this one serves its own.
    Ok(match std::fs::rename(&dir, &shared) {
        Ok(()) => shared,
        Err(_) => dir,
    })
}

// The bounds every lab run keeps whatever its suite says (`lab::results::TIMING_BOUND`: each
// scene's A/A control agrees; nothing is faster than its floor) judge the machine's quiet as
// much as the code. On this shared 2-core virtual machine an A/A control disagreed in two clean
// runs of 2026-12-24: one beside the other tests' load (3.73 ms [3.65, 3.87] against 3.64
// [3.56, 3.65]), one with the run alone (2.71 [2.59, 3.02] against 2.36 [2.13, 2.56], 13 %
// apart). The lab says so and exits 1, as it should for a person; a test accepts such a run
// when it is complete and every other bound holds (the verdicts themselves are checked against
// the data: tests/it/lab.rs `check_timing`).

/// Whether a `shadelab lab` run that exited 1 failed only its timing bounds ([`TIMING_BOUND`]):
/// its results complete, and it says which.
pub fn only_timing_failed(out: &std::process::Output, dir: &Path) -> bool {
    if out.status.code() != Some(1) || !dir.join("results.json").is_file() {
        return false;
    }
    let results = results(dir);
    let failed = results.failed_bounds();
    let only_timing = results.complete
        && !failed.is_empty()
        && failed.iter().all(|name| name.starts_with(TIMING_BOUND));
    if only_timing {
        eprintln!("lab: the machine was too noisy for these timing bounds (accepted): {failed:?}");
    }
    only_timing
}

/// The lab output directory (made once, and shared by the test binaries: [`run`]).
pub fn lab_output() -> Result<&'static Path, String> {
    static DIR: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    DIR.get_or_init(run)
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
