//! `cargo bench --bench cluster`: what the deployment of docs/deploy.md costs per request.
//!
//! Starts, on loopback, a throwaway PostgreSQL cluster (`tests/pg_support`), one release
//! `shadelab serve` on SQLite, three on the PostgreSQL store, and three nginx processes in
//! front of the first one, two and three of those (the `scripts/cluster` configuration). Then,
//! interleaved round by round in one run (each round visits the five targets in a shuffled
//! order), batches of `POST /api/scenes` (a new scene each request: a real insert) and
//! `POST /api/render` (`Cache-Control: no-cache`, the 4-light bench scene at 128²) with 4
//! concurrent clients: p50/p99 over every request, and throughput as the median of the
//! batches' rates with its 95 % interval (`shadelab::timing`).
//!
//! Prints a Markdown table; with `SHADELAB_BENCH_WRITE_DOCS=1` it also goes into
//! docs/deploy.md between `<!-- cluster-bench:begin -->` and `<!-- cluster-bench:end -->`.
//! `SHADELAB_BENCH_ROUNDS` (default 8) and `SHADELAB_BENCH_BATCH` (requests a batch, default
//! 32) size the run.

use shadelab::timing::{estimate, ms, Rng};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[path = "../tests/pg_support/mod.rs"]
mod pg_support;
#[path = "../tests/server_support/mod.rs"]
mod server_support;
use server_support::Server;

const CLIENTS: usize = 4;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// nginx in the foreground (a child, killed on drop) in front of `upstreams`.
struct Nginx {
    child: Child,
    url: String,
}

impl Nginx {
    fn start(dir: &Path, upstreams: &[&str]) -> Nginx {
        std::fs::create_dir_all(dir.join("tmp")).unwrap();
        let _ = Command::new("chmod")
            .args(["-R", "a+rwX"])
            .arg(dir.join("tmp"))
            .status();
        let port = pg_support::free_port();
        let servers: String = upstreams
            .iter()
            .map(|u| {
                format!(
                    "        server {} max_fails=2 fail_timeout=5s;\n",
                    u.trim_start_matches("http://")
                )
            })
            .collect();
        let d = dir.display();
        let conf = format!(
            "daemon off;\nworker_processes 1;\npid {d}/nginx.pid;\nerror_log {d}/error.log warn;\n\
             events {{ worker_connections 1024; }}\nhttp {{\n    access_log off;\n\
             client_body_temp_path {d}/tmp/body;\n    proxy_temp_path {d}/tmp/proxy;\n\
             fastcgi_temp_path {d}/tmp/fastcgi;\n    uwsgi_temp_path {d}/tmp/uwsgi;\n\
             scgi_temp_path {d}/tmp/scgi;\n    client_max_body_size 64m;\n\
             upstream shadelab {{\n{servers}        keepalive 16;\n    }}\n    server {{\n\
             listen 127.0.0.1:{port};\n        location / {{\n            proxy_pass http://shadelab;\n\
             proxy_http_version 1.1;\n            proxy_set_header Connection \"\";\n\
             proxy_set_header Host $http_host;\n\
             proxy_set_header X-Forwarded-For $proxy_add_x_forwarded_for;\n\
             proxy_next_upstream error timeout non_idempotent;\n            proxy_read_timeout 60s;\n\
             gzip off;\n        }}\n    }}\n}}\n"
        );
        let conf_path = dir.join("nginx.conf");
        std::fs::write(&conf_path, conf).unwrap();
        let child = Command::new("nginx")
            .arg("-e")
            .arg(dir.join("error.log"))
            .arg("-p")
            .arg(dir)
            .arg("-c")
            .arg(&conf_path)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start nginx (scripts/setup installs it)");
        let deadline = Instant::now() + Duration::from_secs(10);
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(Instant::now() < deadline, "nginx did not listen on {port}");
            std::thread::sleep(Duration::from_millis(50));
        }
        Nginx {
            child,
            url: format!("http://127.0.0.1:{port}"),
        }
    }
}

