//! The server's counters, gauges and histograms, written out in the Prometheus text format
//! for `GET /api/metrics`. Labels are low-cardinality by construction: routes are axum's route
//! templates (`/api/scenes/{id}`), never raw paths.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::Mutex;

/// Upper bounds of the latency buckets, in seconds.
const LATENCY_BUCKETS: [f64; 14] = [
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0,
];

#[derive(Clone, Debug, Default)]
struct Histogram {
    buckets: [u64; LATENCY_BUCKETS.len()],
    count: u64,
    sum: f64,
}

impl Histogram {
    fn observe(&mut self, seconds: f64) {
        for (bucket, le) in self.buckets.iter_mut().zip(LATENCY_BUCKETS) {
            if seconds <= le {
                *bucket += 1;
            }
        }
        self.count += 1;
        self.sum += seconds;
    }

    fn write(&self, out: &mut String, name: &str, labels: &str) {
        for (count, le) in self.buckets.iter().zip(LATENCY_BUCKETS) {
            let _ = writeln!(out, "{name}_bucket{{{labels},le=\"{le}\"}} {count}");
        }
        let _ = writeln!(out, "{name}_bucket{{{labels},le=\"+Inf\"}} {}", self.count);
        let _ = writeln!(out, "{name}_sum{{{labels}}} {}", self.sum);
        let _ = writeln!(out, "{name}_count{{{labels}}} {}", self.count);
    }
}

