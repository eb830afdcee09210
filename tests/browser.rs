//! The playground in a real browser: Debian's Chromium, driven by `tests/browser/driver.mjs`
//! (playwright-core, never a downloaded browser), against `shadelab serve` on 127.0.0.1 — once
//! with WebGPU (SwiftShader) and once without it, where the page falls back to WebGL2.
//!
//! The suite runs once (the first test to ask builds the wasm with `scripts/build-web`, starts
//! the server, renders every scene in `tests/browser/scenes/` through `POST /api/render`, and
//! runs the driver on both paths); each test then judges one part of the report. Captures and
//! diff heatmaps are written to `tests/output/browser/` (git-ignored).
//!
//! Needs what `scripts/setup` installs: chromium, wasm-bindgen-cli, and `npm ci` in `web/`.

use image::RgbaImage;
use serde_json::Value;
use shadelab::gpu::custom::holds_handle;
use shadelab::metrics::{self, Metrics, Tolerance};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const PATHS: [&str; 2] = ["webgpu", "webgl"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

struct Suite {
    out: PathBuf,
    /// The lab output directory the suite's server serves at `/lab/` (a real `shadelab lab` run).
    lab: PathBuf,
    reports: BTreeMap<&'static str, Value>,
    /// The server's `/api/render` of each scene, by scene name.
    server: BTreeMap<String, PathBuf>,
    scenes: BTreeMap<String, Value>,
}

impl Suite {
    fn check(&self, path: &str, name: &str) -> &Value {
        let c = &self.reports[path]["checks"][name];
        assert!(
            c["ok"].as_bool() == Some(true),
            "{path}: the driver's `{name}` check did not run through:\n{}",
            c["error"].as_str().unwrap_or("(no report)")
        );
        c
    }
}

#[path = "assets_support/mod.rs"]
mod assets_support;
mod lab_support;
mod server_support;

/// The server the suite talks to: its own (killed when dropped), or one already running.
enum Target {
    Own(server_support::Server),
    External(String),
}

impl Target {
    fn base(&self) -> &str {
        match self {
            Target::Own(server) => &server.base,
            Target::External(base) => base,
        }
    }
}

fn run(cmd: &mut Command, what: &str) -> Result<(), String> {
    let out = cmd
        .output()
        .map_err(|e| format!("{what}: could not run: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{what} failed ({}):\n{}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

fn prerequisites() -> Result<(), String> {
    let chromium =
        std::env::var("SHADELAB_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    if !Path::new(&chromium).exists() {
        return Err(format!(
            "{chromium} is missing: the browser tests need Debian's chromium (run scripts/setup)"
        ));
    }
    if !root().join("web/node_modules/playwright-core").exists() {
        return Err(
            "web/node_modules is missing: run scripts/setup (or `cd web && npm ci`)".into(),
        );
    }
    Ok(())
}

fn build_suite() -> Result<Suite, String> {
    let t0 = Instant::now();
    prerequisites()?;
    if std::env::var_os("SHADELAB_SKIP_BUILD_WEB").is_none() {
        run(
            Command::new(root().join("scripts/build-web")).current_dir(root()),
            "scripts/build-web",
        )?;
    }
    if !root().join("static/pkg/shadelab_web_bg.wasm").exists() {
        return Err("static/pkg is missing: run scripts/build-web".into());
    }
    let built = t0.elapsed();
    let out = root().join("tests/output/browser");
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).map_err(|e| e.to_string())?;
    // SHADELAB_BROWSER_BASE points the suite at a server that is already running; else one
    // of its own on `out/data`, logging to `out/server-N.log`.
    // The Lab tab's report: a real `shadelab lab` run, served with --lab. Alone, not beside
    // the renders below: its timing bounds (each scene's A/A control agrees) fail on a machine
    // busy with other work.
    let lab = lab_support::lab_output()?.to_path_buf();
    let lab_arg = lab.to_str().ok_or("the lab directory is not UTF-8")?;
    // The site as `scripts/build-web` just wrote it (the binary's embedded copy is as it was
    // when the binary was compiled; tests/it/server_api.rs tests that one).
    let statics = root().join("static");
    let statics = statics.to_str().ok_or("the checkout's path is not UTF-8")?;
    let server = match std::env::var("SHADELAB_BROWSER_BASE") {
        Ok(base) => Target::External(base),
        Err(_) => Target::Own(server_support::Server::try_start_in(
            &out,
            &["--lab", lab_arg, "--static", statics],
            "shadelab=info,tower_http=warn",
        )?),
    };
    // A second server with no lab report, for the Lab tab's "how to make one" message.
    std::fs::create_dir_all(out.join("bare")).map_err(|e| e.to_string())?;
    let bare = server_support::Server::try_start_in(
        &out.join("bare"),
        &["--no-lab", "--workers", "1", "--static", statics],
        "shadelab=info,tower_http=warn",
    )?;

    let http = reqwest::blocking::Client::builder()
        .timeout(Duration::from_secs(120))
        .build()
        .map_err(|e| e.to_string())?;
    let mut scenes = BTreeMap::new();
    let mut server_frames = BTreeMap::new();
    let dir = root().join("tests/browser/scenes");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            name.strip_suffix(".json").map(str::to_string)
        })
        .collect();
    names.sort();
    // The scenes the driver reads: the files, and one drawn with a custom shader (the
    // built-in one with its output's channels swapped), which must match the server's too.
    let scenes_dir = out.join("scenes");
    std::fs::create_dir_all(&scenes_dir).map_err(|e| e.to_string())?;
    let mut texts = BTreeMap::new();
    for name in &names {
        texts.insert(
            name.clone(),
            std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap(),
        );
    }
    texts.insert(
        "custom-wgsl".into(),
        custom_shader_scene(&texts["point-phong"])?,
    );
    // The glTF conformance assets (JPEG, texture transforms, emission, unlit, an ignored
    // extension), generated as tests/it/gltf_conformance.rs draws them on the server.
    for (name, scene) in assets_support::conformance_scenes(96) {
        texts.insert(name, scene.to_string());
    }
    // Every gallery example (issue 24, item 2: three failed their own Validate), so that a new
    // example cannot ship failing.
    for (id, scene) in gallery_examples()? {
        texts.insert(format!("example-{id}"), scene);
    }
    let names: Vec<String> = texts.keys().cloned().collect();
    for (name, text) in &texts {
        std::fs::write(scenes_dir.join(format!("{name}.json")), text).map_err(|e| e.to_string())?;
    }
    for name in &names {
        let text = texts[name].clone();
        let r = http
            .post(format!("{}/api/render", server.base()))
            .header("content-type", "application/json")
            .body(text.clone())
            .send()
            .map_err(|e| format!("POST /api/render ({name}): {e}"))?;
        let status = r.status();
        let bytes = r.bytes().map_err(|e| e.to_string())?;
        if !status.is_success() {
            return Err(format!(
                "POST /api/render ({name}): HTTP {status}: {}",
                String::from_utf8_lossy(&bytes)
            ));
        }
        let file = out.join(format!("{name}-server.png"));
        std::fs::write(&file, &bytes).map_err(|e| e.to_string())?;
        server_frames.insert(name.clone(), file);
        scenes.insert(name.clone(), serde_json::from_str(&text).unwrap());
    }
    let rendered = t0.elapsed();

    let mut reports = BTreeMap::new();
    for path in PATHS {
        run(
            Command::new("node")
                .arg(root().join("tests/browser/driver.mjs"))
                .args(["--base", server.base(), "--path", path])
                .args(["--bare-base", &bare.base, "--out"])
                .arg(&out)
                .arg("--scenes")
                .arg(&scenes_dir)
                // SHADELAB_BROWSER_ONLY=sweep,explain runs only those checks of the driver
                // (while working on them; the other tests then fail for want of theirs).
                .args(
                    std::env::var("SHADELAB_BROWSER_ONLY")
                        .map(|only| vec!["--only".to_string(), only])
                        .unwrap_or_default(),
                )
                .current_dir(root()),
            &format!("the browser driver ({path})"),
        )?;
        let text = std::fs::read_to_string(out.join(format!("report-{path}.json")))
            .map_err(|e| format!("the driver wrote no report for {path}: {e}"))?;
        reports.insert(
            path,
            serde_json::from_str(&text).map_err(|e| e.to_string())?,
        );
    }
    drop(server);
    drop(bare);
    eprintln!(
        "browser suite: wasm build {:.1} s, server renders {:.1} s, browsers {:.1} s",
        built.as_secs_f64(),
        (rendered - built).as_secs_f64(),
        (t0.elapsed() - rendered).as_secs_f64()
    );
    Ok(Suite {
        out,
        lab,
        reports,
        server: server_frames,
        scenes,
    })
}

/// `base` with `shader.wgsl` set to the built-in source, its output's channels swapped.
/// The playground's gallery (`static/examples.js`, an ES module), each example's id and scene
/// JSON, read by Node as the page reads it.
fn gallery_examples() -> Result<Vec<(String, String)>, String> {
    let module = root().join("static/examples.js");
    let out = Command::new("node")
        .args([
            "--input-type=module",
            "-e",
            "const m = await import(process.argv[1]); \
             console.log(JSON.stringify(m.EXAMPLES.map((e) => [e.id, JSON.stringify(e.scene)])));",
        ])
        .arg(format!("file://{}", module.display()))
        .output()
        .map_err(|e| format!("node: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "reading static/examples.js: {}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    serde_json::from_slice(&out.stdout).map_err(|e| format!("static/examples.js: {e}"))
}

fn custom_shader_scene(base: &str) -> Result<String, String> {
    const FROM: &str = "    return encode(color);";
    let wgsl = shadelab::gpu::shader::PHONG_WGSL;
    if !wgsl.contains(FROM) {
        return Err(format!(
            "shaders/phong.wgsl has no `{FROM}` line to modify: update custom_shader_scene"
        ));
    }
    let mut scene: Value = serde_json::from_str(base).map_err(|e| e.to_string())?;
    scene["name"] = "browser: a custom shader (the built-in one, channels swapped)".into();
    scene["shader"] =
        serde_json::json!({ "wgsl": wgsl.replace(FROM, "    return encode(color.bgr);") });
    Ok(scene.to_string())
}

fn suite() -> &'static Suite {
    static SUITE: OnceLock<Result<Suite, String>> = OnceLock::new();
    match SUITE.get_or_init(build_suite) {
        Ok(s) => s,
        Err(e) => panic!("the browser suite could not run: {e}"),
    }
}

fn load_png(path: &Path) -> RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8()
}

/// The tolerance the page's Validate button states (`static/tolerance.json`, the file the page
/// reads): one for scenes without textures, a wider one for scenes that sample maps.
fn tolerance(textured: bool) -> (Tolerance, String) {
    let (tol, why) = metrics::browser_vs_server(textured);
    (tol, why.to_string())
}

/// The same file's bound on the worst pixel away from silhouettes (the whole frame's worst
/// pixel may be 255 where the two rasterisers cover an edge pixel differently).
fn interior_bound() -> metrics::InteriorBound {
    metrics::browser_vs_server_interior()
}

/// The pixels at least `radius` from any silhouette of the scene (from the f64 reference's
/// object ids at the same size).
fn interior_mask(scene: &Value, radius: u32) -> Vec<bool> {
    let scene = shadelab::scene::parse_value(scene).expect("a valid test scene");
    let linear = shadelab::reference::render_linear(&scene).expect("the reference renders");
    shadelab::reference::silhouette_mask(&linear.ids, scene.image.width, scene.image.height, radius)
}

/// Browser frame vs server frame by the file's tolerances: the whole frame as Validate judges
/// it, and the worst interior pixel. Returns both metrics.
fn judge(
    scene: &Value,
    server: &RgbaImage,
    browser: &RgbaImage,
) -> (Metrics, Metrics, Result<(), String>) {
    let is_textured = textured(scene);
    let (tol, _) = tolerance(is_textured);
    let interior = interior_bound();
    let mask = interior_mask(scene, interior.mask_radius);
    let (whole, masked) = metrics::compare_whole_and_masked(server, browser, &mask).unwrap();
    let mut errors = Vec::new();
    if let Err(e) = metrics::within(&whole, &tol) {
        errors.push(e);
    }
    let bound = interior.max_abs(is_textured);
    let near = nearest_max_abs(server, browser, &mask);
    if near > bound {
        errors.push(format!(
            "interior max_abs {near} > {bound} (pixels {} px from silhouettes, each against the \
             closest of the server's 3 × 3 around it)",
            interior.mask_radius
        ));
    }
    let masked = Metrics {
        max_abs: near,
        ..masked
    };
    let verdict = if errors.is_empty() {
        Ok(())
    } else {
        Err(errors.join("; "))
    };
    (whole, masked, verdict)
}

/// The worst interior pixel of `browser`, each against the closest of the server's pixels in
/// the 3 × 3 around it: a pixel on an edge inside an object (a flat-shaded face's, a crease's)
/// that the two rasterisers give to different sides has its colour a pixel away, which this
/// accepts; anything else is measured as it is.
fn nearest_max_abs(server: &RgbaImage, browser: &RgbaImage, interior: &[bool]) -> u8 {
    let (w, h) = server.dimensions();
    let mut worst = 0u8;
    for y in 0..h {
        for x in 0..w {
            if !interior[(y * w + x) as usize] {
                continue;
            }
            let b = browser.get_pixel(x, y).0;
            let mut best = u8::MAX;
            for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    let s = server.get_pixel(nx, ny).0;
                    let d = (0..3).map(|c| b[c].abs_diff(s[c])).max().unwrap_or(0);
                    best = best.min(d);
                }
            }
            worst = worst.max(best);
        }
    }
    worst
}

/// Whether a scene samples any texture: a map on some object's material, or an environment.
fn textured(scene: &Value) -> bool {
    let scene = shadelab::scene::parse_value(scene).expect("a valid test scene");
    scene.environment.is_some()
        || scene.objects.iter().any(|o| {
            let m = scene.material_of(o);
            m.diffuse_map.is_some()
                || m.bump_map.is_some()
                || m.normal_map.is_some()
                || m.emission_map.is_some()
                // A glTF asset brings its own textures.
                || matches!(o.mesh, shadelab::scene::Mesh::Gltf(_))
        })
}

fn pixel(img: &RgbaImage, x: u32, y: u32) -> [u8; 3] {
    let p = img.get_pixel(x, y).0;
    [p[0], p[1], p[2]]
}

/// A capture is trusted only if its probe pixel, the top-left corner (the scene's distinctive
/// background in every test scene), matches the server's: a failed capture is a silent black
/// (or blank white) image.
fn probe(name: &str, browser: &RgbaImage, server: &RgbaImage) -> Result<(), String> {
    let (b, s) = (pixel(browser, 0, 0), pixel(server, 0, 0));
    let close = b.iter().zip(s).all(|(a, b)| a.abs_diff(b) <= 2);
    // A gallery example is as the page shows it, often on black: its capture is judged by the
    // comparison of the whole frame (a failed capture is far from the server's frame).
    if s == [0, 0, 0] && !name.starts_with("example-") {
        return Err(format!(
            "{name}: the server's probe pixel is black: give the scene a background"
        ));
    }
    if !close {
        return Err(format!(
            "{name}: probe pixel (0, 0) is {b:?} in the browser's capture, {s:?} in the server's: \
             the capture failed (not drawn, not presented, or the wrong size)"
        ));
    }
    Ok(())
}

