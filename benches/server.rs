//! `cargo bench --bench server`: what `/api/render` costs over HTTP, end to end.
//!
//! Starts the release `shadelab serve` (default workers: one per core) and measures
//! - cold start: process start → the readiness line, and → the first PNG received;
//! - latency p50/p99 and throughput of `POST /api/render` at 256² and 512² with 1, 2 and 8
//!   concurrent clients, each sending the benchmark scene of `shadelab bench` (a 256×128
//!   sphere over a floor, 4 point lights) with `Cache-Control: no-cache`, so every request is
//!   a real render on a warm worker.
//!
//! Then, side by side, the same scene's PNG made the way server-side renders are usually made
//! today: headless Chromium opening its frame page (`/s/{id}?frame=1`) and taking a screenshot
//! (`web/bench/screenshot.mjs`: the `--screenshot` command line, playwright cold and warm, and a
//! page kept open), each capture compared with the server's PNG by the playground's tolerance.
//! The captures and a side-by-side picture (server | Chromium | FLIP error) go to
//! `target/tmp/bench-chromium/`. This part needs what the browser tests need (chromium,
//! `web/node_modules`, the wasm build: `scripts/build-web` runs first unless
//! `SHADELAB_SKIP_BUILD_WEB` is set); `SHADELAB_BENCH_NO_CHROMIUM=1` leaves it out.
//!
//! Prints Markdown tables (the ones in docs/server.md); with `SHADELAB_BENCH_WRITE_DOCS=1` the
//! latency table also goes into the README. `SHADELAB_BENCH_REQUESTS` sets the
//! requests per configuration (default 96 at 256², 48 at 512²); `SHADELAB_BENCH_CHROMIUM_RUNS`
//! the Chromium renders per configuration (default 5 cold, 3× that warm).

use image::RgbaImage;
use shadelab::metrics;
use shadelab::timing::ms;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

