//! Running a suite. Each scene is expanded into its configurations; for each (specular model,
//! MSAA, map choice) the f64 ground truth is rendered once (tessellation and method do not change
//! it), then every configuration is prepared and drawn once on the adapter, that frame compared
//! with the ground truth over the whole frame and over the pixels away from its silhouettes.
//! Then all of the scene's configurations, its floor and an A/A copy of one of them are timed
//! interleaved (`crate::timing`: shuffled rounds, the median's 95 % interval, rounds until it
//! is within ±5 %). Images and heatmaps are written as they finish; an interrupted run (Ctrl-C)
//! times what its scene measured so far and leaves whole rows only.
//!
//! The files: `expand.rs` (a suite into its configurations), `features.rs` (the feature costs),
//! `bounds.rs` (judging the run), `tables.rs` (CSV and JSON), `machine.rs` (where it ran); this
//! file is the run loop.

mod bounds;
mod expand;
mod features;
mod machine;
mod tables;

pub use bounds::{check_bounds, metric, timing_bounds};
pub use tables::write_tables;

use super::measure::{scene_timing, time_interleaved};
use super::results::*;
use super::suite::*;
use crate::auto::regressors::object_features;
use crate::gpu::native::NativeRenderer;
use crate::gpu::Prepared;
use crate::gpu::RenderOptions;
use crate::scene::Scene;
use crate::timing::{AaControl, Plan};
use anyhow::Context;
use expand::{expand, imported_triangles, triangles};
use features::{feature_costs, frame_work, FEATURE_CASES};
use image::RgbaImage;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use machine::{machine, versions};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// What `shadelab lab` was asked.
#[derive(Clone, Debug)]
pub struct Options {
    /// A suite name under `lab/suites/` or a path to a suite file.
    pub suite: String,
    pub out: PathBuf,
    /// Overrides the suite's least rounds per configuration.
    pub runs: Option<usize>,
    pub adapter: Option<String>,
    /// Only the scenes whose name matches.
    pub only: Option<regex::Regex>,
    /// The auto model judged on the held-out scenes (`None`: the one built in).
    pub model: Option<crate::auto::AutoModel>,
    /// The charts' x axis.
    pub x_axis: XAxis,
    /// The command line, recorded in `results.json`.
    pub command: String,
    /// The checkout whose `lab/` holds the suites and scenes (`--checkout`, by default `.`).
    pub checkout: PathBuf,
}

fn save(image: &RgbaImage, out: &Path, relative: &str) -> anyhow::Result<()> {
    let path = out.join(relative);
    image
        .save_with_format(&path, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))
}

/// Empties `dir`'s files (an earlier run's images), creating it when missing.
fn fresh_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_file() {
            std::fs::remove_file(&path)?;
        }
    }
    Ok(())
}

