//! Running a suite. Each scene is expanded into its configurations; for each (specular model,
//! MSAA, map choice) the f64 ground truth is rendered once (tessellation and method do not change
//! it), then every configuration is drawn on the adapter: one frame to compile and upload, then
//! `runs` warm frames timed (wall clock, and the GPU's timestamps where the adapter has them),
//! the last compared with the ground truth over the whole frame and over the pixels away from
//! its silhouettes. Rows, images and heatmaps are written as they finish, so an interrupted run
//! (Ctrl-C) leaves whole rows only.

use super::features::object_features;
use super::results::*;
use super::suite::*;
use crate::gpu::native::NativeRenderer;
use crate::gpu::RenderOptions;
use crate::scene::{Attenuation, LightKind, Mesh, Scene, Shading};
use anyhow::Context;
use image::RgbaImage;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What `shadelab lab` was asked.
#[derive(Clone, Debug)]
pub struct Options {
    /// A suite name under `lab/suites/` or a path to a suite file.
    pub suite: String,
    pub out: PathBuf,
    /// Overrides the suite's warm frames per configuration.
    pub runs: Option<usize>,
    pub adapter: Option<String>,
    /// Only the scenes whose name matches.
    pub only: Option<regex::Regex>,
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
                            let object = &mut scene.objects[s.object];
                            if let Some([segments, rings]) = t {
                                object.mesh.set_tessellation(segments, rings);
                            }
                            object.shading = Some(method.into());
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

pub(crate) fn median_f64(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// One frame to compile and upload, then `runs` warm frames: the last image, the median wall
/// time and the median GPU time (when every frame had one).
fn time_frames(
    gpu: &mut NativeRenderer,
    scene: &Scene,
    options: RenderOptions,
    runs: usize,
) -> anyhow::Result<(RgbaImage, f64, Option<f64>)> {
    let (mut image, _) = gpu.render_with(scene, options)?;
    let mut wall = Vec::with_capacity(runs);
    let mut gpu_ms = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        image = gpu.render_with(scene, options)?.0;
        wall.push(ms(start.elapsed()));
        gpu_ms.push(gpu.last_gpu_ms());
    }
    let gpu_ms: Option<Vec<f64>> = gpu_ms.into_iter().collect();
    Ok((image, median_f64(wall), gpu_ms.map(median_f64)))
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
    let resolved = crate::mesh::parts::Resolved::new(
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
    let mut scene = crate::bench::scene(size, count);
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
/// map, in its specialised pipeline and in the general sixteen-slot shader.
fn feature_costs(
    gpu: &mut NativeRenderer,
    size: u32,
    runs: usize,
    stop: &AtomicBool,
    progress: &ProgressBar,
) -> anyhow::Result<Vec<FeatureCost>> {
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
    for (name, scene) in crate::bench::map_scenes(&crate::bench::scene(size, 1)) {
        cases.push((name.to_string(), 1, scene));
    }
    let mut out = Vec::new();
    for (feature, count, scene) in cases {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        progress.set_message(format!("feature cost: {feature} × {count}"));
        let (_, specialised_ms, _) = time_frames(gpu, &scene, RenderOptions::default(), runs)?;
        let (_, general_ms, _) = time_frames(gpu, &scene, general, runs)?;
        out.push(FeatureCost {
            feature,
            count,
            specialised_ms,
            general_ms,
        });
        progress.inc(1);
    }
    Ok(out)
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
    let runs = options.runs.unwrap_or(suite.runs).max(1);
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
        "lab: suite {} — {} configurations in {} groups, {runs} warm frames each, on {adapter}",
        options.suite,
        configs,
        groups.len()
    );

    let mut rows: Vec<Row> = Vec::new();
    let mut floors: Vec<SceneFloor> = Vec::new();
    let mut interrupted = false;
    'groups: for (g, group) in groups.iter().enumerate() {
        if !tty {
            eprintln!(
                "lab: [{}/{total}] {} ({} configurations)",
                progress.position(),
                group.scene,
                group.configs.len()
            );
        }
        progress.set_message(format!("{}: ground truth", group.scene));
        let (w, h) = (group.truth.image.width, group.truth.image.height);
        let linear = crate::reference::render_linear(&group.truth)
            .with_context(|| format!("ground truth of {}", group.scene))?;
        let truth = if group.truth.render.msaa == 4 {
            crate::reference::render(&group.truth)?
        } else {
            linear.encode(group.truth.render.encoding)
        };
        let mask = crate::reference::silhouette_mask(&linear.ids, w, h, 2);
        let id = group.object as u32;
        let coverage =
            linear.ids.iter().filter(|&&i| i == Some(id)).count() as f64 / linear.ids.len() as f64;
        let truth_path = format!("images/{}-{g:03}-truth.png", group.scene);
        save(&truth, out, &truth_path)?;
        if !floors.iter().any(|f: &SceneFloor| f.scene == group.scene) {
            progress.set_message(format!("{}: floor", group.scene));
            let floor = RenderOptions {
                floor: true,
                ..RenderOptions::default()
            };
            let (_, frame_ms, _) = time_frames(&mut gpu, &group.truth, floor, runs)
                .with_context(|| format!("the floor of {}", group.scene))?;
            floors.push(SceneFloor {
                scene: group.scene.clone(),
                frame_ms,
            });
        }
        let imported = imported_triangles(&group.truth)?;
        let features = object_features(&group.truth, group.object)
            .context("the studied object exists (checked when the suite was read)")?;
        for config in &group.configs {
            if stop.load(Ordering::Relaxed) {
                interrupted = true;
                break 'groups;
            }
            let label = match (config.segments, config.rings) {
                (Some(s), Some(r)) => format!("{s}×{r}"),
                _ => String::new(),
            };
            progress.set_message(format!(
                "{} {} {label}",
                group.scene,
                method_name(config.method)
            ));
            let (image, frame_ms, gpu_ms) =
                time_frames(&mut gpu, &config.scene, RenderOptions::default(), runs)
                    .with_context(|| format!("rendering {}", group.scene))?;
            let (whole, interior) = if mask.iter().any(|&m| m) {
                crate::metrics::compare_whole_and_masked(&truth, &image, &mask)?
            } else {
                let m = crate::metrics::compare(&truth, &image)?;
                (m.clone(), m)
            };
            let n = rows.len();
            let image_path = format!("images/{}-{n:04}.png", group.scene);
            let diff_path = format!("images/{}-{n:04}-diff.png", group.scene);
            save(&image, out, &image_path)?;
            save(
                &crate::metrics::diff_heatmap(&truth, &image)?,
                out,
                &diff_path,
            )?;
            rows.push(Row {
                scene: group.scene.clone(),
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
                frame_ms,
                gpu_ms,
                flip_mean: whole.flip_mean,
                psnr_db: whole.psnr_db,
                max_abs: whole.max_abs,
                pct_over_1: whole.pct_over_1,
                pareto: false,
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
            progress.inc(1);
        }
    }
    mark_pareto(&mut rows);

    let size = suite.size.map_or(512, |[w, _]| w);
    let features = if suite.features && !interrupted {
        let f = feature_costs(&mut gpu, size, runs, stop, &progress)?;
        interrupted |= f.len() < FEATURE_CASES as usize;
        f
    } else {
        Vec::new()
    };
    let mut auto = Vec::new();
    for name in heldout {
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        progress.set_message(format!("auto: {name}"));
        let scene = load_scene(&lab, name)?;
        auto.push(super::auto::evaluate(
            &mut gpu,
            scene_name(name),
            &scene,
            runs,
        )?);
        progress.inc(1);
    }
    progress.finish_and_clear();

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

/// Evaluates the suite's bounds on the run's rows. With `partial` (a filtered or interrupted
/// run), a bound none of whose rows were measured is left out rather than failed.
pub fn check_bounds(suite: &Suite, results: &LabResults, partial: bool) -> Vec<BoundResult> {
    let rows = &results.rows;
    let mut out = Vec::new();
    for bound in &suite.bounds {
        match bound {
            Bound::Within {
                scenes,
                method,
                min_segments,
                msaa,
                specular,
                metric: name,
                max,
                ..
            } => {
                let picked: Vec<&Row> = rows
                    .iter()
                    .filter(|r| {
                        scenes.contains(&r.scene)
                            && r.method == *method
                            && r.segments.is_none_or(|s| s >= *min_segments)
                            && msaa.is_none_or(|m| r.msaa == m)
                            && specular.is_none_or(|s| r.specular == s)
                    })
                    .collect();
                let mut only = String::new();
                if let Some(m) = msaa {
                    only += &format!(", MSAA {m}");
                }
                if let Some(s) = specular {
                    only += &format!(", {} specular", specular_name(*s));
                }
                let from = if *min_segments > 0 {
                    format!(" from {min_segments} segments")
                } else {
                    String::new()
                };
                let label = format!(
                    "{}{from}{only} on {}: {name} ≤ {}",
                    method_name(*method),
                    scenes.join(", "),
                    number(*max)
                );
                if picked.is_empty() {
                    if !partial {
                        out.push(BoundResult {
                            name: label,
                            holds: false,
                            measured: "no rows were measured".into(),
                        });
                    }
                    continue;
                }
                let worst = picked
                    .iter()
                    .filter_map(|r| metric(r, name).map(|v| (v, r)))
                    .max_by(|a, b| a.0.total_cmp(&b.0));
                let (holds, measured) = match worst {
                    Some((v, r)) => (
                        v <= *max,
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
                out.push(BoundResult {
                    name: label,
                    holds,
                    measured,
                });
            }
            Bound::Falls {
                scenes,
                method,
                min_segments,
                metric: name,
                slack,
                ..
            } => {
                let from = if *min_segments > 0 {
                    format!(" from {min_segments} segments")
                } else {
                    String::new()
                };
                let label = format!(
                    "{} on {}: {name} falls as tessellation rises{from} (slack {:.0} %)",
                    method_name(*method),
                    scenes.join(", "),
                    slack * 100.0
                );
                let mut series: std::collections::BTreeMap<String, Vec<(u32, f64)>> =
                    Default::default();
                for r in rows.iter().filter(|r| {
                    scenes.contains(&r.scene)
                        && r.method == *method
                        && r.segments.is_some_and(|s| s >= *min_segments)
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
                    if !partial {
                        out.push(BoundResult {
                            name: label,
                            holds: false,
                            measured: "fewer than two tessellations were measured".into(),
                        });
                    }
                    continue;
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
                out.push(BoundResult {
                    name: label,
                    holds: broken.is_empty(),
                    measured: if broken.is_empty() {
                        summary.join("; ")
                    } else {
                        broken.join("; ")
                    },
                });
            }
            Bound::AutoWithinBudget { .. } => {
                let label = "auto: achieved FLIP ≤ budget on every held-out scene".to_string();
                if results.auto.is_empty() {
                    if !partial {
                        out.push(BoundResult {
                            name: label,
                            holds: false,
                            measured: "no held-out scene was evaluated".into(),
                        });
                    }
                    continue;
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
                out.push(BoundResult {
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
                });
            }
        }
    }
    out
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
    fn pareto_marks_only_the_undominated() {
        let mut rows = vec![
            row("s", Shading::Flat, 8, 0.1, 1.0),
            row("s", Shading::Phong, 8, 0.05, 1.0), // dominates the flat row
            row("s", Shading::Phong, 64, 0.001, 5.0),
            row("s", Shading::Gouraud, 64, 0.01, 6.0), // slower and worse than phong 64
            row("t", Shading::Flat, 8, 0.5, 9.0),      // alone in its scene
        ];
        mark_pareto(&mut rows);
        let marks: Vec<bool> = rows.iter().map(|r| r.pareto).collect();
        assert_eq!(marks, [false, true, true, false, true]);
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
