//! The deployment's real parts (docs/deploy.md), started here: `shadelab serve --store
//! postgres://…` on a throwaway PostgreSQL cluster (the database stopped under it and started
//! again; a newer schema refused at start), `--trust-proxy` against forged `X-Forwarded-For`,
//! and `scripts/cluster` (PostgreSQL + instances + nginx): one store behind every instance,
//! concurrent identical writes, and `kill -9` of an instance mid write-burst losing nothing
//! acknowledged.

use crate::pg_support;
use crate::server_support;

use pg_support::PgCluster;
use serde_json::Value;
use server_support::{client, error_body, scene, temp_dir, wait_until, Server};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn post_scene(base: &str, body: &str) -> (u16, Value) {
    let r = client()
        .post(format!("{base}/api/scenes"))
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .unwrap_or_else(|e| panic!("POST {base}/api/scenes: {e}"));
    let status = r.status().as_u16();
    (status, r.json().unwrap_or(Value::Null))
}

fn health(server: &Server) -> (u16, Value) {
    let r = client().get(server.url("/api/health")).send().unwrap();
    (r.status().as_u16(), r.json().unwrap())
}

/// The database stopped under a running server: `/api/health` and the store-backed routes answer
/// 503 with a reason (bounded in time), a posted scene still renders; started again, the same
/// server recovers by itself.
#[test]
fn a_database_outage_is_503_then_recovers_without_a_restart() {
    let mut pg = PgCluster::start();
    let url = pg.create_db("outage");
    let server = Server::start("pg-outage", &["--workers", "1", "--store", &url]);
    let (status, h) = health(&server);
    assert_eq!(status, 200, "{h}");
    assert_eq!(h["store"]["kind"], "postgres");
    let info: Value = client()
        .get(server.url("/api/info"))
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert_eq!(info["store"]["kind"], "postgres", "{info}");
    let before = scene(16, 16, 0.1).to_string();
    let (status, stored) = post_scene(&server.base, &before);
    assert_eq!(status, 201, "{stored}");
    let id = stored["id"].as_str().unwrap().to_string();

    pg.stop_server();
    let started = Instant::now();
    let (status, h) = health(&server);
    assert_eq!(status, 503, "{h}");
    assert_eq!(h["status"], "unavailable");
    assert!(
        h["store"]["error"]
            .as_str()
            .unwrap()
            .contains("unavailable"),
        "{h}"
    );
    let during = scene(16, 16, 0.2).to_string();
    let r = client()
        .post(server.url("/api/scenes"))
        .header("content-type", "application/json")
        .body(during.clone())
        .send()
        .unwrap();
    assert!(r.headers().get("retry-after").is_some());
    let (status, body) = error_body(r);
    assert_eq!(status, 503, "{body}");
    assert_eq!(body["error"], "store unavailable");
    let r = client()
        .get(server.url(&format!("/api/scenes/{id}")))
        .send()
        .unwrap();
    assert_eq!(error_body(r).0, 503);
    let outage_answers = started.elapsed();
    eprintln!("three answers while the database is down: {outage_answers:?}");
    // The pool's waits: 2 s for health, 3 s for each route; measured 8.01 s, twice.
    assert!(
        outage_answers < Duration::from_secs(9),
        "{outage_answers:?}"
    );
    // A posted scene needs no store: it still renders.
    let r = client()
        .post(server.url("/api/render"))
        .header("content-type", "application/json")
        .body(during.clone())
        .send()
        .unwrap();
    assert_eq!(r.status(), 200, "render while the database is down");
    assert_eq!(&r.bytes().unwrap()[..4], b"\x89PNG");

    pg.start_server();
    wait_until(
        "the server's store to recover",
        Duration::from_secs(30),
        || health(&server).0 == 200,
    );
    let r = client()
        .get(server.url(&format!("/api/scenes/{id}")))
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.text().unwrap(),
        before,
        "stored before the outage, byte for byte"
    );
    assert_eq!(
        post_scene(&server.base, &during).0,
        201,
        "not stored during the outage"
    );
}

/// A database whose schema is newer than this build's: the server refuses to start and says
/// which versions.
#[test]
fn a_server_refuses_a_newer_schema_and_says_which() {
    let pg = PgCluster::start();
    let url = pg.create_db("newer");
    let dir = temp_dir("pg-newer");
    // Control: this schema starts (and creates the migrations table).
    let mut ok = Server::start_in(&dir, &["--workers", "1", "--store", &url]);
    ok.stop();
    let known = shadelab::server::store::postgres::schema_version();
    pg.client("newer")
        .execute(
            "INSERT INTO shadelab_schema (version) VALUES ($1)",
            &[&(known + 1)],
        )
        .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args(["serve", "--addr", "127.0.0.1:0", "--workers", "1", "--data"])
        .arg(dir.join("data"))
        .env("SHADELAB_STORE", &url)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "started on a newer schema: {stderr}");
    assert!(
        stderr.contains(&format!("version {}", known + 1))
            && stderr.contains(&format!("up to {known}")),
        "{stderr}"
    );
}