// The server tests' helper: `shadelab serve` on an ephemeral port with its own data folder,
// killed when dropped.
#[path = "../tests/server_support/mod.rs"]
mod server_support;
use server_support::Server;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh server (no rate limit, a queue of 64) and the time it took to print its readiness
/// line (store opened, every worker's device open). Its log keeps warnings only.
fn start(name: &str) -> (Server, Duration) {
    let start = Instant::now();
    let server = Server::try_start_in(
        &server_support::temp_dir(&format!("bench-{name}")),
        &["--rate", "0", "--queue", "64"],
        "warn",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    (server, start.elapsed())
}

fn scene_json(size: u32) -> String {
    shadelab::fixtures::bench_scene(size, 4).canonical_json()
}

/// One request: its latency, the worker's own render time (`x-render-ms`) and the PNG.
fn render(http: &reqwest::blocking::Client, base: &str, body: &str) -> (Duration, f64, Vec<u8>) {
    let start = Instant::now();
    let r = http
        .post(format!("{base}/api/render"))
        .header("content-type", "application/json")
        .header("cache-control", "no-cache")
        .body(body.to_string())
        .send()
        .expect("render request");
    assert_eq!(r.status(), 200, "render failed");
    let render_ms = r.headers()["x-render-ms"]
        .to_str()
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN);
    let png = r.bytes().expect("the PNG");
    assert!(png.starts_with(b"\x89PNG"));
    (start.elapsed(), render_ms, png.to_vec())
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Prints a line and keeps it for the README (`SHADELAB_BENCH_WRITE_DOCS`).
macro_rules! emit {
    ($doc:expr, $($arg:tt)*) => {{
        let line = format!($($arg)*);
        println!("{line}");
        $doc.push_str(&line);
        $doc.push('\n');
    }};
}

/// `SHADELAB_BENCH_WRITE_DOCS=1`: the latency table goes into the README between its
/// server-bench markers, with the command and the date.
fn write_docs(doc: &str) {
    let body = format!(
        "`SHADELAB_BENCH_WRITE_DOCS=1 cargo bench --bench server`, {}: the release server, \
         the 4-light bench scene, cache bypassed.\n\n{doc}",
        jiff::Timestamp::now().strftime("%Y-%m-%d")
    );
    shadelab::lab::docs::write_marked(
        &root().join("README.md"),
        "<!-- server-bench:begin -->",
        "<!-- server-bench:end -->",
        &body,
    )
    .expect("the README's server-bench section");
    eprintln!("wrote README.md");
}

fn main() {
    let mut doc = String::new();
    let requests_env: Option<usize> = std::env::var("SHADELAB_BENCH_REQUESTS")
        .ok()
        .and_then(|v| v.parse().ok());

    // Cold start: three fresh processes, the median.
    let mut cold = Vec::new();
    for run in 0..3 {
        let t0 = Instant::now();
        let (server, listening_after) = start(&format!("cold{run}"));
        let http = reqwest::blocking::Client::new();
        render(&http, &server.base, &scene_json(256));
        cold.push((listening_after, t0.elapsed()));
    }
    cold.sort();
    let (listening, first_png) = cold[1];

    let (server, _) = start("warm");
    let info: serde_json::Value = reqwest::blocking::get(format!("{}/api/info", server.base))
        .and_then(|r| r.json())
        .expect("info");
    emit!(
        doc,
        "adapter: {}; workers: {}; {} cores",
        info["adapter"].as_str().unwrap_or("?"),
        info["limits"]["workers"],
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    emit!(
        doc,
        "cold start (median of 3): listening after {:.0} ms, first 256² PNG after {:.0} ms\n",
        ms(listening),
        ms(first_png)
    );
    emit!(
        doc,
        "| size | clients | requests | p50 ms | p99 ms | throughput /s | render in worker, p50 ms |"
    );
    emit!(doc, "|---|---|---|---|---|---|---|");
    for size in [256u32, 512] {
        let body = scene_json(size);
        let total = requests_env.unwrap_or(if size == 256 { 96 } else { 48 });
        // Warm every worker: device, pipeline and mesh made once.
        let http = reqwest::blocking::Client::new();
        let warm: Vec<_> = (0..4)
            .map(|_| {
                let (base, body) = (server.base.clone(), body.clone());
                std::thread::spawn(move || render(&reqwest::blocking::Client::new(), &base, &body))
            })
            .collect();
        warm.into_iter().for_each(|h| {
            h.join().expect("warm-up");
        });
        render(&http, &server.base, &body);
        for clients in [1usize, 2, 8] {
            let per_client = total.div_ceil(clients);
            let start = Instant::now();
            let handles: Vec<_> = (0..clients)
                .map(|_| {
                    let (base, body) = (server.base.clone(), body.clone());
                    std::thread::spawn(move || {
                        let http = reqwest::blocking::Client::new();
                        (0..per_client)
                            .map(|_| render(&http, &base, &body))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            let results: Vec<(Duration, f64, Vec<u8>)> = handles
                .into_iter()
                .flat_map(|h| h.join().expect("client"))
                .collect();
            let wall = start.elapsed();
            let mut latencies: Vec<Duration> = results.iter().map(|r| r.0).collect();
            latencies.sort();
            let mut worker: Vec<f64> = results.iter().map(|r| r.1).collect();
            worker.sort_by(f64::total_cmp);
            emit!(
                doc,
                "| {size}² | {clients} | {} | {:.1} | {:.1} | {:.1} | {:.1} |",
                latencies.len(),
                ms(percentile(&latencies, 50.0)),
                ms(percentile(&latencies, 99.0)),
                latencies.len() as f64 / wall.as_secs_f64(),
                worker[worker.len() / 2]
            );
        }
    }

    if std::env::var_os("SHADELAB_BENCH_WRITE_DOCS").is_some() {
        write_docs(&doc);
    }
    if std::env::var_os("SHADELAB_BENCH_NO_CHROMIUM").is_some() {
        println!("\n(SHADELAB_BENCH_NO_CHROMIUM is set: the Chromium comparison is left out)");
        return;
    }
    let runs: usize = std::env::var("SHADELAB_BENCH_CHROMIUM_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5);
    chromium::side_by_side(&server.base, first_png, runs);
}

/// The same PNG from headless Chromium, beside `/api/render`.
mod chromium {
    use super::*;

    /// One way of getting the PNG: its timings and the picture shown for it.
    struct Way {
        label: String,
        times: Vec<Duration>,
        verdict: String,
        picture: Option<RgbaImage>,
    }

    fn prerequisites() {
        let chromium =
            std::env::var("SHADELAB_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
        let missing = [
            (chromium.as_str(), "Debian's chromium"),
            ("web/node_modules/playwright-core", "`npm ci` in web/"),
        ]
        .into_iter()
        .filter(|(path, _)| !root().join(path).exists())
        .map(|(path, what)| format!("{path} ({what})"))
        .collect::<Vec<_>>();
        assert!(
            missing.is_empty(),
            "the Chromium comparison needs {}: run scripts/setup, or set \
             SHADELAB_BENCH_NO_CHROMIUM=1 to leave it out",
            missing.join(", ")
        );
        if std::env::var_os("SHADELAB_SKIP_BUILD_WEB").is_none() {
            let status = Command::new(root().join("scripts/build-web"))
                .current_dir(root())
                .stdout(Stdio::null())
                .status()
                .expect("run scripts/build-web");
            assert!(status.success(), "scripts/build-web failed");
        }
        assert!(
            root().join("static/pkg/shadelab_web_bg.wasm").exists(),
            "static/pkg is missing: run scripts/build-web"
        );
    }

    /// The bench scene with a distinctive background: a capture that never drew is then told
    /// apart at once (its corner is black or white, not sky blue).
    fn scene(size: u32) -> String {
        let mut scene = shadelab::fixtures::bench_scene(size, 4);
        scene.image.background = [0.25, 0.5, 0.75];
        scene.canonical_json()
    }

    /// A capture judged against the server's PNG by the playground's tolerance.
    struct Verdict {
        same: bool,
        text: String,
    }

    fn judge(server: &RgbaImage, capture: &RgbaImage) -> Verdict {
        let bad = |text: String| Verdict { same: false, text };
        if capture.dimensions() != server.dimensions() {
            let (w, h) = capture.dimensions();
            return bad(format!("**wrong size** {w}×{h}"));
        }
        let corner = |img: &RgbaImage| {
            let p = img.get_pixel(0, 0).0;
            [p[0], p[1], p[2]]
        };
        let (c, s) = (corner(capture), corner(server));
        if c.iter().zip(s).any(|(a, b)| a.abs_diff(b) > 2) {
            return bad(format!(
                "**blank** (corner pixel {c:?}, the server's {s:?}: no frame drawn)"
            ));
        }
        let m = metrics::compare(server, capture).expect("same size");
        let (tol, _) = metrics::browser_vs_server(false);
        let summary = format!(
            "FLIP {:.4}, {:.2} % of pixels over 2/255",
            m.flip_mean, m.pct_over_2
        );
        match metrics::within(&m, &tol) {
            Ok(()) => Verdict {
                same: true,
                text: format!("same picture ({summary})"),
            },
            Err(why) => bad(format!("**differs** ({why})")),
        }
    }

    /// `images` left to right with an 8-pixel white gutter.
    fn strip(images: &[&RgbaImage]) -> RgbaImage {
        let gap = 8;
        let height = images.iter().map(|i| i.height()).max().unwrap_or(0);
        let width = images.iter().map(|i| i.width()).sum::<u32>()
            + gap * images.len().saturating_sub(1) as u32;
        let mut out = RgbaImage::from_pixel(width, height, image::Rgba([255; 4]));
        let mut x = 0;
        for img in images {
            image::imageops::replace(&mut out, *img, i64::from(x), 0);
            x += img.width() + gap;
        }
        out
    }

    fn load(path: &Path) -> RgbaImage {
        image::open(path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .to_rgba8()
    }

    pub fn side_by_side(base: &str, cold_start: Duration, runs: usize) {
        prerequisites();
        let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench-chromium");
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).expect("create the output folder");
        let http = reqwest::blocking::Client::new();
        let mut table = Vec::new();
        let mut chromium_version = String::new();
        for size in [256u32, 512] {
            let body = scene(size);
            let stored: serde_json::Value = http
                .post(format!("{base}/api/scenes"))
                .header("content-type", "application/json")
                .body(body.clone())
                .send()
                .and_then(|r| r.error_for_status())
                .and_then(|r| r.json())
                .expect("POST /api/scenes");
            let id = stored["id"].as_str().expect("the scene id").to_string();

            // The server: warm, one client, every request a real render.
            render(&http, base, &body);
            let served: Vec<_> = (0..runs * 3).map(|_| render(&http, base, &body)).collect();
            let png = &served.last().expect("a render").2;
            let server_png = out.join(format!("server-{size}.png"));
            std::fs::write(&server_png, png).expect("write the server's PNG");
            let server = load(&server_png);
            let mut ways = vec![Way {
                label: "`POST /api/render`, warm worker".into(),
                times: served.iter().map(|r| r.0).collect(),
                verdict: "the reference; every capture below is judged against it".into(),
                picture: None,
            }];
            if size == 256 {
                ways.push(Way {
                    label: "`shadelab serve` cold start → first PNG".into(),
                    times: vec![cold_start],
                    verdict: "median of 3 processes (above)".into(),
                    picture: None,
                });
            }

            let status = Command::new("node")
                .arg(root().join("web/bench/screenshot.mjs"))
                .args(["--base", base, "--id", &id])
                .args(["--width", &size.to_string(), "--height", &size.to_string()])
                .arg("--out")
                .arg(&out)
                .args(["--cold-runs", &runs.to_string()])
                .args(["--warm-runs", &(runs * 3).to_string()])
                .current_dir(root())
                .status()
                .expect("run node web/bench/screenshot.mjs");
            assert!(status.success(), "web/bench/screenshot.mjs failed");
            let report: serde_json::Value = serde_json::from_slice(
                &std::fs::read(out.join(format!("screenshot-{size}.json")))
                    .expect("the screenshot report"),
            )
            .expect("a JSON report");
            chromium_version = report["chromium"].as_str().unwrap_or("?").to_string();
            for r in report["results"].as_array().expect("results") {
                let (mode, path) = (r["mode"].as_str().unwrap(), r["path"].as_str().unwrap());
                let how = match mode {
                    "cli" => "`chromium --headless --screenshot`, fresh process",
                    "cold" => "playwright: launch, open, screenshot, quit",
                    "warm" => "playwright: browser kept, a new page a render",
                    "page" => "playwright: page kept, scene handed to it",
                    other => panic!("unknown mode {other}"),
                };
                let on = if path == "webgpu" { "WebGPU" } else { "WebGL2" };
                let times: Vec<Duration> = r["ms"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter_map(|v| v.as_f64())
                    .map(|ms| Duration::from_secs_f64(ms / 1e3))
                    .collect();
                // Every capture judged: a race shows as some blank ones among good ones.
                let captures: Vec<RgbaImage> = r["files"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|f| load(Path::new(f.as_str().unwrap())))
                    .collect();
                let verdicts: Vec<Verdict> = captures.iter().map(|c| judge(&server, c)).collect();
                let bad = verdicts.iter().filter(|v| !v.same).count();
                let mut verdict = match verdicts.iter().find(|v| !v.same) {
                    None if !verdicts.is_empty() => verdicts[verdicts.len() - 1].text.clone(),
                    None => String::new(),
                    Some(v) => format!("{bad} of {} captures: {}", verdicts.len(), v.text),
                };
                if let Some(e) = r["error"].as_str() {
                    verdict = format!("**failed** after {} renders: {e}. {verdict}", times.len());
                }
                // The picture shown: a failed capture if there was one, else the last.
                let shown = verdicts
                    .iter()
                    .position(|v| !v.same)
                    .or(captures.len().checked_sub(1));
                let picture = shown.map(|i| captures[i].clone());
                ways.push(Way {
                    label: format!("{how} ({on})"),
                    times,
                    verdict,
                    picture,
                });
            }

            // server | the kept page's WebGPU capture | its FLIP error, and the CLI's capture.
            let pick = |label: &str| {
                ways.iter()
                    .find(|w| w.label.contains(label))
                    .and_then(|w| w.picture.clone())
            };
            if let Some(page) = pick("page kept, scene handed to it (WebGPU)") {
                let flip = metrics::flip_heatmap(&server, &page).expect("same size");
                let mut row = vec![&server, &page, &flip];
                let cli = pick("fresh process (WebGPU)");
                row.extend(cli.as_ref());
                let file = out.join(format!("side-by-side-{size}.png"));
                strip(&row)
                    .save(&file)
                    .expect("write the side-by-side picture");
                println!(
                    "\n{size}²: {} (server | Chromium WebGPU, page kept | FLIP error | `--screenshot` on WebGPU)",
                    file.display()
                );
            }
            table.push((size, ways));
        }

        for (_, ways) in &mut table {
            ways.iter_mut().for_each(|w| w.times.sort());
        }
        let reference: Vec<f64> = table
            .iter()
            .map(|(_, w)| ms(percentile(&w[0].times, 50.0)))
            .collect();
        println!(
            "\nHeadless Chromium {chromium_version} (SwiftShader) beside the server (lavapipe):\n"
        );
        println!("| size | how the PNG is made | renders | p50 ms | p99 ms | × `/api/render` p50 | the picture |");
        println!("|---|---|---:|---:|---:|---:|---|");
        for ((size, ways), reference) in table.iter().zip(reference) {
            for w in ways {
                let sorted = &w.times;
                let (p50, p99, ratio) = if sorted.is_empty() {
                    ("—".into(), "—".into(), "—".into())
                } else {
                    let p50 = ms(percentile(sorted, 50.0));
                    (
                        format!("{p50:.0}"),
                        format!("{:.0}", ms(percentile(sorted, 99.0))),
                        format!("{:.1}", p50 / reference),
                    )
                };
                println!(
                    "| {size}² | {} | {} | {p50} | {p99} | {ratio} | {} |",
                    w.label,
                    sorted.len(),
                    w.verdict
                );
            }
        }
    }
}
