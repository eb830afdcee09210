//! `shadelab bench`: what a render costs. GPU renders on the software adapter, cold (a new
//! process from start to PNG) and warm (device and pipelines reused), beside the f64
//! reference, at 256², 512² and 1024² with 1, 4 and 16 lights; the scene's specialised
//! pipeline against the general sixteen-slot shader on the same scene; and what each map
//! costs; first, where a server render's time goes ([`server_path`]). Each shading method's
//! error against its time is the lab's study (`shadelab lab`, `crate::lab`).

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

/// A prepared scene's draw: its wall time and its pass's GPU time (timestamps, where
/// the adapter has them), each the median over `runs`.
fn time_draw(
    gpu: &mut NativeRenderer,
    prepared: &crate::gpu::Prepared,
    runs: usize,
) -> (Duration, Option<f64>) {
    let mut pass = Vec::with_capacity(runs);
    let wall = time(runs, || {
        let image = gpu.draw(prepared);
        pass.push(gpu.last_gpu_ms());
        image
    });
    let pass: Option<Vec<f64>> = pass.into_iter().collect();
    (wall, pass.map(crate::lab::run::median_f64))
}

/// Where a warm server render of the server bench's scene (512², 4 lights) goes, step by step,
/// measured in this process on the adapter the workers use: parsing, preparing (meshes,
/// textures, pipelines found in the cache, bind groups, uniforms), drawing (record, GPU,
/// readback), the floor (the same draw with the constant fragment shader `fs_floor`)
/// and PNG encoding at the API's settings and the alternatives, with their sizes. The worker
/// round trip is what `cargo bench --bench server` adds on top (docs/performance.md).
pub fn server_path(gpu: &mut NativeRenderer, runs: usize) -> anyhow::Result<String> {
    use crate::server::worker::encode_png_with;
    use image::codecs::png::{CompressionType, FilterType};
    let size = 512;
    let s = scene(size, 4);
    let json = s.canonical_json();
    let floor = RenderOptions {
        floor: true,
        ..RenderOptions::default()
    };
    // Warm: pipelines compiled, meshes uploaded, as on a worker after its first request.
    gpu.render(&s)?;
    gpu.render_with(&s, floor)?;
    let parse = time(runs, || parse_scene(&json));
    let prepare = time(runs, || gpu.prepare(&s));
    let whole = time(runs, || gpu.render(&s));
    let prepared = gpu.prepare(&s)?;
    let floor_prepared = gpu.prepare_with(&s, floor)?;
    let (draw, gpu_ms) = time_draw(gpu, &prepared, runs);
    let (floor_draw, floor_gpu_ms) = time_draw(gpu, &floor_prepared, runs);
    let image = gpu.draw(&prepared)?;
    let pass = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.1}"));
    let mut out = format!(
        "| step (512², the server bench's scene, warm) | ms | notes |\n|---|---:|---|\n\
         | parse the scene JSON | {:.2} | |\n\
         | prepare: meshes, textures, pipelines (cached), bind groups, uniforms | {:.2} | |\n\
         | draw: record, GPU, read back | {} | the scene pass alone (GPU timestamps): {} |\n\
         | the floor: the same draw, a constant fragment shader | {} | pass: {}; the draw is {:.2}× its floor |\n\
         | render (auto, resolve, prepare, draw: the worker's `x-render-ms`) | {} | |\n",
        parse.as_secs_f64() * 1e3,
        prepare.as_secs_f64() * 1e3,
        ms(draw),
        pass(gpu_ms),
        ms(floor_draw),
        pass(floor_gpu_ms),
        draw.as_secs_f64() / floor_draw.as_secs_f64(),
        ms(whole),
    );
    for (name, compression, filter) in [
        (
            "fast, adaptive filter (the API's)",
            CompressionType::Fast,
            FilterType::Adaptive,
        ),
        (
            "fast, no filter",
            CompressionType::Fast,
            FilterType::NoFilter,
        ),
        (
            "fast, Paeth filter",
            CompressionType::Fast,
            FilterType::Paeth,
        ),
        (
            "default, adaptive filter",
            CompressionType::Default,
            FilterType::Adaptive,
        ),
        (
            "best, adaptive filter",
            CompressionType::Best,
            FilterType::Adaptive,
        ),
    ] {
        let bytes = encode_png_with(&image, compression, filter).len();
        let t = time(runs, || encode_png_with(&image, compression, filter));
        out += &format!("| PNG encode, {name} | {} | {bytes} B |\n", ms(t));
    }
    Ok(out)
}

/// Writes `table` ([`server_path`]'s) into `root`/docs/performance.md between its
/// `<!-- server-path:begin -->` and `<!-- server-path:end -->` markers, with the command, the
/// date and the adapter.
pub fn write_server_path_docs(
    root: &Path,
    table: &str,
    runs: usize,
    adapter: &str,
) -> anyhow::Result<()> {
    let body = format!(
        "`target/release/shadelab bench --path --runs {runs} --write-docs`, {}, {} cores, \
         {adapter}; medians of {runs}:\n\n{table}",
        jiff::Timestamp::now().strftime("%Y-%m-%d"),
        std::thread::available_parallelism().map_or(0, |n| n.get()),
    );
    crate::lab::docs::write_marked(
        &root.join("docs/performance.md"),
        "<!-- server-path:begin -->",
        "<!-- server-path:end -->",
        &body,
    )
}

/// Runs every measurement and returns a Markdown report. `exe` is the shadelab binary used
/// for the cold (new process) timings.
pub fn run(exe: &Path, runs: usize, adapter: Option<&str>) -> anyhow::Result<String> {
    let tmp = std::env::temp_dir().join(format!("shadelab-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp)?;
    let mut gpu = NativeRenderer::new(adapter)?;
    let path = server_path(&mut gpu, runs)?;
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
            ..RenderOptions::default()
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
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(format!("{path}\n{out}"))
}
