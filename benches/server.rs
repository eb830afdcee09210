//! `cargo bench --bench server`: what `/api/render` costs over HTTP, end to end.
//!
//! Starts the release `shadelab serve` (default workers: one per core) and measures
//! - cold start: process start → the readiness line, and → the first PNG received;
//! - latency p50/p99 and throughput of `POST /api/render` at 256² and 512² with 1, 2 and 8
//!   concurrent clients, each sending the benchmark scene of `shadelab bench` (a 256×128
//!   sphere over a floor, 4 point lights) with `Cache-Control: no-cache`, so every request is
//!   a real render on a warm worker.
//!
//! Prints a Markdown table (the one in docs/server.md). `SHADELAB_BENCH_REQUESTS` sets the
//! requests per configuration (default 96 at 256², 48 at 512²).

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Server {
    child: Child,
    base: String,
    listening_after: Duration,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn data_dir(name: &str) -> std::path::PathBuf {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("bench-server-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn start(name: &str) -> Server {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--rate",
            "0",
            "--queue",
            "64",
            "--data",
        ])
        .arg(data_dir(name))
        .env("SHADELAB_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn shadelab serve");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Some(url) = line.strip_prefix("shadelab: listening on ") {
                let _ = tx.send(url.trim().to_string());
            }
        }
    });
    let base = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the server's readiness line");
    Server {
        child,
        base,
        listening_after: start.elapsed(),
    }
}

fn scene_json(size: u32) -> String {
    shadelab::bench::scene(size, 4).canonical_json()
}

/// One request: its latency and the worker's own render time (`x-render-ms`).
fn render(http: &reqwest::blocking::Client, base: &str, body: &str) -> (Duration, f64) {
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
    (start.elapsed(), render_ms)
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() {
    let requests_env: Option<usize> = std::env::var("SHADELAB_BENCH_REQUESTS")
        .ok()
        .and_then(|v| v.parse().ok());

    // Cold start: three fresh processes, the median.
    let mut cold = Vec::new();
    for run in 0..3 {
        let t0 = Instant::now();
        let server = start(&format!("cold{run}"));
        let http = reqwest::blocking::Client::new();
        render(&http, &server.base, &scene_json(256));
        cold.push((server.listening_after, t0.elapsed()));
    }
    cold.sort();
    let (listening, first_png) = cold[1];

    let server = start("warm");
    let info: serde_json::Value = reqwest::blocking::get(format!("{}/api/info", server.base))
        .and_then(|r| r.json())
        .expect("info");
    println!(
        "adapter: {}; workers: {}; {} cores",
        info["adapter"].as_str().unwrap_or("?"),
        info["limits"]["workers"],
        std::thread::available_parallelism().map_or(0, |n| n.get())
    );
    println!(
        "cold start (median of 3): listening after {:.0} ms, first 256² PNG after {:.0} ms\n",
        ms(listening),
        ms(first_png)
    );
    println!("| size | clients | requests | p50 ms | p99 ms | throughput /s | render in worker, p50 ms |");
    println!("|---|---|---|---|---|---|---|");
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
            let results: Vec<(Duration, f64)> = handles
                .into_iter()
                .flat_map(|h| h.join().expect("client"))
                .collect();
            let wall = start.elapsed();
            let mut latencies: Vec<Duration> = results.iter().map(|r| r.0).collect();
            latencies.sort();
            let mut worker: Vec<f64> = results.iter().map(|r| r.1).collect();
            worker.sort_by(f64::total_cmp);
            println!(
                "| {size}² | {clients} | {} | {:.1} | {:.1} | {:.1} | {:.1} |",
                latencies.len(),
                ms(percentile(&latencies, 50.0)),
                ms(percentile(&latencies, 99.0)),
                latencies.len() as f64 / wall.as_secs_f64(),
                worker[worker.len() / 2]
            );
        }
    }
}
