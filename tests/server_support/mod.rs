//! Shared by the `server_*` tests: a real `shadelab serve` on an ephemeral port with its own
//! data directory, started and stopped per test, and helpers for scenes and HTTP.
#![allow(dead_code)]

use reqwest::blocking::{Client, Response};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

static DIRS: AtomicUsize = AtomicUsize::new(0);

/// A fresh directory under the target's tmp folder (kept after the test, for its log).
pub fn temp_dir(name: &str) -> PathBuf {
    let n = DIRS.fetch_add(1, Ordering::SeqCst);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("server-tests")
        .join(format!("{name}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create the test directory");
    dir
}

pub struct Server {
    child: Option<Child>,
    pub base: String,
    pub data: PathBuf,
    pub log: PathBuf,
    pub pid: u32,
}

impl Server {
    /// Starts a server with its own data directory; `args` are extra `serve` options.
    pub fn start(name: &str, args: &[&str]) -> Server {
        let dir = temp_dir(name);
        Server::start_in(&dir, args)
    }

    /// Starts a server on `dir/data`, logging to `dir/server-N.log`.
    pub fn start_in(dir: &Path, args: &[&str]) -> Server {
        Server::try_start_in(dir, args, "shadelab=debug").unwrap_or_else(|e| panic!("{e}"))
    }

    /// [`Server::start_in`] with the log filter `log_filter` (`SHADELAB_LOG`), as an error
    /// rather than a panic when the server does not come up.
    pub fn try_start_in(dir: &Path, args: &[&str], log_filter: &str) -> Result<Server, String> {
        Server::try_start_exe(
            Path::new(env!("CARGO_BIN_EXE_shadelab")),
            Path::new(env!("CARGO_MANIFEST_DIR")),
            dir,
            args,
            log_filter,
        )
    }

    /// Starts the binary `exe` (the built one, or a copy of it elsewhere) in the working
    /// directory `cwd`, on `dir/data`, logging to `dir/server-N.log`.
    pub fn try_start_exe(
        exe: &Path,
        cwd: &Path,
        dir: &Path,
        args: &[&str],
        log_filter: &str,
    ) -> Result<Server, String> {
        let data = dir.join("data");
        let n = DIRS.fetch_add(1, Ordering::SeqCst);
        let log = dir.join(format!("server-{n}.log"));
        let log_file = std::fs::File::create(&log)
            .map_err(|e| format!("create the server log {}: {e}", log.display()))?;
        let mut child = Command::new(exe)
            .args(["serve", "--addr", "127.0.0.1:0", "--data"])
            .arg(&data)
            .args(args)
            .current_dir(cwd)
            .env("SHADELAB_LOG", log_filter)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(log_file)
            .spawn()
            .map_err(|e| format!("could not start `shadelab serve`: {e}"))?;
        let pid = child.id();
        let Some(stdout) = child.stdout.take() else {
            return Err("`shadelab serve` has no stdout".into());
        };
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            // The readiness line, then keep draining so the server never blocks on stdout.
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Some(url) = line.strip_prefix("shadelab: listening on ") {
                    let _ = tx.send(url.trim().to_string());
                }
            }
        });
        let base = match rx.recv_timeout(Duration::from_secs(120)) {
            Ok(base) => base,
            Err(_) => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!(
                    "the server did not report its address; log:\n{}",
                    std::fs::read_to_string(&log).unwrap_or_default()
                ));
            }
        };
        Ok(Server {
            child: Some(child),
            base,
            data,
            log,
            pid,
        })
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// The end of the server's log, for failure messages.
    pub fn log_tail(&self) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        lines[lines.len().saturating_sub(40)..].join("\n")
    }

    /// SIGKILL: no shutdown code runs.
    pub fn kill9(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }

    /// SIGTERM and wait for the graceful exit.
    pub fn stop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status();
            let deadline = Instant::now() + Duration::from_secs(20);
            while Instant::now() < deadline {
                if let Ok(Some(_)) = child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            let _ = child.kill();
            let _ = child.wait();
            panic!("the server did not stop on SIGTERM");
        }
    }

    /// The render workers: the server's child processes.
    pub fn worker_pids(&self) -> Vec<u32> {
        let mut pids = Vec::new();
        let Ok(tasks) = std::fs::read_dir(format!("/proc/{}/task", self.pid)) else {
            return pids;
        };
        for task in tasks.flatten() {
            if let Ok(text) = std::fs::read_to_string(task.path().join("children")) {
                pids.extend(
                    text.split_whitespace()
                        .filter_map(|p| p.parse::<u32>().ok()),
                );
            }
        }
        pids
    }

    /// A gauge or counter from `/api/metrics` (the line `name value`, labels included in `name`).
    pub fn metric(&self, name: &str) -> f64 {
        let text = client()
            .get(self.url("/api/metrics"))
            .send()
            .and_then(|r| r.text())
            .unwrap_or_default();
        text.lines()
            .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
            .unwrap_or(f64::NAN)
    }

    pub fn assert_healthy(&self) {
        let r = client()
            .get(self.url("/api/health"))
            .send()
            .expect("health request");
        assert_eq!(r.status(), 200, "health; log:\n{}", self.log_tail());
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.kill9();
    }
}

