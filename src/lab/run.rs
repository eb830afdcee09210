//! Running a suite. Each scene is expanded into its configurations; for each (specular model,
//! MSAA, map choice) the f64 ground truth is rendered once (tessellation and method do not change
//! it), then every configuration is prepared and drawn once on the adapter, that frame compared
//! with the ground truth over the whole frame and over the pixels away from its silhouettes.
//! Then all of the scene's configurations, its floor and an A/A copy of one of them are timed
//! interleaved (`crate::timing`: shuffled rounds, the median's 95 % interval, rounds until it
//! is within ±5 %). Images and heatmaps are written as they finish; an interrupted run (Ctrl-C)
//! times what its scene measured so far and leaves whole rows only.

use super::measure::{scene_timing, time_interleaved};
use super::results::*;
use super::suite::*;
use crate::auto::regressors::object_features;
use crate::gpu::native::NativeRenderer;
use crate::gpu::Prepared;
use crate::gpu::RenderOptions;
use crate::scene::{Attenuation, LightKind, Mesh, Scene, Shading, SpecularModel};
use crate::timing::{AaControl, Plan};
use anyhow::Context;
use image::RgbaImage;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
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
}

/// One configuration to measure.
struct Config {
    method: Shading,
    segments: Option<u32>,
    rings: Option<u32>,
    scene: Scene,
}

/// A ground truth and the configurations measured against it.
struct Group {
    scene: String,
    object: usize,
    variant: Option<Variant>,
    truth: Scene,
    configs: Vec<Config>,
}

/// Gives the configuration to the whole scene, so no part of the frame is held fixed while
/// the studied object is swept (a floor left at one subdivision under Gouraud would keep the
/// frame's error from falling however fine the sphere): every object gets `method`; the
/// studied object gets the tessellation `t`, and every other sphere, torus or plane the same
/// fineness — a plane of `n` subdivisions matches a sphere of `2n × n` (its rows as many as
/// the sphere's rings).
fn sweep_every_object(scene: &mut Scene, studied: usize, method: Shading, t: Option<[u32; 2]>) {
    use crate::scene::{MAX_SEGMENTS, MIN_SEGMENTS};
    let studied_is_plane = matches!(scene.objects[studied].mesh, Mesh::Plane { .. });
    for (i, object) in scene.objects.iter_mut().enumerate() {
        object.shading = Some(method.into());
        let Some([segments, rings]) = t else {
            continue;
        };
        if i == studied {
            object.mesh.set_tessellation(segments, rings);
            continue;
        }
        match (&object.mesh, studied_is_plane) {
            (Mesh::Plane { .. }, false) => {
                object.mesh.set_tessellation(rings.max(1), rings.max(1));
            }
            (Mesh::Sphere { .. } | Mesh::Torus { .. }, true) => {
                let s = (2 * segments).clamp(MIN_SEGMENTS, MAX_SEGMENTS);
                let r = segments.clamp(MIN_SEGMENTS, MAX_SEGMENTS);
                object.mesh.set_tessellation(s, r);
            }
            (Mesh::Plane { .. }, true) | (Mesh::Sphere { .. } | Mesh::Torus { .. }, false) => {
                object.mesh.set_tessellation(segments, rings);
            }
            _ => {}
        }
    }
}

