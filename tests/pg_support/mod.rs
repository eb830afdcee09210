//! A throwaway PostgreSQL cluster for the tests: Debian's PostgreSQL binaries, `initdb` in a
//! fresh temporary directory (as the `postgres` user when the tests run as root: `initdb`
//! refuses root), on a free loopback port, with its socket directory inside the temporary one.
//! Stopped (`-m immediate`) and removed on drop, which also runs on a test's panic. It never
//! touches a system cluster on 5432, if one runs.
#![allow(dead_code)]

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

static CLUSTERS: AtomicUsize = AtomicUsize::new(0);

/// Where Debian's PostgreSQL keeps its server binaries: the newest `/usr/lib/postgresql/N/bin`
/// with an `initdb`, or `SHADELAB_PG_BIN`.
pub fn pg_bin() -> PathBuf {
    if let Ok(dir) = std::env::var("SHADELAB_PG_BIN") {
        return PathBuf::from(dir);
    }
    let mut versions: Vec<(u32, PathBuf)> = std::fs::read_dir("/usr/lib/postgresql")
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let v: u32 = e.file_name().to_str()?.parse().ok()?;
            let bin = e.path().join("bin");
            bin.join("initdb").exists().then_some((v, bin))
        })
        .collect();
    versions.sort();
    versions.pop().map(|v| v.1).unwrap_or_else(|| {
        panic!("no PostgreSQL server binaries in /usr/lib/postgresql/*/bin (run scripts/setup)")
    })
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// A free loopback port (bound, read, released: the cluster binds it right after).
pub fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free loopback port")
}

pub struct PgCluster {
    pub dir: PathBuf,
    pub data: PathBuf,
    pub port: u16,
    bin: PathBuf,
    as_postgres: bool,
    running: bool,
}

impl PgCluster {
    /// initdb and start; panics with PostgreSQL's own output if either fails.
    pub fn start() -> PgCluster {
        let n = CLUSTERS.fetch_add(1, Ordering::SeqCst);
        // Under /tmp (not the target dir): the postgres user must reach it, and the socket path
        // must stay under the 107-byte limit of a unix socket name.
        let dir = std::env::temp_dir().join(format!("shadelab-pg-{}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create the cluster's directory");
        let as_postgres = is_root();
        if as_postgres {
            run_ok(
                Command::new("chown")
                    .args(["-R", "postgres:postgres"])
                    .arg(&dir),
            );
        }
        let mut cluster = PgCluster {
            data: dir.join("data"),
            dir,
            port: free_port(),
            bin: pg_bin(),
            as_postgres,
            running: false,
        };
        let out = cluster.pg(
            "initdb",
            &[
                "-D",
                path(&cluster.data),
                "-U",
                "shadelab",
                "-A",
                "trust",
                "-E",
                "UTF8",
                "--no-sync",
            ],
        );
        check(&out, "initdb");
        cluster.start_server();
        cluster
    }

    /// Runs a PostgreSQL binary as the cluster's owner.
    fn pg(&self, tool: &str, args: &[&str]) -> Output {
        let exe = self.bin.join(tool);
        let mut command = if self.as_postgres {
            let mut c = Command::new("runuser");
            c.args(["-u", "postgres", "--"]).arg(exe);
            c
        } else {
            Command::new(exe)
        };
        command
            .args(args)
            .current_dir(&self.dir)
            .output()
            .unwrap_or_else(|e| panic!("running {tool}: {e}"))
    }

    /// `pg_ctl start` on the cluster's port (waits until it accepts connections, 60 s at most).
    pub fn start_server(&mut self) {
        let options = format!(
            "-p {} -k {} -c listen_addresses=127.0.0.1 -c fsync=on -c synchronous_commit=on",
            self.port,
            self.dir.display()
        );
        let log = self.dir.join("postgres.log");
        let out = self.pg(
            "pg_ctl",
            &[
                "-D",
                path(&self.data),
                "-l",
                path(&log),
                "-o",
                &options,
                "-w",
                "-t",
                "60",
                "start",
            ],
        );
        if !out.status.success() {
            panic!(
                "pg_ctl start failed: {}{}\nlog:\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr),
                std::fs::read_to_string(&log).unwrap_or_default()
            );
        }
        self.running = true;
    }

    /// `pg_ctl stop -m fast`: connections are closed, the port stops answering.
    pub fn stop_server(&mut self) {
        let out = self.pg(
            "pg_ctl",
            &[
                "-D",
                path(&self.data),
                "-m",
                "fast",
                "-w",
                "-t",
                "60",
                "stop",
            ],
        );
        check(&out, "pg_ctl stop");
        self.running = false;
    }

    /// The URL of database `db` (the superuser `shadelab`, trust authentication on loopback).
    pub fn url(&self, db: &str) -> String {
        format!("postgres://shadelab@127.0.0.1:{}/{db}", self.port)
    }

    /// A client on the `postgres` database, for set-up and inspection.
    pub fn client(&self, db: &str) -> postgres::Client {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            match postgres::Client::connect(&self.url(db), postgres::NoTls) {
                Ok(c) => return c,
                Err(e) if Instant::now() > deadline => panic!("connect to {}: {e}", self.url(db)),
                Err(_) => std::thread::sleep(Duration::from_millis(100)),
            }
        }
    }

    /// Creates database `name` and answers its URL.
    pub fn create_db(&self, name: &str) -> String {
        self.client("postgres")
            .batch_execute(&format!("CREATE DATABASE {name}"))
            .unwrap_or_else(|e| panic!("CREATE DATABASE {name}: {e}"));
        self.url(name)
    }
}

impl Drop for PgCluster {
    fn drop(&mut self) {
        if self.running {
            let _ = self.pg(
                "pg_ctl",
                &[
                    "-D",
                    path(&self.data),
                    "-m",
                    "immediate",
                    "-w",
                    "-t",
                    "30",
                    "stop",
                ],
            );
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn path(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

fn run_ok(command: &mut Command) {
    let out = command.output().expect("run a command");
    check(&out, &format!("{command:?}"));
}

fn check(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
