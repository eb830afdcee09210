//! Timing prepared scenes on the adapter, interleaved (`crate::timing`), as the lab's rows and
//! its check of `"auto"` both do: one timer for both, so the rows and the regret are measured
//! alike.

use super::results::SceneTiming;
use super::suite::MIN_RUNS;
use crate::gpu::native::NativeRenderer;
use crate::gpu::Prepared;
use crate::timing::{ms, AaControl, Estimate, Plan};
use anyhow::Context;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Prepared scenes timed interleaved, one of them twice (the A/A control).
pub(crate) struct Timed {
    /// One per prepared scene, in order.
    pub estimates: Vec<Estimate>,
    /// The median GPU time of each, where every frame had one.
    pub gpu_ms: Vec<Option<f64>>,
    /// `prepared[aa]` against its second copy.
    pub aa: (Estimate, Estimate),
}

/// A seed from a name: the same scene is shuffled the same way in every run.
fn seed(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    })
}

/// Draws `prepared` interleaved under `plan` (`crate::timing`), with `prepared[aa]` entered a
/// second time as the A/A control; each frame is timed from recording to its pixels read back.
/// Once `stop` is set the rounds end as soon as every configuration has the least rounds an
/// interval needs ([`MIN_RUNS`]).
pub(crate) fn time_interleaved(
    gpu: &mut NativeRenderer,
    prepared: &[Prepared],
    aa: usize,
    plan: Plan,
    name: &str,
    stop: &AtomicBool,
    mut progress: impl FnMut(usize, usize),
) -> anyhow::Result<Timed> {
    let arms = prepared.len() + 1;
    let of = |arm: usize| if arm == prepared.len() { aa } else { arm };
    let mut gpu_samples: Vec<Vec<Option<f64>>> = vec![Vec::new(); arms];
    let mut schedule = crate::timing::Schedule::new(arms, plan, seed(name));
    let mut round = 0;
    while let Some(arm) = schedule.next_configuration() {
        // Ctrl-C: the least rounds an interval needs, then stop (a second Ctrl-C quits).
        if stop.load(Ordering::Relaxed) && schedule.samples().iter().all(|s| s.len() >= MIN_RUNS) {
            break;
        }
        if schedule.progress().0 != round {
            round = schedule.progress().0;
            progress(round, schedule.progress().1);
        }
        let start = Instant::now();
        gpu.draw(&prepared[of(arm)])
            .with_context(|| format!("timing {name}"))?;
        let elapsed = ms(start.elapsed());
        if !schedule.warming_up() {
            gpu_samples[arm].push(gpu.last_gpu_ms());
        }
        schedule.record(elapsed);
    }
    let estimates = schedule.estimates();
    let gpu_ms = gpu_samples[..prepared.len()]
        .iter()
        .map(|v| {
            let all: Option<Vec<f64>> = v.iter().copied().collect();
            all.filter(|a| !a.is_empty())
                .map(|a| crate::timing::median(&a))
        })
        .collect();
    Ok(Timed {
        aa: (estimates[aa], estimates[prepared.len()]),
        estimates: estimates[..prepared.len()].to_vec(),
        gpu_ms,
    })
}

/// A timed scene's A/A control, rounds and whether it can be ranked.
pub(crate) fn scene_timing(scene: &str, configuration: &str, timed: &Timed) -> SceneTiming {
    let aa = AaControl::new(format!("{scene}: {configuration}"), timed.aa.0, timed.aa.1);
    SceneTiming {
        scene: scene.to_string(),
        ranked: aa.agree,
        arms: timed.estimates.len() + 1,
        rounds: timed.aa.1.rounds,
        converged: timed.estimates.iter().all(|e| e.converged) && timed.aa.1.converged,
        aa,
    }
}
