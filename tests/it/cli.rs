//! The `shadelab` binary end to end: render, reference and compare, exit statuses (0 success,
//! 2 bad input with the JSON path, 1 anything else), `-` for stdin.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shadelab"))
}

fn out_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/output/cli")
        .join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_with_stdin(args: &[&str], stdin: &str) -> Output {
    let mut child = bin()
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn shadelab");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const MINIMAL: &str = r#"{ "image": {"width": 64, "height": 48},
  "lights": [{ "type": "point", "position": [2, 2, 3] }],
  "objects": [{ "mesh": { "sphere": {} } }] }"#;

#[test]
fn render_reference_compare_round_trip() {
    let dir = out_dir("round-trip");
    let (gpu, reference, diff) = (
        dir.join("gpu.png"),
        dir.join("ref.png"),
        dir.join("diff.png"),
    );
    let o = run_with_stdin(&["render", "-", "-o", gpu.to_str().unwrap()], MINIMAL);
    assert!(o.status.success(), "render: {}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("adapter:") && err.contains("Cpu"),
        "render names the software adapter: {err}"
    );
    assert!(err.contains("timings:"), "render prints timings: {err}");
    let o = run_with_stdin(
        &["reference", "-", "-o", reference.to_str().unwrap()],
        MINIMAL,
    );
    assert!(o.status.success(), "reference: {}", stderr(&o));

    let o = bin()
        .args([
            "compare",
            reference.to_str().unwrap(),
            gpu.to_str().unwrap(),
            "--json",
            "--diff",
            diff.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "compare: {}", stderr(&o));
    let m: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("one JSON object on stdout");
    for key in [
        "max_abs",
        "mean_abs",
        "rmse",
        "psnr_db",
        "pct_over_1",
        "pct_over_2",
        "flip_mean",
    ] {
        assert!(m.get(key).is_some(), "--json lacks {key}: {m}");
    }
    // The default sphere (64×32) against the exact one: the silhouettes differ, the rest not.
    assert!(m["pct_over_2"].as_f64().unwrap() < 5.0, "{m}");
    let heat = image::open(&diff).expect("diff heatmap").to_rgba8();
    assert_eq!(heat.dimensions(), (64, 48));

    let o = bin()
        .args([
            "compare",
            reference.to_str().unwrap(),
            gpu.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("flip"),
        "human-readable metrics"
    );
}

fn expect_bad_input(scene: &str, path_fragment: &str) {
    let dir = out_dir("bad");
    let png = dir.join("never.png");
    for cmd in ["render", "reference"] {
        let o = run_with_stdin(&[cmd, "-", "-o", png.to_str().unwrap()], scene);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd} {scene}: {err}");
        assert!(
            err.contains(path_fragment),
            "{cmd}: the message names {path_fragment}: {err}"
        );
        assert!(!err.contains("panicked"), "{cmd} panicked: {err}");
    }
}

#[test]
fn bad_scenes_exit_2_naming_the_path() {
    expect_bad_input(
        r#"{"objects": [{"mesh": {"sphere": {"radius": 1, "segmets": 8}}}]}"#,
        "objects[0].mesh.sphere.segmets",
    );
    expect_bad_input(r#"{"image": {"width": "wide"}}"#, "image.width");
    expect_bad_input(r#"{"image": {"width": 0}}"#, "image.width");
    expect_bad_input(r#"{"image": {"height": 99999}}"#, "image.height");
    expect_bad_input(
        r#"{"materials": {"m": {"kd": [2, 0, 0]}}}"#,
        "materials.m.kd",
    );
    let lights: Vec<String> = (0..17)
        .map(|_| r#"{"type": "directional", "direction": [0, -1, 0]}"#.to_string())
        .collect();
    expect_bad_input(
        &format!(r#"{{"lights": [{}]}}"#, lights.join(",")),
        "lights",
    );
    expect_bad_input(
        r#"{"objects": [{"mesh": {"torus": {"segments": 1000000}}}]}"#,
        "objects[0].mesh.torus.segments",
    );
    expect_bad_input(
        r#"{"lights": [{"type": "point", "position": [0,0,0], "attenuation": {"constant": 0}}]}"#,
        "lights[0].attenuation",
    );
    expect_bad_input("{ not json", "$");
}

#[test]
fn missing_files_and_mismatched_images_are_bad_input() {
    let dir = out_dir("missing");
    let o = bin()
        .args([
            "render",
            "/nonexistent/scene.json",
            "-o",
            dir.join("x.png").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));

    let small = dir.join("small.png");
    let large = dir.join("large.png");
    image::RgbaImage::new(4, 4).save(&small).unwrap();
    image::RgbaImage::new(5, 4).save(&large).unwrap();
    let o = bin()
        .args(["compare", small.to_str().unwrap(), large.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "different sizes are an error: {}",
        stderr(&o)
    );
    let not_png = dir.join("not.png");
    std::fs::write(&not_png, b"definitely not a png").unwrap();
    let o = bin()
        .args([
            "compare",
            not_png.to_str().unwrap(),
            small.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn an_unknown_adapter_is_a_clear_failure() {
    let dir = out_dir("adapter");
    let o = run_with_stdin(
        &[
            "render",
            "-",
            "-o",
            dir.join("x.png").to_str().unwrap(),
            "--adapter",
            "no-such-gpu",
        ],
        MINIMAL,
    );
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("no adapter matches") && err.contains("available"),
        "{err}"
    );
}

use crate::assets_support;

/// What the glTF importer skipped or ignored is printed as a warning at its JSON path, and the
/// graphics stack's chatter never reaches stderr as `error:` (libwayland's XDG_RUNTIME_DIR line,
/// on a machine without the variable, as CI is). Control: a model without anything to skip
/// prints no warning.
#[test]
fn render_prints_the_importers_warnings_and_no_stray_errors() {
    let dir = out_dir("warnings");
    let out = dir.join("out.png");
    let scenes = assets_support::conformance_scenes(32);
    for (name, scene) in &scenes {
        let mut cmd = bin();
        cmd.env_remove("XDG_RUNTIME_DIR")
            .args(["render", "-", "-o", out.to_str().unwrap()])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = cmd.spawn().unwrap();
        child
            .stdin
            .take()
            .unwrap()
            .write_all(scene.to_string().as_bytes())
            .unwrap();
        let o = child.wait_with_output().unwrap();
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let err = stderr(&o);
        assert!(
            !err.lines().any(|l| l.starts_with("error")),
            "{name}: an error line on stderr of a successful render: {err}"
        );
        let warned = err.lines().any(|l| {
            l.starts_with("warning: objects[0].mesh.gltf: ")
                && l.contains("KHR_materials_clearcoat")
        });
        assert_eq!(warned, name == "gltf-ignored-extension", "{name}: {err}");
    }
}