fn frames_match(path: &str) {
    let s = suite();
    let frames = &s.check(path, "frames")["scenes"];
    let mut failures = Vec::new();
    let mut table = Vec::new();
    for (name, server_file) in &s.server {
        let f = &frames[name.as_str()];
        let server = load_png(server_file);
        let file = PathBuf::from(f["file"].as_str().expect("a capture file"));
        let browser = load_png(&file);
        let errors = f["errors"].as_array().map_or(0, Vec::len);
        if errors > 0 || f["state"] != "ready" {
            failures.push(format!(
                "{name}: the frame page was {} with console errors {}",
                f["state"], f["errors"]
            ));
            continue;
        }
        if browser.dimensions() != server.dimensions() {
            failures.push(format!(
                "{name}: browser frame is {:?}, server's {:?}",
                browser.dimensions(),
                server.dimensions()
            ));
            continue;
        }
        if let Err(e) = probe(name, &browser, &server) {
            failures.push(e);
            continue;
        }
        let is_textured = textured(&s.scenes[name]);
        let (tol, _) = tolerance(is_textured);
        let (m, interior, verdict) = judge(&s.scenes[name], &server, &browser);
        table.push(format!(
            "{name:24} flip_mean {:.4} (≤ {})  pct_over_2 {:6.3}% (≤ {}%)  pct_over_1 {:6.3}%  mean_abs {:.4} (≤ {})  max_abs {:3}  interior max_abs {:3} (≤ {}){}",
            m.flip_mean,
            tol.flip_mean.unwrap_or(f64::NAN),
            m.pct_over_2,
            tol.pct_over_2.unwrap_or(f64::NAN),
            m.pct_over_1,
            m.mean_abs,
            tol.mean_abs.unwrap_or(f64::NAN),
            m.max_abs,
            interior.max_abs,
            interior_bound().max_abs(is_textured),
            if is_textured { "  (textured)" } else { "" }
        ));
        if let Err(e) = verdict {
            let diff = s.out.join(format!("{name}-{path}-diff.png"));
            metrics::diff_heatmap(&server, &browser)
                .unwrap()
                .save(&diff)
                .unwrap();
            failures.push(format!(
                "{name}: {e} (capture {}, diff {})",
                file.display(),
                diff.display()
            ));
        }
    }
    eprintln!(
        "{path} vs /api/render, tolerances as static/tolerance.json states them:\n  {}\n  textured: {}\n{}",
        tolerance(false).1,
        tolerance(true).1,
        table.join("\n")
    );
    assert!(s.server.len() >= 6, "at least six scenes are compared");
    assert!(
        s.scenes.values().any(textured),
        "at least one scene samples a map"
    );
    assert!(
        failures.is_empty(),
        "{path}: browser frames differ from the server's:\n{}",
        failures.join("\n")
    );
}

fn page_loads(path: &str, backend: &str) {
    let s = suite();
    let load = s.check(path, "load");
    assert_eq!(load["state"], "ready", "{path}: {load:#}");
    assert_eq!(
        load["errors"].as_array().map(Vec::len),
        Some(0),
        "{path}: console errors on load: {:#}",
        load["errors"]
    );
    assert_eq!(load["backend"], backend, "{path}: {load:#}");
    // The page fetches the one renderer build its path runs, and not the other.
    let (build, stem) = if backend == "WebGPU" {
        ("webgpu", "/pkg/shadelab_webgpu_bg")
    } else {
        ("webgl", "/pkg/shadelab_web_bg")
    };
    assert_eq!(load["build"], build, "{path}: {load:#}");
    let wasm: Vec<&str> = load["wasm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(
        wasm.len() == 1 && wasm[0].starts_with(stem),
        "{path}: fetched {wasm:?}, not one {stem}"
    );
    let badge = load["badge"].as_str().unwrap_or_default();
    assert!(
        badge.starts_with(backend),
        "the page says which backend: {badge:?}"
    );
    assert!(
        load["frames"].as_u64() >= Some(1),
        "{path}: no frame drawn: {load:#}"
    );
    assert_eq!(load["banner"], "", "{path}: an error banner on load");
    // No WebGL call the context refused (the WebGL2 path draws into the default framebuffer,
    // whose draw buffer wgpu would name wrongly: `draw_buffers_to_back` in web/src/wasm.rs).
    let refused: Vec<&Value> = load["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w.as_str().unwrap_or_default().contains("INVALID_"))
        .collect();
    assert!(refused.is_empty(), "{path}: {refused:?}");
}

#[test]
fn the_page_loads_without_console_errors_on_webgpu() {
    page_loads("webgpu", "WebGPU");
}

#[test]
fn the_page_falls_back_to_webgl2_without_webgpu() {
    page_loads("webgl", "WebGL2");
}

#[test]
fn browser_frames_match_the_server_on_webgpu() {
    frames_match("webgpu");
}

#[test]
fn browser_frames_match_the_server_on_webgl2() {
    frames_match("webgl");
}

#[test]
fn the_frame_page_is_only_the_canvas_at_the_image_size() {
    let s = suite();
    for path in PATHS {
        for (name, f) in s.check(path, "frames")["scenes"].as_object().unwrap() {
            // The image size as parsed (a gallery example leaves it to the default).
            let parsed = shadelab::scene::parse_value(&s.scenes[name]).expect("a valid scene");
            let image =
                serde_json::json!({"width": parsed.image.width, "height": parsed.image.height});
            assert_eq!(f["width"], image["width"], "{path} {name}");
            assert_eq!(f["height"], image["height"], "{path} {name}");
            assert_eq!(f["cssWidth"], image["width"], "{path} {name}: CSS pixels");
            assert_eq!(f["cssHeight"], image["height"], "{path} {name}: CSS pixels");
            assert_eq!(
                (f["left"].as_f64(), f["top"].as_f64()),
                (Some(0.0), Some(0.0))
            );
            assert_eq!(
                f["visible"],
                Value::Array(vec![]),
                "{path} {name}: nothing but the canvas"
            );
            // What the page shows (the screenshot: the compositor's output) is what its
            // readers read (`upright`: Validate, Save PNG, the Lab, the explanation). The
            // WebGL2 path stores the frame bottom row first (docs/performance.md#the-webgl2-
            // canvas): there the canvas as stored differs from what is shown (the control;
            // measured 2026-12-18: mean_abs 10.1 to 85.5 over these scenes) and matches once
            // flipped back; on WebGPU it is the upright read itself. Measured max_abs 0 for
            // both matches.
            let c = &f["canvas"];
            let webgl = path == "webgl";
            assert_eq!(c["flipped"], webgl, "{path} {name}: {c:#}");
            assert_eq!(c["shownFlipped"], webgl, "{path} {name}: shown flipped");
            let png = |k: &str| load_png(Path::new(c[k].as_str().unwrap()));
            let shown = load_png(Path::new(f["file"].as_str().unwrap()));
            let (upright, stored) = (png("upright"), png("raw"));
            let m = metrics::compare(&shown, &upright).expect("the scene's size");
            assert!(m.max_abs <= 1, "{path} {name}: shown ≠ read: {m}");
            // A frame that is its own mirror image (an example's lone sphere in ambient light)
            // cannot show which way up it was stored: the control needs one that is not.
            let symmetric = shown == image::imageops::flip_vertical(&shown);
            if webgl && !symmetric {
                let m = metrics::compare(&shown, &stored).expect("the scene's size");
                // (measured 3.56 on the dark terms-specular example, 10.1 to 85.5 on the test
                // scenes)
                assert!(m.mean_abs > 1.0, "{path} {name}: not upside down: {m}");
                let back = image::imageops::flip_vertical(&stored);
                let m = metrics::compare(&shown, &back).expect("the scene's size");
                assert!(m.max_abs <= 1, "{path} {name}: flipped back: {m}");
            } else if !webgl {
                assert_eq!(stored, upright, "{path} {name}: read as stored");
            }
        }
    }
}

/// The comparator's negative controls: the browser's real frame of each scene against the
/// server's frame of the same scene made subtly wrong (one light 3 % brighter) must fail, on
/// both paths; so must a black capture's probe. (Measured 2026-12-17: mean_abs 0.11 to 0.78
/// against bounds of 0.035 and 0.13. A shininess 10 % higher is *not* caught on these 256²
/// frames: mean_abs 0.026 on point-phong, under the bound that msaa-linear's own 0.028 sets.)
#[test]
fn a_subtly_wrong_frame_fails_the_comparison() {
    let s = suite();
    let mut gpu = shadelab::gpu::native::NativeRenderer::new(None).expect("software adapter");
    let mut passed = Vec::new();
    for path in PATHS {
        let frames = &s.check(path, "frames")["scenes"];
        // Two scenes without maps, and every scene with one (issue 24, item 2: a wider
        // textured bound holds only while this fails on every textured example).
        let names: Vec<&str> = ["point-phong", "three-types-blinn"]
            .into_iter()
            .chain(
                s.scenes
                    .iter()
                    .filter(|(_, v)| textured(v))
                    .map(|(n, _)| n.as_str()),
            )
            .collect();
        for name in names {
            let scene_json = &s.scenes[name];
            let browser = load_png(Path::new(frames[name]["file"].as_str().unwrap_or_default()));
            let scene = shadelab::scene::parse_value(scene_json).unwrap();
            // The first light 3 % brighter (a scene lit by its environment alone: the ambient);
            // where that does not show (a mirror sphere is its environment's picture), the
            // environment 3 % brighter; where neither does (an unlit glTF material), no
            // control.
            let original = gpu.render(&scene).unwrap();
            let mut brighter = scene.clone();
            if let Some(light) = brighter.lights.first_mut() {
                light.diffuse = light.diffuse.map(|c| c * 1.03);
                light.specular = light.specular.map(|c| c * 1.03);
            } else {
                brighter.ambient = brighter.ambient.map(|c| c * 1.03);
            }
            let mut server = gpu.render(&brighter).unwrap();
            if judge(scene_json, &original, &server).2.is_ok() {
                if let Some(environment) = &mut brighter.environment {
                    environment.intensity *= 1.03;
                    server = gpu.render(&brighter).unwrap();
                }
            }
            if judge(scene_json, &original, &server).2.is_ok() {
                eprintln!("{path} {name}: nothing 3 % brighter changes the frame: no control");
                continue;
            }
            let (m, interior, verdict) = judge(scene_json, &server, &browser);
            eprintln!(
                "{path} {name}, 3 % brighter: mean_abs {:.4} flip {:.4} pct_over_2 {:.3} interior max {}",
                m.mean_abs, m.flip_mean, m.pct_over_2, interior.max_abs
            );
            if verdict.is_ok() {
                passed.push(format!("{path} {name}: 3 % brighter passed ({m})"));
            }
        }
    }
    assert!(passed.is_empty(), "{}", passed.join("\n"));
    let server = load_png(&s.server["point-phong"]);
    let black = RgbaImage::from_pixel(server.width(), server.height(), image::Rgba([0, 0, 0, 255]));
    assert!(
        probe("black", &black, &server).is_err(),
        "a black capture passed the probe"
    );
}

#[test]
fn changing_a_light_in_the_panels_changes_the_frame_and_the_canvas_orbits() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "ui-light");
        assert_eq!(c["light"]["position"][0], -2.5, "{path}: {c:#}");
        assert_eq!(c["light"]["diffuse"][1], 0.2, "{path}: {c:#}");
        let before = load_png(Path::new(c["before"].as_str().unwrap()));
        let after = load_png(Path::new(c["after"].as_str().unwrap()));
        assert_eq!(before.dimensions(), after.dimensions());
        let m = metrics::compare(&before, &after).unwrap();
        // The light moved across and lost most of its green: a large part of the frame changes.
        assert!(
            m.pct_over_2 > 10.0 && m.mean_abs > 2.0,
            "{path}: the frame barely changed: {m}"
        );
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");

        // Orbit keeps the distance to the target and the height; the wheel (down) moves away.
        let cam = &c["camera"];
        let v = |x: &Value| -> [f64; 3] { [0, 1, 2].map(|i| x[i].as_f64().unwrap()) };
        let dist =
            |e: [f64; 3], t: [f64; 3]| (0..3).map(|i| (e[i] - t[i]).powi(2)).sum::<f64>().sqrt();
        let (e0, e1, e2) = (
            v(&cam["before"]["eye"]),
            v(&cam["orbited"]["eye"]),
            v(&cam["zoomed"]["eye"]),
        );
        let t = v(&cam["before"]["target"]);
        assert!(e0 != e1, "{path}: the drag did not orbit: {cam:#}");
        assert!(
            (dist(e0, t) - dist(e1, t)).abs() < 1e-3,
            "{path}: orbit changed the distance: {cam:#}"
        );
        assert!(
            (e0[1] - e1[1]).abs() < 1e-3,
            "{path}: a horizontal drag changed the height: {cam:#}"
        );
        assert!(
            dist(e2, t) > dist(e1, t) + 0.1,
            "{path}: the wheel did not zoom out: {cam:#}"
        );
    }
}

#[test]
fn share_links_restore_the_identical_scene() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "share");
        let original = c["original"].as_str().unwrap();
        assert!(original.contains("all three light types"), "{path}: {c:#}");
        for how in ["stored", "fragment"] {
            let r = &c[how];
            assert_eq!(r["state"], "ready", "{path} {how}: {r:#}");
            assert_eq!(
                r["canonical"].as_str(),
                Some(original),
                "{path}: the {how} link ({}) did not restore the scene",
                r["url"]
            );
            assert_eq!(r["errors"], Value::Array(vec![]), "{path} {how}");
        }
        assert!(c["stored"]["url"].as_str().unwrap().contains("/s/"));
        assert!(c["fragment"]["url"].as_str().unwrap().contains("/#scene="));
    }
}