/// `--render-cache shared`: a render one server made is a cache hit on another; `/api/info`
/// says which cache; asking for it without PostgreSQL is refused at start.
#[test]
fn a_shared_render_cache_serves_one_servers_render_from_another() {
    let pg = PgCluster::start();
    let url = pg.create_db("shared");
    let args = [
        "--workers",
        "1",
        "--store",
        &url,
        "--render-cache",
        "shared",
    ];
    let a = Server::start("shared-a", &args);
    let b = Server::start("shared-b", &args);
    let info = |s: &Server| -> Value {
        client()
            .get(s.url("/api/info"))
            .send()
            .unwrap()
            .json()
            .unwrap()
    };
    assert_eq!(info(&a)["store"]["render_cache"], "shared");
    let (status, stored) = post_scene(&a.base, &scene(16, 16, 0.4).to_string());
    assert_eq!(status, 201);
    let png = format!("/api/scenes/{}/render.png", stored["id"].as_str().unwrap());
    let r = client().get(a.url(&png)).send().unwrap();
    assert_eq!(r.headers()["x-cache"], "miss");
    let made = r.bytes().unwrap();
    // A writes its cache entry after answering: wait for it.
    wait_until("A's cache write", Duration::from_secs(10), || {
        info(&a)["store"]["render_cache_bytes"]
            .as_u64()
            .unwrap_or(0)
            > 0
    });
    let r = client().get(b.url(&png)).send().unwrap();
    assert_eq!(r.headers()["x-cache"], "hit", "B served A's render");
    assert_eq!(r.bytes().unwrap(), made);
    // Control: a local cache on a third server misses.
    let c = Server::start("shared-c", &["--workers", "1", "--store", &url]);
    assert_eq!(info(&c)["store"]["render_cache"], "local");
    let r = client().get(c.url(&png)).send().unwrap();
    assert_eq!(r.headers()["x-cache"], "miss");
    // Shared without PostgreSQL: refused, saying why.
    let err = Server::try_start_in(
        &temp_dir("shared-sqlite"),
        &["--render-cache", "shared"],
        "warn",
    )
    .err()
    .expect("started a shared cache on SQLite");
    assert!(err.contains("needs --store postgres://"), "{err}");
}

fn post_with_xff(server: &Server, xff: Option<&str>) -> u16 {
    let mut r = client()
        .post(server.url("/api/scenes"))
        .header("content-type", "application/json")
        .body(scene(8, 8, 0.5).to_string());
    if let Some(xff) = xff {
        r = r.header("x-forwarded-for", xff);
    }
    r.send().unwrap().status().as_u16()
}

/// `--trust-proxy`: from an untrusted peer a new forged `X-Forwarded-For` on every request does
/// not escape the limit; from a trusted one each forwarded client has its own bucket.
#[test]
fn a_forged_forwarded_for_does_not_escape_the_rate_limit() {
    let limited = ["--workers", "1", "--rate", "0.01", "--burst", "2"];
    // The tests' peer is 127.0.0.1; here only 10.0.0.0/8 is trusted, so the peer is untrusted.
    let untrusted = Server::start(
        "xff-untrusted",
        &[&limited[..], &["--trust-proxy", "10.0.0.0/8"]].concat(),
    );
    let statuses: Vec<u16> = (0..4)
        .map(|n| post_with_xff(&untrusted, Some(&format!("192.0.2.{n}"))))
        .collect();
    assert_eq!(
        statuses,
        [201, 200, 429, 429],
        "forged headers from an untrusted peer"
    );
    // Control: the peer trusted, distinct forwarded clients are distinct buckets.
    let trusted = Server::start(
        "xff-trusted",
        &[&limited[..], &["--trust-proxy", "127.0.0.1,10.0.0.0/8"]].concat(),
    );
    for n in 0..4 {
        let status = post_with_xff(&trusted, Some(&format!("192.0.2.{n}")));
        assert!(status == 201 || status == 200, "client {n}: {status}");
    }
    // And one forwarded client is still limited.
    let one: Vec<u16> = (0..3)
        .map(|_| post_with_xff(&trusted, Some("198.51.100.1")))
        .collect();
    assert_eq!(one, [200, 200, 429]);
}

/// `scripts/cluster up` / `down` around a test; down runs on drop (a panic too).
struct Cluster {
    dir: PathBuf,
    env: HashMap<String, String>,
}

