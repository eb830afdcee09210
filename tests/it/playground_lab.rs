//! The server's side of the playground's Lab tab (docs/playground.md): `/lab/` serving a real
//! `shadelab lab` output directory read-only, `/api/compare` against the f64 ground truth, and
//! `/api/lab/chart`. No browser: tests/browser.rs drives the tab itself.

use crate::lab_support;
use crate::server_support;

use base64::Engine as _;
use serde_json::{json, Value};
use server_support::{client, decode_png, error_body, post_json, scene, Server};

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn unb64(v: &Value) -> Vec<u8> {
    base64::engine::general_purpose::STANDARD
        .decode(v.as_str().expect("a base64 string"))
        .expect("valid base64")
}

fn lab_server(name: &str) -> (Server, &'static std::path::Path) {
    let dir = lab_support::lab_output().unwrap_or_else(|e| panic!("{e}"));
    let arg = dir.to_str().expect("a UTF-8 path").to_string();
    (Server::start(name, &["--lab", &arg, "--workers", "1"]), dir)
}

fn get(server: &Server, path: &str) -> reqwest::blocking::Response {
    client()
        .get(server.url(path))
        .send()
        .unwrap_or_else(|e| panic!("GET {path}: {e}"))
}

#[test]
fn lab_files_are_served_read_only_and_escapes_are_refused() {
    let (server, dir) = lab_server("lab-files");
    let results = lab_support::results(dir);
    assert!(!results.rows.is_empty(), "the lab run has no rows");

    // results.json: the run's own bytes, as JSON, never cached.
    let r = get(&server, "/lab/results.json");
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "application/json");
    assert_eq!(r.headers()["cache-control"], "no-cache");
    let served = r.bytes().unwrap();
    assert_eq!(
        served.as_ref(),
        std::fs::read(dir.join("results.json")).unwrap()
    );

    // The report keeps its own inline styles and nothing else runs; other pages keep the
    // site's policy (which has no 'unsafe-inline').
    let r = get(&server, "/lab/report.html");
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["content-type"], "text/html; charset=utf-8");
    let policy = r.headers()["content-security-policy"].to_str().unwrap();
    assert!(
        policy.contains("style-src 'unsafe-inline'") && policy.contains("default-src 'none'"),
        "{policy}"
    );
    let site = get(&server, "/lab/results.json");
    let site = site.headers()["content-security-policy"].to_str().unwrap();
    assert!(!site.contains("unsafe-inline"), "{site}");

    // Each row's frame and heatmap decode, at the same size.
    for row in results.rows.iter().take(4) {
        let mut sizes = Vec::new();
        for file in [&row.image, &row.diff] {
            let r = get(&server, &format!("/lab/{file}"));
            assert_eq!(r.status(), 200, "{file}");
            assert_eq!(r.headers()["content-type"], "image/png", "{file}");
            sizes.push(decode_png(&r.bytes().unwrap()).dimensions());
        }
        assert_eq!(sizes[0], sizes[1], "{row:?}");
    }

    // The index lists every chart PNG of charts/, with its sidecar; each decodes.
    let index: Value = get(&server, "/api/lab").json().unwrap();
    assert_eq!(index["served"], true, "{index}");
    let on_disk = std::fs::read_dir(dir.join("charts"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "png"))
        })
        .count();
    let charts = index["charts"].as_array().unwrap();
    assert!(on_disk > 0, "the lab run wrote no charts");
    assert_eq!(charts.len(), on_disk, "{index}");
    for c in charts {
        let r = get(&server, c["png"].as_str().unwrap());
        assert_eq!(r.status(), 200, "{c}");
        let png = decode_png(&r.bytes().unwrap());
        if let Some(sidecar) = c["sidecar"].as_str() {
            let s: Value = get(&server, sidecar).json().unwrap();
            assert_eq!(s["width"].as_u64(), Some(png.width() as u64), "{c}");
            assert_eq!(s["height"].as_u64(), Some(png.height() as u64), "{c}");
        }
    }
    let info: Value = get(&server, "/api/info").json().unwrap();
    assert_eq!(info["lab"]["served"], true, "{info}");

    // Escapes: `..` (with an encoded `/` in the same segment, so no client resolves it as a
    // dot segment), an absolute path, a symbolic link inside the directory leading out of it.
    let outside = std::env::temp_dir().join(format!("shadelab-outside-{}", std::process::id()));
    std::fs::write(&outside, "{\"secret\": true}").unwrap();
    let link = dir.join("leak.json");
    let _ = std::fs::remove_file(&link);
    std::os::unix::fs::symlink(&outside, &link).unwrap();
    for path in [
        "/lab/%2e%2e%2fCargo.toml",
        "/lab/charts/..%2f..%2fCargo.toml",
        "/lab/..%2fCargo.toml",
        "/lab/%2fetc%2fpasswd",
        "/lab/leak.json",
    ] {
        let (status, body) = error_body(get(&server, path));
        assert!(
            status == 400,
            "{path} was not refused: {status} {body}; log:\n{}",
            server.log_tail()
        );
    }
    let _ = std::fs::remove_file(&link);
    let _ = std::fs::remove_file(&outside);
    // Missing files and other extensions are 404, and nothing is writable.
    assert_eq!(get(&server, "/lab/nothing.png").status(), 404);
    let r = client()
        .post(server.url("/lab/results.json"))
        .body("{}")
        .send()
        .unwrap();
    assert_eq!(r.status(), 405);
}