#[test]
fn invalid_wgsl_shows_a_diagnostic_at_its_line_and_keeps_the_last_good_frame() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "wgsl");
        let line = c["expectedLine"].as_u64().unwrap();
        let d = &c["diagnostics"][0];
        assert_eq!(d["line"].as_u64(), Some(line), "{path}: naga's line: {c:#}");
        assert_eq!(
            d["editorLine"].as_u64(),
            Some(line),
            "{path}: the editor's line: {c:#}"
        );
        // The `;` after a comment holding two non-ASCII characters: byte and UTF-16 columns differ.
        assert_eq!(d["column"], c["expectedByteColumn"], "{path}: {c:#}");
        assert_eq!(d["editorColumn"], c["expectedUtf16Column"], "{path}: {c:#}");
        assert_ne!(c["expectedByteColumn"], c["expectedUtf16Column"]);
        assert_eq!(c["listed"][0]["line"].as_u64(), Some(line), "{path}");
        assert!(
            c["lintMarks"].as_u64() >= Some(1),
            "{path}: no mark in the editor"
        );
        // Issue 24, item 6: the first error and its gutter mark are in view; the editor's
        // first line, some 300 lines above, is not (so the page did scroll to it).
        let in_view = &c["inView"];
        assert_eq!(in_view["range"], true, "{path}: {in_view}");
        assert_eq!(in_view["marker"], true, "{path}: {in_view}");
        assert_eq!(in_view["firstLine"], false, "{path}: {in_view}");
        assert!(
            c["status"]
                .as_str()
                .unwrap_or_default()
                .contains("last good"),
            "{path}: {c:#}"
        );
        let before = load_png(Path::new(c["before"].as_str().unwrap()));
        let after = load_png(Path::new(c["after"].as_str().unwrap()));
        let m = metrics::compare(&before, &after).unwrap();
        assert!(m.max_abs <= 1, "{path}: the frame changed: {m}");
        assert!(
            pixel(&after, 0, 0) != [0, 0, 0],
            "{path}: the kept frame is black"
        );
    }
}

#[test]
fn the_json_view_round_trips_and_shows_the_parsers_paths() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "json");
        assert_eq!(c["name"], "edited in the JSON view", "{path}: {c:#}");
        assert_eq!(c["position"], serde_json::json!([-1, 3, 2]), "{path}");
        assert_eq!(
            c["panelName"], "edited in the JSON view",
            "{path}: the panels follow"
        );
        assert_eq!(c["malformed"]["list"][0], "$", "{path}: {c:#}");
        assert!(
            c["invalid"]["list"]
                .as_array()
                .unwrap()
                .iter()
                .any(|p| p == "lights[0].attenuation.linear"),
            "{path}: {c:#}"
        );
        for bad in ["malformed", "invalid"] {
            assert_eq!(
                c[bad]["still"], "edited in the JSON view",
                "{path}: the last good scene stays after {bad} JSON"
            );
        }
        // Issue 24, item 11: short arrays on one line; the control (the same scene written
        // by JSON.stringify with indents) has a number a line.
        let layout = &c["layout"];
        assert_eq!(layout["sameScene"], true, "{path}: {layout}");
        assert_eq!(layout["numberLines"], 0, "{path}: {layout}");
        assert!(
            layout["controlNumberLines"].as_u64().unwrap() > 10,
            "{path}: {layout}"
        );
        eprintln!("{path}: the JSON view: {layout}");
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

#[test]
fn a_custom_shader_from_the_scene_draws_in_the_browser_as_on_the_server() {
    let s = suite();
    for path in PATHS {
        let f = &s.check(path, "frames")["scenes"]["custom-wgsl"];
        let custom = load_png(Path::new(f["file"].as_str().unwrap()));
        let builtin = load_png(&s.server["point-phong"]);
        // frames_match compares it with the server's render; here: it is not the built-in look.
        let m = metrics::compare(&builtin, &custom).unwrap();
        assert!(
            m.pct_over_2 > 10.0,
            "{path}: the custom shader made no difference: {m}"
        );
    }
}

#[test]
fn the_validate_button_shows_a_passing_verdict() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "validate");
        assert_eq!(c["verdict"], "pass", "{path}: {c:#}");
        for img in c["images"].as_array().unwrap() {
            assert_eq!(img["loaded"], true, "{path}: {img} did not load");
        }
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

#[test]
fn failures_are_visible_on_the_page() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "failures");
        assert_eq!(c["bad"]["ok"], false);
        assert!(
            c["bad"]["errors"]
                .as_array()
                .unwrap()
                .iter()
                .any(|p| p == "lights[0].attenuation.linear"),
            "{path}: invalid JSON names its path: {c:#}"
        );
        assert!(
            c["malformed"]["errors"][0]
                .as_str()
                .unwrap_or_default()
                .starts_with('$'),
            "{path}: {c:#}"
        );
        let panic = c["panic"].as_str().unwrap_or_default();
        assert!(
            panic.contains("crashed") && panic.contains("debug_panic"),
            "{path}: {panic:?}"
        );
        assert_eq!(c["stateAfterPanic"], "error");
    }
    let lost = s.check("webgpu", "failures")["lost"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    assert!(lost.contains("device was lost"), "{lost:?}");
}

/// A number as the page printed it (`toPrecision`), or NaN.
fn shown_number(v: &Value) -> f64 {
    v.as_str()
        .and_then(|t| t.replace('∞', "inf").parse().ok())
        .unwrap_or(f64::NAN)
}

fn close(shown: f64, actual: f64) -> bool {
    (shown == actual) || (shown - actual).abs() <= 1e-3 * actual.abs().max(1e-9)
}

#[test]
fn the_lab_tab_shows_the_reports_charts_and_the_row_under_the_pointer() {
    let s = suite();
    let results = lab_support::results(&s.lab);
    let pngs = std::fs::read_dir(s.lab.join("charts"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "png"))
        })
        .count();
    for path in PATHS {
        let c = s.check(path, "lab");
        assert_eq!(c["lab"], "served", "{path}: {c:#}");
        let charts = c["charts"].as_array().unwrap();
        assert_eq!(charts.len(), pngs, "{path}: every chart is listed: {c:#}");
        assert!(
            charts.iter().all(|c| c["loaded"] == true),
            "{path}: a chart did not load: {c:#}"
        );
        let hovers = c["hovers"].as_array().unwrap();
        assert!(
            !hovers.is_empty(),
            "{path}: no chart with markers to hover: {c:#}"
        );
        for h in hovers {
            let want = h["marker"]["row"].as_u64().unwrap() as usize;
            assert_eq!(
                h["shown"].as_u64(),
                Some(want as u64),
                "{path}: hovering a marker showed another row: {h:#}"
            );
            let row = &results.rows[want];
            assert_eq!(h["image"], format!("/lab/{}", row.image), "{path}: {h:#}");
            assert_eq!(h["diff"], format!("/lab/{}", row.diff), "{path}: {h:#}");
            assert_eq!(h["imagesLoaded"], true, "{path}: {h:#}");
            let n = &h["numbers"];
            assert_eq!(
                n["method"],
                shadelab::lab::results::method_name(row.method),
                "{path}: {h:#}"
            );
            for (field, value) in [
                ("flip_mean", row.flip_mean),
                ("frame_ms", row.frame_ms),
                ("pct_over_1", row.pct_over_1),
                ("max_abs", row.max_abs as f64),
            ] {
                assert!(
                    close(shown_number(&n[field]), value),
                    "{path}: {field} shows {} for row {want}, results.json has {value}",
                    n[field]
                );
            }
            if let (Some(seg), Some(rings)) = (row.segments, row.rings) {
                assert_eq!(n["tessellation"], format!("{seg} × {rings}"), "{path}");
            }
        }
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");

        let none = s.check(path, "lab-none");
        assert_eq!(none["lab"], "none", "{path}: {none:#}");
        let text = none["text"].as_str().unwrap_or_default();
        assert!(
            text.contains("shadelab lab --suite quick")
                && text.contains("shadelab serve --lab lab-out"),
            "{path}: the message does not say how to make a report: {text:?}"
        );
        assert_eq!(none["charts"], 0, "{path}");
    }
}

/// Gouraud's FLIP at 128 segments over its FLIP at 16 on the default scene (a sphere over a
/// floor, a point light): at most this with the floor swept (measured ×0.065 on WebGPU,
/// 0.0283 → 0.00185), at least [`GOURAUD_HELD_FALL`] with the floor held at one subdivision
/// (measured ×0.86, 0.142 → 0.123: the floor's two triangles dominate the error).
const GOURAUD_FALL: f64 = 0.25;
const GOURAUD_HELD_FALL: f64 = 0.6;

/// Every row of a timed sweep carries its median inside its 95 % interval, from at least the
/// plan's minimum of kept rounds.
fn assert_intervals(path: &str, rows: &[Value]) {
    for r in rows {
        let (lo, m, hi) = (
            r["frame_ms_lo"].as_f64().unwrap_or(f64::NAN),
            r["frame_ms"].as_f64().unwrap_or(f64::NAN),
            r["frame_ms_hi"].as_f64().unwrap_or(f64::NAN),
        );
        assert!(
            0.0 < lo && lo <= m && m <= hi,
            "{path}: no interval around the median: {r}"
        );
        assert!(
            r["rounds"].as_u64().is_some_and(|n| n >= 8),
            "{path}: fewer than the lab plan's 8 kept rounds: {r}"
        );
        assert!(r["converged"].is_boolean(), "{path}: {r}");
    }
}

/// The page's schedule (the wasm `TimingSchedule`, shadelab::timing) gave each configuration
/// once per round, and the page drew and recorded exactly what it gave, in its order.
fn assert_each_once_per_round(path: &str, timing: &Value) {
    let n = timing["configurations"].as_u64().unwrap() as usize;
    let orders: Vec<Vec<usize>> = serde_json::from_value(timing["orders"].clone()).unwrap();
    let drawn: Vec<usize> = serde_json::from_value(timing["drawn"].clone()).unwrap();
    // Two warm-up rounds, then at least the plan's 8 kept.
    assert!(orders.len() >= 10, "{path}: {} rounds", orders.len());
    assert_eq!(
        timing["rounds"].as_u64(),
        Some(orders.len() as u64 - 2),
        "{path}"
    );
    for (r, o) in orders.iter().enumerate() {
        let mut sorted = o.clone();
        sorted.sort_unstable();
        assert_eq!(
            sorted,
            (0..n).collect::<Vec<_>>(),
            "{path}: round {r}: {o:?}"
        );
    }
    assert_eq!(
        drawn,
        orders.concat(),
        "{path}: drawn out of the schedule's order"
    );
    // Shuffled: not every round in the same order.
    assert!(
        orders.windows(2).any(|w| w[0] != w[1]),
        "{path}: {orders:?}"
    );
}

/// The sweep's rows of `method` by segments, in order of segments.
fn sweep_flip(rows: &[Value], method: &str) -> Vec<(u64, f64)> {
    let mut v: Vec<(u64, f64)> = rows
        .iter()
        .filter(|r| r["method"] == method)
        .map(|r| {
            (
                r["segments"].as_u64().unwrap(),
                r["flip_mean"].as_f64().unwrap(),
            )
        })
        .collect();
    v.sort_by_key(|p| p.0);
    v
}

