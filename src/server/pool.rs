//! The render worker pool: one slot per worker process, a bounded queue in front of them.
//!
//! Each slot is a task that owns one `shadelab worker` child, takes the next job from the
//! shared queue, sends it down the child's stdin and waits for the answer on its stdout — for
//! at most the render deadline. A child that misses the deadline is killed; one whose pipe
//! breaks has crashed; either way the job's caller gets [`JobError::Deadline`] or
//! [`JobError::Crashed`], the slot starts a fresh child, and no other job notices. A full
//! queue refuses at once ([`JobError::Busy`], a 503 with `Retry-After`).

use super::protocol::{self, Message, Reply, Request};
use super::telemetry::Telemetry;
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::BufReader;
use tokio::process::{Child, ChildStdin, ChildStdout};
use tokio::sync::{mpsc, oneshot, Mutex};
use tracing::Instrument as _;

/// How long a new worker may take to open its device and say it is ready.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(60);
/// The largest reply the server reads from a worker (a 4096² PNG and its heatmap fit).
const MAX_REPLY_BYTES: u64 = 512 << 20;
/// Extra time a worker's own watchdog allows past the server's deadline.
const WATCHDOG_GRACE: Duration = Duration::from_secs(5);

#[derive(Clone, Debug)]
pub struct PoolConfig {
    pub exe: PathBuf,
    pub adapter: Option<String>,
    pub workers: usize,
    pub queue: usize,
    pub deadline: Duration,
    /// `--auto-check`: what a worker spends checking auto's choice.
    pub auto_check: Duration,
    pub max_jobs_per_worker: u64,
}

#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error("the render queue is full")]
    Busy { retry_after_secs: u64 },
    #[error("the render ran past its {}-second deadline", .limit.as_secs_f64())]
    Deadline { limit: Duration },
    #[error("the render worker crashed: {0}")]
    Crashed(String),
    #[error("the render worker answered something unreadable: {0}")]
    Protocol(String),
    #[error("the render pool is shutting down")]
    Closed,
}

/// A worker's answer: its reply and the blobs that came with it.
#[derive(Debug)]
pub struct Outcome {
    pub reply: Reply,
    pub blobs: Vec<Vec<u8>>,
    pub worker_ms: f64,
}

struct Job {
    kind: &'static str,
    message: Message,
    reply: oneshot::Sender<Result<Outcome, JobError>>,
    span: tracing::Span,
}

struct Shared {
    config: PoolConfig,
    telemetry: Arc<Telemetry>,
    /// A moving average of job time, in microseconds, for Retry-After.
    average_us: AtomicU64,
}

pub struct Pool {
    tx: mpsc::Sender<Job>,
    shared: Arc<Shared>,
    adapter: String,
}

struct Worker {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    pid: u32,
    jobs: u64,
}

async fn spawn_worker(config: &PoolConfig) -> Result<(Worker, String), String> {
    let mut cmd = tokio::process::Command::new(&config.exe);
    cmd.arg("worker")
        .arg("--hard-deadline-ms")
        .arg((config.deadline + WATCHDOG_GRACE).as_millis().to_string())
        .arg("--auto-check-ms")
        .arg(config.auto_check.as_millis().max(1).to_string());
    if let Some(adapter) = &config.adapter {
        cmd.arg("--adapter").arg(adapter);
    }
    cmd.stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .kill_on_drop(true);
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("starting {}: {e}", config.exe.display()))?;
    let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
        return Err("the worker's pipes are missing".into());
    };
    let mut stdout = BufReader::new(stdout);
    let ready = tokio::time::timeout(
        STARTUP_TIMEOUT,
        protocol::read_message_async(&mut stdout, 1 << 20),
    )
    .await;
    let message = match ready {
        Ok(Ok(m)) => m,
        Ok(Err(e)) => {
            let status = child
                .wait()
                .await
                .map(|s| s.to_string())
                .unwrap_or_default();
            return Err(format!(
                "the worker exited before it was ready ({status}): {e}"
            ));
        }
        Err(_) => {
            let _ = child.kill().await;
            return Err(format!(
                "the worker was not ready within {}s",
                STARTUP_TIMEOUT.as_secs()
            ));
        }
    };
    match message.header::<Reply>() {
        Ok(Reply::Ready { adapter, pid }) => Ok((
            Worker {
                child,
                stdin,
                stdout,
                pid,
                jobs: 0,
            },
            adapter,
        )),
        Ok(Reply::Failed { error, details, .. }) => {
            let _ = child.kill().await;
            let why: Vec<String> = details.into_iter().map(|d| d.message).collect();
            Err(format!("{error}: {}", why.join("; ")))
        }
        Ok(other) => {
            let _ = child.kill().await;
            Err(format!("expected a ready message, got {other:?}"))
        }
        Err(e) => {
            let _ = child.kill().await;
            Err(e.to_string())
        }
    }
}

impl Worker {
    async fn exchange(&mut self, message: &Message) -> Result<Message, protocol::ProtocolError> {
        protocol::write_message_async(&mut self.stdin, message).await?;
        protocol::read_message_async(&mut self.stdout, MAX_REPLY_BYTES).await
    }

