//! Timing a careful reader accepts: configurations of one scene timed **interleaved**, in rounds
//! (A B C … then a new shuffled order), after warm-up rounds that are not kept, so drift and
//! load hit every configuration alike; each reports its median and a 95 % confidence interval
//! of the median (order statistics: no distribution assumed), and the rounds go on until every
//! interval is within ±`target` of its median or a cap says stop.
//!
//! One module for every timed thing in the project: the lab, its feature costs, `shadelab
//! bench`, and (through the wasm crate) the playground's Methods tab and browser sweep. It
//! measures nothing itself: [`Schedule`] says which configuration to draw next and takes the
//! time the caller measured, so a synchronous native loop ([`interleave`]) and the browser's
//! asynchronous frames drive the same rules. Pure, no clock, no GPU.

use serde::{Deserialize, Serialize};

/// How long to go on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Rounds drawn first and thrown away (compiling, caches, the clock settling).
    pub warmup_rounds: usize,
    /// Rounds always kept before the stop rule is asked (≥ 6: fewer samples have no 95 %
    /// interval of the median).
    pub min_rounds: usize,
    /// At most this many kept rounds.
    pub max_rounds: usize,
    /// Stop once every interval's half-width is within this share of its median (0.05: ±5 %).
    pub target: f64,
    /// Stop at the end of the round in which the kept samples add up to this many ms.
    pub max_total_ms: f64,
}

impl Plan {
    /// The lab's default: 2 warm-up rounds, 8 to 60 kept, ±5 %, at most 20 s of frames.
    pub const LAB: Plan = Plan {
        warmup_rounds: 2,
        min_rounds: 8,
        max_rounds: 60,
        target: 0.05,
        max_total_ms: 20_000.0,
    };

    /// The plan with `rounds` as both the minimum and the maximum (a fixed count).
    pub fn fixed(rounds: usize) -> Plan {
        Plan {
            min_rounds: rounds,
            max_rounds: rounds,
            ..Plan::LAB
        }
    }
}

/// One configuration's time: the median of its kept samples and the 95 % interval of the
/// median, ms.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub median: f64,
    pub lo: f64,
    pub hi: f64,
    /// Kept samples (one a round).
    pub rounds: usize,
    /// The interval is within ±`target` of the median (false: the cap stopped the run first).
    pub converged: bool,
}

impl Estimate {
    /// Half the interval's width over the median: 0.05 is ±5 %.
    pub fn relative_half_width(&self) -> f64 {
        if self.median > 0.0 {
            (self.hi - self.lo) / 2.0 / self.median
        } else {
            f64::INFINITY
        }
    }

    /// This one is faster than `other` beyond both intervals (its whole interval lies below
    /// the other's).
    pub fn faster_beyond(&self, other: &Estimate) -> bool {
        self.hi < other.lo
    }

    /// The two intervals overlap: the measurement cannot tell the two apart.
    pub fn overlaps(&self, other: &Estimate) -> bool {
        self.lo <= other.hi && other.lo <= self.hi
    }

    /// A value known exactly (tests, a row that was not timed).
    pub fn exact(ms: f64) -> Estimate {
        Estimate {
            median: ms,
            lo: ms,
            hi: ms,
            rounds: 0,
            converged: true,
        }
    }
}

/// A duration in milliseconds, the unit every time here is stated in.
pub fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The median of `samples` (the mean of the two middle ones for an even count).
pub fn median(samples: &[f64]) -> f64 {
    let mut v = samples.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        _ => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

/// The 1-based rank `l` of the lower end of the distribution-free 95 % interval of the median
/// of `n` samples: `[x₍l₎, x₍n+1−l₎]` covers the true median with probability
/// `1 − 2·P(B ≤ l−1)`, B ~ Binomial(n, ½), the largest `l` keeping that ≥ 95 %. `None` below 6
/// samples, where even `[min, max]` covers less than 95 %.
pub fn interval_rank(n: usize) -> Option<usize> {
    if n == 0 {
        return None;
    }
    // ln P(B = k), accumulated from k = 0 in log space (0.5ⁿ underflows beyond n ≈ 1074).
    let ln_half_n = n as f64 * 0.5f64.ln();
    let mut ln_choose = 0.0f64;
    let mut cdf = 0.0f64;
    let mut rank = None;
    for k in 0..n {
        cdf += (ln_choose + ln_half_n).exp();
        // P(B ≤ k) ≤ 2.5 % makes l = k + 1 acceptable.
        if cdf <= 0.025 {
            rank = Some(k + 1);
        } else {
            break;
        }
        ln_choose += ((n - k) as f64).ln() - ((k + 1) as f64).ln();
    }
    rank
}

/// The median and its 95 % interval from `samples`, with `[min, max]` when there are too few
/// samples for a 95 % interval (then never `converged`).
pub fn estimate(samples: &[f64], target: f64) -> Estimate {
    let mut v = samples.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return Estimate {
            median: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
            rounds: 0,
            converged: false,
        };
    }
    let rank = interval_rank(n);
    let (lo, hi) = match rank {
        Some(l) => (v[l - 1], v[n - l]),
        None => (v[0], v[n - 1]),
    };
    let mut e = Estimate {
        median: median(&v),
        lo,
        hi,
        rounds: n,
        converged: false,
    };
    e.converged = rank.is_some() && e.relative_half_width() <= target;
    e
}