#[test]
fn the_sweep_times_every_method_and_tessellation_and_measures_it_against_the_ground_truth() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "sweep");
        assert_eq!(c["state"], "done", "{path}: {:#}", c["progress"]);
        let rows = c["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 12, "{path}: 3 methods × 4 tessellations");
        for method in ["flat", "gouraud", "phong"] {
            let segments: Vec<u64> = sweep_flip(rows, method).iter().map(|p| p.0).collect();
            assert_eq!(segments, [16, 32, 64, 128], "{path} {method}");
        }
        // Timed interleaved in one run: each row's median with its interval, each
        // configuration (and the A/A copy) once a round.
        assert_intervals(path, rows);
        let timing = &c["timing"];
        assert_eq!(timing["configurations"], 13, "{path}: 12 and the A/A copy");
        assert_each_once_per_round(path, timing);
        let aa = &timing["aa"];
        let agree = aa["agree"].as_bool().unwrap();
        assert_eq!(c["aa"]["agree"], agree.to_string(), "{path}");
        assert_eq!(
            c["aa"]["text"]
                .as_str()
                .unwrap()
                .contains("too noisy to rank"),
            !agree,
            "{path}: {:#}",
            c["aa"]
        );
        eprintln!(
            "{path} sweep: {} rounds; A/A {}: {:.3} [{:.3}, {:.3}] vs {:.3} [{:.3}, {:.3}] ms, agree {agree}",
            timing["rounds"],
            aa["configuration"],
            aa["a"]["median"].as_f64().unwrap(),
            aa["a"]["lo"].as_f64().unwrap(),
            aa["a"]["hi"].as_f64().unwrap(),
            aa["b"]["median"].as_f64().unwrap(),
            aa["b"]["lo"].as_f64().unwrap(),
            aa["b"]["hi"].as_f64().unwrap(),
        );
        for t in c["table"].as_array().unwrap() {
            let shown = t["shown"].as_str().unwrap();
            assert!(
                shown.contains('[') && shown.contains(']'),
                "{path}: the table shows no interval: {t}"
            );
            assert!(
                t["frameMsLo"].as_f64() <= t["frameMs"].as_f64()
                    && t["frameMs"].as_f64() <= t["frameMsHi"].as_f64(),
                "{path}: {t}"
            );
        }
        for r in rows {
            assert!(
                r["frame_ms"].as_f64().is_some_and(|t| t > 0.0),
                "{path}: no time: {r}"
            );
            assert_eq!(r["rings"].as_u64(), r["segments"].as_u64().map(|s| s / 2));
            // The floor follows the tessellation: as many subdivisions as the sphere's rings.
            assert_eq!(r["plane_subdivisions"], r["rings"], "{path}: {r}");
            for k in ["flip_mean", "pct_over_1", "rmse", "mean_abs"] {
                assert!(
                    r[k].as_f64().is_some_and(f64::is_finite),
                    "{path}: {k}: {r}"
                );
            }
        }
        assert_eq!(
            c["table"].as_array().map(Vec::len),
            Some(12),
            "{path}: the table"
        );
        let progress: Vec<&str> = c["progress"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(Value::as_str)
            .collect();
        assert!(
            progress.iter().any(|p| p.starts_with("3 of 12")),
            "{path}: progress: {progress:?}"
        );
        assert!(
            progress.iter().any(|p| p.contains("round 3 of at most 62")),
            "{path}: the timing rounds' progress: {progress:?}"
        );
        assert_eq!(
            c["sceneRestored"], true,
            "{path}: the page's scene came back"
        );
        let before = load_png(Path::new(c["frameBefore"].as_str().unwrap()));
        let after = load_png(Path::new(c["frameAfter"].as_str().unwrap()));
        let m = metrics::compare(&before, &after).unwrap();
        assert!(
            m.max_abs <= 1,
            "{path}: the page's frame is not drawn again after the sweep: {m}"
        );
        // The chart, drawn by the server's tiny-skia code (POST /api/lab/chart).
        assert_eq!(c["chart"]["shown"], true, "{path}: {:#}", c["chart"]);
        assert_eq!(c["chart"]["loaded"], true, "{path}");
        assert_eq!(c["chart"]["markers"], 12, "{path}: a marker per row");
        // Sent with each row's interval and the scene's error budget (the default scene gives
        // none: the default, 0.005).
        let asked = &c["sent"]["asked"];
        assert_eq!(asked["budget"], 0.005, "{path}: {asked:#}");
        for r in asked["rows"].as_array().unwrap() {
            let (lo, m, hi) = (
                r["frame_ms_lo"].as_f64(),
                r["frame_ms"].as_f64(),
                r["frame_ms_hi"].as_f64(),
            );
            assert!(
                matches!((lo, m, hi), (Some(lo), Some(m), Some(hi)) if lo <= m && m <= hi),
                "{path}: a chart row without its interval: {r}"
            );
        }
        eprintln!(
            "{path} sweep chart: the server took the intervals: {}",
            c["sent"]["intervals"]
        );
        assert_sweep_chart_fits_and_hovers(path, c, rows);

        let flat = sweep_flip(rows, "flat");
        let phong = sweep_flip(rows, "phong");
        let gouraud = sweep_flip(rows, "gouraud");
        eprintln!(
            "{path} sweep ({} ms): flat {flat:?}, gouraud {gouraud:?}, phong {phong:?}",
            c["ms"],
        );
        // At the finest tessellation Phong is at least as close to the ground truth as flat.
        assert!(
            phong[3].1 <= flat[3].1,
            "{path}: phong {phong:?} vs flat {flat:?}"
        );
        // Measured (both paths, SwiftShader; the floor at 64): phong at 128 × 64 0.00099, flat
        // 0.00373.
        assert!(phong[3].1 <= 0.0012, "{path}: phong {phong:?}");
        assert!(flat[3].1 <= 0.0042, "{path}: flat {flat:?}");
        // Flat's error falls with every step of tessellation (measured 0.0300, 0.0166,
        // 0.0084, 0.0037: each step at most 0.6 of the one before).
        for w in flat.windows(2) {
            assert!(
                w[1].1 <= 0.6 * w[0].1,
                "{path}: flat's error did not fall: {flat:?}"
            );
        }

        // The floor is swept too (the bug: Gouraud did not improve from 16 to 128 segments
        // because the floor quad was never subdivided): Gouraud's error falls from the coarsest
        // to the finest tessellation. The negative control, the same sweep with the floor held
        // at its one subdivision ("subdivide planes too" unticked), falls far less.
        let held = &c["held"];
        assert_eq!(held["state"], "done", "{path}: {held:#}");
        assert_eq!(held["planesTicked"], false, "{path}");
        let held_rows = held["rows"].as_array().unwrap();
        assert_eq!(held_rows.len(), 12, "{path}");
        for r in held_rows {
            assert_eq!(
                r["plane_subdivisions"], 1,
                "{path}: the floor was held: {r}"
            );
        }
        let held_gouraud = sweep_flip(held_rows, "gouraud");
        let fall = gouraud[3].1 / gouraud[0].1;
        let held_fall = held_gouraud[3].1 / held_gouraud[0].1;
        eprintln!(
            "{path} gouraud FLIP 16 → 128: floor swept {:.5} → {:.5} (×{fall:.3}), floor held at 1 {:.5} → {:.5} (×{held_fall:.3})",
            gouraud[0].1, gouraud[3].1, held_gouraud[0].1, held_gouraud[3].1
        );
        assert!(
            fall <= GOURAUD_FALL,
            "{path}: gouraud's error does not fall with the floor swept: {gouraud:?}"
        );
        assert!(
            held_fall >= GOURAUD_HELD_FALL,
            "{path}: the negative control falls as far: held {held_gouraud:?}, swept {gouraud:?}"
        );

        let k = &c["cancelled"];
        assert_eq!(k["state"], "cancelled", "{path}: {k:#}");
        let kept = k["rows"].as_u64().unwrap();
        assert!((1..12).contains(&kept), "{path}: {k:#}");
        assert_eq!(k["runEnabled"], true, "{path}: {k:#}");
        assert_eq!(c["banner"], "", "{path}");
        // A server without the interval fields (before the server side of frame_ms_lo /
        // frame_ms_hi is merged) refuses the first chart request of each finished sweep (the
        // browser logs the 422); with them, nothing may reach the console.
        let errors: Vec<&str> = c["errors"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(Value::as_str)
            .filter(|e| !(c["sent"]["intervals"] == false && e.contains("status of 422")))
            .collect();
        assert!(errors.is_empty(), "{path}: console errors: {errors:?}");
    }
}

/// Issue 24, item 7 at 1280 × 800: the sweep chart is drawn at the width it is shown (its
/// natural width over devicePixelRatio equals its shown width within a pixel; control: the
/// served report's charts, the lab's 860 px files, are shrunk); its labels do not overlap;
/// and a real mouse move onto a marker shows that marker's row beside the pointer, in the
/// window, leaving it shows nothing (the control for "names the row under the pointer").
fn assert_sweep_chart_fits_and_hovers(path: &str, c: &Value, rows: &[Value]) {
    let sized = &c["sized"];
    let (shown, natural, dpr) = (
        sized["shown"].as_f64().unwrap(),
        sized["natural"].as_f64().unwrap(),
        sized["dpr"].as_f64().unwrap(),
    );
    eprintln!("{path} sweep chart at 1280 × 800: shown {shown} CSS px, natural {natural} px at {dpr}×; report chart {}", sized["report"]);
    assert!(
        (shown - natural / dpr).abs() <= 1.0,
        "{path}: the chart is shown at {shown} px, drawn for {} ({sized:#})",
        natural / dpr
    );
    // Shown as wide as its column (less its border), not the lab's 860.
    assert!(
        (shown - (sized["box"].as_f64().unwrap() - 2.0)).abs() <= 1.0,
        "{path}: {sized:#}"
    );
    let report = &sized["report"];
    let (rs, rn) = (
        report["shown"].as_f64().unwrap(),
        report["natural"].as_f64().unwrap(),
    );
    assert!(
        (rs - rn / dpr).abs() > 1.0,
        "{path}: the control (a fixed-size report chart) is not shrunk here, so the check proves nothing: {report}"
    );
    let labels: Vec<[f64; 4]> = c["drawn"]["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| {
            let r: Vec<f64> = l["rect"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            [r[0], r[1], r[2], r[3]]
        })
        .collect();
    for (i, a) in labels.iter().enumerate() {
        for b in &labels[i + 1..] {
            assert!(
                a[0] >= b[2] || b[0] >= a[2] || a[1] >= b[3] || b[1] >= a[3],
                "{path}: two labels overlap: {a:?} {b:?}"
            );
        }
    }
    let hover = &c["hover"];
    let targets = hover["targets"].as_array().unwrap();
    assert_eq!(targets.len(), 2, "{path}: {hover:#}");
    for t in targets {
        let m = &t["marker"];
        let label = m["label"].as_str().unwrap();
        assert_eq!(t["shown"], true, "{path}: no tooltip on {label}: {t:#}");
        assert_eq!(
            t["inView"], true,
            "{path}: the tooltip of {label} is out of the window: {t:#}"
        );
        assert_eq!(
            t["row"].as_str(),
            Some(m["row"].to_string().as_str()),
            "{path}: {t:#}"
        );
        let row = &rows[m["row"].as_u64().unwrap() as usize];
        assert_eq!(
            row["label"].as_str(),
            Some(label),
            "{path}: the marker's row"
        );
        assert!(
            t["text"].as_str().unwrap().contains(label),
            "{path}: the tooltip does not name {label}: {t:#}"
        );
        // Beside the pointer: its nearest corner within 40 CSS px of it.
        let (px, py) = (
            t["pointer"]["x"].as_f64().unwrap(),
            t["pointer"]["y"].as_f64().unwrap(),
        );
        let r = &t["rect"];
        let dx = (r["left"].as_f64().unwrap() - px)
            .abs()
            .min((r["right"].as_f64().unwrap() - px).abs());
        let dy = (r["top"].as_f64().unwrap() - py)
            .abs()
            .min((r["bottom"].as_f64().unwrap() - py).abs());
        assert!(
            dx <= 40.0 && dy <= 40.0,
            "{path}: the tooltip is {dx} × {dy} px from the pointer: {t:#}"
        );
    }
    assert_ne!(
        targets[0]["row"], targets[1]["row"],
        "{path}: two markers, two rows"
    );
    // Control of the in-window check: the detail box under the chart, where the row used to
    // show, is out of the window here (measured: its top at 771 of 800 px).
    assert_eq!(hover["detailBelow"]["hidden"], false, "{path}: {hover:#}");
    assert_eq!(hover["detailBelow"]["inView"], false, "{path}: {hover:#}");
    assert_eq!(
        hover["blank"]["shown"], false,
        "{path}: a tooltip off every marker"
    );
}

fn mean_brightness(img: &RgbaImage) -> f64 {
    let sum: u64 = img
        .pixels()
        .map(|p| p.0[0] as u64 + p.0[1] as u64 + p.0[2] as u64)
        .sum();
    sum as f64 / (3 * img.width() * img.height()) as f64
}

/// A heatmap legend as the page shows it (`[{d, rgb}]`): seven stops, each in the renderer's
/// own `heatmap_color`, no two alike.
fn assert_heatmap_legend(path: &str, legend: &Value) {
    let legend = legend.as_array().unwrap();
    assert_eq!(legend.len(), 7, "{path}: {legend:?}");
    let mut seen = std::collections::BTreeSet::new();
    for stop in legend {
        let d = stop["d"].as_u64().unwrap() as u8;
        let rgb: Vec<u8> = stop["rgb"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as u8)
            .collect();
        assert_eq!(rgb, metrics::heatmap_color(d).to_vec(), "{path}: stop {d}");
        assert!(seen.insert(rgb), "{path}: two stops share a colour");
    }
}

#[test]
fn the_compare_view_shows_each_method_with_its_heatmap_and_the_terms_alone() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "compare");
        assert_eq!(c["state"], "done", "{path}: {}", c["status"]);
        // Issue 24, item 7: the heatmaps have a legend, in the renderer's own colours.
        assert_heatmap_legend(path, &c["legend"]);
        let panels = c["panels"].as_array().unwrap();
        let methods: Vec<&str> = panels.iter().filter_map(|p| p["method"].as_str()).collect();
        assert_eq!(methods, ["flat", "gouraud", "phong"], "{path}");
        for p in panels {
            assert_eq!(p["frameLoaded"], true, "{path}: {p}");
            assert_eq!(p["heatmapLoaded"], true, "{path}: {p}");
            assert!(
                p["frameMs"].as_f64().is_some_and(|t| t > 0.0),
                "{path}: {p}"
            );
            // Timed interleaved: the median inside its 95 % interval, on the figure and in
            // the caption as `median [lo, hi] ms`.
            let (lo, m, hi) = (
                p["frameMsLo"].as_f64().unwrap_or(f64::NAN),
                p["frameMs"].as_f64().unwrap(),
                p["frameMsHi"].as_f64().unwrap_or(f64::NAN),
            );
            assert!(lo <= m && m <= hi, "{path}: {p}");
            assert!(p["rounds"].as_u64().is_some_and(|n| n >= 8), "{path}: {p}");
            let caption = p["caption"].as_str().unwrap_or_default();
            assert!(
                caption.contains(" [") && caption.contains("] ms"),
                "{path}: no interval in the caption: {caption}"
            );
            assert!(
                p["flip"].as_f64().is_some_and(f64::is_finite),
                "{path}: {p}"
            );
            assert!(
                p["caption"].as_str().unwrap_or_default().contains("FLIP"),
                "{path}: {p}"
            );
        }
        eprintln!(
            "{path} methods: {}",
            panels
                .iter()
                .map(|p| p["caption"].as_str().unwrap_or_default())
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let progress: Vec<&str> = c["progress"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(Value::as_str)
            .collect();
        // The page is polled, so which rounds were seen varies: one past the two warm-up rounds.
        let round_of = |p: &str| -> Option<u32> {
            let rest = p.split("round ").nth(1)?;
            let (n, tail) = rest.split_once(' ')?;
            tail.starts_with("of at most 62").then(|| n.parse().ok())?
        };
        assert!(
            progress
                .iter()
                .any(|p| p.contains("interleaved") && round_of(p).is_some_and(|n| n >= 3)),
            "{path}: progress: {progress:?}"
        );
        let aa = &c["aa"];
        let text = aa["text"].as_str().unwrap_or_default();
        assert!(text.starts_with("A/A control"), "{path}: {aa:#}");
        assert_eq!(
            text.contains("too noisy to rank"),
            aa["agree"] == "false",
            "{path}: {aa:#}"
        );
        eprintln!("{path} methods: {text}");
        let flip = |i: usize| panels[i]["flip"].as_f64().unwrap();
        assert!(
            flip(2) <= flip(0),
            "{path}: phong {} vs flat {}",
            flip(2),
            flip(0)
        );

        let term = |t: &str| load_png(Path::new(c["terms"][t].as_str().unwrap()));
        let (all, ambient, diffuse, specular) = (
            term("all"),
            term("ambient"),
            term("diffuse"),
            term("specular"),
        );
        let (b_all, b_amb, b_dif, b_spec) = (
            mean_brightness(&all),
            mean_brightness(&ambient),
            mean_brightness(&diffuse),
            mean_brightness(&specular),
        );
        eprintln!("{path} terms: mean brightness all {b_all:.2}, ambient {b_amb:.2}, diffuse {b_dif:.2}, specular {b_spec:.2}");
        // Measured (both paths): all 87.9, ambient 52.2, diffuse 70.7, specular 0.66 (of 255).
        assert!(b_amb < 0.65 * b_all, "{path}: ambient alone is not darker");
        assert!(b_dif < b_all && b_spec < b_all, "{path}");
        // Specular alone is black away from the highlights: most of the surface (the pixels the
        // full frame lights) is black, where the full frame has none black.
        let lit: Vec<(u32, u32)> = all
            .enumerate_pixels()
            .filter(|(_, _, p)| p.0[..3].iter().any(|&c| c > 8))
            .map(|(x, y, _)| (x, y))
            .collect();
        let black = |img: &RgbaImage| {
            lit.iter()
                .filter(|&&(x, y)| pixel(img, x, y).iter().all(|&c| c <= 2))
                .count() as f64
                / lit.len() as f64
        };
        eprintln!(
            "{path} terms: black share of the lit surface: specular {:.3}, diffuse {:.3}, ambient {:.3}",
            black(&specular),
            black(&diffuse),
            black(&ambient)
        );
        assert!(!lit.is_empty(), "{path}: the full frame is black");
        // Measured (both paths): specular alone 0.980 of the lit surface black, ambient 0.000.
        assert!(
            black(&specular) > 0.95,
            "{path}: specular alone is not black away from highlights"
        );
        assert!(
            black(&ambient) < 0.01,
            "{path}: ambient alone is lit everywhere"
        );
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// Friendly failures (issue 13, item 8): an unknown stored id, a damaged `#scene=` link, a link
/// whose scene does not parse and an unknown `?example=` each open the default scene with a
/// one-line warning saying why; `/s/{unknown}` is the page (404, HTML), and with `?frame=1` the
/// line alone. Control: the default scene's canonical JSON is what `/` shows with nothing asked.
#[test]
fn broken_links_open_the_default_scene_with_a_warning() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "friendly");
        for (name, says) in [
            ("unknown-id", "No stored scene has the id"),
            // Said once (issue 24, item 11: "The scene link is damaged (the #scene= link is
            // damaged (…))").
            ("damaged-fragment", "The #scene= link is "),
            ("invalid-scene", "not a valid scene"),
            ("unknown-example", "There is no example “no-such-example”"),
        ] {
            let r = &c[name];
            assert_eq!(r["state"], "ready", "{path} {name}: {r:#}");
            assert_eq!(r["isDefault"], true, "{path} {name}: not the default scene");
            assert_eq!(r["fallback"], "default", "{path} {name}");
            let banner = r["banner"].as_str().unwrap();
            assert!(banner.contains(says), "{path} {name}: banner {banner:?}");
            assert!(
                banner.matches("link").count() <= 1,
                "{path} {name}: said twice: {banner:?}"
            );
            assert!(
                !banner.contains('\n'),
                "{path} {name}: one line: {banner:?}"
            );
            for e in r["errors"].as_array().unwrap() {
                let e = e.as_str().unwrap();
                // The browser logs the 404s themselves, and for a link whose scene does not
                // parse the first picture's `POST /api/render`, refused (422: the page has no
                // parser before the wasm); nothing else may reach the console.
                let refused_picture = name == "invalid-scene" && e.contains("422");
                assert!(
                    e.contains("404") || refused_picture,
                    "{path} {name}: console error {e}"
                );
            }
        }
        assert_eq!(c["unknown-id"]["status"], 404);
        assert!(c["unknown-id"]["type"]
            .as_str()
            .unwrap()
            .starts_with("text/html"));
        let frame = &c["unknown-id-frame"];
        assert!(
            frame["message"]
                .as_str()
                .unwrap()
                .contains("No stored scene"),
            "{path}: {frame:#}"
        );
        assert_eq!(frame["canvasShown"], false, "{path}: {frame:#}");
        // Issue 24, item 11: no frame is shown in its place, and it does not say one is.
        assert!(
            !frame["message"].as_str().unwrap().contains("default scene"),
            "{path}: {frame:#}"
        );
    }
}

