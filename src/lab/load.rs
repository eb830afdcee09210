//! How busy the machine was while a run timed things: the load average before and after, and
//! the other processes that used the CPU meanwhile (from `/proc`, Linux; empty elsewhere). A
//! time measured beside a compiler is not a time measured on an idle machine: the run says
//! which it was.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::time::Instant;

/// What [`Watch::finish`] reports.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Load {
    /// `/proc/loadavg`'s 1, 5 and 15 minute averages when the run began and ended.
    pub before: [f64; 3],
    pub after: [f64; 3],
    /// CPUs the machine has.
    pub cpus: usize,
    /// The CPU every other process used during the run, in CPUs (1.0: one core kept busy):
    /// the machine's busy time (`/proc/stat`) less this process's and its children's.
    pub others_cpus: f64,
    /// The other processes alive at both ends of the run that used at least 5 % of a CPU,
    /// busiest first: `name (pid): 0.83`.
    pub busy: Vec<String>,
}

impl Load {
    /// One line for the report: `load 0.4 → 1.9 (2 CPUs); others used 0.93 CPUs: cc1plus …`.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "load average {:.2} → {:.2} ({} CPUs); other processes used {:.2} CPUs",
            self.before[0], self.after[0], self.cpus, self.others_cpus
        );
        if !self.busy.is_empty() {
            s += &format!(": {}", self.busy.join(", "));
        }
        s
    }
}

fn loadavg() -> [f64; 3] {
    let text = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let mut v = text.split_whitespace().map(|x| x.parse().unwrap_or(0.0));
    [
        v.next().unwrap_or(0.0),
        v.next().unwrap_or(0.0),
        v.next().unwrap_or(0.0),
    ]
}

/// Every process's CPU time so far, in clock ticks, and its name.
fn cpu_times() -> BTreeMap<u32, (String, u64)> {
    let mut out = BTreeMap::new();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return out;
    };
    for entry in dir.flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|s| s.parse::<u32>().ok())
        else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // `pid (name) state ppid … utime stime …`: the name may hold spaces; fields after
        // the closing parenthesis are space-separated, utime and stime the 12th and 13th.
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let name = stat[open + 1..close].to_string();
        let fields: Vec<&str> = stat[close + 1..].split_whitespace().collect();
        let tick = |i: usize| {
            fields
                .get(i)
                .and_then(|f| f.parse::<u64>().ok())
                .unwrap_or(0)
        };
        out.insert(pid, (name, tick(11) + tick(12)));
    }
    out
}

/// The machine's busy CPU time so far (every CPU, every process: `/proc/stat`'s first line
/// less idle and iowait), and this process's own with its waited-for children, in ticks.
fn busy_ticks() -> (u64, u64) {
    let stat = std::fs::read_to_string("/proc/stat").unwrap_or_default();
    let total = stat.lines().next().map_or(0, |cpu| {
        let v: Vec<u64> = cpu
            .split_whitespace()
            .skip(1)
            .map(|x| x.parse().unwrap_or(0))
            .collect();
        // user nice system idle iowait irq softirq steal …
        v.iter().take(8).sum::<u64>()
            - v.get(3).copied().unwrap_or(0)
            - v.get(4).copied().unwrap_or(0)
    });
    let own = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let own = own.rfind(')').map_or(0, |close| {
        let f: Vec<u64> = own[close + 1..]
            .split_whitespace()
            .map(|x| x.parse().unwrap_or(0))
            .collect();
        // utime, stime, cutime, cstime: the 12th to 15th fields after the name.
        f.get(11..15).map_or(0, |t| t.iter().sum())
    });
    (total, own)
}

/// Started when a run begins; [`Watch::finish`] when it ends.
pub struct Watch {
    started: Instant,
    before: [f64; 3],
    times: BTreeMap<u32, (String, u64)>,
    busy: (u64, u64),
}

impl Watch {
    pub fn start() -> Self {
        Self {
            started: Instant::now(),
            before: loadavg(),
            times: cpu_times(),
            busy: busy_ticks(),
        }
    }

    pub fn finish(self) -> Load {
        // Linux's USER_HZ is 100 on every architecture it ships for.
        const TICKS_PER_SECOND: f64 = 100.0;
        let seconds = self.started.elapsed().as_secs_f64().max(1e-3);
        let me = std::process::id();
        let mut busy: Vec<(f64, String)> = Vec::new();
        // Every other process, the short-lived ones (a compiler's) included: the machine's
        // busy time less this process's.
        let (total, own) = busy_ticks();
        let others = (total.saturating_sub(self.busy.0) as f64
            - own.saturating_sub(self.busy.1) as f64)
            .max(0.0)
            / TICKS_PER_SECOND
            / seconds;
        for (pid, (name, ticks)) in cpu_times() {
            if pid == me {
                continue;
            }
            let before = self.times.get(&pid).map_or(0, |(_, t)| *t);
            let cpus = ticks.saturating_sub(before) as f64 / TICKS_PER_SECOND / seconds;
            if cpus >= 0.05 {
                busy.push((cpus, format!("{name} ({pid}): {cpus:.2}")));
            }
        }
        busy.sort_by(|a, b| b.0.total_cmp(&a.0));
        Load {
            before: self.before,
            after: loadavg(),
            cpus: std::thread::available_parallelism().map_or(0, |n| n.get()),
            others_cpus: others,
            busy: busy.into_iter().take(8).map(|(_, s)| s).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_busy_process_beside_the_run_is_named() {
        if !std::path::Path::new("/proc/loadavg").exists() {
            return; // No /proc: nothing to watch here.
        }
        let watch = Watch::start();
        // Another process spinning beside the run (still running when the watch ends: an
        // exited process has left /proc).
        let Ok(mut child) = std::process::Command::new("sh")
            .args(["-c", "while :; do :; done"])
            .spawn()
        else {
            return; // No shell.
        };
        std::thread::sleep(std::time::Duration::from_millis(700));
        let load = watch.finish();
        let _ = child.kill();
        let _ = child.wait();
        assert!(load.cpus >= 1);
        // The spinner alone is about one CPU over the watch (measured 0.9-1.0 here).
        assert!(load.others_cpus > 0.3, "{load:?}");
        assert!(load.busy.iter().any(|b| b.starts_with("sh (")), "{load:?}");
        // Control: an idle wait names no shell.
        let watch = Watch::start();
        std::thread::sleep(std::time::Duration::from_millis(300));
        let idle = watch.finish();
        assert!(!idle.busy.iter().any(|b| b.starts_with("sh (")), "{idle:?}");
    }
}
