//! `"auto"` judged by brute force: on a held-out scene, the cheapest configuration that meets
//! the scene's budget, found by exhaustive search over method × tessellation (measured against
//! the f64 ground truth, never predicted), timed interleaved with auto's own choice in the
//! same run. The measure is auto's regret, `auto / cheapest`, never its savings against the
//! dearest configuration.
//!
//! The search gives every object under auto the same configuration: each method, and for a
//! sphere or torus each segment count of auto's ladder (rings half as many); a plane or cube
//! keeps its geometry and is drawn per-fragment Phong (exact on flat faces; auto gives it the
//! same), a glTF or triangle mesh keeps its geometry and takes the method. Within a method a
//! finer tessellation only adds triangles, so its cheapest configuration that meets the budget
//! is the coarsest that does: the ladder is walked from the coarsest up and stops there. The
//! contenders (one a method at most) are then timed interleaved with auto's scene and an A/A
//! copy of it. Auto's scene is what `shadelab render` draws: the model's proposal checked
//! against the same ground truth ([`checked`]).

use super::auto_fit::checked;
use super::measure::{scene_timing, time_interleaved};
use super::results::{AutoEvaluation, Cheapest, SceneTiming};
use crate::auto::{AutoModel, LADDER};
use crate::gpu::native::NativeRenderer;
use crate::scene::{Mesh, Scene, Shading, ShadingChoice};
use crate::timing::Plan;
use anyhow::Context;
use std::sync::atomic::AtomicBool;

/// Auto is over its bound when its whole interval lies above this many times the cheapest's.
pub const REGRET_BOUND: f64 = 1.25;

/// `scene` with every auto object drawn with `method` at `segments` (spheres and tori; other
/// meshes keep their geometry, planes and cubes Phong). `None` where the configuration cannot
/// be drawn (past the scene's triangle limit).
pub fn uniform(scene: &Scene, method: Shading, segments: u32) -> Option<Scene> {
    let mut s = scene.clone();
    for object in &mut s.objects {
        if scene.choice_of(object) != ShadingChoice::Auto {
            continue;
        }
        let m = match object.mesh {
            Mesh::Plane { .. } | Mesh::Cube { .. } => Shading::Phong,
            _ => method,
        };
        object.shading = Some(ShadingChoice::Method(m));
        if matches!(object.mesh, Mesh::Sphere { .. } | Mesh::Torus { .. }) {
            object.mesh.set_tessellation(segments, segments / 2);
        }
    }
    if s.render.shading == ShadingChoice::Auto {
        s.render.shading = ShadingChoice::Method(Shading::Phong);
    }
    s.tessellation_given.clear();
    let triangles: u64 = s.objects.iter().map(|o| o.mesh.triangle_count()).sum();
    (triangles <= crate::scene::MAX_TRIANGLES).then_some(s)
}

/// Whether any auto object's tessellation is the project's to choose.
fn tessellated(scene: &Scene) -> bool {
    scene.objects.iter().any(|o| {
        scene.choice_of(o) == ShadingChoice::Auto
            && matches!(o.mesh, Mesh::Sphere { .. } | Mesh::Torus { .. })
    })
}

/// A candidate's name: `phong 24x12`, `gouraud` (no tessellation chosen).
fn name(method: Shading, segments: Option<u32>) -> String {
    match segments {
        Some(s) => format!("{} {s}x{}", method.name(), s / 2),
        None => method.name().to_string(),
    }
}

