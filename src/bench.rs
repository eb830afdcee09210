//! `shadelab bench`: what a render costs. GPU renders on the software adapter, cold (a new
//! process from start to PNG) and warm (device and pipelines reused), beside the f64
//! reference, at 256², 512² and 1024² with 1, 4 and 16 lights; the scene's specialised
//! pipeline against the general sixteen-slot shader on the same scene; each map's cost; and
//! each shading method's error against the f64 ground truth against its time, as a table and
//! (with `--chart FILE`) an SVG chart.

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

/// The 1-2-5 values (`m × 10^e`) from `lo` to `hi`, both in log10.
fn ticks(lo: f64, hi: f64) -> Vec<(u32, i32)> {
    let mut out = Vec::new();
    for e in lo.floor() as i32..=hi.ceil() as i32 {
        for m in [1u32, 2, 5] {
            let v = (m as f64).log10() + e as f64;
            if v >= lo - 1e-9 && v <= hi + 1e-9 {
                out.push((m, e));
            }
        }
    }
    out
}

/// The log10 range of the 1-2-5 ticks just around `values`.
fn tick_range(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let lo = values.clone().fold(f64::INFINITY, f64::min).log10();
    let hi = values.fold(f64::NEG_INFINITY, f64::max).log10();
    let all = ticks(lo.floor(), hi.ceil());
    let at = |(m, e): (u32, i32)| (m as f64).log10() + e as f64;
    let below = all.iter().copied().map(at).filter(|&v| v <= lo + 1e-9);
    let above = all.iter().copied().map(at).filter(|&v| v >= hi - 1e-9);
    let (lo, hi) = (
        below.fold(lo.floor(), f64::max),
        above.fold(hi.ceil(), f64::min),
    );
    if hi > lo {
        (lo, hi)
    } else {
        (lo, lo + 1.0)
    }
}

/// `m × 10^e` written out in decimals: `5`, `20`, `0.05`, `0.0002`.
fn tick_label(m: u32, e: i32) -> String {
    if e >= 0 {
        format!("{}", m as u64 * 10u64.pow(e as u32))
    } else {
        format!("0.{}{m}", "0".repeat((-e - 1) as usize))
    }
}