fn cluster_script(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/cluster"))
        .args(args)
        .env("SHADELAB_CLUSTER_DIR", dir)
        .env("SHADELAB_BIN", env!("CARGO_BIN_EXE_shadelab"))
        .env("SHADELAB_CLUSTER_ARGS", "--workers 1 --rate 0")
        .output()
        .expect("run scripts/cluster")
}

impl Cluster {
    fn up(n: u32) -> Cluster {
        let dir =
            std::env::temp_dir().join(format!("shadelab-cluster-test-{}", std::process::id()));
        let _ = cluster_script(&["down"], &dir);
        let out = cluster_script(&["up", &n.to_string()], &dir);
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(
            out.status.success(),
            "scripts/cluster up failed:\n{stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let env = std::fs::read_to_string(dir.join("cluster.env"))
            .unwrap()
            .lines()
            .filter_map(|l| l.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect::<HashMap<_, _>>();
        assert!(
            stdout.contains(&env["CLUSTER_URL"]),
            "the URL is printed: {stdout}"
        );
        Cluster { dir, env }
    }

    fn get(&self, key: &str) -> String {
        self.env
            .get(key)
            .unwrap_or_else(|| panic!("{key} not in cluster.env"))
            .clone()
    }

    fn instance(&self, i: u32) -> String {
        self.get(&format!("CLUSTER_INSTANCE_{i}_URL"))
    }

    fn pids(&self) -> Vec<u32> {
        let mut pids: Vec<u32> = self
            .env
            .iter()
            .filter(|(k, _)| k.ends_with("_PID"))
            .map(|(_, v)| v.parse().unwrap())
            .collect();
        for file in ["nginx.pid", "pg/data/postmaster.pid"] {
            if let Ok(text) = std::fs::read_to_string(self.dir.join(file)) {
                pids.extend(
                    text.lines()
                        .next()
                        .and_then(|l| l.trim().parse::<u32>().ok()),
                );
            }
        }
        pids
    }

    fn down(&mut self) {
        let out = cluster_script(&["down"], &self.dir);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = cluster_script(&["down"], &self.dir);
    }
}

fn alive(pid: u32) -> bool {
    // A zombie (exited, not yet reaped) is not running.
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            !s.split(") ")
                .nth(1)
                .is_some_and(|rest| rest.starts_with('Z'))
        })
        .unwrap_or(false)
}