#[test]
fn without_a_lab_directory_nothing_is_served_and_info_says_so() {
    let server = Server::start("lab-none", &["--no-lab", "--workers", "1"]);
    let info: Value = get(&server, "/api/info").json().unwrap();
    assert_eq!(info["lab"]["served"], false, "{info}");
    let index: Value = get(&server, "/api/lab").json().unwrap();
    assert_eq!(index["served"], false);
    assert!(index["how"].as_str().unwrap().contains("shadelab lab"));
    assert_eq!(error_body(get(&server, "/lab/results.json")).0, 404);
}

#[test]
fn compare_against_the_reference_measures_the_f64_ground_truth() {
    let server = Server::start("lab-compare", &["--no-lab", "--workers", "1"]);
    let s = scene(96, 96, 0.1);
    let text = s.to_string();
    let reference = post_json(&server, "/api/reference", &text).bytes().unwrap();
    let gpu = post_json(&server, "/api/render", &text).bytes().unwrap();
    let compare = |png: &[u8], against: Option<&str>| -> Value {
        let mut body = json!({"scene": s, "png": b64(png)});
        if let Some(a) = against {
            body["against"] = a.into();
        }
        let r = post_json(&server, "/api/compare", &body.to_string());
        assert_eq!(r.status(), 200, "log:\n{}", server.log_tail());
        r.json().unwrap()
    };
    // The ground truth against itself: exact.
    let same = compare(&reference, Some("reference"));
    assert_eq!(same["metrics"]["max_abs"], 0, "{same}");
    assert_eq!(same["against"], "reference");
    assert_eq!(unb64(&same["reference_png"]), reference.to_vec());
    // The GPU's frame: what the library's metrics say between the two images.
    let gpu_vs_truth = compare(&gpu, Some("reference"));
    let expected = shadelab::metrics::compare(&decode_png(&reference), &decode_png(&gpu)).unwrap();
    assert_eq!(
        gpu_vs_truth["metrics"]["max_abs"].as_u64(),
        Some(expected.max_abs as u64)
    );
    assert!(
        (gpu_vs_truth["metrics"]["flip_mean"].as_f64().unwrap() - expected.flip_mean).abs() < 1e-9,
        "{gpu_vs_truth} vs {expected}"
    );
    assert!(expected.max_abs > 0, "the GPU frame is not the f64 one");
    let heatmap = decode_png(&unb64(&gpu_vs_truth["diff_png"]));
    assert_eq!(heatmap.dimensions(), (96, 96));
    // The default stays the server's GPU render: its own frame matches it exactly.
    let gpu_vs_gpu = compare(&gpu, None);
    assert_eq!(gpu_vs_gpu["metrics"]["max_abs"], 0, "{gpu_vs_gpu}");
    assert_eq!(compare(&gpu, Some("server"))["metrics"]["max_abs"], 0);
    // Another method and tessellation share the one reference (same cached ground truth).
    let mut coarse = s.clone();
    coarse["objects"][0]["mesh"]["sphere"]["segments"] = 8.into();
    coarse["render"] = json!({"shading": "flat"});
    let r = post_json(
        &server,
        "/api/compare",
        &json!({"scene": coarse, "png": b64(&reference), "against": "reference"}).to_string(),
    );
    let shared: Value = r.json().unwrap();
    assert_eq!(shared["reference_id"], same["reference_id"], "{shared}");

    // Negative control: a deliberately wrong frame (the reference of another scene: the light
    // on the other side) gets a large error.
    let mut other = s.clone();
    other["lights"][0]["position"] = json!([-2, -2, 3]);
    let wrong = post_json(&server, "/api/reference", &other.to_string())
        .bytes()
        .unwrap();
    let bad = compare(&wrong, Some("reference"));
    let flip = bad["metrics"]["flip_mean"].as_f64().unwrap();
    eprintln!(
        "flip_mean against the reference: the GPU frame {}, a wrong frame {flip}",
        gpu_vs_truth["metrics"]["flip_mean"]
    );
    // Measured: the GPU frame 0.0053 against the reference, the wrong frame 0.160.
    assert!(flip > 0.15, "a wrong frame passed as close: {bad}");
    assert!(
        flip > 10.0 * gpu_vs_truth["metrics"]["flip_mean"].as_f64().unwrap(),
        "{bad}"
    );

    // A bad `against` names its path.
    let (status, body) = error_body(post_json(
        &server,
        "/api/compare",
        &json!({"scene": s, "png": b64(&gpu), "against": "truth"}).to_string(),
    ));
    assert_eq!(status, 422);
    assert_eq!(body["details"][0]["path"], "against", "{body}");
}