/// Work is never lost (issue 13, item 2): undo and redo by keyboard and by the API, an example
/// that would replace edits asks first (dismissed: nothing replaced; accepted: replaced, and
/// undo brings the edits back), and a reload restores the autosaved scene with a note.
#[test]
fn edits_survive_undo_examples_and_reloads() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "never-lost");
        let (original, edited, edited2) = (&c["original"], &c["edited"], &c["edited2"]);
        assert!(
            original != edited && edited != edited2,
            "{path}: the edits changed nothing"
        );
        assert_eq!(&c["afterUndo"], edited, "{path}: Ctrl+Z");
        assert_eq!(&c["afterRedo"], edited2, "{path}: Ctrl+Shift+Z");
        assert_eq!(&c["undoTwice"], original, "{path}: undo to the start");
        let dialogs = c["dialogs"].as_array().unwrap();
        assert_eq!(dialogs.len(), 2, "{path}: {c:#}");
        assert!(dialogs[0]
            .as_str()
            .unwrap()
            .contains("Replace your edited scene"));
        assert_eq!(
            &c["afterDismiss"], edited2,
            "{path}: a dismissed example replaced the scene"
        );
        assert!(
            &c["afterAccept"] != edited2,
            "{path}: the accepted example did not open"
        );
        assert_eq!(&c["undoExample"], edited2, "{path}: undo after an example");
        assert_eq!(&c["restored"], edited2, "{path}: the reload lost the edits");
        assert!(
            c["restoredBanner"].as_str().unwrap().contains("restored"),
            "{path}: {c:#}"
        );
        assert_eq!(c["linked"], c["afterAccept"], "{path}: the example link");
        assert_eq!(
            &c["behindLink"], edited2,
            "{path}: the autosave is not one undo behind"
        );
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// Everyday features (issue 13, item 7): Save PNG downloads the frame at the scene's size, and
/// not a blank one; → and ← step through the examples; R puts the camera back after an orbit; F asks for
/// fullscreen; a copy button puts its link on the clipboard; the custom-shader mark shows only
/// with a custom shader.
#[test]
fn save_png_copy_shortcuts_and_the_custom_shader_mark() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "everyday");
        let saved = load_png(Path::new(c["saved"].as_str().unwrap()));
        assert_eq!(
            (u64::from(saved.width()), u64::from(saved.height())),
            (
                c["image"]["width"].as_u64().unwrap(),
                c["image"]["height"].as_u64().unwrap()
            ),
            "{path}"
        );
        let lit = saved
            .pixels()
            .filter(|p| p[0] > 40 || p[1] > 40 || p[2] > 40)
            .count();
        assert!(
            lit > 1000,
            "{path}: the saved PNG is blank ({lit} lit pixels)"
        );
        let names = c["examples"].as_array().unwrap();
        assert_eq!(
            names[0], "directional light",
            "{path}: → from the first example"
        );
        assert_eq!(names[1], "point light", "{path}: ← back");
        assert!(
            c["orbited"] != c["camera"],
            "{path}: the drag did not orbit"
        );
        assert_eq!(
            c["reset"], c["camera"],
            "{path}: R did not reset the camera"
        );
        assert_eq!(c["clipboard"], c["link"], "{path}: the copied link");
        assert!(c["link"].as_str().unwrap().contains("#scene="));
        assert_eq!(c["markBefore"], false, "{path}");
        assert_eq!(c["markAfter"], true, "{path}");
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
        eprintln!("{path}: F gave fullscreen element {:?}", c["fullscreen"]);
    }
}

/// Issue 24, item 1: real key presses in the WGSL and JSON editors (their shadow roots hid the
/// typing from the page's key handler) type every key, the shortcut keys F, R, ← and → among
/// them, and fire no shortcut. Control: the same keys with the frame focused fire them.
#[test]
fn keys_typed_in_the_editors_type_and_fire_no_shortcut() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "typing");
        assert_eq!(c["wgslEnd"], c["wgslTyped"], "{path}: the WGSL editor: {c}");
        assert_eq!(c["jsonEnd"], c["jsonTyped"], "{path}: the JSON editor: {c}");
        assert_eq!(c["shortcutsInEditors"], 0, "{path}: {c}");
        assert_eq!(c["fullscreenInEditors"], "", "{path}: {c}");
        assert_eq!(
            c["nameAfterEditors"], c["nameBefore"],
            "{path}: ← / → switched the example"
        );
        // The control: R and ← → on the frame are three shortcuts, → switching the example.
        assert_eq!(c["shortcutsOnFrame"], 3, "{path}: {c}");
        assert_ne!(c["nameAfterControl"], c["nameBefore"], "{path}: {c}");
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// Issue 24, item 8: what to try is said once, in view under the frame, until "got it" (then
/// not after a reload; the control: a browser with nothing stored shows it again); the Validate
/// tab leads with one plain sentence and folds the measurement's details.
#[test]
fn a_newcomer_is_told_what_to_try_once_and_validate_leads_plainly() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "first-screen");
        assert_eq!(c["shown"], true, "{path}: {c}");
        let text = c["text"].as_str().unwrap();
        for word in ["drag", "click", "Examples"] {
            assert!(text.contains(word), "{path}: {text:?}");
        }
        assert_eq!(c["afterClose"], false, "{path}");
        assert_eq!(c["afterReload"], false, "{path}");
        assert_eq!(c["control"], true, "{path}");
        let v = &c["validate"];
        assert_eq!(v["leadFirst"], true, "{path}: {v}");
        assert_eq!(v["detailsOpen"], false, "{path}: {v}");
        assert_eq!(v["toleranceShown"], false, "{path}: {v}");
        assert!(
            !v["lead"].as_str().unwrap().contains("/api/"),
            "{path}: {v}"
        );
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// Layout (issue 13, item 6, the header and error parts): at 420 px and at 1920 px nothing of
/// the header, the tabs or a long error is outside the viewport and the page does not scroll
/// sideways; screenshots are kept (`tests/output/browser/layout-*.png`). Control: the page shows
/// the error it was given.
#[test]
fn the_header_and_long_errors_fit_a_narrow_screen() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "layout");
        for width in ["420", "1920"] {
            let r = &c[width];
            assert_eq!(r["outside"], Value::Array(vec![]), "{path} {width}: {r:#}");
            assert!(
                r["scrollWidth"].as_u64().unwrap() <= width.parse::<u64>().unwrap(),
                "{path} {width}: the page scrolls sideways: {r:#}"
            );
            assert!(
                r["errors"].as_u64().unwrap() >= 1,
                "{path} {width}: no error shown"
            );
        }
    }
}

