//! `shadelab bench`: what a render costs. GPU renders on the software adapter, cold (a new
//! process from start to PNG) and warm (device and pipelines reused), beside the f64
//! reference, at 256², 512² and 1024² with 1, 4 and 16 lights; the scene's specialised
//! pipeline against the general sixteen-slot shader on the same scene; and what each map
//! costs; first, where a server render's time goes ([`server_path`]). Each shading method's
//! error against its time is the lab's study (`shadelab lab`, `crate::lab`).

use crate::fixtures::{bench_scene, map_scenes};
use crate::gpu::native::NativeRenderer;
use crate::gpu::RenderOptions;
use crate::scene::*;
use crate::timing::{Estimate, Plan};
use std::path::Path;
use std::time::Instant;

/// The bench's timing plan: `runs` rounds at least (6 at the least: a median's 95 % interval
/// needs them), up to four times as many, until every interval is within ±5 %.
fn plan(runs: usize) -> Plan {
    let min = runs.max(6);
    Plan {
        min_rounds: min,
        max_rounds: 4 * min,
        ..Plan::LAB
    }
}

/// `12.3 [12.1, 12.6]`: a median and its 95 % interval, ms.
fn ms(e: &Estimate) -> String {
    format!("{:.1} [{:.1}, {:.1}]", e.median, e.lo, e.hi)
}

