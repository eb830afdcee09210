//! The feature costs a suite with `features` measures: the bench scene with 1, 4 and 16 lights of
//! each type and with each map, in its specialised pipeline and in the general shader, timed
//! interleaved; and a frame's deterministic work.

use crate::gpu::native::NativeRenderer;
use crate::gpu::{Prepared, RenderOptions};
use crate::lab::measure::{scene_timing, time_interleaved};
use crate::lab::results::{FeatureCost, SceneTiming};
use crate::scene::{Attenuation, LightKind, Scene};
use crate::timing::Plan;
use indicatif::ProgressBar;
use std::sync::atomic::AtomicBool;

/// The benchmark scene with its `count` lights turned into `kind` lights (same places, aimed at
/// the origin).
pub(super) fn lights_scene(size: u32, count: usize, kind: &str) -> Scene {
    let mut scene = crate::fixtures::bench_scene(size, count);
    for light in &mut scene.lights {
        let LightKind::Point { position, .. } = light.kind else {
            continue;
        };
        let towards = [-position[0], -position[1], -position[2]];
        light.kind = match kind {
            "directional" => LightKind::Directional { direction: towards },
            "spot" => LightKind::Spot {
                position,
                direction: towards,
                cutoff_deg: 30.0,
                exponent: 10.0,
                attenuation: Attenuation::default(),
            },
            _ => light.kind.clone(),
        };
    }
    scene
}

/// What each feature costs: the bench scene with 1, 4 and 16 lights of each type, and with each
/// map, in its specialised pipeline and in the general sixteen-slot shader, every case and
/// both shaders timed interleaved in one run (so "specialised is slower than general" cannot
/// come from the machine's load moving between two timings).
pub(super) fn feature_costs(
    gpu: &mut NativeRenderer,
    size: u32,
    plan: Plan,
    stop: &AtomicBool,
    progress: &ProgressBar,
) -> anyhow::Result<(Vec<FeatureCost>, SceneTiming)> {
    let general = RenderOptions {
        general_shader: true,
        ..RenderOptions::default()
    };
    let mut cases: Vec<(String, u32, Scene)> = Vec::new();
    for kind in ["directional", "point", "spot"] {
        for count in [1usize, 4, 16] {
            cases.push((
                format!("{kind} lights"),
                count as u32,
                lights_scene(size, count, kind),
            ));
        }
    }
    for (name, scene) in crate::fixtures::map_scenes(&crate::fixtures::bench_scene(size, 1)) {
        cases.push((name.to_string(), 1, scene));
    }
    progress.set_message("feature costs: preparing");
    let mut prepared = Vec::with_capacity(2 * cases.len());
    let mut work = Vec::with_capacity(2 * cases.len());
    for (_, _, scene) in &cases {
        for options in [RenderOptions::default(), general] {
            let p = gpu.prepare_with(scene, options)?;
            gpu.draw(&p)?; // compiles the pipelines before anything is timed
            work.push(frame_work(gpu, &p).map(|w| w.2));
            prepared.push(p);
        }
    }
    // The A/A copy: directional lights × 4 in the specialised shader (cases[1], arm 2).
    let aa = 2;
    let timed = time_interleaved(gpu, &prepared, aa, plan, "features", stop, |r, max| {
        progress.set_message(format!("feature costs: round {r}/{max}"))
    })?;
    progress.inc(FEATURE_CASES);
    let costs = cases
        .into_iter()
        .enumerate()
        .map(|(i, (feature, count, _))| FeatureCost {
            feature,
            count,
            specialised_ms: timed.estimates[2 * i].median,
            general_ms: timed.estimates[2 * i + 1].median,
            specialised: timed.estimates[2 * i],
            general: timed.estimates[2 * i + 1],
            specialised_work: work[2 * i],
            general_work: work[2 * i + 1],
        })
        .collect();
    let timing = scene_timing("features", "directional lights × 4, specialised", &timed);
    Ok((costs, timing))
}

/// The GPU work of one frame of `prepared` (`crate::gpu::work`: pipeline statistics where
/// the adapter has them, else the rasterised coverage): vertex and fragment invocations and
/// the total work. Deterministic.
pub(super) fn frame_work(gpu: &mut NativeRenderer, prepared: &Prepared) -> Option<(u64, u64, u64)> {
    let w = gpu.work(prepared).ok()?;
    Some((w.vertex_invocations, w.fragment_invocations, w.work()))
}

pub(super) const FEATURE_CASES: u64 = 9 + 6;