/// Runs the suite, stopping between configurations once `stop` is set (the rows so far are
/// kept, `complete` is false). Writes images as it goes; [`write_outputs`] writes the rest.
pub fn run(options: &Options, stop: &AtomicBool) -> anyhow::Result<LabResults> {
    let started = Instant::now();
    let lab = lab_dir(&options.checkout);
    let suite = Suite::load(&lab, &suite_path(&lab, &options.suite))?;
    let runs = options.runs.unwrap_or(suite.runs).max(MIN_RUNS);
    let groups = expand(&suite, &lab, options.only.as_ref())?;
    let heldout: Vec<&String> = suite
        .heldout
        .iter()
        .filter(|h| {
            options
                .only
                .as_ref()
                .is_none_or(|re| re.is_match(scene_name(h)))
        })
        .collect();
    let out = &options.out;
    fresh_dir(&out.join("images"))?;
    fresh_dir(&out.join("charts"))?;

    let watch = super::load::Watch::start();
    let mut gpu = NativeRenderer::new(options.adapter.as_deref())?;
    let adapter = crate::gpu::native::describe(gpu.adapter_info());
    let configs: u64 = groups.iter().map(|g| g.configs.len() as u64).sum();
    let total = configs + if suite.features { FEATURE_CASES } else { 0 } + heldout.len() as u64;
    let tty = std::io::stderr().is_terminal();
    let progress = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    progress.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:32} {pos}/{len} (eta {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    eprintln!(
        "lab: suite {} — {} configurations in {} groups, timed interleaved scene by scene ({runs} rounds at least), on {adapter}",
        options.suite,
        configs,
        groups.len()
    );

    let plan = Plan {
        min_rounds: runs,
        max_rounds: suite.max_rounds.max(runs),
        ..Plan::LAB
    };
    let mut rows: Vec<Row> = Vec::new();
    let mut floors: Vec<SceneFloor> = Vec::new();
    let mut timings: Vec<SceneTiming> = Vec::new();
    let mut interrupted = false;
    // The groups of one scene (its specular models, MSAA and maps) are consecutive: the
    // scene's configurations are all prepared, then timed interleaved with its floor and the
    // A/A copy.
    let mut g = 0;
    'scenes: while g < groups.len() {
        let scene = groups[g].scene.clone();
        let batch: Vec<usize> = (g..groups.len())
            .take_while(|&k| groups[k].scene == scene)
            .collect();
        g += batch.len();
        let configs: usize = batch.iter().map(|&k| groups[k].configs.len()).sum();
        if !tty {
            eprintln!(
                "lab: [{}/{total}] {scene} ({configs} configurations)",
                progress.position(),
            );
        }
        let mut scene_rows: Vec<Row> = Vec::new();
        let mut prepared: Vec<Prepared> = Vec::new();
        // The floor's geometry: the scene's configuration with the fewest triangles.
        let mut floor_scene: Option<(u64, Scene)> = None;
        'accuracy: for &k in &batch {
            let group = &groups[k];
            if stop.load(Ordering::Relaxed) {
                interrupted = true;
                break;
            }
            progress.set_message(format!("{scene}: ground truth"));
            let (w, h) = (group.truth.image.width, group.truth.image.height);
            let linear = crate::reference::render_linear(&group.truth)
                .with_context(|| format!("ground truth of {scene}"))?;
            let truth = if group.truth.render.msaa == 4 {
                crate::reference::render(&group.truth)?
            } else {
                linear.encode(group.truth.render.encoding)
            };
            let mask = crate::reference::silhouette_mask(&linear.ids, w, h, 2);
            let id = group.object as u32;
            let coverage = linear.ids.iter().filter(|&&i| i == Some(id)).count() as f64
                / linear.ids.len() as f64;
            let truth_path = format!("images/{scene}-{k:03}-truth.png");
            save(&truth, out, &truth_path)?;
            let imported = imported_triangles(&group.truth)?;
            let features = object_features(&group.truth, group.object)
                .context("the studied object exists (checked when the suite was read)")?;
            for config in &group.configs {
                // Ctrl-C: no more configurations; the ones measured so far are still timed.
                if stop.load(Ordering::Relaxed) {
                    interrupted = true;
                    break 'accuracy;
                }
                let label = match (config.segments, config.rings) {
                    (Some(s), Some(r)) => format!("{s}×{r}"),
                    _ => String::new(),
                };
                progress.set_message(format!(
                    "{scene}: {} {label} (accuracy)",
                    method_name(config.method)
                ));
                let p = gpu
                    .prepare(&config.scene)
                    .with_context(|| format!("preparing {scene}"))?;
                // The first frame compiles and uploads; it is the one compared (every frame
                // of a prepared scene is the same).
                let image = gpu.draw(&p).with_context(|| format!("rendering {scene}"))?;
                let work = frame_work(&mut gpu, &p);
                prepared.push(p);
                let frame_triangles = triangles(&config.scene, &imported);
                if floor_scene
                    .as_ref()
                    .is_none_or(|(t, _)| frame_triangles < *t)
                {
                    floor_scene = Some((frame_triangles, config.scene.clone()));
                }
                let (whole, interior) = if mask.iter().any(|&m| m) {
                    crate::metrics::compare_whole_and_masked(&truth, &image, &mask)?
                } else {
                    let m = crate::metrics::compare(&truth, &image)?;
                    (m.clone(), m)
                };
                let n = rows.len() + scene_rows.len();
                let image_path = format!("images/{scene}-{n:04}.png");
                let diff_path = format!("images/{scene}-{n:04}-diff.png");
                save(&image, out, &image_path)?;
                save(
                    &crate::metrics::diff_heatmap(&truth, &image)?,
                    out,
                    &diff_path,
                )?;
                scene_rows.push(Row {
                    scene: scene.clone(),
                    object: format!("objects[{}]", group.object),
                    method: config.method,
                    specular: config.scene.render.specular,
                    segments: config.segments,
                    rings: config.rings,
                    msaa: config.scene.render.msaa,
                    variant: group
                        .variant
                        .map_or(String::new(), |v| v.name().to_string()),
                    triangles: triangles(&config.scene, &imported),
                    frame_ms: f64::NAN,
                    gpu_ms: None,
                    flip_mean: whole.flip_mean,
                    psnr_db: whole.psnr_db,
                    max_abs: whole.max_abs,
                    pct_over_1: whole.pct_over_1,
                    pareto: false,
                    frame_ms_lo: f64::NAN,
                    frame_ms_hi: f64::NAN,
                    rounds: 0,
                    pareto_tie: false,
                    vertex_invocations: work.as_ref().map(|w| w.0),
                    fragment_invocations: work.as_ref().map(|w| w.1),
                    work: work.as_ref().map(|w| w.2),
                    mean_abs: whole.mean_abs,
                    pct_over_2: whole.pct_over_2,
                    flip_interior: interior.flip_mean,
                    pct_over_1_interior: interior.pct_over_1,
                    coverage,
                    extent_px: features.extent_px,
                    shininess: features.shininess,
                    lights: features.lights.clone(),
                    maps: features.maps.clone(),
                    image: image_path,
                    diff: diff_path,
                });
            }
        }
        if scene_rows.is_empty() {
            break 'scenes;
        }
        // The floor: the scene's cheapest geometry (its configuration with the fewest
        // triangles) with the constant fragment shader: no configuration draws less.
        let floor_options = RenderOptions {
            floor: true,
            ..RenderOptions::default()
        };
        let floor_of = floor_scene.map_or_else(|| groups[batch[0]].truth.clone(), |(_, s)| s);
        let floor = gpu
            .prepare_with(&floor_of, floor_options)
            .with_context(|| format!("the floor of {scene}"))?;
        gpu.draw(&floor)?;
        prepared.push(floor);
        // The A/A copy: the configuration in the middle of the scene's list.
        let aa = scene_rows.len() / 2;
        let timed = time_interleaved(&mut gpu, &prepared, aa, plan, &scene, stop, |r, max| {
            progress.set_message(format!("{scene}: timing, round {r}/{max}"))
        })?;
        for ((row, e), gpu_ms) in scene_rows
            .iter_mut()
            .zip(&timed.estimates)
            .zip(&timed.gpu_ms)
        {
            row.frame_ms = e.median;
            row.frame_ms_lo = e.lo;
            row.frame_ms_hi = e.hi;
            row.rounds = e.rounds;
            row.gpu_ms = *gpu_ms;
        }
        let floor_timing = timed.estimates[scene_rows.len()];
        floors.push(SceneFloor {
            scene: scene.clone(),
            frame_ms: floor_timing.median,
            timing: floor_timing,
        });
        let aa_row = &scene_rows[aa];
        let configuration = format!(
            "{} {}",
            method_name(aa_row.method),
            super::chart::row_label(aa_row)
        );
        timings.push(scene_timing(&scene, &configuration, &timed));
        progress.inc(configs as u64);
        rows.extend(scene_rows);
        if interrupted || stop.load(Ordering::Relaxed) {
            interrupted = true;
            break 'scenes;
        }
    }
    mark_pareto(&mut rows);

    let size = suite.size.map_or(512, |[w, _]| w);
    let mut features = Vec::new();
    if suite.features && !interrupted {
        let (f, timing) = feature_costs(&mut gpu, size, plan, stop, &progress)?;
        features = f;
        timings.push(timing);
    }
    let mut auto = Vec::new();
    for name in heldout {
        if interrupted || stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let scene = load_scene(&lab, name)?;
        let (evaluation, timing) = super::regret::evaluate(
            &mut gpu,
            scene_name(name),
            &scene,
            options
                .model
                .as_ref()
                .unwrap_or_else(|| crate::auto::AutoModel::builtin()),
            plan,
            stop,
            |m| progress.set_message(m),
        )?;
        auto.push(evaluation);
        timings.push(timing);
        progress.inc(1);
    }
    progress.finish_and_clear();

    let aa_control = timings.iter().map(|t| t.aa.clone()).max_by(|a, b| {
        let off = |x: &AaControl| (x.ratio.ln()).abs();
        (!a.agree, off(a))
            .partial_cmp(&(!b.agree, off(b)))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut results = LabResults {
        command: options.command.clone(),
        suite: options.suite.clone(),
        complete: !interrupted,
        machine: machine(),
        adapter,
        versions: versions(),
        runs,
        budget: suite.budget,
        seconds: started.elapsed().as_secs_f64(),
        rows,
        features,
        bounds: Vec::new(),
        auto,
        floors,
        aa_control,
        timings,
        plan,
        load: watch.finish(),
        x_axis: options.x_axis,
    };
    results.bounds = check_bounds(&suite, &results, options.only.is_some() || interrupted);
    Ok(results)
}

#[cfg(test)]
mod tests;