/// Times the `n` things `f` does (`f(i)` does thing `i` once) interleaved in shuffled rounds
/// (`crate::timing`): what is compared with what is measured in the same rounds.
fn time_each(plan: Plan, seed: u64, n: usize, mut f: impl FnMut(usize)) -> Vec<Estimate> {
    crate::timing::interleave::<std::convert::Infallible>(
        n,
        plan,
        seed,
        |i| {
            let start = Instant::now();
            f(i);
            Ok(start.elapsed().as_secs_f64() * 1e3)
        },
        |_, _| {},
    )
    .unwrap_or_else(|never| match never {})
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
    let s = bench_scene(size, 4);
    let json = s.canonical_json();
    let floor = RenderOptions {
        floor: true,
        ..RenderOptions::default()
    };
    // Warm: pipelines compiled, meshes uploaded, as on a worker after its first request.
    gpu.render(&s)?;
    gpu.render_with(&s, floor)?;
    let prepared = gpu.prepare(&s)?;
    let floor_prepared = gpu.prepare_with(&s, floor)?;
    let image = gpu.draw(&prepared)?;
    // Every step interleaved with the others; the GPU's own time of the two draws kept aside.
    let plan = plan(runs);
    let mut passes: [Vec<Option<f64>>; 2] = [Vec::new(), Vec::new()];
    let t = time_each(plan, 1, 5, |i| match i {
        0 => drop(std::hint::black_box(parse_scene(&json))),
        1 => drop(std::hint::black_box(gpu.prepare(&s))),
        2 => drop(std::hint::black_box(gpu.render(&s))),
        k => {
            let p = if k == 3 { &prepared } else { &floor_prepared };
            drop(std::hint::black_box(gpu.draw(p)));
            passes[k - 3].push(gpu.last_gpu_ms());
        }
    });
    let pass = |v: &[Option<f64>]| {
        let all: Option<Vec<f64>> = v.iter().copied().collect();
        all.map_or("—".to_string(), |v| {
            format!("{:.1}", crate::timing::median(&v))
        })
    };
    let mut out = format!(
        "| step (512², the server bench's scene, warm) | ms [95 %] | notes |\n|---|---:|---|\n\
         | parse the scene JSON | {:.2} [{:.2}, {:.2}] | |\n\
         | prepare: meshes, textures, pipelines (cached), bind groups, uniforms | {:.2} [{:.2}, {:.2}] | |\n\
         | draw: record, GPU, read back | {} | the scene pass alone (GPU timestamps): {} |\n\
         | the floor: the same draw, a constant fragment shader | {} | pass: {}; the draw is {:.2}× its floor |\n\
         | render (auto, resolve, prepare, draw: the worker's `x-render-ms`) | {} | |\n",
        t[0].median,
        t[0].lo,
        t[0].hi,
        t[1].median,
        t[1].lo,
        t[1].hi,
        ms(&t[3]),
        pass(&passes[0]),
        ms(&t[4]),
        pass(&passes[1]),
        t[3].median / t[4].median,
        ms(&t[2]),
    );
    let encodings = [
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
    ];
    let t = time_each(plan, 2, encodings.len(), |i| {
        let (_, compression, filter) = encodings[i];
        drop(std::hint::black_box(encode_png_with(
            &image,
            compression,
            filter,
        )));
    });
    for ((name, compression, filter), t) in encodings.iter().zip(&t) {
        let bytes = encode_png_with(&image, *compression, *filter).len();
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
    let plan = plan(runs);
    let mut out = format!(
        "adapter: {}; medians [95 % intervals], each table's cells timed interleaved in shuffled \
         rounds ({} to {}, until every interval is within ±5 %); scene: 256×128 sphere over a \
         floor, N point lights\n\n\
         | size | lights | GPU warm (ms) | GPU cold, process start to PNG (ms) | f64 reference (ms) |\n\
         |---|---|---|---|---|\n",
        crate::gpu::native::describe(gpu.adapter_info()),
        plan.min_rounds,
        plan.max_rounds
    );
    // Cold starts and the reference are slow: a few rounds each.
    let slow = Plan {
        min_rounds: 6,
        max_rounds: 6,
        ..plan
    };
    for size in [256u32, 512, 1024] {
        for lights in [1usize, 4, 16] {
            let s = bench_scene(size, lights);
            gpu.render(&s)?; // compile the variant, upload the meshes
            let path = tmp.join(format!("{size}-{lights}.json"));
            std::fs::write(&path, s.canonical_json())?;
            let png = tmp.join("out.png");
            let warm = time_each(plan, 3, 1, |_| drop(std::hint::black_box(gpu.render(&s))));
            let t = time_each(slow, 4, 2, |i| {
                if i == 0 {
                    let _ = std::process::Command::new(exe)
                        .args([
                            "render".as_ref(),
                            path.as_os_str(),
                            "-o".as_ref(),
                            png.as_os_str(),
                        ])
                        .stderr(std::process::Stdio::null())
                        .status();
                } else {
                    drop(std::hint::black_box(crate::reference::render(&s)));
                }
            });
            out += &format!(
                "| {size}² | {lights} | {} | {} | {} |\n",
                ms(&warm[0]),
                ms(&t[0]),
                ms(&t[1])
            );
        }
    }
    out += "\n| scene | specialised pipeline (ms) | general 16-slot shader (ms) |\n|---|---|---|\n";
    let general = RenderOptions {
        general_shader: true,
        ..RenderOptions::default()
    };
    let cases: Vec<Scene> = [1usize, 4].map(|lights| bench_scene(1024, lights)).to_vec();
    let mut prepared = Vec::new();
    for s in &cases {
        for options in [RenderOptions::default(), general] {
            let p = gpu.prepare_with(s, options)?;
            gpu.draw(&p)?;
            prepared.push(p);
        }
    }
    let t = time_each(plan, 5, prepared.len(), |i| {
        drop(std::hint::black_box(gpu.draw(&prepared[i])))
    });
    for (k, lights) in [1usize, 4].into_iter().enumerate() {
        out += &format!(
            "| 1024², {lights} point light(s) | {} | {} |\n",
            ms(&t[2 * k]),
            ms(&t[2 * k + 1])
        );
    }
    out += "\n| map (1024², 1 point light, every object mapped) | GPU warm (ms) | vs plain Phong |\n|---|---|---|\n";
    let plain = bench_scene(1024, 1);
    let maps = map_scenes(&plain);
    let mut prepared = Vec::new();
    for (_, s) in &maps {
        let p = gpu.prepare(s)?;
        gpu.draw(&p)?;
        prepared.push(p);
    }
    // The first of `map_scenes` is the plain scene itself: the base every map is against.
    let t = time_each(plan, 6, prepared.len(), |i| {
        drop(std::hint::black_box(gpu.draw(&prepared[i])))
    });
    for ((name, _), e) in maps.iter().zip(&t) {
        out += &format!(
            "| {name} | {} | {:+.0} % |\n",
            ms(e),
            (e.median / t[0].median - 1.0) * 100.0
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(format!("{path}\n{out}"))
}