#[test]
fn a_cluster_behind_nginx_shares_one_store_and_loses_nothing_acknowledged() {
    let mut cluster = Cluster::up(2);
    let (one, two, front) = (
        cluster.instance(1),
        cluster.instance(2),
        cluster.get("CLUSTER_URL"),
    );
    let http = client();

    // Stored through one instance, served by the other (and through nginx).
    let body = scene(16, 16, 0.3).to_string();
    let (status, stored) = post_scene(&one, &body);
    assert_eq!(status, 201, "{stored}");
    let id = stored["id"].as_str().unwrap().to_string();
    for base in [&two, &front] {
        let r = http.get(format!("{base}/api/scenes/{id}")).send().unwrap();
        assert_eq!(r.status(), 200, "{base}");
        assert_eq!(r.text().unwrap(), body, "{base}");
    }
    let png = image_png();
    let r = http
        .post(format!("{two}/api/assets"))
        .header("content-type", "image/png")
        .body(png.clone())
        .send()
        .unwrap();
    assert_eq!(r.status(), 201);
    let asset: Value = r.json().unwrap();
    let r = http
        .get(format!(
            "{one}/api/assets/{}",
            asset["id"].as_str().unwrap()
        ))
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.bytes().unwrap().to_vec(), png);

    // The page compressed by shadelab passes through nginx as it was sent.
    let r = http
        .get(format!("{front}/"))
        .header("accept-encoding", "gzip")
        .send()
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(
        r.headers()
            .get("content-encoding")
            .map(|v| v.to_str().unwrap()),
        Some("gzip")
    );
    assert_eq!(&r.bytes().unwrap()[..2], b"\x1f\x8b", "gzip bytes");
    let r = http.get(format!("{front}/")).send().unwrap();
    assert_eq!(
        r.headers().get("content-encoding"),
        None,
        "control: not asked, not compressed"
    );

    // The same new scene through both instances at once: one id, one row.
    let same = scene(16, 16, 0.77).to_string();
    let barrier = std::sync::Arc::new(std::sync::Barrier::new(2));
    let answers: Vec<(u16, Value)> = [one.clone(), two.clone()]
        .into_iter()
        .map(|base| {
            let (barrier, same) = (barrier.clone(), same.clone());
            std::thread::spawn(move || {
                barrier.wait();
                post_scene(&base, &same)
            })
        })
        .collect::<Vec<_>>()
        .into_iter()
        .map(|t| t.join().unwrap())
        .collect();
    let mut statuses: Vec<u16> = answers.iter().map(|a| a.0).collect();
    statuses.sort();
    assert_eq!(statuses, [200, 201], "{answers:?}");
    assert_eq!(answers[0].1["id"], answers[1].1["id"]);
    let same_id = answers[0].1["id"].as_str().unwrap().to_string();
    let mut db =
        postgres::Client::connect(&cluster.get("CLUSTER_POSTGRES"), postgres::NoTls).unwrap();
    let rows: i64 = db
        .query_one("SELECT COUNT(*) FROM scenes WHERE id = $1", &[&same_id])
        .unwrap()
        .get(0);
    assert_eq!(rows, 1);

    // A write burst through nginx; instance 1 is killed -9 once 80 writes are acknowledged, and
    // the burst goes on to 400 (or 30 s). Every 201 (and 200) must be readable through instance 2
    // afterwards, byte for byte; clients see only documented statuses.
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let done = std::sync::Arc::new(AtomicUsize::new(0));
    let killed = std::sync::Arc::new(AtomicBool::new(false));
    let after_kill = std::sync::Arc::new(AtomicUsize::new(0));
    let stop_at = Instant::now() + Duration::from_secs(30);
    let writers: Vec<_> = (0..4)
        .map(|w| {
            let (front, done, killed, after_kill) = (
                front.clone(),
                done.clone(),
                killed.clone(),
                after_kill.clone(),
            );
            std::thread::spawn(move || {
                let mut acked = Vec::new();
                let mut statuses = Vec::new();
                for n in 0.. {
                    if Instant::now() > stop_at || done.fetch_add(1, Ordering::SeqCst) >= 400 {
                        break;
                    }
                    let sent_after_kill = killed.load(Ordering::SeqCst);
                    let body = scene(8, 8, (w * 1000 + n) as f64 / 10_000.0).to_string();
                    let (status, answer) = post_scene(&front, &body);
                    statuses.push(status);
                    if status == 201 || status == 200 {
                        if sent_after_kill {
                            after_kill.fetch_add(1, Ordering::SeqCst);
                        }
                        acked.push((answer["id"].as_str().unwrap().to_string(), body));
                    }
                }
                (acked, statuses)
            })
        })
        .collect();
    let victim: u32 = cluster.get("CLUSTER_INSTANCE_1_PID").parse().unwrap();
    wait_until("80 writes", Duration::from_secs(30), || {
        done.load(Ordering::SeqCst) >= 80
    });
    Command::new("kill")
        .args(["-KILL", &victim.to_string()])
        .status()
        .unwrap();
    killed.store(true, Ordering::SeqCst);
    let mut acked = Vec::new();
    let mut seen: HashMap<u16, usize> = HashMap::new();
    for w in writers {
        let (a, s) = w.join().unwrap();
        acked.extend(a);
        for status in s {
            *seen.entry(status).or_default() += 1;
        }
    }
    let after_kill = after_kill.load(Ordering::SeqCst);
    eprintln!(
        "write burst: {seen:?}, {} acknowledged, {after_kill} of them sent after the kill",
        acked.len()
    );
    assert!(
        after_kill > 50,
        "the burst went on after the kill: {after_kill}"
    );
    for status in seen.keys() {
        // 502/504: nginx found no instance for a request (documented in docs/deploy.md); 200:
        // nginx resent a write whose first instance had committed it, then died, unanswered.
        assert!(
            [200, 201, 502, 504].contains(status),
            "undocumented status {status}: {seen:?}"
        );
    }
    assert!(acked.len() > 300, "a burst: {seen:?}");
    for (id, body) in &acked {
        let r = http.get(format!("{two}/api/scenes/{id}")).send().unwrap();
        assert_eq!(r.status(), 200, "acknowledged {id} lost");
        assert_eq!(&r.text().unwrap(), body);
    }

    // Down leaves nothing running.
    let pids = cluster.pids();
    assert!(pids.len() >= 4, "instances, nginx and postgres: {pids:?}");
    cluster.down();
    for pid in pids {
        assert!(!alive(pid), "pid {pid} still running after down");
    }
    assert!(!cluster.dir.exists());
    assert!(
        http.get(format!("{front}/api/health")).send().is_err(),
        "nginx still answers"
    );
}

/// A 1×1 PNG.
fn image_png() -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image::RgbaImage::from_pixel(1, 1, image::Rgba([10, 20, 30, 255]))
        .write_to(&mut out, image::ImageFormat::Png)
        .unwrap();
    out.into_inner()
}