/// A small deterministic generator (xorshift64*): the shuffles are reproducible from the seed.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `[0, 1)`.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Fisher–Yates.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = (self.next_u64() % (i as u64 + 1)) as usize;
            items.swap(i, j);
        }
    }
}

/// Which configuration to draw next, round by round, and when to stop.
///
/// ```text
/// let mut s = Schedule::new(n, Plan::LAB, seed);
/// while let Some(i) = s.next_configuration() { let ms = draw(i); s.record(ms); }
/// let estimates = s.estimates();
/// ```
#[derive(Clone, Debug)]
pub struct Schedule {
    plan: Plan,
    rng: Rng,
    samples: Vec<Vec<f64>>,
    /// This round's order and how far into it the caller is.
    order: Vec<usize>,
    at: usize,
    /// Rounds begun so far (warm-up included).
    round: usize,
    kept_ms: f64,
    /// The index `next` handed out and `record` has not yet taken.
    pending: Option<usize>,
    done: bool,
    /// Every round's order, for the tests and the JSON (`orders`).
    orders: Vec<Vec<usize>>,
}

impl Schedule {
    pub fn new(configurations: usize, plan: Plan, seed: u64) -> Self {
        Self {
            plan,
            rng: Rng::new(seed),
            samples: vec![Vec::new(); configurations],
            order: Vec::new(),
            at: 0,
            round: 0,
            kept_ms: 0.0,
            pending: None,
            done: configurations == 0,
            orders: Vec::new(),
        }
    }

    /// Rounds completed and kept.
    pub fn kept_rounds(&self) -> usize {
        self.samples.first().map_or(0, Vec::len)
    }

    /// Whether the round being drawn is a warm-up round (its times are thrown away).
    pub fn warming_up(&self) -> bool {
        self.round <= self.plan.warmup_rounds
    }

    /// The round being drawn (1-based, warm-up included) and the most there can be.
    pub fn progress(&self) -> (usize, usize) {
        (self.round, self.plan.warmup_rounds + self.plan.max_rounds)
    }

    fn stop_now(&self) -> bool {
        let kept = self.kept_rounds();
        if kept >= self.plan.max_rounds || (kept > 0 && self.kept_ms >= self.plan.max_total_ms) {
            return true;
        }
        kept >= self.plan.min_rounds
            && self
                .samples
                .iter()
                .all(|s| estimate(s, self.plan.target).converged)
    }

    /// The configuration to draw and time next, or `None` when the run is over. Call
    /// [`Self::record`] with its time before asking again.
    pub fn next_configuration(&mut self) -> Option<usize> {
        if self.done {
            return None;
        }
        if let Some(i) = self.pending {
            return Some(i);
        }
        if self.at == self.order.len() {
            // A round just ended (or none began): ask the stop rule, then shuffle the next.
            if self.round > self.plan.warmup_rounds && self.stop_now() {
                self.done = true;
                return None;
            }
            self.order = (0..self.samples.len()).collect();
            self.rng.shuffle(&mut self.order);
            self.orders.push(self.order.clone());
            self.at = 0;
            self.round += 1;
        }
        let i = self.order[self.at];
        self.pending = Some(i);
        Some(i)
    }

    /// The time of the configuration [`Self::next_configuration`] returned, ms.
    pub fn record(&mut self, ms: f64) {
        let Some(i) = self.pending.take() else {
            return;
        };
        self.at += 1;
        if !self.warming_up() {
            self.samples[i].push(ms);
            self.kept_ms += ms;
        }
    }