/// `"auto"` on one held-out scene: resolved with `model`, its FLIP against the f64 ground
/// truth, the exhaustive cheapest configuration within the budget, and the two timed
/// interleaved (with an A/A copy of auto's); once `stop` is set the timing ends at the least
/// rounds an interval needs.
pub fn evaluate(
    gpu: &mut NativeRenderer,
    scene_name: &str,
    scene: &Scene,
    model: &AutoModel,
    plan: Plan,
    stop: &AtomicBool,
    mut progress: impl FnMut(String),
) -> anyhow::Result<(AutoEvaluation, SceneTiming)> {
    let budget = scene.render.error_budget;
    progress(format!("auto: {scene_name}: ground truth"));
    let truth =
        crate::reference::render(scene).with_context(|| format!("{scene_name}: reference"))?;
    let flip_of = |gpu: &mut NativeRenderer, s: &Scene| -> anyhow::Result<f64> {
        let image = gpu.render(s)?;
        Ok(crate::metrics::compare(&truth, &image)?.flip_mean)
    };
    progress(format!("auto: {scene_name}: checking the model's choice"));
    let auto = checked(scene, model, |s| flip_of(gpu, s))
        .with_context(|| format!("{scene_name}: auto"))?;
    let (resolved, choices, auto_flip) = (auto.scene, auto.choices, auto.flip_mean);

    // The exhaustive search: per method, the coarsest configuration that meets the budget.
    let ladder: Vec<Option<u32>> = if tessellated(scene) {
        LADDER.iter().copied().map(Some).collect()
    } else {
        vec![None]
    };
    let mut searched = 0;
    let mut contenders: Vec<(String, Scene, f64)> = Vec::new();
    for method in Shading::ALL {
        for &segments in &ladder {
            let Some(s) = uniform(scene, method, segments.unwrap_or(LADDER[0])) else {
                break;
            };
            progress(format!(
                "auto: {scene_name}: searching {}",
                name(method, segments)
            ));
            let flip = flip_of(gpu, &s)?;
            searched += 1;
            if flip <= budget {
                contenders.push((name(method, segments), s, flip));
                break;
            }
        }
    }

    // Timed interleaved: auto's scene (arm 0, entered twice: the A/A control) and each
    // contender; a contender that is auto's own scene is auto's arm, not a second copy (the
    // two would differ by noise alone).
    let auto_json = resolved.canonical_json();
    let mut prepared = vec![gpu.prepare(&resolved)?];
    let mut arm_of = Vec::with_capacity(contenders.len());
    for (_, s, _) in &contenders {
        if s.canonical_json() == auto_json {
            arm_of.push(0);
        } else {
            arm_of.push(prepared.len());
            prepared.push(gpu.prepare(s)?);
        }
    }
    for p in &prepared {
        gpu.draw(p)?;
    }
    let timed = time_interleaved(
        gpu,
        &prepared,
        0,
        plan,
        &format!("auto-{scene_name}"),
        stop,
        |r, max| progress(format!("auto: {scene_name}: timing, round {r}/{max}")),
    )?;
    let auto_timing = timed.estimates[0];
    let cheapest = contenders
        .iter()
        .zip(arm_of.iter().map(|&k| &timed.estimates[k]))
        .min_by(|a, b| a.1.median.total_cmp(&b.1.median))
        .map(|((configuration, _, flip), e)| Cheapest {
            configuration: configuration.clone(),
            flip_mean: *flip,
            frame_ms: e.median,
            timing: *e,
        });
    let ratio = cheapest.as_ref().map(|c| auto_timing.median / c.frame_ms);
    let over = cheapest
        .as_ref()
        .is_some_and(|c| auto_timing.lo > REGRET_BOUND * c.timing.hi);
    let timing = scene_timing(&format!("auto: {scene_name}"), "auto's choice", &timed);
    Ok((
        AutoEvaluation {
            scene: scene_name.to_string(),
            budget,
            predicted_flip: crate::auto::predicted_frame_flip(scene, model, &choices),
            choices: choices.iter().map(ToString::to_string).collect(),
            flip_mean: auto_flip,
            frame_ms: auto_timing.median,
            timing: auto_timing,
            cheapest,
            auto_over_cheapest: ratio,
            over_regret_bound: over,
            searched,
            checked: auto.measured,
        },
        timing,
    ))
}