pub fn client() -> Client {
    Client::builder()
        .timeout(Duration::from_secs(120))
        .build()
        .expect("an HTTP client")
}

/// Polls `condition` until it holds (a readiness check, not a fixed sleep).
pub fn wait_until(what: &str, timeout: Duration, mut condition: impl FnMut() -> bool) {
    let deadline = Instant::now() + timeout;
    while !condition() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A small lit sphere; `tint` makes distinct scenes (distinct ids, no cache hits).
pub fn scene(width: u32, height: u32, tint: f64) -> Value {
    json!({
        "image": {"width": width, "height": height},
        "ambient": [0.1, 0.1, tint],
        "lights": [{"type": "point", "position": [2, 2, 3]}],
        "objects": [{"mesh": {"sphere": {"segments": 32, "rings": 16}}}]
    })
}

pub fn post_json(server: &Server, path: &str, body: &str) -> Response {
    client()
        .post(server.url(path))
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .unwrap_or_else(|e| panic!("POST {path}: {e}; log:\n{}", server.log_tail()))
}

/// Status and JSON body of an error answer (asserting the documented shape).
pub fn error_body(response: Response) -> (u16, Value) {
    let status = response.status().as_u16();
    let content_type = response
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    let text = response.text().unwrap_or_default();
    let body: Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("error body is not JSON ({e}): {text}"));
    assert_eq!(content_type, "application/json", "{text}");
    assert!(body["error"].is_string(), "no `error`: {body}");
    assert!(body["details"].is_array(), "no `details`: {body}");
    for d in body["details"].as_array().into_iter().flatten() {
        assert!(
            d["path"].is_string() && d["message"].is_string(),
            "a detail without path and message: {body}"
        );
    }
    (status, body)
}

pub fn decode_png(bytes: &[u8]) -> image::RgbaImage {
    image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .expect("a PNG")
        .to_rgba8()
}

/// The built-in shader with `lines` inserted at the top of `fs_main`'s body.
pub fn shader_with_fs_prelude(lines: &str) -> String {
    let source = shadelab::gpu::shader::PHONG_WGSL;
    let head = "fn fs_main(in: VertexOut, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {\n";
    assert!(source.contains(head), "fs_main's signature changed");
    source.replacen(head, &format!("{head}{lines}\n"), 1)
}

/// A scene whose fragment shader runs for minutes: lavapipe bounds every loop to 65535
/// iterations (so a bare `loop {}` ends by itself there), so the body does real work whose
/// result is used, on a surface that fills the image.
pub fn endless_scene(tint: f64) -> Value {
    let body = "spin = sin(spin) * 43758.5453; ".repeat(32);
    let wgsl = shader_with_fs_prelude(&format!(
        "    var spin = in.uv.x + 0.5;\n    loop {{ {body}if spin > 1e30 {{ break; }} }}\n    if spin == 0.123 {{ discard; }}"
    ));
    json!({
        "image": {"width": 256, "height": 256},
        "ambient": [tint, 0.1, 0.1],
        "lights": [{"type": "point", "position": [2, 2, 3]}],
        "objects": [{"mesh": {"cube": {"size": 8}}, "material": {"double_sided": true}}],
        "shader": {"wgsl": wgsl}
    })
}