    pub fn samples(&self) -> &[Vec<f64>] {
        &self.samples
    }

    /// Every round's order (warm-up included).
    pub fn orders(&self) -> &[Vec<usize>] {
        &self.orders
    }

    pub fn estimates(&self) -> Vec<Estimate> {
        self.samples
            .iter()
            .map(|s| estimate(s, self.plan.target))
            .collect()
    }
}

/// Times `configurations` interleaved under `plan`: `time(i)` draws configuration `i` once and
/// returns how long it took, ms. `progress(round, max)` is called as each round begins.
pub fn interleave<E>(
    configurations: usize,
    plan: Plan,
    seed: u64,
    mut time: impl FnMut(usize) -> Result<f64, E>,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<Estimate>, E> {
    let mut s = Schedule::new(configurations, plan, seed);
    let mut round = 0;
    while let Some(i) = s.next_configuration() {
        if s.progress().0 != round {
            round = s.progress().0;
            let (r, max) = s.progress();
            progress(r, max);
        }
        let ms = time(i)?;
        s.record(ms);
    }
    Ok(s.estimates())
}

/// The A/A control: one configuration timed twice under two names in the same interleaved run.
/// Its two intervals must overlap; when they do not, the run is too noisy to rank.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AaControl {
    /// What was entered twice (`sphere-point phong 64×32`).
    pub configuration: String,
    pub a: Estimate,
    pub b: Estimate,
    /// `b.median / a.median`.
    pub ratio: f64,
    /// The intervals overlap.
    pub agree: bool,
}

