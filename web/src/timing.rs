//! The page's handle on the project's one timing module, [`shadelab::timing`]: a
//! [`Schedule`] the page's asynchronous frames drive (the Methods tab and the Lab's browser
//! sweep, `static/lab.js`'s `measureInterleaved`), answering in JSON. No statistics here: the
//! median, its interval, the stop rule and the A/A comparison are the library's.
//!
//! Target-independent (tested natively); `wasm.rs` exposes it to the page as `TimingSchedule`.

use shadelab::timing::{AaControl, Plan, Schedule};

/// A [`Schedule`] and the plan it was made with (the plan can be changed until the first
/// [`PageSchedule::next_index`]).
pub struct PageSchedule {
    configurations: usize,
    plan: Plan,
    seed: u64,
    schedule: Schedule,
    started: bool,
}

impl PageSchedule {
    /// `configurations` timed interleaved: [`Plan::LAB`]'s warm-up rounds and total-time cap,
    /// with `min_rounds`, `max_rounds` and `target` (0.05: ±5 %) as given (`min_rounds` at
    /// least 6, below which there is no 95 % interval; `max_rounds` at least `min_rounds`).
    pub fn new(
        configurations: usize,
        min_rounds: usize,
        max_rounds: usize,
        target: f64,
        seed: u64,
    ) -> Self {
        let min_rounds = min_rounds.max(6);
        let plan = Plan {
            min_rounds,
            max_rounds: max_rounds.max(min_rounds),
            target: if target.is_finite() && target > 0.0 {
                target
            } else {
                Plan::LAB.target
            },
            ..Plan::LAB
        };
        Self::with_plan(configurations, plan, seed)
    }

    /// The lab's own plan, [`Plan::LAB`].
    pub fn lab(configurations: usize, seed: u64) -> Self {
        Self::with_plan(configurations, Plan::LAB, seed)
    }

    fn with_plan(configurations: usize, plan: Plan, seed: u64) -> Self {
        Self {
            configurations,
            plan,
            seed,
            schedule: Schedule::new(configurations, plan, seed),
            started: false,
        }
    }

    /// Changes the plan before the first [`Self::next_index`] (`false`, and nothing changed, after).
    fn replan(&mut self, change: impl FnOnce(&mut Plan)) -> bool {
        if self.started {
            return false;
        }
        change(&mut self.plan);
        self.schedule = Schedule::new(self.configurations, self.plan, self.seed);
        true
    }

    pub fn set_warmup_rounds(&mut self, rounds: usize) -> bool {
        self.replan(|p| p.warmup_rounds = rounds)
    }

    pub fn set_max_total_ms(&mut self, ms: f64) -> bool {
        self.replan(|p| {
            p.max_total_ms = if ms.is_finite() && ms > 0.0 {
                ms
            } else {
                f64::INFINITY
            }
        })
    }

    pub fn plan(&self) -> Plan {
        self.plan
    }

    /// The configuration to draw next, `None` when the run is over.
    pub fn next_index(&mut self) -> Option<usize> {
        self.started = true;
        self.schedule.next_configuration()
    }

    /// The time of the configuration `next_index` gave, ms (ignored when it gave none).
    pub fn record(&mut self, ms: f64) {
        self.schedule.record(ms);
    }

    pub fn warming_up(&self) -> bool {
        self.schedule.warming_up()
    }

    /// The round being drawn (1-based, warm-up included) and the most there can be.
    pub fn progress(&self) -> (usize, usize) {
        self.schedule.progress()
    }

    pub fn kept_rounds(&self) -> usize {
        self.schedule.kept_rounds()
    }

    /// `[{"median", "lo", "hi", "rounds", "converged"}]`, one per configuration, ms (NaN, as
    /// `null`, before any kept round).
    pub fn estimates_json(&self) -> String {
        serde_json::to_string(&self.schedule.estimates()).unwrap_or_else(|_| "[]".into())
    }

    /// Every round's order so far, warm-up included: `[[2, 0, 1], [1, 2, 0], …]`.
    pub fn orders_json(&self) -> String {
        serde_json::to_string(self.schedule.orders()).unwrap_or_else(|_| "[]".into())
    }

    /// The A/A control of configurations `a` and `b` (one scene entered twice, named
    /// `configuration`): `{"configuration", "a", "b", "ratio", "agree"}`, `agree` when the two
    /// intervals overlap; `null` for an index out of range.
    pub fn aa_json(&self, a: usize, b: usize, configuration: &str) -> String {
        let e = self.schedule.estimates();
        match (e.get(a), e.get(b)) {
            (Some(&ea), Some(&eb)) => {
                serde_json::to_string(&AaControl::new(configuration.to_string(), ea, eb))
                    .unwrap_or_else(|_| "null".into())
            }
            _ => "null".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    fn run(s: &mut PageSchedule, time: impl Fn(usize) -> f64) -> usize {
        let mut frames = 0;
        while let Some(i) = s.next_index() {
            s.record(time(i));
            frames += 1;
        }
        frames
    }

    #[test]
    fn every_round_gives_each_configuration_once() {
        let mut s = PageSchedule::new(4, 6, 6, 0.05, 9);
        let frames = run(&mut s, |i| 10.0 + i as f64);
        let orders: Vec<Vec<usize>> = serde_json::from_str(&s.orders_json()).unwrap();
        // Two warm-up rounds (the lab's), then six kept.
        assert_eq!(orders.len(), 8);
        assert_eq!(frames, 8 * 4);
        for o in &orders {
            let mut sorted = o.clone();
            sorted.sort();
            assert_eq!(sorted, [0, 1, 2, 3]);
        }
        let e: Vec<Value> = serde_json::from_str(&s.estimates_json()).unwrap();
        assert_eq!(e.len(), 4);
        assert_eq!(e[2]["median"], 12.0);
        assert_eq!(e[2]["rounds"], 6);
        assert_eq!(e[2]["converged"], true);
    }

    #[test]
    fn the_plan_changes_only_before_the_first_frame_and_the_aa_control_reads_two_entries() {
        let mut s = PageSchedule::new(3, 2, 1, f64::NAN, 1);
        assert_eq!(s.plan().min_rounds, 6, "no 95 % interval below 6");
        assert_eq!(s.plan().max_rounds, 6);
        assert!(s.set_warmup_rounds(0));
        assert!(s.set_max_total_ms(f64::NAN));
        assert_eq!(s.progress(), (0, 6));
        // 0 and 2 are the same configuration; 1 is slower.
        run(&mut s, |i| if i == 1 { 20.0 } else { 10.0 });
        assert!(!s.set_warmup_rounds(3));
        let aa: Value = serde_json::from_str(&s.aa_json(0, 2, "phong")).unwrap();
        assert_eq!(aa["agree"], true);
        assert_eq!(aa["ratio"], 1.0);
        let ab: Value = serde_json::from_str(&s.aa_json(0, 1, "not one")).unwrap();
        assert_eq!(ab["agree"], false);
        assert_eq!(s.aa_json(0, 7, "x"), "null");
    }
}