impl Drop for Nginx {
    /// SIGQUIT (the master stops its workers), then SIGKILL after 10 s: killing the master
    /// first would leave its workers running.
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-QUIT", &self.child.id().to_string()])
            .status();
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Route {
    Scenes,
    Render,
}

/// One batch of `n` requests from `CLIENTS` threads: each request's latency and the batch's
/// requests a second.
fn batch(base: &str, route: Route, n: usize, seed: u64) -> (Vec<f64>, f64) {
    let render_body = shadelab::fixtures::bench_scene(128, 4).canonical_json();
    let started = Instant::now();
    let threads: Vec<_> = (0..CLIENTS)
        .map(|c| {
            let (base, render_body) = (base.to_string(), render_body.clone());
            std::thread::spawn(move || {
                let http = server_support::client();
                let mut latencies = Vec::new();
                for i in (c..n).step_by(CLIENTS) {
                    let (path, body) = match route {
                        Route::Scenes => (
                            "/api/scenes",
                            server_support::scene(8, 8, (seed * 100_000 + i as u64) as f64 / 1e9)
                                .to_string(),
                        ),
                        Route::Render => ("/api/render", render_body.clone()),
                    };
                    let t = Instant::now();
                    let r = http
                        .post(format!("{base}{path}"))
                        .header("content-type", "application/json")
                        .header("cache-control", "no-cache")
                        .body(body)
                        .send()
                        .expect("a request");
                    let status = r.status().as_u16();
                    let _ = r.bytes();
                    assert!(status == 200 || status == 201, "{path} on {base}: {status}");
                    latencies.push(ms(t.elapsed()));
                }
                latencies
            })
        })
        .collect();
    let latencies: Vec<f64> = threads
        .into_iter()
        .flat_map(|t| t.join().unwrap())
        .collect();
    let rate = n as f64 / started.elapsed().as_secs_f64();
    (latencies, rate)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let rank = ((p / 100.0) * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

fn main() {
    let rounds = env_usize("SHADELAB_BENCH_ROUNDS", 8);
    let per_batch = env_usize("SHADELAB_BENCH_BATCH", 32);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let pg = pg_support::PgCluster::start();
    let url = pg.create_db("bench");
    let quiet = ["--rate", "0", "--queue", "64"];
    let start = |name: &str, extra: &[&str]| {
        Server::try_start_in(
            &server_support::temp_dir(&format!("bench-cluster-{name}")),
            &[&quiet[..], extra].concat(),
            "warn",
        )
        .unwrap_or_else(|e| panic!("{e}"))
    };
    let sqlite = start("sqlite", &[]);
    let instances: Vec<Server> = (1..=3)
        .map(|i| {
            start(
                &format!("pg{i}"),
                &["--store", &url, "--trust-proxy", "127.0.0.1"],
            )
        })
        .collect();
    let bases: Vec<&str> = instances.iter().map(|s| s.base.as_str()).collect();
    let nginx_dir = server_support::temp_dir("bench-cluster-nginx");
    let fronts: Vec<Nginx> = (1..=3)
        .map(|k| Nginx::start(&nginx_dir.join(format!("n{k}")), &bases[..k]))
        .collect();
    let targets: Vec<(String, String)> = vec![
        ("direct, SQLite".into(), sqlite.base.clone()),
        ("direct, PostgreSQL".into(), instances[0].base.clone()),
        ("nginx, 1 instance".into(), fronts[0].url.clone()),
        ("nginx, 2 instances".into(), fronts[1].url.clone()),
        ("nginx, 3 instances".into(), fronts[2].url.clone()),
    ];
    let routes = [
        (Route::Scenes, "POST /api/scenes"),
        (Route::Render, "POST /api/render"),
    ];
    // Warm-up: one small batch of each on each target (connections, workers' pipelines).
    for (_, base) in &targets {
        for (route, _) in routes {
            batch(base, route, CLIENTS, 0);
        }
    }
    let cells = targets.len() * routes.len();
    let mut latencies = vec![Vec::new(); cells];
    let mut rates = vec![Vec::new(); cells];
    let mut rng = Rng::new(26);
    let mut order: Vec<usize> = (0..cells).collect();
    let started = Instant::now();
    for round in 0..rounds {
        rng.shuffle(&mut order);
        for &cell in &order {
            let (t, r) = (cell / routes.len(), cell % routes.len());
            let seed = 1 + (round * cells + cell) as u64;
            let (l, rate) = batch(&targets[t].1, routes[r].0, per_batch, seed);
            latencies[cell].extend(l);
            rates[cell].push(rate);
        }
        eprintln!("round {}/{rounds} done", round + 1);
    }
    let mut table = format!(
        "{cores} cores; {rounds} rounds × {per_batch} requests a configuration, {CLIENTS} \
         clients, interleaved ({:.0} s).\n\n\
         | route | target | p50 ms | p99 ms | requests/s (95 % interval) |\n|---|---|---|---|---|\n",
        started.elapsed().as_secs_f64()
    );
    for (r, (_, route_name)) in routes.iter().enumerate() {
        for (t, (target, _)) in targets.iter().enumerate() {
            let cell = t * routes.len() + r;
            let mut sorted = latencies[cell].clone();
            sorted.sort_by(f64::total_cmp);
            let e = estimate(&rates[cell], 0.05);
            table.push_str(&format!(
                "| `{route_name}` | {target} | {:.1} | {:.1} | {:.0} ({:.0}–{:.0}) |\n",
                percentile(&sorted, 50.0),
                percentile(&sorted, 99.0),
                e.median,
                e.lo,
                e.hi
            ));
        }
    }
    println!("{table}");
    if std::env::var("SHADELAB_BENCH_WRITE_DOCS").is_ok_and(|v| v == "1") {
        let body = format!(
            "`SHADELAB_BENCH_WRITE_DOCS=1 cargo bench --bench cluster`, {}:\n\n{table}",
            jiff::Timestamp::now().strftime("%Y-%m-%d")
        );
        shadelab::lab::docs::write_marked(
            &root().join("docs/deploy.md"),
            "<!-- cluster-bench:begin -->",
            "<!-- cluster-bench:end -->",
            &body,
        )
        .expect("docs/deploy.md's cluster-bench section");
        eprintln!("wrote docs/deploy.md");
    }
    drop(fronts);
}
