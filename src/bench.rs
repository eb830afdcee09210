//! `shadelab bench`: what a render costs. GPU renders on the software adapter, cold (a new
//! process from start to PNG) and warm (device and pipelines reused), beside the f64
//! reference, at 256², 512² and 1024² with 1, 4 and 16 lights; the scene's specialised
//! pipeline against the general sixteen-slot shader on the same scene; each map's cost; and
//! each shading method's error against the f64 ground truth against its time, as a table and
//! (with `--chart FILE.png`) a chart drawn by the lab's charts (`crate::lab::chart`).

use crate::gpu::native::NativeRenderer;
use crate::gpu::RenderOptions;
use crate::scene::*;
use std::path::Path;
use std::time::{Duration, Instant};

/// The benchmark scene: a fine sphere over a floor lit by `lights` point lights (unit total).
pub fn scene(size: u32, lights: usize) -> Scene {
    let lights = (0..lights)
        .map(|i| {
            let a = i as f64 / lights as f64 * std::f64::consts::TAU;
            let c = 1.0 / lights as f64;
            Light {
                diffuse: [c; 3],
                specular: [c; 3],
                kind: LightKind::Point {
                    position: [3.0 * a.cos(), 3.0, 3.0 * a.sin() + 1.0],
                    attenuation: Attenuation::default(),
                },
            }
        })
        .collect();
    Scene {
        image: Image {
            width: size,
            height: size,
            background: [0.0; 3],
        },
        camera: Camera {
            eye: [0.0, 2.0, 5.0],
            ..Camera::default()
        },
        lights,
        objects: vec![
            Object {
                mesh: Mesh::Sphere {
                    radius: 1.0,
                    segments: 256,
                    rings: 128,
                },
                material: MaterialRef::default(),
                transform: Transform::default(),
                shading: None,
            },
            Object {
                mesh: Mesh::Plane {
                    size: [8.0, 8.0],
                    subdivisions: 1,
                },
                material: MaterialRef::default(),
                transform: Transform {
                    translate: [0.0, -1.0, 0.0],
                    ..Transform::default()
                },
                shading: None,
            },
        ],
        ..Scene::default()
    }
}

/// Tessellations of the method study's sphere: segments around (rings are half as many).
const METHOD_SEGMENTS: [u32; 6] = [8, 16, 32, 64, 128, 256];

/// The method study's scene: one sphere of `segments` × `segments / 2` facets drawn with
/// `shading`, one point light up and to the side, specular on (where Gouraud breaks first),
/// 512², nothing else, so that every error is the method's and the tessellation's.
pub fn method_scene(shading: Shading, segments: u32) -> Scene {
    let mut s = scene(512, 1);
    s.objects.truncate(1);
    s.objects[0].mesh = Mesh::Sphere {
        radius: 1.0,
        segments,
        rings: segments / 2,
    };
    s.objects[0].shading = Some(shading);
    s.camera.eye = [0.0, 0.0, 3.2];
    s
}

/// One point of the method study.
struct MethodPoint {
    shading: Shading,
    segments: u32,
    time: Duration,
    metrics: crate::metrics::Metrics,
}

/// Each shading method at each tessellation: GPU time (warm) and error against the f64 ground
/// truth (which draws the exact sphere per pixel whatever the method), over the pixels at least
/// 2 pixels from the exact silhouette. A coarse sphere's outline is part of its error.
fn methods(gpu: &mut NativeRenderer, runs: usize) -> anyhow::Result<Vec<MethodPoint>> {
    let exact = method_scene(Shading::Phong, METHOD_SEGMENTS[0]);
    let truth = crate::reference::render_linear(&exact)?;
    let expected = truth.encode(exact.render.encoding);
    let (w, h) = (exact.image.width, exact.image.height);
    let mask = crate::reference::silhouette_mask(&truth.ids, w, h, 2);
    let mut points = Vec::new();
    for shading in Shading::ALL {
        for segments in METHOD_SEGMENTS {
            let s = method_scene(shading, segments);
            gpu.render(&s)?;
            let time = time(runs, || gpu.render(&s));
            let actual = gpu.render(&s)?;
            let metrics = crate::metrics::compare_masked(&expected, &actual, &mask)?;
            points.push(MethodPoint {
                shading,
                segments,
                time,
                metrics,
            });
        }
    }
    Ok(points)
}

fn method_name(shading: Shading) -> &'static str {
    match shading {
        Shading::Flat => "flat",
        Shading::Gouraud => "Gouraud",
        Shading::Phong => "Phong (per fragment)",
    }
}