/// The method study as an SVG chart: FLIP error against GPU time, both on log scales, a line
/// a method through its tessellations (each point labelled with its segment count).
fn method_chart(points: &[MethodPoint]) -> String {
    const W: f64 = 720.0;
    const H: f64 = 440.0;
    const L: f64 = 80.0;
    const R: f64 = 190.0;
    const T: f64 = 30.0;
    const B: f64 = 60.0;
    // The FLIP floor keeps an exact match on the chart (log scales have no zero).
    const FLOOR: f64 = 1e-5;
    let flip = |p: &MethodPoint| p.metrics.flip_mean.max(FLOOR);
    let ms = |p: &MethodPoint| p.time.as_secs_f64() * 1e3;
    let (x0, x1) = tick_range(points.iter().map(ms));
    let (y0, y1) = tick_range(points.iter().map(flip));
    let x = |v: f64| L + (v.log10() - x0) / (x1 - x0) * (W - L - R);
    let y = |v: f64| H - B - (v.log10() - y0) / (y1 - y0) * (H - T - B);
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {W} {H}\" width=\"{W}\" \
         height=\"{H}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"{W}\" height=\"{H}\" fill=\"white\"/>\n"
    );
    // Grid and ticks at 1, 2, 5 × each power of ten.
    for (lo, hi, horizontal) in [(x0, x1, false), (y0, y1, true)] {
        for (m, e) in ticks(lo, hi) {
            let v = m as f64 * 10f64.powi(e);
            let label = tick_label(m, e);
            let stroke = if m == 1 { "#bbb" } else { "#eee" };
            if horizontal {
                let py = y(v);
                svg += &format!(
                    "<line x1=\"{L}\" x2=\"{:.1}\" y1=\"{py:.1}\" y2=\"{py:.1}\" stroke=\"{stroke}\"/>\n\
                     <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{label}</text>\n",
                    W - R,
                    L - 6.0,
                    py + 4.0
                );
            } else {
                let px = x(v);
                svg += &format!(
                    "<line x1=\"{px:.1}\" x2=\"{px:.1}\" y1=\"{T}\" y2=\"{:.1}\" stroke=\"{stroke}\"/>\n\
                     <text x=\"{px:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{label}</text>\n",
                    H - B,
                    H - B + 16.0
                );
            }
        }
    }
    svg += &format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">GPU time of a warm 512² frame (ms), lavapipe</text>\n\
         <text transform=\"translate(18 {:.1}) rotate(-90)\" text-anchor=\"middle\">FLIP error against the f64 ground truth</text>\n",
        (L + W - R) / 2.0,
        H - 14.0,
        (T + H - B) / 2.0
    );
    let colours = ["#d1495b", "#edae49", "#00798c"];
    for (k, shading) in Shading::ALL.into_iter().enumerate() {
        let colour = colours[k];
        let line: Vec<&MethodPoint> = points.iter().filter(|p| p.shading == shading).collect();
        let path: Vec<String> = line
            .iter()
            .map(|p| format!("{:.1},{:.1}", x(ms(p)), y(flip(p))))
            .collect();
        svg += &format!(
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>\n",
            path.join(" ")
        );
        for p in &line {
            let (px, py) = (x(ms(p)), y(flip(p)));
            svg += &format!(
                "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"4\" fill=\"{colour}\"/>\n\
                 <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"#333\">{}</text>\n",
                px + 6.0,
                py - 6.0,
                p.segments
            );
        }
        let ly = T + 20.0 + 22.0 * k as f64;
        svg += &format!(
            "<line x1=\"{:.1}\" x2=\"{:.1}\" y1=\"{ly:.1}\" y2=\"{ly:.1}\" stroke=\"{colour}\" stroke-width=\"3\"/>\n\
             <text x=\"{:.1}\" y=\"{:.1}\">{}</text>\n",
            W - R + 16.0,
            W - R + 40.0,
            W - R + 46.0,
            ly + 4.0,
            method_name(shading)
        );
    }
    svg += &format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"#555\">labels: sphere segments</text>\n\
         <text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"#555\">FLIP below {FLOOR:e} drawn at it</text>\n</svg>\n",
        W - R + 16.0,
        T + 100.0,
        W - R + 16.0,
        T + 116.0
    );
    svg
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
/// With `chart`, the method study's SVG chart is written there.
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
        std::fs::write(path, method_chart(&points))?;
        out += &format!("\n(chart: {})\n", path.display());
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_one_two_five_and_cover_the_values() {
        assert_eq!(tick_label(5, -1), "0.5");
        assert_eq!(tick_label(2, -4), "0.0002");
        assert_eq!(tick_label(1, 0), "1");
        assert_eq!(tick_label(5, 1), "50");
        let (lo, hi) = tick_range([4.1, 16.3].into_iter());
        assert!((10f64.powf(lo) - 2.0).abs() < 1e-9, "{}", 10f64.powf(lo));
        assert!((10f64.powf(hi) - 20.0).abs() < 1e-9, "{}", 10f64.powf(hi));
        assert_eq!(ticks(lo, hi), vec![(2, 0), (5, 0), (1, 1), (2, 1)]);
        // A single value still gets a range.
        let (lo, hi) = tick_range([3.0].into_iter());
        assert!(hi > lo);
    }

    #[test]
    fn the_chart_places_every_point_inside_its_plot() {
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
            .flat_map(|shading| {
                METHOD_SEGMENTS.map(|segments| MethodPoint {
                    shading,
                    segments,
                    time: Duration::from_micros(3000 + 50 * u64::from(segments)),
                    // An exact match (0) too: drawn at the floor, not lost.
                    metrics: metrics(if segments == 256 {
                        0.0
                    } else {
                        1.0 / f64::from(segments)
                    }),
                })
            })
            .collect();
        let svg = method_chart(&points);
        let circles: Vec<&str> = svg.lines().filter(|l| l.starts_with("<circle")).collect();
        assert_eq!(circles.len(), points.len());
        let attr = |line: &str, name: &str| -> f64 {
            let at = line.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
            line[at..].split('"').next().unwrap().parse().unwrap()
        };
        for c in circles {
            let (x, y) = (attr(c, "cx"), attr(c, "cy"));
            assert!(
                (80.0..=530.0).contains(&x) && (30.0..=380.0).contains(&y),
                "{c}"
            );
        }
        assert_eq!(svg.matches("<polyline").count(), 3, "a line a method");
    }
}