/// Validate tells the truth (issue 13, item 3): a result is marked out of date by any change to
/// the scene; against the exact ground truth it shows the numbers (no pass or fail: methods
/// differ from the truth by design) with the truth's image and heatmap; the legend's colours are
/// the server's `heatmap_color` for each of its stops. Control: a fresh result is not stale, and
/// the stops' colours are all different.
#[test]
fn validate_is_marked_stale_and_measures_against_the_ground_truth() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "validate-modes");
        assert_eq!(c["first"]["verdict"], "pass", "{path}: {c:#}");
        assert_eq!(c["first"]["stale"], "", "{path}: a fresh result is stale");
        assert_eq!(
            c["changed"]["stale"], "1",
            "{path}: a change did not mark it: {c:#}"
        );
        assert_eq!(c["changed"]["staleShown"], true, "{path}");
        let t = &c["truth"];
        assert_eq!(t["verdict"], "measured", "{path}: {t:#}");
        assert_eq!(t["against"], "reference");
        assert_eq!(t["stale"], "");
        assert_eq!(t["caption"], "exact ground truth");
        let max = t["maxAbs"].as_f64().unwrap();
        assert!(
            max.is_finite() && (0.0..=255.0).contains(&max),
            "{path}: {t:#}"
        );
        assert!(t["flip"].as_f64().unwrap().is_finite());
        for w in t["images"].as_array().unwrap() {
            assert!(
                w.as_u64().unwrap() > 0,
                "{path}: an image did not load: {t:#}"
            );
        }
        assert_heatmap_legend(path, &c["legend"]);
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// The glTF importer's warnings reach the playground (issue 12, item 3): a model with an
/// ignored extension and a points primitive lists both at `objects[0].mesh.gltf`; control: a
/// model with nothing to skip lists no import warning.
#[test]
fn the_importers_warnings_are_listed_in_the_playground() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "gltf-warnings");
        let warned = &c["gltf-ignored-extension"];
        assert_eq!(warned["ok"], true, "{path}: {c:#}");
        let at_gltf: Vec<&str> = warned["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|w| w["path"] == "objects[0].mesh.gltf")
            .map(|w| w["text"].as_str().unwrap())
            .collect();
        assert!(
            at_gltf
                .iter()
                .any(|t| t.contains("KHR_materials_clearcoat")),
            "{path}: {c:#}"
        );
        assert!(
            at_gltf.iter().any(|t| t.contains("skipped")),
            "{path}: {c:#}"
        );
        let clean = &c["gltf-jpeg-baseline"];
        assert_eq!(clean["ok"], true, "{path}: {c:#}");
        assert!(
            !clean["warnings"]
                .as_array()
                .unwrap()
                .iter()
                .any(|w| w["path"] == "objects[0].mesh.gltf"),
            "{path}: {c:#}"
        );
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not a vector: {v}"));
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

/// Where a world point lands in normalised device coordinates (x, y in −1..1 inside the view)
/// for a scene camera, and its depth along the view direction.
fn project(camera: &Value, aspect: f64, p: [f64; 3]) -> (f64, f64, f64) {
    use glam::DVec3;
    let eye = DVec3::from(vec3(&camera["eye"]));
    let f = (DVec3::from(vec3(&camera["target"])) - eye).normalize();
    let r = f.cross(DVec3::from(vec3(&camera["up"]))).normalize();
    let u = r.cross(f);
    let t = (camera["fov_y_deg"].as_f64().unwrap().to_radians() / 2.0).tan();
    let d = DVec3::from(p) - eye;
    let z = d.dot(f);
    (d.dot(r) / (z * t * aspect), d.dot(u) / (z * t), z)
}

/// Drag and drop (issue 13, item 1): a model dropped on the frame is uploaded as an asset (its
/// id is the SHA-256 of the very bytes dropped), added as a new object beside the scene's
/// solid objects (not inside them), and the camera frames it — every corner of its bounds in
/// view — in one undo step; a texture lands on the object under the pointer (the sphere at the
/// centre, the floor at a corner: the control that the pick is by position); a file that is
/// neither is refused by name; the file picker adds the model too.
#[test]
fn a_model_or_texture_dropped_on_the_frame_is_uploaded_placed_and_framed() {
    use base64::Engine as _;
    use sha2::Digest as _;
    let s = suite();
    let src = s.scenes["gltf-jpeg-baseline"]["objects"][0]["mesh"]["gltf"]
        .as_str()
        .unwrap()
        .to_string();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(&src[src.find(',').unwrap() + 1..])
        .unwrap();
    let id = format!(
        "asset:{}",
        base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(sha2::Sha256::digest(&bytes))
    );
    for path in PATHS {
        let c = s.check(path, "drop");
        assert_eq!(c["model"]["drop"], "done", "{path}: {:#}", c["model"]);
        let before = c["before"]["objects"].as_u64().unwrap();
        let m = &c["withModel"];
        assert_eq!(m["objects"].as_u64().unwrap(), before + 1, "{path}: {m:#}");
        assert_eq!(
            m["last"]["mesh"]["gltf"],
            id.as_str(),
            "{path}: not the dropped bytes"
        );
        let bounds = c["bounds"].as_array().unwrap();
        let (sphere, model) = (&bounds[0], bounds.last().unwrap());
        let (lo, hi) = (vec3(&model[0]), vec3(&model[1]));
        assert!(
            lo[0] >= vec3(&sphere[1])[0],
            "{path}: the model overlaps the sphere: {bounds:?}"
        );
        let centre = [0, 1, 2].map(|i| (lo[i] + hi[i]) / 2.0);
        let target = vec3(&m["camera"]["target"]);
        for i in 0..3 {
            assert!(
                (target[i] - centre[i]).abs() < 1e-3,
                "{path}: {target:?} vs {centre:?}"
            );
        }
        let aspect = m["image"]["width"].as_f64().unwrap() / m["image"]["height"].as_f64().unwrap();
        for k in 0..8 {
            let corner = [0, 1, 2].map(|i| if k >> i & 1 == 0 { lo[i] } else { hi[i] });
            let (x, y, z) = project(&m["camera"], aspect, corner);
            assert!(
                x.abs() <= 1.0 && y.abs() <= 1.0 && z > m["camera"]["near"].as_f64().unwrap(),
                "{path}: corner {corner:?} is out of view: ({x}, {y}, {z})"
            );
        }
        let (a, b) = (
            load_png(Path::new(c["frameBefore"].as_str().unwrap())),
            load_png(Path::new(c["frameModel"].as_str().unwrap())),
        );
        let changed = metrics::compare(&a, &b).unwrap().mean_abs;
        assert!(
            changed > 2.0,
            "{path}: the frame did not change ({changed})"
        );
        assert_eq!(c["undone"]["objects"].as_u64().unwrap(), before, "{path}");
        assert_eq!(
            c["undone"]["camera"], c["before"]["camera"],
            "{path}: two undo steps"
        );
        assert_eq!(
            c["onSphere"]["path"], "objects[0].material.diffuse_map",
            "{path}: {c:#}"
        );
        assert_eq!(
            c["onFloor"]["path"], "objects[1].material.diffuse_map",
            "{path}: {c:#}"
        );
        let maps = c["maps"].as_array().unwrap();
        assert!(
            maps[..2]
                .iter()
                .all(|m| m.as_str().is_some_and(|m| m.starts_with("asset:"))),
            "{path}: {maps:?}"
        );
        assert_eq!(c["notAFile"]["drop"], "error", "{path}");
        assert!(
            c["notAFile"]["note"]
                .as_str()
                .unwrap()
                .contains("notes.txt is not a PNG, a JPEG, a .glb or a .gltf"),
            "{path}: {c:#}"
        );
        assert_eq!(c["picked"]["last"]["gltf"], id.as_str(), "{path}: {c:#}");
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// Forms and JSON (issue 13, item 5): an emptied number field is marked and changes nothing,
/// and leaving it puts the scene's value back (visibly); an invalid value's error carries the
/// panel's words beside the path and clicking it focuses that field; the sliders set what they
/// say (the shininess slider is logarithmic: 2 → 100; the k_s strength scales all three
/// channels); choosing mesh "gltf" shows its source field and file picker; a JSON error is
/// marked in the editor on the line of its path, a syntax error on the line the parser names
/// (the control: the two lines differ, so the marks follow the errors), and neither is left
/// once the editor goes back to the scene.
#[test]
fn forms_revert_name_their_fields_and_json_errors_are_marked_in_the_editor() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "forms");
        // Issue 24, item 11: labels of paths that hold fields; the control, a field's path.
        let label = |k: &str| c[k].as_str().unwrap_or_default().to_string();
        eprintln!(
            "{path}: labels: lights {:?}, objects[0].mesh.sphere {:?}, lights[0].position {:?}",
            label("containerLabel"),
            label("autoLabel"),
            label("fieldLabel")
        );
        assert_eq!(label("containerLabel"), "Lights", "{path}");
        assert!(
            label("autoLabel").ends_with("· sphere"),
            "{path}: {:?}",
            label("autoLabel")
        );
        assert!(
            label("fieldLabel").ends_with("· position"),
            "{path}: the control: {:?}",
            label("fieldLabel")
        );
        assert_eq!(c["sceneOption"], "scene (gouraud)", "{path}");
        assert_eq!(c["emptied"]["invalid"], true, "{path}: {c:#}");
        assert_eq!(
            c["unchanged"], true,
            "{path}: an empty field changed the scene"
        );
        assert_eq!(c["left"]["invalid"], false, "{path}");
        assert_eq!(c["left"]["reverted"], true, "{path}");
        assert_eq!(c["left"]["value"], "1", "{path}: not the scene's value");
        let listed = c["listed"].as_array().unwrap();
        assert_eq!(listed.len(), 1, "{path}: {listed:?}");
        assert_eq!(listed[0]["path"], "lights[0].attenuation.constant");
        assert_eq!(listed[0]["label"], "light 0 · attenuation c", "{path}");
        assert!(listed[0]["text"]
            .as_str()
            .unwrap()
            .starts_with("light 0 · attenuation c · lights[0].attenuation.constant: "));
        assert_eq!(
            c["focused"]["path"], "lights[0].attenuation.constant",
            "{path}: {c:#}"
        );
        assert_eq!(c["focused"]["tab"], "panels");
        let sliders: Vec<&str> = c["sliders"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        for want in [
            "objects[0].material.shininess",
            "objects[0].material.ks",
            "render.error_budget",
        ] {
            assert!(
                sliders.contains(&want),
                "{path}: no slider for {want}: {sliders:?}"
            );
        }
        assert_eq!(
            c["slid"]["shininess"].as_f64(),
            Some(100.0),
            "{path}: {c:#}"
        );
        assert_eq!(vec3(&c["slid"]["ks"]), [0.25; 3], "{path}");
        assert_eq!(c["shownShininess"], "100", "{path}");
        assert_eq!(c["gltfRow"]["source"], true, "{path}: {c:#}");
        assert_eq!(c["gltfRow"]["file"], true, "{path}");
        // Issue 24, item 11: a model at once, no error before a source is chosen.
        assert_eq!(
            c["gltfRow"]["mesh"],
            serde_json::json!({"gltf": "builtin:uv-sphere"}),
            "{path}: {c:#}"
        );
        assert_eq!(
            c["gltfRow"]["errors"],
            serde_json::json!([]),
            "{path}: {c:#}"
        );
        let value = &c["valueMarks"][0];
        assert_eq!(
            value["path"], "objects[0].material.shininess",
            "{path}: {c:#}"
        );
        assert_eq!(value["line"], c["expectedValueLine"], "{path}: {c:#}");
        assert!(
            c["valueShown"].as_u64().unwrap() >= 1,
            "{path}: the editor shows no mark"
        );
        let syntax = c["syntaxMarks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["path"] == "$")
            .expect("a syntax mark");
        assert_eq!(syntax["line"], c["expectedSyntaxLine"], "{path}: {c:#}");
        assert_ne!(
            c["expectedValueLine"], c["expectedSyntaxLine"],
            "the control needs two lines"
        );
        assert!(c["jsonListed"].as_u64().unwrap() >= 1, "{path}");
        let after = &c["afterRevert"];
        assert_eq!(
            (after["marks"].as_u64(), after["shown"].as_u64()),
            (Some(0), Some(0)),
            "{path}: {after:#}"
        );
        assert_eq!(
            (after["json"].as_u64(), after["scene"].as_u64()),
            (Some(0), Some(0)),
            "{path}: stale errors: {after:#}"
        );
        assert_eq!(
            after["same"], true,
            "{path}: the editor did not go back to the scene"
        );
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// Every screen (issue 13, item 6): at 420 px, 1920 px and on a 2× display nothing of the
/// header or the frame is outside the viewport, the frame fits the window's height, grows past
/// the scene's 512 px where there is room, and is sharp: one canvas pixel per device pixel
/// (measured on the 2× display: 1248 canvas pixels for 624 CSS px; a frame drawn at the
/// scene's size, 512, stretched over them would fail); what Validate and Save PNG read is
/// still the scene's own size. Screenshots: tests/output/browser/screen-*.png.
#[test]
fn the_frame_fits_every_screen_sharply_and_reads_at_the_scenes_size() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "screens");
        for name in ["narrow", "wide", "retina"] {
            let r = &c[name];
            let z = &r["size"];
            let dpr = r["dpr"].as_f64().unwrap();
            assert_eq!(r["outside"], Value::Array(vec![]), "{path} {name}: {r:#}");
            let (w, h) = (z["width"].as_f64().unwrap(), z["height"].as_f64().unwrap());
            let (cw, ch) = (
                z["cssWidth"].as_f64().unwrap(),
                z["cssHeight"].as_f64().unwrap(),
            );
            assert!(
                (w - cw * dpr).abs() <= 1.0 && (h - ch * dpr).abs() <= 1.0,
                "{path} {name}: not sharp: {z:#}"
            );
            assert!(
                z["right"].as_f64().unwrap() <= r["width"].as_f64().unwrap(),
                "{path} {name}: {z:#}"
            );
            assert!(
                z["bottom"].as_f64().unwrap() <= r["height"].as_f64().unwrap(),
                "{path} {name}: taller than the window: {z:#}"
            );
            let image = [
                r["image"]["width"].as_u64().unwrap(),
                r["image"]["height"].as_u64().unwrap(),
            ];
            let captured = [
                r["captured"][0].as_u64().unwrap(),
                r["captured"][1].as_u64().unwrap(),
            ];
            assert_eq!(
                captured, image,
                "{path} {name}: Validate reads another size"
            );
        }
        assert!(
            c["wide"]["size"]["cssWidth"].as_f64().unwrap() > 512.0,
            "{path}: the frame does not grow: {c:#}"
        );
        assert!(
            c["narrow"]["size"]["cssWidth"].as_f64().unwrap() <= 420.0 - 24.0,
            "{path}: {c:#}"
        );
        assert!(
            c["retina"]["size"]["width"].as_f64().unwrap()
                > 1.9 * c["retina"]["size"]["cssWidth"].as_f64().unwrap(),
            "{path}: {c:#}"
        );
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// Examples (issue 13, item 9): every example that compares objects (more than one that is not
/// a floor) labels each of them on the frame, inside it; an example of one object (and a floor)
/// shows none (the control); the spot examples say there are no shadows; "Phong vs
/// Blinn–Phong" shows the scene under both models, labelled, each frame matching the server's
/// render of its model within Validate's tolerance — and not the other model's (the control);
/// an edit draws them again, another scene takes them away.
#[test]
fn examples_label_their_objects_and_phong_vs_blinn_shows_both() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "examples");
        if path == "webgl" {
            // WebGL2 draws upside down and the page flips the canvas back: the case item 3 is
            // about, so the control below runs.
            assert!(
                c["examples"]
                    .as_object()
                    .unwrap()
                    .values()
                    .all(|ex| ex["shown"]["flipped"] == true),
                "{path}: the WebGL2 canvas is not flipped"
            );
        }
        for (id, ex) in c["examples"].as_object().unwrap() {
            let solid = ex["objects"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|k| *k != "plane")
                .count();
            let shown = ex["shown"]["labels"].as_array().unwrap();
            if solid > 1 {
                let labels = ex["labels"]
                    .as_array()
                    .unwrap_or_else(|| panic!("{path}: {id} has no labels"));
                assert_eq!(
                    labels.len(),
                    ex["objects"].as_array().unwrap().len(),
                    "{path}: {id}"
                );
                let want: Vec<(usize, &str)> = labels
                    .iter()
                    .enumerate()
                    .filter_map(|(i, l)| l.as_str().map(|l| (i, l)))
                    .collect();
                assert_eq!(
                    want.len(),
                    solid,
                    "{path}: {id}: a solid object has no label"
                );
                let got: Vec<(usize, &str)> = shown
                    .iter()
                    .map(|l| {
                        (
                            l["object"].as_u64().unwrap() as usize,
                            l["text"].as_str().unwrap(),
                        )
                    })
                    .collect();
                assert_eq!(got, want, "{path}: {id}");
                assert!(
                    shown.iter().all(|l| l["inside"] == true),
                    "{path}: {id}: a label outside the frame: {shown:?}"
                );
                // Issue 24, item 3: painted on top of the frame, the flipped (WebGL2) canvas
                // too; the control (the label layer without its stacking order) is covered.
                assert!(
                    shown.iter().all(|l| l["topmost"] == true),
                    "{path}: {id}: a label under the canvas: {shown:?}"
                );
                if ex["shown"]["flipped"] == true {
                    assert_eq!(
                        ex["shown"]["control"], false,
                        "{path}: {id}: the control is on top too, so the check cannot fail"
                    );
                }
            } else {
                assert!(shown.is_empty(), "{path}: {id} shows labels: {shown:?}");
            }
            if id.starts_with("spot") {
                assert!(
                    ex["shown"]["note"].as_str().unwrap().contains("No shadows"),
                    "{path}: {id}: {ex:#}"
                );
            }
        }
        let variants = c["variants"].as_array().unwrap();
        assert_eq!(variants.len(), 2, "{path}: {c:#}");
        let image = |v: &Value, key: &str| load_png(Path::new(v[key].as_str().unwrap()));
        for (v, other) in [(&variants[0], &variants[1]), (&variants[1], &variants[0])] {
            let model = v["specular"].as_str().unwrap();
            let word = if model == "phong" {
                "Phong: "
            } else {
                "Blinn–Phong: "
            };
            assert!(
                v["caption"].as_str().unwrap().starts_with(word),
                "{path}: {v:#}"
            );
            let (_, _, verdict) = judge(&v["scene"], &image(v, "server"), &image(v, "file"));
            verdict.unwrap_or_else(|e| panic!("{path}: the {model} variant: {e}"));
            let (_, _, control) = judge(&v["scene"], &image(other, "server"), &image(v, "file"));
            assert!(
                control.is_err(),
                "{path}: the {model} variant also matches the other model"
            );
        }
        assert_eq!(c["redrawn"]["changed"], true, "{path}: {c:#}");
        assert_eq!(vec3(&c["redrawn"]["kd"]), [0.6, 0.6, 0.1], "{path}");
        assert_eq!(c["afterCode"]["hidden"], true, "{path}");
        assert_eq!(c["afterCode"]["labels"], 0, "{path}");
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
    }
}

/// Issue 13, readable shader errors: in the Shader tab, a validation error names the
/// expressions and types (naga's own message would hold `[N]` handles) at the line of the
/// expression, and a missing `;` is shown at the end of the line lacking it, not at the next.
#[test]
fn shader_errors_name_expressions_and_types_and_a_missing_semicolon_is_placed_on_its_line() {
    // The control for the handle check: naga's wording for a wrong return type.
    assert!(holds_handle(
        "The `return` expression Some([11]) does not match the declared return type Some([2])"
    ));
    assert!(!holds_handle("Argument 1 to Pow, member[x]"));
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "readable-errors");
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
        for (edit, wanted) in [
            (
                "returnType",
                &[
                    "`vec2<f32>(denominator)` of type vec2<f32>",
                    "declared return type f32",
                    "'attenuation_factor'",
                ][..],
            ),
            (
                "binary",
                &["Add can't work with `vec3<f32>(1.0)` of type vec3<f32> and `vec2<f32>(1.0)` of type vec2<f32>"][..],
            ),
        ] {
            let e = &c[edit];
            assert_eq!(e["found"], true, "{path} {edit}: the line to edit: {e:#}");
            let d = &e["diagnostics"][0];
            let message = d["message"].as_str().unwrap_or_default();
            assert!(!holds_handle(message), "{path} {edit}: a handle: {e:#}");
            for w in wanted {
                assert!(message.contains(w), "{path} {edit}: {w:?} in {e:#}");
            }
            assert_eq!(d["line"], e["expectedLine"], "{path} {edit}: {e:#}");
            assert_eq!(d["editorLine"], e["expectedLine"], "{path} {edit}: {e:#}");
            let listed = e["listed"][0]["text"].as_str().unwrap_or_default();
            assert!(listed.contains(message), "{path} {edit}: the list shows it: {e:#}");
        }
        let e = &c["semicolon"];
        assert_eq!(e["found"], true, "{path}: the line to edit: {e:#}");
        let d = &e["diagnostics"][0];
        assert_eq!(
            e["diagnostics"].as_array().map(Vec::len),
            Some(1),
            "{path}: {e:#}"
        );
        assert!(
            d["message"]
                .as_str()
                .unwrap_or_default()
                .contains("expected `;` at the end of this line"),
            "{path}: {e:#}"
        );
        // The edited line, just after its last character; naga's own place was the next line.
        assert_ne!(e["expectedLine"], e["nextLine"]);
        assert_eq!(d["line"], e["expectedLine"], "{path}: {e:#}");
        assert_eq!(d["editorLine"], e["expectedLine"], "{path}: {e:#}");
        assert_eq!(d["column"], e["endColumn"], "{path}: {e:#}");
        assert_eq!(d["editorColumn"], e["endColumn"], "{path}: {e:#}");
        assert_eq!(e["listed"][0]["line"], e["expectedLine"], "{path}: {e:#}");
    }
}