fn expand(suite: &Suite, lab: &Path, only: Option<&regex::Regex>) -> anyhow::Result<Vec<Group>> {
    use crate::scene::{MAX_SEGMENTS, MIN_SEGMENTS};
    let mut groups = Vec::new();
    for (i, s) in suite.scenes.iter().enumerate() {
        let name = scene_name(&s.scene).to_string();
        if only.is_some_and(|re| !re.is_match(&name)) {
            continue;
        }
        let invalid = |message: String| SuiteError::Invalid {
            path: PathBuf::from(&s.scene),
            message: format!("scenes[{i}]: {message}"),
        };
        let mut base = load_scene(lab, &s.scene)?;
        if let Some([w, h]) = suite.size {
            base.image.width = w;
            base.image.height = h;
        }
        if s.object >= base.objects.len() {
            return Err(invalid(format!(
                "object {} does not exist (the scene has {})",
                s.object,
                base.objects.len()
            ))
            .into());
        }
        let (lowest, kind) = match base.objects[s.object].mesh {
            Mesh::Plane { .. } => (1, "a plane's subdivisions"),
            _ => (MIN_SEGMENTS, "segments and rings"),
        };
        if let Some(t) = s
            .tessellations
            .iter()
            .flatten()
            .find(|&&n| !(lowest..=MAX_SEGMENTS).contains(&n))
        {
            return Err(invalid(format!(
                "tessellations: {t} is outside {lowest}..={MAX_SEGMENTS} ({kind})"
            ))
            .into());
        }
        let speculars = if s.specular.is_empty() {
            vec![base.render.specular]
        } else {
            s.specular.clone()
        };
        let msaas = if s.msaa.is_empty() {
            vec![base.render.msaa]
        } else {
            s.msaa.clone()
        };
        let variants: Vec<Option<Variant>> = if s.variants.is_empty() {
            vec![None]
        } else {
            s.variants.iter().copied().map(Some).collect()
        };
        let tessellations: Vec<Option<[u32; 2]>> = if s.tessellations.is_empty() {
            vec![None]
        } else {
            s.tessellations.iter().copied().map(Some).collect()
        };
        for &specular in &speculars {
            for &msaa in &msaas {
                for &variant in &variants {
                    let mut truth = base.clone();
                    truth.render.specular = specular;
                    truth.render.msaa = msaa;
                    if let Some(v) = variant {
                        v.apply(&mut truth, s.object);
                    }
                    let mut configs = Vec::new();
                    for &method in &s.methods {
                        for &t in &tessellations {
                            let mut scene = truth.clone();
                            if suite.sweep_every_object {
                                sweep_every_object(&mut scene, s.object, method, t);
                            } else {
                                let object = &mut scene.objects[s.object];
                                if let Some([segments, rings]) = t {
                                    object.mesh.set_tessellation(segments, rings);
                                }
                                object.shading = Some(method.into());
                            }
                            let object = &scene.objects[s.object];
                            let (segments, rings) = object.mesh.tessellation().unzip();
                            configs.push(Config {
                                method,
                                segments,
                                rings,
                                scene,
                            });
                        }
                    }
                    groups.push(Group {
                        scene: name.clone(),
                        object: s.object,
                        variant,
                        truth,
                        configs,
                    });
                }
            }
        }
    }
    Ok(groups)
}

/// Triangles of the whole frame; glTF assets counted after import.
fn triangles(scene: &Scene, imported: &[u64]) -> u64 {
    scene
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| match o.mesh {
            Mesh::Gltf(_) => imported.get(i).copied().unwrap_or(0),
            ref m => m.triangle_count(),
        })
        .sum()
}

/// Each object's imported triangle count (0 for meshes the project tessellates).
fn imported_triangles(scene: &Scene) -> anyhow::Result<Vec<u64>> {
    if !scene
        .objects
        .iter()
        .any(|o| matches!(o.mesh, Mesh::Gltf(_)))
    {
        return Ok(vec![0; scene.objects.len()]);
    }
    let resolved = crate::mesh::parts::Loaded::new(
        scene,
        &crate::texture::NoAssets,
        &crate::texture::TextureLimits::default(),
    )
    .map_err(|e| anyhow::anyhow!("{}", crate::scene::SceneErrors(e)))?;
    Ok(resolved
        .parts
        .iter()
        .map(|parts| {
            parts
                .iter()
                .map(|p| match &p.geometry {
                    crate::mesh::parts::Geometry::Imported { data, .. } => {
                        data.triangle_count() as u64
                    }
                    crate::mesh::parts::Geometry::Primitive { mesh: m, .. } => m.triangle_count(),
                })
                .sum()
        })
        .collect())
}

fn save(image: &RgbaImage, out: &Path, relative: &str) -> anyhow::Result<()> {
    let path = out.join(relative);
    image
        .save_with_format(&path, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))
}

/// The machine: host name, CPU model and count, OS.
fn machine() -> String {
    let read = |p: &str| std::fs::read_to_string(p).unwrap_or_default();
    let host = read("/etc/hostname").trim().to_string();
    let cpuinfo = read("/proc/cpuinfo");
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .map(|l| l.trim_start_matches([' ', '\t', ':']).to_string())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    let os = read("/etc/os-release")
        .lines()
        .find_map(|l| l.strip_prefix("PRETTY_NAME="))
        .map(|l| l.trim_matches('"').to_string())
        .unwrap_or_else(|| std::env::consts::OS.to_string());
    format!("{host}: {cpus} × {model}, {os}")
}