fn label(value: &str) -> String {
    value
        .replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// Everything `/api/metrics` reports that is not read from the pool or store at scrape time.
#[derive(Default)]
pub struct Telemetry {
    requests: Mutex<BTreeMap<(String, String, u16), u64>>,
    request_latency: Mutex<BTreeMap<String, Histogram>>,
    render_latency: Mutex<BTreeMap<&'static str, Histogram>>,
    render_failures: Mutex<BTreeMap<(&'static str, &'static str), u64>>,
    worker_restarts: Mutex<BTreeMap<&'static str, u64>>,
    pub workers_busy: AtomicI64,
    pub workers_alive: AtomicI64,
    pub cache_hits: AtomicU64,
    pub cache_misses: AtomicU64,
    pub queue_rejections: AtomicU64,
    pub rate_limited: AtomicU64,
}

/// Values read at scrape time.
pub struct Snapshot {
    pub queue_depth: usize,
    pub queue_capacity: usize,
    pub workers: usize,
    pub scenes: u64,
    pub assets: u64,
    pub cache_bytes: u64,
}

impl Telemetry {
    pub fn request(&self, route: &str, method: &str, status: u16, seconds: f64) {
        if let Ok(mut m) = self.requests.lock() {
            *m.entry((route.to_string(), method.to_string(), status))
                .or_default() += 1;
        }
        if let Ok(mut m) = self.request_latency.lock() {
            m.entry(route.to_string()).or_default().observe(seconds);
        }
    }

    /// A job's time in a worker (sent to received), by kind (`render`, `reference`, …).
    pub fn render(&self, kind: &'static str, seconds: f64) {
        if let Ok(mut m) = self.render_latency.lock() {
            m.entry(kind).or_default().observe(seconds);
        }
    }

    /// A job that failed outside the worker's own answer: `deadline`, `crash`, `busy`, ….
    pub fn render_failure(&self, kind: &'static str, cause: &'static str) {
        if let Ok(mut m) = self.render_failures.lock() {
            *m.entry((kind, cause)).or_default() += 1;
        }
    }

    /// A worker replaced: `deadline`, `crash`, `panic`, `protocol` or `recycle`.
    pub fn worker_restart(&self, cause: &'static str) {
        if let Ok(mut m) = self.worker_restarts.lock() {
            *m.entry(cause).or_default() += 1;
        }
    }

    pub fn render_prometheus(&self, snapshot: &Snapshot) -> String {
        let mut out = String::new();
        let family = |out: &mut String, name: &str, kind: &str, help: &str| {
            let _ = writeln!(out, "# HELP {name} {help}");
            let _ = writeln!(out, "# TYPE {name} {kind}");
        };

        family(
            &mut out,
            "shadelab_http_requests_total",
            "counter",
            "HTTP requests answered, by route template, method and status.",
        );
        if let Ok(m) = self.requests.lock() {
            for ((route, method, status), n) in m.iter() {
                let _ = writeln!(
                    out,
                    "shadelab_http_requests_total{{route=\"{}\",method=\"{}\",status=\"{status}\"}} {n}",
                    label(route),
                    label(method)
                );
            }
        }
        family(
            &mut out,
            "shadelab_http_request_duration_seconds",
            "histogram",
            "Time to answer an HTTP request, by route template.",
        );
        if let Ok(m) = self.request_latency.lock() {
            for (route, h) in m.iter() {
                h.write(
                    &mut out,
                    "shadelab_http_request_duration_seconds",
                    &format!("route=\"{}\"", label(route)),
                );
            }
        }
        family(
            &mut out,
            "shadelab_render_duration_seconds",
            "histogram",
            "Time a job spent in a render worker, by kind.",
        );
        if let Ok(m) = self.render_latency.lock() {
            for (kind, h) in m.iter() {
                h.write(
                    &mut out,
                    "shadelab_render_duration_seconds",
                    &format!("kind=\"{kind}\""),
                );
            }
        }
        family(
            &mut out,
            "shadelab_render_failures_total",
            "counter",
            "Jobs that ended without a worker's answer, by kind and cause.",
        );
        if let Ok(m) = self.render_failures.lock() {
            for ((kind, cause), n) in m.iter() {
                let _ = writeln!(
                    out,
                    "shadelab_render_failures_total{{kind=\"{kind}\",cause=\"{cause}\"}} {n}"
                );
            }
        }
        family(
            &mut out,
            "shadelab_worker_restarts_total",
            "counter",
            "Render workers replaced, by cause.",
        );
        if let Ok(m) = self.worker_restarts.lock() {
            for cause in ["deadline", "crash", "panic", "protocol", "recycle"] {
                let n = m.get(cause).copied().unwrap_or(0);
                let _ = writeln!(
                    out,
                    "shadelab_worker_restarts_total{{cause=\"{cause}\"}} {n}"
                );
            }
        }
        let gauges: [(&str, &str, &str, String); 10] = [
            (
                "shadelab_render_queue_depth",
                "gauge",
                "Jobs waiting for a worker.",
                snapshot.queue_depth.to_string(),
            ),
            (
                "shadelab_render_queue_capacity",
                "gauge",
                "Jobs that may wait before requests are refused with 503.",
                snapshot.queue_capacity.to_string(),
            ),
            (
                "shadelab_workers",
                "gauge",
                "Render worker slots.",
                snapshot.workers.to_string(),
            ),
            (
                "shadelab_workers_alive",
                "gauge",
                "Render worker processes running and ready.",
                self.workers_alive.load(Ordering::SeqCst).to_string(),
            ),
            (
                "shadelab_workers_busy",
                "gauge",
                "Render workers working on a job.",
                self.workers_busy.load(Ordering::SeqCst).to_string(),
            ),
            (
                "shadelab_queue_rejections_total",
                "counter",
                "Requests refused with 503 because the queue was full.",
                self.queue_rejections.load(Ordering::SeqCst).to_string(),
            ),
            (
                "shadelab_rate_limited_total",
                "counter",
                "Requests refused with 429 by the per-client token bucket.",
                self.rate_limited.load(Ordering::SeqCst).to_string(),
            ),
            (
                "shadelab_scenes_stored",
                "gauge",
                "Scenes in the store.",
                snapshot.scenes.to_string(),
            ),
            (
                "shadelab_assets_stored",
                "gauge",
                "Assets in the store.",
                snapshot.assets.to_string(),
            ),
            (
                "shadelab_render_cache_bytes",
                "gauge",
                "Bytes of PNG in the render cache.",
                snapshot.cache_bytes.to_string(),
            ),
        ];
        for (name, kind, help, value) in gauges {
            family(&mut out, name, kind, help);
            let _ = writeln!(out, "{name} {value}");
        }
        family(
            &mut out,
            "shadelab_render_cache_lookups_total",
            "counter",
            "Render cache lookups, by result.",
        );
        let _ = writeln!(
            out,
            "shadelab_render_cache_lookups_total{{result=\"hit\"}} {}",
            self.cache_hits.load(Ordering::SeqCst)
        );
        let _ = writeln!(
            out,
            "shadelab_render_cache_lookups_total{{result=\"miss\"}} {}",
            self.cache_misses.load(Ordering::SeqCst)
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histograms_are_cumulative() {
        let t = Telemetry::default();
        t.render("render", 0.003);
        t.render("render", 0.2);
        let text = t.render_prometheus(&Snapshot {
            queue_depth: 0,
            queue_capacity: 4,
            workers: 2,
            scenes: 0,
            assets: 0,
            cache_bytes: 0,
        });
        assert!(
            text.contains(
                "shadelab_render_duration_seconds_bucket{kind=\"render\",le=\"0.005\"} 1"
            ),
            "{text}"
        );
        assert!(
            text.contains("shadelab_render_duration_seconds_bucket{kind=\"render\",le=\"0.25\"} 2"),
            "{text}"
        );
        assert!(
            text.contains("shadelab_render_duration_seconds_count{kind=\"render\"} 2"),
            "{text}"
        );
        assert!(text.contains("shadelab_render_queue_capacity 4"), "{text}");
    }
}