#[test]
fn the_chart_route_draws_a_png_with_a_marker_per_row() {
    let server = Server::start("lab-chart", &["--no-lab", "--workers", "1"]);
    let rows: Vec<Value> = ["flat", "gouraud", "phong"]
        .iter()
        .enumerate()
        .flat_map(|(m, method)| {
            (0..4).map(move |t| {
                json!({"method": method, "frame_ms": 10.0 + 5.0 * t as f64 + m as f64,
                       "flip_mean": 0.05 / (1.0 + t as f64 + m as f64), "label": format!("{method} {t}")})
            })
        })
        .collect();
    let r = post_json(
        &server,
        "/api/lab/chart",
        &json!({"title": "test", "rows": rows}).to_string(),
    );
    assert_eq!(r.status(), 200, "log:\n{}", server.log_tail());
    let chart: Value = r.json().unwrap();
    let png = decode_png(&unb64(&chart["png"]));
    assert_eq!(chart["width"].as_u64(), Some(png.width() as u64));
    assert_eq!(chart["height"].as_u64(), Some(png.height() as u64));
    let markers = chart["markers"].as_array().unwrap();
    assert_eq!(markers.len(), rows.len(), "a marker per row");
    for (i, m) in markers.iter().enumerate() {
        assert_eq!(m["row"].as_u64(), Some(i as u64));
        assert_eq!(m["method"], rows[i]["method"]);
        let (x, y) = (m["x"].as_f64().unwrap(), m["y"].as_f64().unwrap());
        assert!(
            x >= 0.0 && x < png.width() as f64 && y >= 0.0 && y < png.height() as f64,
            "{m}"
        );
    }
    // Drawn at the size it is shown: 594 CSS pixels (the Lab column at 1280 px) at 2 device
    // pixels a CSS pixel is a PNG 1188 wide, its markers in the PNG's pixels; the default is
    // the lab's 860 at 1.
    assert_eq!(chart["width"], 860, "{}", chart["scale"]);
    assert_eq!(chart["scale"], 1.0);
    let sized: Value = post_json(
        &server,
        "/api/lab/chart",
        &json!({"title": "test", "rows": rows, "budget": 0.01, "width": 594, "scale": 2.0})
            .to_string(),
    )
    .json()
    .unwrap();
    let png = decode_png(&unb64(&sized["png"]));
    assert_eq!((png.width(), sized["width"].as_u64()), (1188, Some(1188)));
    assert_eq!(sized["scale"], 2.0);
    assert_eq!(sized["height"].as_u64(), Some(png.height() as u64));
    for m in sized["markers"].as_array().unwrap() {
        let (x, y) = (m["x"].as_f64().unwrap(), m["y"].as_f64().unwrap());
        assert!(x < 1188.0 && y < png.height() as f64, "{m}");
    }
    // Every marker labelled, in PNG pixels, no two labels overlapping.
    let labels = sized["labels"].as_array().unwrap();
    assert_eq!(labels.len(), rows.len(), "{labels:#?}");
    let rect = |l: &Value| -> Vec<f64> {
        l["rect"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    for (i, a) in labels.iter().enumerate() {
        for b in &labels[i + 1..] {
            let (a, b) = (rect(a), rect(b));
            assert!(
                a[0] >= b[2] || b[0] >= a[2] || a[1] >= b[3] || b[1] >= a[3],
                "{a:?} {b:?}"
            );
        }
    }
    // Negative controls: no rows, a bad method, a negative time, a width or a scale out of
    // range are refused at their paths.
    for (body, path) in [
        (json!({"rows": rows, "width": 100}), "width"),
        (json!({"rows": rows, "width": 594, "scale": 0}), "scale"),
        (json!({"rows": []}), "rows"),
        (
            json!({"rows": [rows[0].clone(), {"method": "toon", "frame_ms": 1, "flip_mean": 0.1}]}),
            "$",
        ),
        (
            json!({"rows": [{"method": "flat", "frame_ms": -1, "flip_mean": 0.1}]}),
            "rows[0].frame_ms",
        ),
    ] {
        let (status, err) = error_body(post_json(&server, "/api/lab/chart", &body.to_string()));
        assert_eq!(status, 422, "{body}");
        assert_eq!(err["details"][0]["path"], path, "{err}");
    }
}