    /// How the child ended. `kill`: at once; otherwise its stdin is closed (a healthy worker
    /// then exits) and it is killed only if it has not ended within a moment.
    async fn end(mut self, kill: bool) -> String {
        if kill {
            let _ = self.child.start_kill();
        }
        drop(self.stdin);
        match tokio::time::timeout(Duration::from_secs(2), self.child.wait()).await {
            Ok(Ok(status)) => status.to_string(),
            Ok(Err(e)) => format!("unknown status ({e})"),
            Err(_) => {
                let _ = self.child.kill().await;
                "killed after it did not exit".into()
            }
        }
    }
}

impl Pool {
    /// Starts every worker and waits until each is ready (or has failed; at least one must
    /// start). The adapter is the first ready worker's.
    pub async fn start(config: PoolConfig, telemetry: Arc<Telemetry>) -> anyhow::Result<Pool> {
        let mut starting = tokio::task::JoinSet::new();
        for slot in 0..config.workers {
            let config = config.clone();
            starting.spawn(async move { (slot, spawn_worker(&config).await) });
        }
        let mut ready = Vec::new();
        let mut failures = Vec::new();
        while let Some(joined) = starting.join_next().await {
            match joined {
                Ok((slot, Ok(worker))) => ready.push((slot, worker)),
                Ok((slot, Err(e))) => failures.push(format!("worker {slot}: {e}")),
                Err(e) => failures.push(e.to_string()),
            }
        }
        ready.sort_by_key(|(slot, _)| *slot);
        let Some(adapter) = ready.first().map(|(_, (_, adapter))| adapter.clone()) else {
            anyhow::bail!("no render worker started: {}", failures.join("; "));
        };
        for failure in &failures {
            tracing::error!("{failure}; the slot will keep retrying");
        }
        let (tx, rx) = mpsc::channel(config.queue.max(1));
        let rx = Arc::new(Mutex::new(rx));
        let shared = Arc::new(Shared {
            config,
            telemetry,
            average_us: AtomicU64::new(100_000),
        });
        let mut initial: Vec<Option<Worker>> = (0..shared.config.workers).map(|_| None).collect();
        for (slot, (worker, _)) in ready {
            tracing::info!(slot, pid = worker.pid, "render worker ready");
            initial[slot] = Some(worker);
        }
        for (slot, worker) in initial.into_iter().enumerate() {
            if worker.is_some() {
                shared
                    .telemetry
                    .workers_alive
                    .fetch_add(1, Ordering::SeqCst);
            }
            tokio::spawn(run_slot(slot, worker, rx.clone(), shared.clone()));
        }
        Ok(Pool {
            tx,
            shared,
            adapter,
        })
    }

    pub fn adapter(&self) -> &str {
        &self.adapter
    }

    pub fn workers(&self) -> usize {
        self.shared.config.workers
    }

    pub fn capacity(&self) -> usize {
        self.tx.max_capacity()
    }

    pub fn queue_depth(&self) -> usize {
        self.tx.max_capacity() - self.tx.capacity()
    }

    /// Seconds a refused client should wait: the queue's expected drain time, at least 1.
    fn retry_after_secs(&self) -> u64 {
        let average = self.shared.average_us.load(Ordering::Relaxed) as f64 / 1e6;
        let waiting = (self.queue_depth() + self.workers()) as f64;
        ((average * waiting / self.workers() as f64).ceil() as u64).clamp(1, 60)
    }

    /// Queues a job and waits for its outcome. Refused at once when the queue is full.
    pub async fn submit(
        &self,
        request: &Request,
        blobs: Vec<Vec<u8>>,
    ) -> Result<Outcome, JobError> {
        let kind = request.kind();
        let (reply, answer) = oneshot::channel();
        let job = Job {
            kind,
            message: Message::new(request, blobs),
            reply,
            span: tracing::Span::current(),
        };
        match self.tx.try_send(job) {
            Ok(()) => {}
            Err(mpsc::error::TrySendError::Full(_)) => {
                self.shared
                    .telemetry
                    .queue_rejections
                    .fetch_add(1, Ordering::SeqCst);
                self.shared.telemetry.render_failure(kind, "busy");
                return Err(JobError::Busy {
                    retry_after_secs: self.retry_after_secs(),
                });
            }
            Err(mpsc::error::TrySendError::Closed(_)) => return Err(JobError::Closed),
        }
        // The slot always answers; a dropped sender means its task ended (shutdown).
        answer.await.unwrap_or(Err(JobError::Closed))
    }
}