/// The method study as a chart (PNG, `crate::lab::chart`): FLIP error against warm frame
/// time, both on log axes, a marker per point in its method's shape and colour, labelled with
/// its tessellation. No Pareto front and no budget: the study's target is a share of pixels
/// (below), not a FLIP budget.
fn method_chart(
    points: &[MethodPoint],
) -> Result<crate::lab::chart::Chart, crate::lab::chart::ChartError> {
    let markers = method_markers(points);
    crate::lab::chart::error_time_chart(&crate::lab::chart::ChartSpec {
        title: "Shading methods on a lone sphere, 512², 1 point light, specular",
        x_label: "warm 512² frame time, ms (render and readback)",
        y_label: "FLIP against the f64 ground truth, 2+ px from silhouettes",
        markers: &markers,
        budget: None,
    })
}

fn method_markers(points: &[MethodPoint]) -> Vec<crate::lab::chart::Marker> {
    points
        .iter()
        .enumerate()
        .map(|(row, p)| crate::lab::chart::Marker {
            method: p.shading,
            x_ms: p.time.as_secs_f64() * 1e3,
            y_flip: p.metrics.flip_mean,
            label: format!("{}×{}", p.segments, p.segments / 2),
            pareto: false,
            row,
        })
        .collect()
}

/// The benchmark scene with each kind of map on every object, one at a time.
pub fn map_scenes(plain: &Scene) -> Vec<(&'static str, Scene)> {
    let with = |f: &dyn Fn(&mut Material, &mut Scene)| {
        let mut s = plain.clone();
        let mut m = Material::default();
        f(&mut m, &mut s);
        for o in &mut s.objects {
            o.material = MaterialRef::Inline(m.clone());
        }
        s
    };
    let tex = |name: &str| Some(Texture::new(format!("builtin:{name}")));
    let env = |projection| Environment {
        map: Texture::new(if projection == Projection::Equirect {
            "builtin:environment".to_string()
        } else {
            "builtin:environment-sphere".to_string()
        }),
        projection,
        intensity: 1.0,
        background: false,
    };
    vec![
        ("plain Phong", plain.clone()),
        ("diffuse map", with(&|m, _| m.diffuse_map = tex("bricks"))),
        ("bump map", with(&|m, _| m.bump_map = tex("bricks-height"))),
        (
            "normal map",
            with(&|m, _| m.normal_map = tex("bricks-normal")),
        ),
        (
            "reflection (equirect)",
            with(&|m, s| {
                m.reflectivity = [0.5; 3];
                s.environment = Some(env(Projection::Equirect));
            }),
        ),
        (
            "reflection (sphere map)",
            with(&|m, s| {
                m.reflectivity = [0.5; 3];
                s.environment = Some(env(Projection::Sphere));
            }),
        ),
    ]
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn ms(d: Duration) -> String {
    format!("{:.1}", d.as_secs_f64() * 1e3)
}

fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> Duration {
    median(
        (0..runs)
            .map(|_| {
                let s = Instant::now();
                std::hint::black_box(f());
                s.elapsed()
            })
            .collect(),
    )
}

/// Runs every measurement and returns a Markdown report. `exe` is the shadelab binary used
/// for the cold (new process) timings.
/// With `chart`, the method study's chart is written there as a PNG.
pub fn run(
    exe: &Path,
    runs: usize,
    adapter: Option<&str>,
    chart: Option<&Path>,
) -> anyhow::Result<String> {
    let tmp = std::env::temp_dir().join(format!("shadelab-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let mut gpu = NativeRenderer::new(adapter)?;
    let mut out = format!(
        "adapter: {}; median of {runs} runs; scene: 256×128 sphere over a floor, N point lights\n\n\
         | size | lights | GPU warm (ms) | GPU cold, process start to PNG (ms) | f64 reference (ms) |\n\
         |---|---|---|---|---|\n",
        crate::gpu::native::describe(gpu.adapter_info())
    );
    for size in [256u32, 512, 1024] {
        for lights in [1usize, 4, 16] {
            let s = scene(size, lights);
            gpu.render(&s)?; // compile the variant, upload the meshes
            let warm = time(runs, || gpu.render(&s));
            let path = tmp.join(format!("{size}-{lights}.json"));
            std::fs::write(&path, s.canonical_json())?;
            let png = tmp.join("out.png");
            let cold = time(runs.min(5), || {
                std::process::Command::new(exe)
                    .args([
                        "render".as_ref(),
                        path.as_os_str(),
                        "-o".as_ref(),
                        png.as_os_str(),
                    ])
                    .stderr(std::process::Stdio::null())
                    .status()
            });
            let reference = time(runs.min(5), || crate::reference::render(&s));
            out += &format!(
                "| {size}² | {lights} | {} | {} | {} |\n",
                ms(warm),
                ms(cold),
                ms(reference)
            );
        }
    }
    out += "\n| scene | specialised pipeline (ms) | general 16-slot shader (ms) |\n|---|---|---|\n";
    for lights in [1usize, 4] {
        let s = scene(1024, lights);
        let general = RenderOptions {
            general_shader: true,
        };
        gpu.render_with(&s, general)?;
        gpu.render(&s)?;
        let spec = time(runs, || gpu.render(&s));
        let gen = time(runs, || gpu.render_with(&s, general));
        out += &format!(
            "| 1024², {lights} point light(s) | {} | {} |\n",
            ms(spec),
            ms(gen)
        );
    }
    out += "\n| map (1024², 1 point light, every object mapped) | GPU warm (ms) | vs plain Phong |\n|---|---|---|\n";
    let plain = scene(1024, 1);
    gpu.render(&plain)?;
    let base = time(runs, || gpu.render(&plain));
    for (name, s) in map_scenes(&plain) {
        gpu.render(&s)?;
        let t = time(runs, || gpu.render(&s));
        out += &format!(
            "| {name} | {} | {:+.0} % |\n",
            ms(t),
            (t.as_secs_f64() / base.as_secs_f64() - 1.0) * 100.0
        );
    }
    out +=
        "\nEach shading method against the f64 ground truth (a lone sphere, 512², 1 point light, \
             specular; error over the pixels 2 or more from the exact silhouette):\n\n\
             | method | sphere segments | GPU warm (ms) | pixels > 1/255 | > 2/255 | max | FLIP |\n\
             |---|---|---|---|---|---|---|\n";
    let points = methods(&mut gpu, runs)?;
    for p in &points {
        let m = &p.metrics;
        out += &format!(
            "| {} | {} × {} | {} | {:.2} % | {:.2} % | {} | {:.5} |\n",
            method_name(p.shading),
            p.segments,
            p.segments / 2,
            ms(p.time),
            m.pct_over_1,
            m.pct_over_2,
            m.max_abs,
            m.flip_mean
        );
    }
    // The project's accuracy target: at most 0.1 % of the pixels off by more than 1/255.
    let budget = 0.1;
    let cheapest = points
        .iter()
        .filter(|p| p.metrics.pct_over_1 <= budget)
        .min_by_key(|p| p.time);
    out += &match cheapest {
        Some(p) => format!(
            "\nCheapest that meets the target (≤ {budget} % of pixels over 1/255): {} on a {} × {} \
             sphere, {} ms.\n",
            method_name(p.shading),
            p.segments,
            p.segments / 2,
            ms(p.time)
        ),
        None => format!("\nNo method meets the target (≤ {budget} % of pixels over 1/255).\n"),
    };
    if let Some(path) = chart {
        std::fs::write(path, method_chart(&points)?.png)?;
        out += &format!("\n(chart: {})\n", path.display());
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The chart has a marker per point, each where the lab's chart check finds it in its
    /// method's colour; an exact match (FLIP 0) is drawn at the floor, not lost.
    #[test]
    fn the_chart_has_a_marker_per_point_inside_its_plot() {
        let metrics = |flip_mean| crate::metrics::Metrics {
            width: 1,
            height: 1,
            pixels: 1,
            max_abs: 0,
            mean_abs: 0.0,
            rmse: 0.0,
            psnr_db: f64::INFINITY,
            pct_over_1: 0.0,
            pct_over_2: 0.0,
            flip_mean,
        };
        let points: Vec<MethodPoint> = Shading::ALL
            .into_iter()
            .enumerate()
            .flat_map(|(k, shading)| {
                METHOD_SEGMENTS.map(|segments| MethodPoint {
                    shading,
                    segments,
                    // Methods a factor 1.4 apart in time so that no two markers overlap.
                    time: Duration::from_micros(
                        ((2000.0 + 60.0 * f64::from(segments)) * 1.4f64.powi(k as i32)) as u64,
                    ),
                    metrics: metrics(if segments == 256 {
                        0.0
                    } else {
                        1.0 / f64::from(segments)
                    }),
                })
            })
            .collect();
        let chart = method_chart(&points).unwrap();
        let markers = method_markers(&points);
        assert_eq!(markers.len(), points.len());
        crate::lab::chart::check_markers(&chart, &markers).unwrap();
        // Negative control: the same check on a chart drawn without the last point fails.
        let fewer = method_chart(&points[..points.len() - 1]).unwrap();
        let forged = crate::lab::chart::Chart {
            marker_centres: chart.marker_centres.clone(),
            ..fewer
        };
        assert!(crate::lab::chart::check_markers(&forged, &markers).is_err());
    }
}