/// The versions of shadelab and of the graphics crates it was built with (from Cargo.lock).
fn versions() -> std::collections::BTreeMap<String, String> {
    let lock = include_str!("../../Cargo.lock");
    let mut out = std::collections::BTreeMap::new();
    out.insert("shadelab".into(), env!("CARGO_PKG_VERSION").into());
    for name in ["wgpu", "naga", "nv-flip", "tiny-skia"] {
        let entry = format!("name = \"{name}\"\nversion = \"");
        if let Some(at) = lock.find(&entry) {
            let rest = &lock[at + entry.len()..];
            if let Some(end) = rest.find('"') {
                out.insert(name.into(), rest[..end].into());
            }
        }
    }
    out
}

/// The benchmark scene with its `count` lights turned into `kind` lights (same places, aimed at
/// the origin).
fn lights_scene(size: u32, count: usize, kind: &str) -> Scene {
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
fn feature_costs(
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
fn frame_work(gpu: &mut NativeRenderer, prepared: &Prepared) -> Option<(u64, u64, u64)> {
    let w = gpu.work(prepared).ok()?;
    Some((w.vertex_invocations, w.fragment_invocations, w.work()))
}

const FEATURE_CASES: u64 = 9 + 6;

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
    let lab = lab_dir();
    let suite = Suite::load(&suite_path(&lab, &options.suite))?;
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

/// A numeric column of a row, by its CSV name.
pub fn metric(row: &Row, name: &str) -> Option<f64> {
    serde_json::to_value(row).ok()?.get(name)?.as_f64()
}

fn number(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

/// Evaluates the suite's bounds on the run's rows ([`Bound::check`]), then the timing bounds
/// every run keeps. With `partial` (a filtered or interrupted run), a bound none of whose rows
/// were measured is left out rather than failed.
pub fn check_bounds(suite: &Suite, results: &LabResults, partial: bool) -> Vec<BoundResult> {
    let mut out: Vec<BoundResult> = suite
        .bounds
        .iter()
        .filter_map(|b| b.check(results, partial))
        .collect();
    out.extend(timing_bounds(results));
    out
}

impl Bound {
    /// Whether the run keeps this bound, and what it measured; `None` when `partial` and none
    /// of its rows were measured.
    pub fn check(&self, results: &LabResults, partial: bool) -> Option<BoundResult> {
        let rows = &results.rows;
        match self {
            Bound::Within {
                scenes,
                method,
                min_segments,
                msaa,
                specular,
                metric: name,
                max,
                ..
            } => within(
                rows,
                scenes,
                *method,
                *min_segments,
                *msaa,
                *specular,
                name,
                *max,
                partial,
            ),
            Bound::Falls {
                scenes,
                method,
                min_segments,
                metric: name,
                slack,
                ..
            } => falls(rows, scenes, *method, *min_segments, name, *slack, partial),
            Bound::AutoRegret { max, .. } => auto_regret(results, *max, partial),
            Bound::AutoWithinBudget { .. } => auto_within_budget(results, partial),
        }
    }
}

/// A bound on the held-out scenes when none was evaluated (a whole run fails it).
fn nothing_evaluated(label: String) -> BoundResult {
    BoundResult {
        name: label,
        holds: false,
        measured: "no held-out scene was evaluated".into(),
    }
}

/// [`Bound::Within`]: the worst of the bound's rows against `max`.
#[allow(clippy::too_many_arguments)]
fn within(
    rows: &[Row],
    scenes: &[String],
    method: Shading,
    min_segments: u32,
    msaa: Option<u32>,
    specular: Option<SpecularModel>,
    name: &str,
    max: f64,
    partial: bool,
) -> Option<BoundResult> {
    let picked: Vec<&Row> = rows
        .iter()
        .filter(|r| {
            scenes.contains(&r.scene)
                && r.method == method
                && r.segments.is_none_or(|s| s >= min_segments)
                && msaa.is_none_or(|m| r.msaa == m)
                && specular.is_none_or(|s| r.specular == s)
        })
        .collect();
    let mut only = String::new();
    if let Some(m) = msaa {
        only += &format!(", MSAA {m}");
    }
    if let Some(s) = specular {
        only += &format!(", {} specular", specular_name(s));
    }
    let from = if min_segments > 0 {
        format!(" from {min_segments} segments")
    } else {
        String::new()
    };
    let label = format!(
        "{}{from}{only} on {}: {name} ≤ {}",
        method_name(method),
        scenes.join(", "),
        number(max)
    );
    if picked.is_empty() {
        return (!partial).then(|| BoundResult {
            name: label,
            holds: false,
            measured: "no rows were measured".into(),
        });
    }
    let worst = picked
        .iter()
        .filter_map(|r| metric(r, name).map(|v| (v, r)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let (holds, measured) = match worst {
        Some((v, r)) => (
            v <= max,
            format!(
                "worst {} ({}{} {}{}) over {} rows",
                number(v),
                r.scene,
                match (r.segments, r.rings) {
                    (Some(s), Some(g)) => format!(" {s}×{g}"),
                    _ => String::new(),
                },
                specular_name(r.specular),
                if r.variant.is_empty() {
                    String::new()
                } else {
                    format!(" {}", r.variant)
                },
                picked.len()
            ),
        ),
        None => (false, format!("no numeric column {name:?}")),
    };
    Some(BoundResult {
        name: label,
        holds,
        measured,
    })
}

/// [`Bound::Falls`]: each series along rising segments never rises beyond `slack`.
#[allow(clippy::too_many_arguments)]
fn falls(
    rows: &[Row],
    scenes: &[String],
    method: Shading,
    min_segments: u32,
    name: &str,
    slack: f64,
    partial: bool,
) -> Option<BoundResult> {
    let from = if min_segments > 0 {
        format!(" from {min_segments} segments")
    } else {
        String::new()
    };
    let label = format!(
        "{} on {}: {name} falls as tessellation rises{from} (slack {:.0} %)",
        method_name(method),
        scenes.join(", "),
        slack * 100.0
    );
    let mut series: std::collections::BTreeMap<String, Vec<(u32, f64)>> = Default::default();
    for r in rows.iter().filter(|r| {
        scenes.contains(&r.scene)
            && r.method == method
            && r.segments.is_some_and(|s| s >= min_segments)
    }) {
        let key = format!(
            "{} {} msaa{} {}",
            r.scene,
            specular_name(r.specular),
            r.msaa,
            r.variant
        );
        if let (Some(s), Some(v)) = (r.segments, metric(r, name)) {
            series.entry(key).or_default().push((s, v));
        }
    }
    series.retain(|_, s| s.len() >= 2);
    if series.is_empty() {
        return (!partial).then(|| BoundResult {
            name: label,
            holds: false,
            measured: "fewer than two tessellations were measured".into(),
        });
    }
    let mut broken = Vec::new();
    let mut summary = Vec::new();
    for (key, mut s) in series {
        s.sort_by_key(|p| p.0);
        for pair in s.windows(2) {
            if pair[1].1 > pair[0].1 * (1.0 + slack) + 1e-12 {
                broken.push(format!(
                    "{key}: {} at {} > {} at {}",
                    number(pair[1].1),
                    pair[1].0,
                    number(pair[0].1),
                    pair[0].0
                ));
            }
        }
        let (first, last) = (s[0], s[s.len() - 1]);
        if last.1 >= first.1 && first.1 > 0.0 {
            broken.push(format!(
                "{key}: finest {} not below coarsest {}",
                number(last.1),
                number(first.1)
            ));
        }
        summary.push(format!(
            "{} {} → {}",
            key.trim(),
            number(first.1),
            number(last.1)
        ));
    }
    Some(BoundResult {
        name: label,
        holds: broken.is_empty(),
        measured: if broken.is_empty() {
            summary.join("; ")
        } else {
            broken.join("; ")
        },
    })
}

/// [`Bound::AutoRegret`]: auto within `max`× the cheapest on every held-out scene.
#[allow(clippy::too_many_arguments)]
fn auto_regret(results: &LabResults, max: f64, partial: bool) -> Option<BoundResult> {
    let label = format!(
        "auto: within {max}× the cheapest configuration that meets the budget (exhaustive search) on every held-out scene"
    );
    if results.auto.is_empty() {
        return (!partial).then(|| nothing_evaluated(label));
    }
    let words = |a: &AutoEvaluation| match &a.cheapest {
        Some(c) => format!(
            "{}: {:.2}× ({:.2} ms [{:.2}, {:.2}] against {} {:.2} ms [{:.2}, {:.2}])",
            a.scene,
            a.auto_over_cheapest.unwrap_or(f64::NAN),
            a.timing.median,
            a.timing.lo,
            a.timing.hi,
            c.configuration,
            c.timing.median,
            c.timing.lo,
            c.timing.hi
        ),
        None => format!("{}: nothing searched meets the budget", a.scene),
    };
    let over: Vec<String> = results
        .auto
        .iter()
        .filter(|a| a.timing.lo > max * a.cheapest.as_ref().map_or(f64::INFINITY, |c| c.timing.hi))
        .map(words)
        .collect();
    let worst = results
        .auto
        .iter()
        .filter(|a| a.auto_over_cheapest.is_some())
        .max_by(|a, b| {
            a.auto_over_cheapest
                .unwrap_or(0.0)
                .total_cmp(&b.auto_over_cheapest.unwrap_or(0.0))
        });
    Some(BoundResult {
        name: label,
        holds: over.is_empty(),
        measured: if over.is_empty() {
            worst.map_or("no scene had a cheapest".into(), |a| {
                format!("{} scenes; the worst {}", results.auto.len(), words(a))
            })
        } else {
            over.join("; ")
        },
    })
}

/// [`Bound::AutoWithinBudget`]: auto's measured FLIP within its budget on every held-out scene.
#[allow(clippy::too_many_arguments)]
fn auto_within_budget(results: &LabResults, partial: bool) -> Option<BoundResult> {
    let label = "auto: achieved FLIP ≤ budget on every held-out scene".to_string();
    if results.auto.is_empty() {
        return (!partial).then(|| nothing_evaluated(label));
    }
    let over: Vec<String> = results
        .auto
        .iter()
        .filter(|a| a.flip_mean > a.budget)
        .map(|a| {
            format!(
                "{}: {} > {}",
                a.scene,
                number(a.flip_mean),
                number(a.budget)
            )
        })
        .collect();
    let worst = results
        .auto
        .iter()
        .map(|a| a.flip_mean / a.budget)
        .fold(0.0, f64::max);
    Some(BoundResult {
        name: label,
        holds: over.is_empty(),
        measured: if over.is_empty() {
            format!(
                "{} scenes, worst at {:.0} % of its budget",
                results.auto.len(),
                worst * 100.0
            )
        } else {
            over.join("; ")
        },
    })
}

/// The bounds every run keeps whatever its suite says: each scene's A/A control agrees (the
/// two copies' intervals overlap), and no configuration is faster than its scene's floor
/// beyond both intervals (the floor draws the same geometry with a constant fragment shader).
pub fn timing_bounds(results: &LabResults) -> Vec<BoundResult> {
    let mut out = Vec::new();
    if !results.timings.is_empty() {
        let failed: Vec<String> = results
            .timings
            .iter()
            .filter(|t| !t.aa.agree)
            .map(|t| aa_words(&t.aa))
            .collect();
        out.push(BoundResult {
            name: "timing: every scene's A/A control agrees (one configuration timed twice under two names, interleaved)".into(),
            holds: failed.is_empty(),
            measured: if failed.is_empty() {
                results
                    .aa_control
                    .as_ref()
                    .map_or(String::new(), |aa| {
                        format!("{} scenes; the widest apart: {}", results.timings.len(), aa_words(aa))
                    })
            } else {
                format!("too noisy to rank: {}", failed.join("; "))
            },
        });
    }
    if !results.floors.is_empty() {
        let below: Vec<String> = results
            .rows
            .iter()
            .filter_map(|r| {
                let f = results.floors.iter().find(|f| f.scene == r.scene)?;
                r.timing().faster_beyond(&f.timing).then(|| {
                    format!(
                        "{} {} {}: {:.2} ms [{:.2}, {:.2}] below the floor's {:.2} [{:.2}, {:.2}]",
                        r.scene,
                        method_name(r.method),
                        super::chart::row_label(r),
                        r.frame_ms,
                        r.frame_ms_lo,
                        r.frame_ms_hi,
                        f.timing.median,
                        f.timing.lo,
                        f.timing.hi
                    )
                })
            })
            .collect();
        let closest = results
            .rows
            .iter()
            .filter_map(|r| {
                let f = results.floors.iter().find(|f| f.scene == r.scene)?;
                Some((r.frame_ms / f.frame_ms, r))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0));
        out.push(BoundResult {
            name: "timing: no configuration's interval lies wholly below its scene's floor".into(),
            holds: below.is_empty(),
            measured: if below.is_empty() {
                closest.map_or(String::new(), |(ratio, r)| {
                    format!(
                        "{} rows; the nearest, {} {} {}, at {ratio:.2}× its floor",
                        results.rows.len(),
                        r.scene,
                        method_name(r.method),
                        super::chart::row_label(r)
                    )
                })
            } else {
                below.join("; ")
            },
        });
    }
    out
}

fn aa_words(aa: &AaControl) -> String {
    format!(
        "{}: {:.2} ms [{:.2}, {:.2}] and {:.2} ms [{:.2}, {:.2}], ratio {:.3}",
        aa.configuration, aa.a.median, aa.a.lo, aa.a.hi, aa.b.median, aa.b.lo, aa.b.hi, aa.ratio
    )
}

/// The CSV fields of a row, in [`CSV_COLUMNS`] order: empty for a missing value, `inf` for an
/// exact match's PSNR.
fn csv_fields(r: &Row) -> Vec<String> {
    let opt = |v: Option<u32>| v.map_or(String::new(), |v| v.to_string());
    vec![
        r.scene.clone(),
        r.object.clone(),
        method_name(r.method).into(),
        specular_name(r.specular).into(),
        opt(r.segments),
        opt(r.rings),
        r.msaa.to_string(),
        r.variant.clone(),
        r.triangles.to_string(),
        format!("{:.3}", r.frame_ms),
        r.gpu_ms.map_or(String::new(), |v| format!("{v:.3}")),
        format!("{:.6}", r.flip_mean),
        if r.psnr_db.is_finite() {
            format!("{:.3}", r.psnr_db)
        } else {
            "inf".into()
        },
        r.max_abs.to_string(),
        format!("{:.4}", r.pct_over_1),
        r.pareto.to_string(),
        format!("{:.3}", r.frame_ms_lo),
        format!("{:.3}", r.frame_ms_hi),
        r.rounds.to_string(),
        r.pareto_tie.to_string(),
        r.vertex_invocations
            .map_or(String::new(), |v| v.to_string()),
        r.fragment_invocations
            .map_or(String::new(), |v| v.to_string()),
        r.work.map_or(String::new(), |v| v.to_string()),
        format!("{:.4}", r.mean_abs),
        format!("{:.4}", r.pct_over_2),
        format!("{:.6}", r.flip_interior),
        format!("{:.4}", r.pct_over_1_interior),
        format!("{:.5}", r.coverage),
        format!("{:.2}", r.extent_px),
        r.shininess.to_string(),
        r.lights.clone(),
        r.maps.clone(),
        r.image.clone(),
        r.diff.clone(),
    ]
}

/// Writes `results.csv` and `results.json` into `out`.
pub fn write_tables(out: &Path, results: &LabResults) -> anyhow::Result<()> {
    let csv_path = out.join("results.csv");
    let mut csv = csv::Writer::from_path(&csv_path)
        .with_context(|| format!("writing {}", csv_path.display()))?;
    csv.write_record(CSV_COLUMNS)?;
    for row in &results.rows {
        csv.write_record(csv_fields(row))?;
    }
    csv.flush()?;
    let json_path = out.join("results.json");
    std::fs::write(&json_path, serde_json::to_string_pretty(results)?)
        .with_context(|| format!("writing {}", json_path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Light;

    fn point_light() -> Light {
        Light {
            diffuse: [1.0; 3],
            specular: [1.0; 3],
            kind: LightKind::Point {
                position: [1.0, 1.0, 1.0],
                attenuation: Attenuation::default(),
            },
        }
    }

    fn row(scene: &str, method: Shading, segments: u32, flip: f64, ms: f64) -> Row {
        Row {
            triangles: u64::from(segments * segments),
            frame_ms: ms,
            frame_ms_lo: ms * 0.98,
            frame_ms_hi: ms * 1.02,
            flip_mean: flip,
            max_abs: 3,
            pct_over_1: 0.5,
            mean_abs: 0.1,
            pct_over_2: 0.1,
            flip_interior: flip / 2.0,
            pct_over_1_interior: 0.2,
            ..sample_row(scene, method, Some(segments))
        }
    }

    fn results(rows: Vec<Row>) -> LabResults {
        LabResults {
            command: String::new(),
            suite: "test".into(),
            complete: true,
            machine: String::new(),
            adapter: String::new(),
            versions: Default::default(),
            runs: 1,
            budget: 0.005,
            seconds: 0.0,
            rows,
            features: Vec::new(),
            bounds: Vec::new(),
            auto: Vec::new(),
            floors: Vec::new(),
            aa_control: None,
            timings: Vec::new(),
            plan: Plan::LAB,
            load: Default::default(),
            x_axis: Default::default(),
        }
    }

    fn suite(bounds: &str) -> Suite {
        serde_json::from_str(&format!(r#"{{"scenes": [], "bounds": {bounds}}}"#)).unwrap()
    }

    #[test]
    fn within_holds_only_from_the_stated_segments() {
        let rows = vec![
            row("s", Shading::Phong, 32, 0.02, 1.0),
            row("s", Shading::Phong, 64, 0.004, 2.0),
            row("s", Shading::Phong, 128, 0.002, 3.0),
        ];
        let s = suite(
            r#"[{"kind": "within", "scenes": ["s"], "method": "phong", "min_segments": 64,
                 "metric": "flip_mean", "max": 0.005}]"#,
        );
        let b = check_bounds(&s, &results(rows.clone()), false);
        assert!(b[0].holds, "{b:?}");
        assert!(b[0].measured.contains("0.0040"), "{}", b[0].measured);
        // Negative control: from 32 segments the 0.02 row breaks it.
        let s32 = suite(
            r#"[{"kind": "within", "scenes": ["s"], "method": "phong", "min_segments": 32,
                 "metric": "flip_mean", "max": 0.005}]"#,
        );
        let b = check_bounds(&s32, &results(rows), false);
        assert!(!b[0].holds && b[0].measured.contains("0.0200"), "{b:?}");
    }

    #[test]
    fn falls_catches_a_rise_beyond_its_slack() {
        let s = suite(
            r#"[{"kind": "falls", "scenes": ["s"], "method": "gouraud", "metric": "flip_mean",
                 "slack": 0.1}]"#,
        );
        let falling = vec![
            row("s", Shading::Gouraud, 8, 0.1, 1.0),
            row("s", Shading::Gouraud, 16, 0.05, 1.0),
            // A rise within the slack is noise, not a failure.
            row("s", Shading::Gouraud, 32, 0.054, 1.0),
        ];
        assert!(check_bounds(&s, &results(falling), false)[0].holds);
        let rising = vec![
            row("s", Shading::Gouraud, 8, 0.1, 1.0),
            row("s", Shading::Gouraud, 16, 0.05, 1.0),
            row("s", Shading::Gouraud, 32, 0.06, 1.0),
        ];
        let b = check_bounds(&s, &results(rising), false);
        assert!(!b[0].holds && b[0].measured.contains("at 32"), "{b:?}");
        // Nothing measured: a failure in a whole run, left out of a filtered one.
        assert!(!check_bounds(&s, &results(vec![]), false)[0].holds);
        assert!(check_bounds(&s, &results(vec![]), true).is_empty());
    }

    #[test]
    fn the_timing_bounds_catch_a_row_below_its_floor_and_an_aa_that_disagrees() {
        use crate::timing::{AaControl, Estimate};
        let mut r = results(vec![
            row("s", Shading::Flat, 8, 0.1, 2.0),
            row("s", Shading::Phong, 64, 0.01, 5.0),
        ]);
        let floor = |ms: f64| SceneFloor {
            scene: "s".into(),
            frame_ms: ms,
            timing: Estimate {
                lo: ms * 0.97,
                hi: ms * 1.03,
                ..Estimate::exact(ms)
            },
        };
        let aa = |b: f64| SceneTiming {
            scene: "s".into(),
            aa: AaControl::new(
                "s: phong 64×32".into(),
                Estimate {
                    lo: 4.9,
                    hi: 5.1,
                    ..Estimate::exact(5.0)
                },
                Estimate {
                    lo: b - 0.1,
                    hi: b + 0.1,
                    ..Estimate::exact(b)
                },
            ),
            arms: 4,
            rounds: 8,
            converged: true,
            ranked: true,
        };
        r.floors = vec![floor(1.5)];
        r.timings = vec![aa(5.05)];
        r.aa_control = Some(r.timings[0].aa.clone());
        let b = timing_bounds(&r);
        assert_eq!(b.len(), 2);
        assert!(b.iter().all(|b| b.holds), "{b:?}");
        // Negative controls: the floor above the flat row beyond both intervals; the A/A copy
        // 20 % slower than its twin.
        r.floors = vec![floor(2.5)];
        r.timings = vec![aa(6.0)];
        let b = timing_bounds(&r);
        assert!(b.iter().all(|b| !b.holds), "{b:?}");
        assert!(b[0].measured.contains("too noisy to rank"), "{b:?}");
        assert!(b[1].measured.contains("flat 8×4"), "{b:?}");
    }

    #[test]
    fn pareto_marks_only_the_undominated() {
        // Every time ±2 %.
        let mut rows = vec![
            row("s", Shading::Flat, 8, 0.1, 1.0),
            row("s", Shading::Phong, 8, 0.05, 1.0), // as fast and better: the flat row ties
            row("s", Shading::Phong, 64, 0.001, 5.0),
            row("s", Shading::Gouraud, 64, 0.01, 6.0), // slower beyond the intervals, worse
            row("t", Shading::Flat, 8, 0.5, 9.0),      // alone in its scene
            row("s", Shading::Flat, 16, 0.2, 1.5),     // slower beyond, and worse
        ];
        mark_pareto(&mut rows);
        let marks: Vec<(bool, bool)> = rows.iter().map(|r| (r.pareto, r.pareto_tie)).collect();
        assert_eq!(
            marks,
            [
                (true, true),
                (true, false),
                (true, false),
                (false, false),
                (true, false),
                (false, false)
            ]
        );
        // With the intervals gone the same times rank strictly: flat 8 is still not beaten
        // (equal time), and flat 16 still is.
        for r in &mut rows {
            (r.frame_ms_lo, r.frame_ms_hi) = (r.frame_ms, r.frame_ms);
        }
        rows[0].frame_ms = 1.01;
        rows[0].frame_ms_lo = 1.01;
        rows[0].frame_ms_hi = 1.01;
        mark_pareto(&mut rows);
        assert!(!rows[0].pareto, "slower by 1 % with exact times: dominated");
    }

    #[test]
    fn variants_swap_the_map_and_the_projection() {
        let mut scene = Scene {
            lights: vec![point_light()],
            objects: vec![crate::scene::Object {
                mesh: crate::scene::DEFAULT_SPHERE,
                material: Default::default(),
                transform: Default::default(),
                shading: None,
            }],
            ..Scene::default()
        };
        Variant::Bump.apply(&mut scene, 0);
        let m = scene.material_of(&scene.objects[0]).clone();
        assert!(m.bump_map.is_some() && m.normal_map.is_none());
        Variant::Normal.apply(&mut scene, 0);
        let m = scene.material_of(&scene.objects[0]).clone();
        assert!(m.normal_map.is_some() && m.bump_map.is_none());
        Variant::Sphere.apply(&mut scene, 0);
        let env = scene.environment.clone().unwrap();
        assert_eq!(env.projection, crate::scene::Projection::Sphere);
        assert_eq!(env.map.src, "builtin:environment-sphere");
    }

    #[test]
    fn csv_has_every_column_in_order() {
        let r = row("s", Shading::Phong, 64, 0.001, 5.0);
        let fields = csv_fields(&r);
        assert_eq!(fields.len(), CSV_COLUMNS.len());
        let json = serde_json::to_value(&r).unwrap();
        let keys: Vec<&String> = json.as_object().unwrap().keys().collect();
        // serde_json's map is sorted; compare as sets, then spot-check positions.
        let mut columns: Vec<&str> = CSV_COLUMNS.to_vec();
        columns.sort_unstable();
        let mut keys: Vec<&str> = keys.iter().map(|k| k.as_str()).collect();
        keys.sort_unstable();
        assert_eq!(columns, keys);
        assert_eq!(fields[2], "phong");
        assert_eq!(fields[4], "64");
        assert_eq!(metric(&r, "flip_mean"), Some(0.001));
        assert_eq!(metric(&r, "no_such_column"), None);
    }
}