/// The numbers in a shown value, in order (`(0.123, -0.456, 1.000)`, `rgb(1, 2, 3)`, `0.5`).
fn numbers_in(text: &str) -> Vec<f64> {
    text.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|t| t.parse().ok())
        .collect()
}

/// Every number in a JSON value, in order (an object's keys sorted, as serde_json keeps them).
fn numbers_of(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Number(n) => out.push(n.as_f64().unwrap()),
        Value::Array(a) => a.iter().for_each(|v| numbers_of(v, out)),
        Value::Object(o) => o.values().for_each(|v| numbers_of(v, out)),
        _ => {}
    }
}

/// Checks every term the panel showed (`s0.lights[0].l` → its text) against the f64
/// explanation (as `POST /api/explain` answers it) of the same scene and pixel: names equal,
/// numbers within the 3 decimals shown. Returns how many numbers were compared.
fn shown_terms_match(
    shown: &serde_json::Map<String, Value>,
    truth: &Value,
) -> Result<usize, String> {
    let mut compared = 0;
    for (term, text) in shown {
        let text = text.as_str().unwrap_or_default();
        if matches!(term.as_str(), "gpu" | "diff") {
            continue;
        }
        // `s0.lights[1].l` → samples[0] → lights[1] → l.
        let mut at = truth;
        for (k, part) in term.split('.').enumerate() {
            let (key, index) = match part.split_once('[') {
                Some((key, i)) => (key, i.trim_end_matches(']').parse::<usize>().ok()),
                None => (part, None),
            };
            at = if k == 0
                && key.starts_with('s')
                && key[1..].parse::<usize>().is_ok()
                && term.contains('.')
            {
                &at["samples"][key[1..].parse::<usize>().unwrap()]
            } else {
                &at[key]
            };
            if let Some(i) = index {
                at = &at[i];
            }
        }
        if term.ends_with(".reflection") {
            at = &at["term"];
        }
        if term.ends_with(".object") {
            at = &at["path"];
        }
        if let Value::String(s) = at {
            if s != text {
                return Err(format!("{term}: shown {text:?}, the truth {s:?}"));
            }
            continue;
        }
        let mut expected = Vec::new();
        numbers_of(at, &mut expected);
        let got = if text == "∞" {
            vec![]
        } else {
            numbers_in(text)
        };
        if expected.len() != got.len() {
            return Err(format!("{term}: shown {text:?}, the truth {at}"));
        }
        for (g, e) in got.iter().zip(&expected) {
            if (g - e).abs() > 5e-4 + 1e-9 {
                return Err(format!("{term}: shown {text:?}, the truth {at}"));
            }
            compared += 1;
        }
    }
    Ok(compared)
}

/// Whether an explanation shown has a light's terms.
fn terms_have_lights(r: &Value) -> bool {
    r["terms"]
        .as_object()
        .is_some_and(|t| t.keys().any(|k| k.contains("lights[")))
}

/// Explain a pixel (issue 13, item 10): a click on the default sphere and one on the background
/// open the equation at that pixel. Every number shown is the f64 explanation's (computed here
/// by the library for the page's scene and pixel, to the 3 decimals shown); its encoded value is
/// the reference image's pixel; the GPU value the page read is the server's render there within
/// the interior bound. Controls: the same shown numbers against a pixel 6 to the right do not
/// match; a drag orbits and explains nothing; the panel closes.
#[test]
fn a_clicked_pixel_is_explained_by_the_ground_truth_beside_what_the_gpu_drew() {
    use shadelab::reference::explain::explain;
    use shadelab::texture::{NoAssets, TextureLimits};
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "explain");
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
        let scene = shadelab::scene::parse_scene(c["canonical"].as_str().unwrap()).unwrap();
        let reference = shadelab::reference::render(&scene).unwrap();
        let server = load_png(Path::new(c["serverPng"].as_str().unwrap()));
        let mask = interior_mask(
            &serde_json::from_str(c["canonical"].as_str().unwrap()).unwrap(),
            interior_bound().mask_radius,
        );
        for name in ["sphere", "background", "scaled"] {
            let r = &c[name];
            assert!(
                r["scrollWidth"].as_f64().unwrap() <= r["viewport"].as_f64().unwrap(),
                "{path} {name}: the open panel makes the page scroll sideways"
            );
            assert_eq!(r["state"], "done", "{path} {name}: {r:#}");
            assert_eq!(r["hidden"], false);
            // Issue 24, item 5: in the window where it opened (1280 × 800 for the first, 420 px
            // wide for the last), and no sideways scroll to reach a term; the frame says a
            // click explains.
            assert_eq!(
                r["inView"], true,
                "{path} {name}: the explanation is out of sight"
            );
            assert_eq!(
                r["sideways"], false,
                "{path} {name}: the terms scroll sideways"
            );
            // Issue 24, item 5: no word broken across lines, no cell overflowing, no rule that
            // breaks words anywhere; at 420 px the lights are blocks of label / value rows.
            assert!(r["words"].as_u64().unwrap() > 20, "{path} {name}: {r:#}");
            assert_eq!(
                r["broken"],
                serde_json::json!([]),
                "{path} {name}: words broken across lines"
            );
            assert_eq!(
                r["overflowing"],
                serde_json::json!([]),
                "{path} {name}: cells whose text overflows"
            );
            assert_eq!(
                r["anywhere"], 0,
                "{path} {name}: cells that may break words anywhere"
            );
            eprintln!(
                "{path} {name}: {} px wide, the lights as {}, {} words in {} cells, none broken",
                r["width"], r["layout"], r["words"], r["cells"]
            );
            if name == "scaled" && terms_have_lights(r) {
                assert_eq!(
                    r["layout"], "blocks",
                    "{path}: at 420 px the lights are blocks"
                );
            }
            assert!(
                r["canvasTitle"].as_str().unwrap().contains("click a pixel"),
                "{path} {name}"
            );
            let (x, y): (u32, u32) = (
                r["x"].as_str().unwrap().parse().unwrap(),
                r["y"].as_str().unwrap().parse().unwrap(),
            );
            assert_eq!(
                serde_json::json!([x, y]),
                r["target"],
                "{path} {name}: the click's CSS point mapped to another pixel ({:#})",
                c["box"]
            );
            let e = explain(&scene, &NoAssets, &TextureLimits::default(), x, y).unwrap();
            let truth = e.to_json(&scene);
            let terms = r["terms"].as_object().unwrap();
            let compared = shown_terms_match(terms, &truth)
                .unwrap_or_else(|m| panic!("{path} {name} ({x}, {y}): {m}"));
            let px = reference.get_pixel(x, y).0;
            assert_eq!(
                e.encoded,
                [px[0], px[1], px[2]],
                "{path} {name}: not the reference's pixel"
            );
            assert_eq!(r["truth"], e.encoded.map(|c| c.to_string()).join(","));
            let seen = truth["samples"][0]["seen"].as_str().unwrap();
            let mut must = vec!["encoded", "linear", "s0.linear"];
            if name != "background" {
                assert_eq!(seen, "object", "{path}: the sphere pixel missed the sphere");
                must.extend([
                    "s0.object",
                    "s0.p",
                    "s0.n",
                    "s0.n_geometric",
                    "s0.v",
                    "s0.ambient",
                    "s0.diffuse",
                    "s0.specular",
                    "s0.emission",
                    "s0.lights[0].l",
                    "s0.lights[0].distance",
                    "s0.lights[0].attenuation",
                    "s0.lights[0].spot",
                    "s0.lights[0].n_dot_l",
                    "s0.lights[0].r",
                    "s0.lights[0].diffuse",
                    "s0.lights[0].specular",
                ]);
                // Lit: the light's terms are not zero (the check is not vacuous).
                assert!(
                    truth["samples"][0]["lights"][0]["n_dot_l"]
                        .as_f64()
                        .unwrap()
                        > 0.1
                );
                assert!(
                    truth["samples"][0]["lights"][0]["specular_factor"]
                        .as_f64()
                        .unwrap()
                        > 0.0
                );
            } else {
                assert_eq!(seen, "background", "{path}: {truth:#}");
                must.push("s0.background");
                assert!(
                    !terms.keys().any(|k| k.contains("lights")),
                    "{path}: lights on the background"
                );
            }
            for m in must {
                assert!(
                    terms.contains_key(m),
                    "{path} {name}: `{m}` is not shown: {terms:#?}"
                );
            }
            // The GPU value the page read, against the server's render of the same scene.
            let gpu: Vec<u8> = r["gpu"]
                .as_str()
                .unwrap()
                .split(',')
                .map(|v| v.parse().unwrap())
                .collect();
            let sp = server.get_pixel(x, y).0;
            let worst = (0..3).map(|i| gpu[i].abs_diff(sp[i])).max().unwrap();
            assert!(
                mask[(y * scene.image.width + x) as usize],
                "{path} {name}: pick a pixel away from the silhouette"
            );
            let bound = interior_bound().max_abs(false);
            assert!(
                worst <= bound,
                "{path} {name}: the GPU drew {gpu:?}, the server {sp:?} (bound {bound})"
            );
            eprintln!(
                "{path} {name} ({x}, {y}): {compared} shown numbers match the f64 explanation; truth {:?}, GPU {gpu:?}, server {:?}",
                e.encoded,
                &sp[..3]
            );
            // Control: the same shown numbers are not a neighbour's explanation.
            if name == "sphere" {
                let other =
                    explain(&scene, &NoAssets, &TextureLimits::default(), x + 6, y).unwrap();
                assert!(
                    shown_terms_match(terms, &other.to_json(&scene)).is_err(),
                    "{path}: the shown numbers also match pixel ({}, {y})",
                    x + 6
                );
            }
        }
        // The narrow screen shows the canvas smaller than its pixels: the mapping was exercised.
        let scaled = &c["scaled"]["box"];
        assert!(
            scaled["width"].as_f64().unwrap() < 0.9 * scaled["w"].as_f64().unwrap(),
            "{path}: the canvas was not scaled on the narrow screen: {scaled:#}"
        );
        assert_eq!(
            c["scaled"]["terms"], c["sphere"]["terms"],
            "{path}: the same pixel, explained alike"
        );
        // Control of the broken-word check: the old rule (overflow-wrap: anywhere) in a panel
        // held at 150 px breaks words, and the check finds them.
        let control = &c["control"];
        assert!(
            !control["broken"].as_array().unwrap().is_empty()
                && control["anywhere"].as_u64() > Some(0),
            "{path}: the control breaks no word: {control:#}"
        );
        eprintln!(
            "{path} explain control: {} broken words at 150 px with overflow-wrap: anywhere",
            control["broken"].as_array().unwrap().len()
        );
        assert_eq!(c["closed"]["hidden"], true, "{path}: {:#}", c["closed"]);
        assert_eq!(c["closed"]["state"], "closed");
        assert_eq!(
            c["dragged"]["moved"], true,
            "{path}: the drag did not orbit"
        );
        assert_eq!(
            c["dragged"]["hidden"], true,
            "{path}: a drag opened the explanation"
        );
        assert_eq!(c["dragged"]["state"], "closed");
    }
}

/// Whether a pixel within `r` of (x, y) is within 40 of colour `c` in every channel.
fn near_color(img: &RgbaImage, (x, y): (f64, f64), r: i64, c: [u8; 3]) -> bool {
    let (cx, cy) = (x.floor() as i64, y.floor() as i64);
    (-r..=r).any(|dy| {
        (-r..=r).any(|dx| {
            let (px, py) = (cx + dx, cy + dy);
            px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() && {
                let p = img.get_pixel(px as u32, py as u32).0;
                (0..3).all(|i| (i32::from(p[i]) - i32::from(c[i])).abs() <= 40)
            }
        })
    })
}

/// Pixels within 40 of colour `c` in every channel.
fn count_color(img: &RgbaImage, c: [u8; 3]) -> usize {
    img.pixels()
        .filter(|p| (0..3).all(|i| (i32::from(p.0[i]) - i32::from(c[i])).abs() <= 40))
        .count()
}

/// Issue 24, item 9: the frame's view toggles, clicked as a person clicks them, on both paths.
/// The lights' markers, the wireframe and the normals are drawn on the frame (each against the
/// frame without it) and not in what Validate and Save PNG read; a Phong term off is off in
/// both, and the frame then matches the server's render of the scene with that term darkened
/// at its light (the control: the frame with the term on does not); the view is kept in the
/// address and the share link, which reopens it; a word that names nothing is said.
#[test]
fn what_the_frame_shows_is_toggled_by_clicks_and_kept_in_the_link() {
    use shadelab::gpu::overlay::{LIGHT_COLOR, NORMAL_COLOR, WIREFRAME_COLOR};
    let s = suite();
    let rgb8 = |c: [f32; 3]| c.map(|v| (v * 255.0).round() as u8);
    for path in PATHS {
        let c = s.check(path, "view");
        assert_eq!(c["errors"], Value::Array(vec![]), "{path}: console errors");
        assert_eq!(c["inView"], true, "{path}: the toggles are not in view");
        let img = |name: &str| load_png(Path::new(c["files"][name].as_str().unwrap()));
        let plain = img("canvas-plain");
        // The light's marker where the light is, at the canvas's own size.
        let mut scene = shadelab::scene::parse_value(&c["scene"]).unwrap();
        scene.image.width = plain.width();
        scene.image.height = plain.height();
        let light = vec3(&c["scene"]["lights"][0]["position"]);
        let clip =
            shadelab::gpu::uniforms::view_projection(&scene) * glam::DVec3::from(light).extend(1.0);
        let at = (
            (clip.x / clip.w + 1.0) * 0.5 * f64::from(plain.width()),
            (1.0 - clip.y / clip.w) * 0.5 * f64::from(plain.height()),
        );
        let yellow = rgb8(LIGHT_COLOR);
        assert!(
            near_color(&img("canvas-lights"), at, 2, yellow),
            "{path}: no marker at {at:?}"
        );
        assert!(
            !near_color(&plain, at, 2, yellow),
            "{path}: yellow at {at:?} without the marker"
        );
        // The wireframe's black edges, the normals' cyan lines: many more than without.
        let black = rgb8(WIREFRAME_COLOR);
        let edges = count_color(&img("canvas-lights-wireframe"), black);
        let none = count_color(&img("canvas-lights"), black);
        // Measured: 9717 (WebGPU), 8780 (WebGL2) with it; 0 without.
        assert!(
            edges > none + 8500,
            "{path}: {edges} black pixels with the wireframe, {none} without"
        );
        let cyan = rgb8(NORMAL_COLOR);
        let normals = count_color(&img("canvas-normals"), cyan);
        // Measured: 5348 (WebGPU), 4923 (WebGL2).
        assert!(
            normals > 4800,
            "{path}: {normals} cyan pixels with the normals"
        );
        assert_eq!(
            count_color(&plain, cyan),
            0,
            "{path}: cyan without the normals"
        );
        // Off again is the frame as it was.
        assert!(
            img("canvas-plain-again") == plain,
            "{path}: the overlay left a trace"
        );
        // What Validate reads has no lines.
        assert!(
            img("captured-lights-wireframe") == img("captured-plain"),
            "{path}: the overlay is in the captured frame"
        );
        // Specular off: the frame is the server's render with every L_s at 0 (measured mean_abs
        // 0.0073 on both paths) …
        let server = img("server-no-specular");
        let (whole, interior, verdict) = judge(&c["scene"], &server, &img("captured-no-specular"));
        assert!(
            verdict.is_ok(),
            "{path}: specular off: {verdict:?}\n{whole:?}\n{interior:?}"
        );
        // … and the frame with it on is not (the control; measured mean_abs 0.161).
        let (_, _, control) = judge(&c["scene"], &server, &img("captured-plain"));
        assert!(
            control.is_err(),
            "{path}: the highlight does not change the frame"
        );
        // The view in the address, the page's data-view, the share link; reopened the same.
        assert_eq!(c["dataView"], "lights,-specular", "{path}");
        for link in ["address", "shareLink"] {
            assert!(
                c[link].as_str().unwrap().contains("view=lights,-specular"),
                "{path}: {link} {}",
                c[link]
            );
        }
        assert_eq!(c["reopened"]["view"], "lights,-specular", "{path}");
        assert_eq!(c["reopened"]["boxes"]["lights"], true, "{path}");
        assert_eq!(c["reopened"]["boxes"]["specular"], false, "{path}");
        assert_eq!(c["reopened"]["boxes"]["wireframe"], false, "{path}");
        assert!(
            img("canvas-reopened") == img("canvas-lights-no-specular"),
            "{path}: the link reopened another frame"
        );
        let bad = c["badBanner"].as_str().unwrap();
        assert!(bad.contains("“sparkles”"), "{path}: {bad:?}");
        assert_eq!(c["badView"], "lights", "{path}: the known word is kept");
    }
}