impl AaControl {
    pub fn new(configuration: String, a: Estimate, b: Estimate) -> Self {
        Self {
            configuration,
            ratio: b.median / a.median,
            agree: a.overlaps(&b),
            a,
            b,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A log-normal sample with median `m` (and spread `s` in log space).
    fn lognormal(rng: &mut Rng, m: f64, s: f64) -> f64 {
        // Box–Muller.
        let (u, v) = (rng.next_f64().max(1e-12), rng.next_f64());
        let z = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
        m * (s * z).exp()
    }

    #[test]
    fn interval_ranks_match_the_binomial_tables() {
        // Tabulated distribution-free 95 % intervals of the median: n = 6 → [x1, x6],
        // n = 10 → [x2, x9], n = 20 → [x6, x15], n = 50 → [x18, x33], n = 100 → [x40, x61].
        assert_eq!(interval_rank(5), None);
        assert_eq!(interval_rank(6), Some(1));
        assert_eq!(interval_rank(10), Some(2));
        assert_eq!(interval_rank(20), Some(6));
        assert_eq!(interval_rank(50), Some(18));
        assert_eq!(interval_rank(100), Some(40));
        // Large n does not underflow: near n/2 − 0.98·√n.
        let l = interval_rank(5000).unwrap();
        assert!((2429..=2432).contains(&l), "{l}");
    }

    #[test]
    fn intervals_cover_the_true_median_at_the_stated_rate() {
        let mut rng = Rng::new(7);
        for n in [10, 20, 60] {
            let trials = 4000;
            let mut covered = 0;
            for _ in 0..trials {
                let s: Vec<f64> = (0..n).map(|_| lognormal(&mut rng, 10.0, 0.3)).collect();
                let e = estimate(&s, 0.05);
                if e.lo <= 10.0 && 10.0 <= e.hi {
                    covered += 1;
                }
            }
            let rate = f64::from(covered) / f64::from(trials);
            // Order-statistic intervals are conservative (exactly n = 10: 97.9 %, 20: 95.9 %,
            // 60: 97.3 %). 4000 trials: ±0.6 %.
            assert!(rate >= 0.945, "n = {n}: covered {rate}");
            assert!(rate <= 0.985, "n = {n}: covered {rate} (too wide)");
        }
        // Negative control: the interquartile half of the samples is no 95 % interval.
        let mut covered = 0;
        for _ in 0..2000 {
            let mut s: Vec<f64> = (0..20).map(|_| lognormal(&mut rng, 10.0, 0.3)).collect();
            s.sort_by(f64::total_cmp);
            if s[8] <= 10.0 && 10.0 <= s[11] {
                covered += 1;
            }
        }
        assert!(f64::from(covered) / 2000.0 < 0.9, "{covered}");
    }

    #[test]
    fn every_round_draws_each_configuration_once_in_a_shuffled_order() {
        let mut s = Schedule::new(5, Plan::fixed(12), 3);
        let mut drawn = 0;
        while let Some(i) = s.next_configuration() {
            s.record(1.0 + i as f64);
            drawn += 1;
        }
        let orders = s.orders();
        assert_eq!(orders.len(), 2 + 12);
        assert_eq!(drawn, 5 * 14);
        for o in orders {
            let mut sorted = o.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, [0, 1, 2, 3, 4]);
        }
        let distinct: std::collections::BTreeSet<&Vec<usize>> = orders.iter().collect();
        assert!(distinct.len() >= 10, "orders are shuffled: {distinct:?}");
        // Warm-up rounds are not kept.
        assert!(s.samples().iter().all(|v| v.len() == 12));
        let e = s.estimates();
        assert_eq!(e[3].median, 4.0);
        assert!(e.iter().all(|e| e.converged));
        // The same seed gives the same orders; another seed others.
        let again = |seed| {
            let mut s = Schedule::new(5, Plan::fixed(12), seed);
            while s.next_configuration().is_some() {
                s.record(1.0);
            }
            s.orders().to_vec()
        };
        assert_eq!(again(3), orders);
        assert_ne!(again(4), orders);
    }

    #[test]
    fn the_run_stops_when_every_interval_is_tight_or_at_the_cap() {
        let plan = Plan {
            warmup_rounds: 1,
            min_rounds: 8,
            max_rounds: 200,
            target: 0.05,
            max_total_ms: f64::INFINITY,
        };
        let mut rng = Rng::new(11);
        // Tight samples: stops at the minimum.
        let tight = interleave::<()>(
            3,
            plan,
            1,
            |i| Ok((i as f64 + 1.0) * (1.0 + 0.01 * rng.next_f64())),
            |_, _| {},
        )
        .unwrap();
        assert!(
            tight.iter().all(|e| e.rounds == 8 && e.converged),
            "{tight:?}"
        );
        // One noisy configuration keeps the run going for all (and they share its rounds).
        let noisy = interleave::<()>(
            3,
            plan,
            1,
            |i| {
                Ok(if i == 2 {
                    lognormal(&mut rng, 5.0, 0.2)
                } else {
                    1.0
                })
            },
            |_, _| {},
        )
        .unwrap();
        assert!(noisy[2].rounds > 8 && noisy[2].converged, "{:?}", noisy[2]);
        assert_eq!(noisy[0].rounds, noisy[2].rounds);
        // Hopeless noise: the cap, not converged.
        let capped = interleave::<()>(
            2,
            Plan {
                max_rounds: 30,
                ..plan
            },
            1,
            |_| Ok(lognormal(&mut rng, 5.0, 3.0)),
            |_, _| {},
        )
        .unwrap();
        assert!(capped.iter().all(|e| e.rounds == 30 && !e.converged));
        // The time cap ends the round in which it is reached.
        let timed = interleave::<()>(
            2,
            Plan {
                max_total_ms: 100.0,
                ..plan
            },
            1,
            |_| Ok(lognormal(&mut rng, 5.0, 3.0)),
            |_, _| {},
        )
        .unwrap();
        assert!(timed[0].rounds < 200, "{:?}", timed[0]);
    }

    #[test]
    fn the_aa_control_agrees_with_itself_and_fails_when_one_is_slowed() {
        let mut rng = Rng::new(5);
        // A drifting machine: every configuration slows over the run. Interleaving makes the
        // drift hit both copies alike.
        let mut t = 0.0;
        let mut run = |slow: f64| {
            interleave::<()>(
                3,
                Plan::LAB,
                9,
                |i| {
                    t += 1.0;
                    let drift = 1.0 + t / 200.0;
                    let base = if i == 2 { 20.0 } else { 10.0 };
                    let factor = if i == 1 { slow } else { 1.0 };
                    Ok(base * factor * drift * (1.0 + 0.1 * rng.next_f64()))
                },
                |_, _| {},
            )
            .unwrap()
        };
        let e = run(1.0);
        let aa = AaControl::new("x".into(), e[0], e[1]);
        assert!(aa.agree, "{aa:?}");
        assert!((aa.ratio - 1.0).abs() < 0.05, "{aa:?}");
        // Negative control: the second copy 15 % slower on purpose.
        let e = run(1.15);
        let aa = AaControl::new("x".into(), e[0], e[1]);
        assert!(!aa.agree, "{aa:?}");
        assert!(e[0].faster_beyond(&e[1]));
    }
}
