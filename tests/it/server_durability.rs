//! Nothing acknowledged is lost: scenes written in a loop by several clients, the server
//! killed with SIGKILL mid-stream, restarted on the same data — every id answered with 201
//! is there, byte for byte, and the database passes SQLite's integrity check.

use crate::server_support;

use serde_json::{json, Value};
use server_support::*;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Duration;

#[test]
fn kill_9_mid_stream_loses_nothing_acknowledged() {
    let dir = temp_dir("durability");
    let mut server = Server::start_in(&dir, &["--workers", "1", "--rate", "0"]);
    let base = server.base.clone();
    let acknowledged: Mutex<Vec<(String, String)>> = Mutex::new(Vec::new());
    let count = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    const WRITERS: usize = 4;
    const KILL_AFTER: usize = 60;

    std::thread::scope(|s| {
        for w in 0..WRITERS {
            let (acknowledged, count, stop, base) = (&acknowledged, &count, &stop, &base);
            s.spawn(move || {
                let http = reqwest::blocking::Client::builder()
                    .timeout(Duration::from_secs(10))
                    .build()
                    .unwrap();
                let mut n = 0u64;
                while !stop.load(Ordering::SeqCst) {
                    // A distinct scene each time, with some bytes the canonical form drops.
                    let body = format!(
                        "{{ \"name\": \"writer {w} scene {n}\",\n  \"objects\": [{}] }}\n",
                        json!({"mesh": {"sphere": {"radius": 1.0 + n as f64 / 1e4}}})
                    );
                    n += 1;
                    let sent = http
                        .post(format!("{base}/api/scenes"))
                        .header("content-type", "application/json")
                        .body(body.clone())
                        .send();
                    let Ok(r) = sent else {
                        // The server is gone: nothing more can be acknowledged.
                        break;
                    };
                    if r.status() != 201 {
                        continue;
                    }
                    // Only a complete answer is an acknowledgement.
                    let Ok(answer) = r.json::<Value>() else { break };
                    let id = answer["id"].as_str().unwrap().to_string();
                    acknowledged.lock().unwrap().push((id, body));
                    count.fetch_add(1, Ordering::SeqCst);
                }
            });
        }
        wait_until(
            "enough acknowledged writes",
            Duration::from_secs(60),
            || count.load(Ordering::SeqCst) >= KILL_AFTER,
        );
        // Writes are still in flight: kill -9 now.
        server.kill9();
        stop.store(true, Ordering::SeqCst);
    });

    let acknowledged = acknowledged.into_inner().unwrap();
    assert!(acknowledged.len() >= KILL_AFTER);

    // The database file itself is sound.
    let db = rusqlite::Connection::open(server.data.join("shadelab.sqlite3")).unwrap();
    let check: String = db
        .query_row("PRAGMA integrity_check", [], |r| r.get(0))
        .unwrap();
    assert_eq!(check, "ok");
    drop(db);

    let server = Server::start_in(&dir, &["--workers", "1"]);
    let http = client();
    for (id, body) in &acknowledged {
        let r = http
            .get(server.url(&format!("/api/scenes/{id}")))
            .send()
            .unwrap();
        assert_eq!(
            r.status(),
            200,
            "acknowledged scene {id} is missing after kill -9"
        );
        assert_eq!(&r.text().unwrap(), body, "scene {id} changed");
    }
    eprintln!(
        "durability: {} acknowledged scenes, all present after kill -9",
        acknowledged.len()
    );
}