/// `img` with the rectangle `[x, y, w, h]` (CSS pixels, rounded outwards) taken from `from`.
fn patched(img: &RgbaImage, from: &RgbaImage, rect: &Value) -> RgbaImage {
    let r: Vec<f64> = rect
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let mut out = img.clone();
    let (w, h) = img.dimensions();
    let x0 = r[0].floor().max(0.0) as u32;
    let y0 = r[1].floor().max(0.0) as u32;
    let x1 = ((r[0] + r[2]).ceil() as u32).min(w);
    let y1 = ((r[1] + r[3]).ceil() as u32).min(h);
    for y in y0..y1 {
        for x in x0..x1 {
            out.put_pixel(x, y, *from.get_pixel(x, y));
        }
    }
    out
}

/// When the page's log (the driver's init script) saw `what` first, in ms from navigation.
fn logged(log: &Value, what: &str) -> Option<f64> {
    log.as_array()?
        .iter()
        .find(|e| e["what"] == what)
        .and_then(|e| e["t"].as_f64())
}

/// The first picture (issue 24, item 10): on `?frame=1` pages (a stored scene's `render.png`, a
/// `#scene=` link's `GET /api/render.png?scene=`, a link too long for that's `POST
/// /api/render`), with the renderer's download held back, the server's
/// render is shown while `body[data-state]` is still `loading`, labelled as the server's (the
/// label topmost at its centre), its bytes are the server's render of the scene, and the screen
/// shows them; released, the live frame replaces it (`data-placeholder=replaced`, the picture
/// gone) and matches it within the tolerance the suite judges every frame by. Control: the live
/// frame with the lights 3 % brighter fails against the same picture. On the full page, with
/// nothing held, the picture comes before the live frame, at the live frame's place and size;
/// control: with `/api/render` refused no picture is shown and the live frame still comes.
#[test]
fn the_first_picture_is_the_servers_render_labelled_then_the_live_frame() {
    let s = suite();
    let mut failures = Vec::new();
    for path in PATHS {
        let c = s.check(path, "first-picture");
        for (key, r) in c["held"].as_object().unwrap() {
            if key.ends_with("/brighter") {
                continue;
            }
            let name = r["scene"].as_str().unwrap();
            let shown = &r["shown"];
            let after = &r["after"];
            let what = format!("{path} {key}");
            assert_eq!(shown["state"], "loading", "{what}: {shown:#}");
            assert_eq!(shown["placeholder"], "shown", "{what}: {shown:#}");
            assert_eq!(shown["source"], "server", "{what}: {shown:#}");
            assert!(
                shown["label"]
                    .as_str()
                    .unwrap_or_default()
                    .contains("the server's render"),
                "{what}: the picture is not labelled as the server's: {shown:#}"
            );
            assert_eq!(shown["labelVisible"], true, "{what}: {shown:#}");
            // Where it came from: a stored scene's render.png; a link's GET, asked for by the
            // page's inline script (static/early-picture.js) before the modules.
            let src = shown["src"].as_str().unwrap_or_default();
            let from = if key.ends_with("/stored") {
                "/api/scenes/"
            } else {
                "/api/render.png?scene="
            };
            assert!(src.contains(from), "{what}: the picture came from {src}");
            assert_eq!(after["state"], "ready", "{what}: {after:#}");
            assert_eq!(after["placeholder"], "replaced", "{what}: {after:#}");
            assert_eq!(after["picture"], false, "{what}: the picture stayed");
            assert_eq!(after["label"], false, "{what}: the label stayed");
            let (shown_at, ready_at) = (
                logged(&after["log"], "picture"),
                logged(&after["log"], "state ready"),
            );
            assert!(
                matches!((shown_at, ready_at), (Some(a), Some(b)) if a < b),
                "{what}: the picture at {shown_at:?} ms, the live frame at {ready_at:?}"
            );
            assert!(
                r["errors"].as_array().unwrap().is_empty(),
                "{what}: console errors {}",
                r["errors"]
            );
            let server = load_png(&s.server[name]);
            let fetched = load_png(Path::new(r["fetched"].as_str().unwrap()));
            assert!(
                fetched == server,
                "{what}: the picture is not the server's render of the scene"
            );
            // What the screen showed is those pixels (outside the label).
            let picture = load_png(Path::new(r["picture"].as_str().unwrap()));
            let on_screen = patched(&picture, &server, &shown["labelRect"]);
            let m = metrics::compare(&server, &on_screen).unwrap();
            // A PNG shown at one CSS pixel a pixel, untagged sRGB: shown as it is (measured 0
            // on both paths); 1 for a rounding in the compositor.
            assert!(
                m.max_abs <= 1,
                "{what}: the screen did not show the server's render ({m})"
            );
            let live = load_png(Path::new(r["live"].as_str().unwrap()));
            let scene = &s.scenes[name];
            // Measured 2026-12-22, both paths: point-phong FLIP 0.0008, mean_abs 0.009, 0.006 %
            // over 2; diffuse-map FLIP 0.0075, mean_abs 0.11, 0.38 % over 2 (the bounds are the
            // suite's: static/tolerance.json). The control, 3 % brighter: FLIP 0.025 / 0.030,
            // 1.7 % / 5.5 % over 2.
            let (m, interior, verdict) = judge(scene, &on_screen, &live);
            eprintln!(
                "{what}: picture vs live frame: flip {:.4} mean_abs {:.4} pct_over_2 {:.3} interior max {}",
                m.flip_mean, m.mean_abs, m.pct_over_2, interior.max_abs
            );
            if let Err(e) = verdict {
                failures.push(format!(
                    "{what}: the live frame jumps from the picture: {e}"
                ));
            }
            let brighter = load_png(Path::new(
                c["held"][format!("{name}/brighter")]["live"]
                    .as_str()
                    .unwrap(),
            ));
            let (m, _, verdict) = judge(scene, &on_screen, &brighter);
            if verdict.is_ok() {
                failures.push(format!(
                    "{what}: the control, the live frame 3 % brighter, passed against the picture ({m})"
                ));
            }
        }
        // A link too long for a request line: posted instead (a blob: URL).
        let long = &c["long"];
        assert!(
            long["length"].as_u64().is_some_and(|n| n > 6000),
            "{path}: {long:#}"
        );
        assert_eq!(long["placeholder"], "shown", "{path}: {long:#}");
        assert!(
            long["src"].as_str().is_some_and(|s| s.starts_with("blob:")),
            "{path}: the long link's picture: {long:#}"
        );
        assert!(
            long["errors"].as_array().unwrap().is_empty(),
            "{path}: {long:#}"
        );
        let page = &c["page"];
        assert_eq!(page["state"], "ready", "{path}: {page:#}");
        assert_eq!(page["placeholder"], "replaced", "{path}: {page:#}");
        let log = &page["log"];
        let (shown_at, ready_at) = (logged(log, "picture"), logged(log, "state ready"));
        eprintln!("{path} /: the picture at {shown_at:?} ms, the live frame at {ready_at:?} ms");
        assert!(
            matches!((shown_at, ready_at), (Some(a), Some(b)) if a < b),
            "{path} /: the picture at {shown_at:?} ms, the live frame at {ready_at:?}: {log:#}"
        );
        let rect = |what: &str| -> Vec<f64> {
            log.as_array()
                .unwrap()
                .iter()
                .find(|e| e["what"] == what)
                .and_then(|e| e["rect"].as_array())
                .map(|r| r.iter().map(|v| v.as_f64().unwrap()).collect())
                .unwrap_or_default()
        };
        let (picture, frame) = (rect("picture"), rect("state ready"));
        assert!(
            picture.len() == 4
                && frame.len() == 4
                && picture
                    .iter()
                    .zip(&frame)
                    .all(|(a, b)| (a - b).abs() <= 1.0),
            "{path} /: the picture at {picture:?}, the live frame at {frame:?}: it jumps"
        );
        let refused = &c["refused"];
        assert_eq!(refused["state"], "ready", "{path}: {refused:#}");
        assert!(
            logged(&refused["log"], "picture").is_none() && refused["placeholder"].is_null(),
            "{path}: with /api/render refused a picture was still shown: {refused:#}"
        );
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The layout of issue 24, item 11 (the page as a person sizes the window): at 1280 × 800 the
/// header is one row (its children grouped by their vertical extent); at 1920 × 1080 the panel
/// starts where the frame ends; at 420 px the header is at most two rows and every colour's (and
/// vector's) three numbers share one row. Controls: the same measures on a header narrowed to
/// 700 px (more than one row), on the old columns at 1920 px (the gap back), on a triplet let
/// wrap in 120 px (split).
#[test]
fn the_header_is_one_row_the_panel_meets_the_frame_and_triplets_stay_whole() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "layout-fit");
        let rows = |w: &str| c[w]["headerRows"].as_u64().unwrap();
        assert_eq!(rows("1280"), 1, "{path} 1280: {:#}", c["1280"]);
        assert!(rows("420") <= 2, "{path} 420: {:#}", c["420"]);
        let gap = c["1920"]["gap"].as_f64().unwrap();
        // The grid's own gap is 12 px (measured 12 on both paths).
        assert!(
            (0.0..=13.0).contains(&gap),
            "{path} 1920: {gap} px between the frame and the panel: {:#}",
            c["1920"]
        );
        for w in ["1280", "1920", "420"] {
            assert!(
                c[w]["scrollWidth"].as_u64().unwrap() <= w.parse::<u64>().unwrap(),
                "{path} {w}: the page scrolls sideways: {:#}",
                c[w]
            );
        }
        let triplets = c["420"]["triplets"].as_array().unwrap();
        assert!(
            triplets.len() >= 10,
            "{path} 420: only {} triplets measured",
            triplets.len()
        );
        assert_eq!(
            c["420"]["split"],
            Value::Array(vec![]),
            "{path} 420: triplets split over rows"
        );
        // Measured 2026-12-22 on WebGL2 (the longer badge): 1 row at 1280 px, 2 at 420 px, a
        // 12 px gap at 1920 px, no triplet split (issue 24 found 2 rows, 4 rows, about 290 px,
        // 2 + 1); the controls measured 2 rows, a 289 px gap and 1 split.
        let controls = &c["controls"];
        assert!(
            controls["narrowHeader"].as_u64().unwrap() > 1,
            "{path}: a 700 px header measured one row: {controls:#}"
        );
        assert!(
            controls["oldColumns"].as_f64().unwrap() > 100.0,
            "{path}: the old columns measured no gap: {controls:#}"
        );
        assert!(
            controls["squeezed"].as_u64().unwrap() >= 1,
            "{path}: a squeezed triplet measured whole: {controls:#}"
        );
        assert!(
            c["errors"].as_array().unwrap().is_empty(),
            "{path}: {}",
            c["errors"]
        );
    }
}

/// The console (issue 24, item 11), every message of a load with both editors shown, and of a
/// reload in the same tab: CodeMirror never warns "Modifier function used at start of tag" (a
/// stream token naming a modifier as its tag); on WebGPU nothing says "No available adapters.";
/// on WebGL2 the browser's own warning comes once, on the tab's first load (the page asks for an
/// adapter once; wgpu used to ask again: two), and not on the reload; each load says once, as
/// information, that it draws with WebGL2 and why. Control: the collector does see that
/// warning of the browser's on the first WebGL2 load.
#[test]
fn the_console_says_once_that_there_is_no_webgpu_adapter_and_the_editor_does_not_warn() {
    let s = suite();
    for path in PATHS {
        let c = s.check(path, "console");
        for load in c["loads"].as_array().unwrap() {
            let which = load["load"].as_str().unwrap();
            assert_eq!(load["state"], "ready", "{path} {which}: {load:#}");
            let messages = load["messages"].as_array().unwrap();
            let count = |text: &str, kind: Option<&str>| {
                messages
                    .iter()
                    .filter(|m| m["text"].as_str().unwrap_or_default().contains(text))
                    .filter(|m| kind.is_none_or(|k| m["type"] == k))
                    .count()
            };
            assert_eq!(
                count("Modifier function used at start of tag", None),
                0,
                "{path} {which}: {messages:#?}"
            );
            let errors = count("", Some("error"));
            assert_eq!(errors, 0, "{path} {which}: {messages:#?}");
            // The browser's own warning (the page's information line quotes it).
            let refused = count("No available adapters.", Some("warning"));
            let told = count("drawing with WebGL2", Some("info"));
            if path == "webgpu" {
                assert_eq!((refused, told), (0, 0), "{path} {which}: {messages:#?}");
            } else {
                let expected = if which == "first" { 1 } else { 0 };
                assert_eq!(refused, expected, "{path} {which}: {messages:#?}");
                assert_eq!(told, 1, "{path} {which}: {messages:#?}");
            }
        }
    }
}