/// One worker slot: keep a ready child, run jobs on it one at a time, replace it when it fails.
async fn run_slot(
    slot: usize,
    mut worker: Option<Worker>,
    rx: Arc<Mutex<mpsc::Receiver<Job>>>,
    shared: Arc<Shared>,
) {
    let telemetry = &shared.telemetry;
    let mut backoff = Duration::from_millis(250);
    loop {
        let mut current = match worker.take() {
            Some(w) => w,
            None => match spawn_worker(&shared.config).await {
                Ok((w, _)) => {
                    tracing::info!(slot, pid = w.pid, "render worker started");
                    telemetry.workers_alive.fetch_add(1, Ordering::SeqCst);
                    backoff = Duration::from_millis(250);
                    w
                }
                Err(e) => {
                    tracing::error!(slot, "render worker failed to start: {e}");
                    tokio::time::sleep(backoff).await;
                    backoff = (backoff * 2).min(Duration::from_secs(10));
                    continue;
                }
            },
        };
        let next = { rx.lock().await.recv().await };
        let Some(job) = next else {
            // The pool is gone: the server is shutting down.
            telemetry.workers_alive.fetch_sub(1, Ordering::SeqCst);
            current.end(false).await;
            return;
        };
        if job.reply.is_closed() {
            // The client went away while the job waited.
            worker = Some(current);
            continue;
        }
        let span = job.span.clone();
        let kind = job.kind;
        telemetry.workers_busy.fetch_add(1, Ordering::SeqCst);
        let start = Instant::now();
        let result = tokio::time::timeout(shared.config.deadline, current.exchange(&job.message))
            .instrument(span.clone())
            .await;
        let elapsed = start.elapsed();
        telemetry.workers_busy.fetch_sub(1, Ordering::SeqCst);
        current.jobs += 1;
        let (kept, outcome) = finish(slot, kind, current, result, elapsed, &shared)
            .instrument(span)
            .await;
        worker = kept;
        // The caller may have gone; nothing to do then.
        let _ = job.reply.send(outcome);
    }
}

type Exchanged = Result<Result<Message, protocol::ProtocolError>, tokio::time::error::Elapsed>;

/// Turns one exchange into the caller's outcome, and decides whether the worker stays.
async fn finish(
    slot: usize,
    kind: &'static str,
    current: Worker,
    result: Exchanged,
    elapsed: Duration,
    shared: &Shared,
) -> (Option<Worker>, Result<Outcome, JobError>) {
    let telemetry = &shared.telemetry;
    let mut worker = None;
    let outcome = match result {
        Ok(Ok(message)) => match message.header::<Reply>() {
            Ok(reply) => {
                telemetry.render(kind, elapsed.as_secs_f64());
                update_average(&shared.average_us, elapsed);
                let fatal = matches!(reply, Reply::Failed { fatal: true, .. });
                if fatal {
                    let status = current.end(false).await;
                    telemetry.workers_alive.fetch_sub(1, Ordering::SeqCst);
                    telemetry.worker_restart("panic");
                    tracing::error!(slot, %status, "render worker failed fatally; replacing it");
                } else if current.jobs >= shared.config.max_jobs_per_worker {
                    let pid = current.pid;
                    telemetry.workers_alive.fetch_sub(1, Ordering::SeqCst);
                    telemetry.worker_restart("recycle");
                    tracing::info!(
                        slot,
                        pid,
                        "render worker recycled after {} jobs",
                        current.jobs
                    );
                    tokio::spawn(current.end(false));
                } else {
                    worker = Some(current);
                }
                Ok(Outcome {
                    reply,
                    blobs: message.blobs,
                    worker_ms: elapsed.as_secs_f64() * 1e3,
                })
            }
            Err(e) => {
                current.end(true).await;
                telemetry.workers_alive.fetch_sub(1, Ordering::SeqCst);
                telemetry.worker_restart("protocol");
                telemetry.render_failure(kind, "protocol");
                tracing::error!(slot, "render worker sent an unreadable reply: {e}");
                Err(JobError::Protocol(e.to_string()))
            }
        },
        Ok(Err(e)) => {
            let pid = current.pid;
            // A crashed worker has exited or is exiting: collect its real status.
            let status = current.end(false).await;
            telemetry.workers_alive.fetch_sub(1, Ordering::SeqCst);
            let broken_pipe = matches!(&e, protocol::ProtocolError::Io(_));
            let cause = if broken_pipe { "crash" } else { "protocol" };
            telemetry.worker_restart(cause);
            telemetry.render_failure(kind, cause);
            tracing::error!(slot, pid, %status, "render worker {cause}: {e}; replacing it");
            if broken_pipe {
                Err(JobError::Crashed(format!(
                    "worker process {pid} ended ({status})"
                )))
            } else {
                Err(JobError::Protocol(e.to_string()))
            }
        }
        Err(_) => {
            let pid = current.pid;
            current.end(true).await;
            telemetry.workers_alive.fetch_sub(1, Ordering::SeqCst);
            telemetry.worker_restart("deadline");
            telemetry.render_failure(kind, "deadline");
            tracing::warn!(
                slot,
                pid,
                "{kind} ran past the {:?} deadline; worker killed and replaced",
                shared.config.deadline
            );
            Err(JobError::Deadline {
                limit: shared.config.deadline,
            })
        }
    };
    (worker, outcome)
}

fn update_average(average_us: &AtomicU64, elapsed: Duration) {
    let sample = elapsed.as_micros().min(u64::MAX as u128) as u64;
    let old = average_us.load(Ordering::Relaxed);
    average_us.store((old * 7 + sample) / 8, Ordering::Relaxed);
}
