//! The render workers under trouble and load: a shader that never finishes is stopped at the
//! deadline, a crashed worker is replaced, a full queue answers 503 with Retry-After, and 32
//! concurrent clients get every render — all without disturbing anyone else.

use crate::server_support;

use serde_json::Value;
use server_support::*;
use std::time::{Duration, Instant};

#[test]
fn a_shader_that_never_finishes_is_stopped_at_the_deadline() {
    let server = Server::start("deadline", &["--workers", "2", "--render-timeout", "3s"]);
    let endless = endless_scene(0.1).to_string();
    let start = Instant::now();
    let hung = std::thread::scope(|s| {
        let hung = s.spawn(|| post_json(&server, "/api/render", &endless));
        // Meanwhile the other worker keeps serving.
        wait_until(
            "the endless render to reach a worker",
            Duration::from_secs(30),
            || server.metric("shadelab_workers_busy") >= 1.0,
        );
        let r = post_json(&server, "/api/render", &scene(32, 32, 0.4).to_string());
        assert_eq!(
            r.status(),
            200,
            "a render beside the hung one: {}",
            server.log_tail()
        );
        hung.join().expect("the hung request's thread")
    });
    let elapsed = start.elapsed();
    let (status, body) = error_body(hung);
    assert_eq!(status, 422, "{body}");
    assert_eq!(body["error"], "render deadline exceeded", "{body}");
    assert!(
        body["details"][0]["message"]
            .as_str()
            .unwrap()
            .contains("3 s deadline"),
        "{body}"
    );
    assert!(
        elapsed >= Duration::from_secs(3),
        "stopped early: {elapsed:?}"
    );
    assert!(
        elapsed < Duration::from_secs(20),
        "not stopped at the deadline: {elapsed:?}"
    );
    assert_eq!(
        server.metric(r#"shadelab_worker_restarts_total{cause="deadline"}"#),
        1.0
    );

    // A bare `loop {}` in fs_main: lavapipe's loop limiter ends it (docs/custom-shaders.md);
    // a driver that did not would cost the worker at the deadline. Never the server.
    let mut bare = scene(32, 32, 0.45);
    bare["shader"] = serde_json::json!({"wgsl": shader_with_fs_prelude("    loop {}")});
    let (status, text) = {
        let r = post_json(&server, "/api/render", &bare.to_string());
        (r.status().as_u16(), r.text().unwrap_or_default())
    };
    assert!(
        status == 200 || (status == 422 && text.contains("render deadline exceeded")),
        "{status}: {text}"
    );

    // The pool is whole again and the next request succeeds.
    server.assert_healthy();
    let r = post_json(&server, "/api/render", &scene(32, 32, 0.5).to_string());
    assert_eq!(r.status(), 200, "{}", server.log_tail());
    wait_until("the replacement worker", Duration::from_secs(30), || {
        server.metric("shadelab_workers_alive") == 2.0
    });
}

#[test]
fn a_crashed_worker_is_replaced_and_a_full_queue_answers_503() {
    let server = Server::start(
        "crash-queue",
        &["--workers", "1", "--queue", "1", "--render-timeout", "60s"],
    );
    let endless = endless_scene(0.2).to_string();
    let queued_scene = scene(32, 32, 0.6).to_string();
    std::thread::scope(|s| {
        let hung = s.spawn(|| post_json(&server, "/api/render", &endless));
        wait_until(
            "the endless render to occupy the worker",
            Duration::from_secs(30),
            || server.metric("shadelab_workers_busy") == 1.0,
        );
        let queued = s.spawn(|| post_json(&server, "/api/render", &queued_scene));
        wait_until(
            "the second render to wait in the queue",
            Duration::from_secs(30),
            || server.metric("shadelab_render_queue_depth") == 1.0,
        );

        // The queue is full: refused at once, with a time to come back.
        let r = post_json(&server, "/api/render", &scene(32, 32, 0.7).to_string());
        let retry: u64 = r.headers()["retry-after"]
            .to_str()
            .unwrap()
            .parse()
            .unwrap();
        assert!(retry >= 1);
        let (status, body) = error_body(r);
        assert_eq!(status, 503, "{body}");
        assert_eq!(body["error"], "busy");

        // Kill the busy worker: its request learns why; the queued one is served by the
        // replacement.
        let workers = server.worker_pids();
        assert_eq!(workers.len(), 1, "one worker process: {workers:?}");
        let killed = std::process::Command::new("kill")
            .args(["-KILL", &workers[0].to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let (status, body) = error_body(hung.join().unwrap());
        assert_eq!(status, 500, "{body}");
        assert_eq!(body["error"], "render worker crashed", "{body}");
        assert!(
            body["details"][0]["message"]
                .as_str()
                .unwrap()
                .contains("signal"),
            "{body}"
        );
        let r = queued.join().unwrap();
        assert_eq!(r.status(), 200, "{}", server.log_tail());
    });
    assert_eq!(
        server.metric(r#"shadelab_worker_restarts_total{cause="crash"}"#),
        1.0
    );
    assert_eq!(server.metric("shadelab_queue_rejections_total"), 1.0);
    server.assert_healthy();
    let workers = server.worker_pids();
    assert_eq!(workers.len(), 1, "replaced, not duplicated: {workers:?}");
}

#[test]
fn thirty_two_clients_rendering_at_once_all_succeed() {
    // A short queue, so that some clients are told to come back; they honour Retry-After.
    let server = Server::start("load", &["--queue", "8", "--rate", "0"]);
    const CLIENTS: usize = 32;
    const RENDERS: usize = 10;
    let barrier = std::sync::Barrier::new(CLIENTS);
    let results: Vec<(usize, usize)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..CLIENTS)
            .map(|c| {
                let (server, barrier) = (&server, &barrier);
                s.spawn(move || {
                    let http = client();
                    barrier.wait();
                    let (mut ok, mut busy) = (0, 0);
                    for i in 0..RENDERS {
                        let tint = (c * RENDERS + i) as f64 / (CLIENTS * RENDERS) as f64;
                        let body = scene(64, 64, tint).to_string();
                        loop {
                            let r = http
                                .post(server.url("/api/render"))
                                .header("content-type", "application/json")
                                .body(body.clone())
                                .send()
                                .unwrap_or_else(|e| panic!("client {c}: {e}"));
                            match r.status().as_u16() {
                                200 => {
                                    let png = decode_png(&r.bytes().unwrap());
                                    assert_eq!(png.dimensions(), (64, 64));
                                    ok += 1;
                                    break;
                                }
                                503 => {
                                    let wait: u64 = r.headers()["retry-after"]
                                        .to_str()
                                        .unwrap()
                                        .parse()
                                        .unwrap();
                                    busy += 1;
                                    assert!(busy < 200, "client {c} refused too often");
                                    std::thread::sleep(Duration::from_secs(wait));
                                }
                                other => panic!(
                                    "client {c}: status {other}: {}",
                                    r.text().unwrap_or_default()
                                ),
                            }
                        }
                    }
                    (ok, busy)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let ok: usize = results.iter().map(|r| r.0).sum();
    let busy: usize = results.iter().map(|r| r.1).sum();
    eprintln!("load: {ok} renders, {busy} answers of 503 (retried after Retry-After)");
    assert_eq!(ok, CLIENTS * RENDERS);
    assert_eq!(
        server.metric("shadelab_queue_rejections_total"),
        busy as f64
    );
    server.assert_healthy();
    let info: Value = client()
        .get(server.url("/api/info"))
        .send()
        .unwrap()
        .json()
        .unwrap();
    assert_eq!(info["queue"]["depth"], 0);
}
