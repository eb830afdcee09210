//! The `shadelab` command line: render, reference, compare, bench, lab, serve.
//! Exit status: 0 success, 2 bad input (the message names the JSON path), 1 anything else.

#![forbid(unsafe_code)]

use anyhow::Context;
use clap::{Parser, Subcommand};
use shadelab::scene::{self, Scene};
use shadelab::timing::ms;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "shadelab",
    version,
    about = "WebGPU shading playground: renders, ground truth, metrics"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene with the WGSL shaders on the wgpu software adapter.
    Render {
        /// Scene JSON, or `-` for standard input.
        scene: String,
        #[arg(short, long)]
        output: PathBuf,
        /// Adapter to use: part of its name, a backend (`vulkan`, `gl`) or a device type
        /// (`cpu`). Default: the software adapter, or $SHADELAB_ADAPTER.
        #[arg(long)]
        adapter: Option<String>,
        /// Draw with the unspecialised sixteen-light shader instead of the scene's variant.
        #[arg(long)]
        general_shader: bool,
    },
    /// Render the f64 CPU ground truth: exact geometry, the same equations, per pixel.
    Reference {
        /// Scene JSON, or `-` for standard input.
        scene: String,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Measure render costs: GPU cold and warm, the f64 reference, specialised vs general.
    Bench {
        /// Repetitions per measurement (the median is reported).
        #[arg(long, default_value_t = 5)]
        runs: usize,
        #[arg(long)]
        adapter: Option<String>,
        /// Only where a server render's time goes (its first table): parse, prepare, draw,
        /// the floor, PNG encoding.
        #[arg(long)]
        path: bool,
        /// With --path: also write the table into docs/performance.md (between its
        /// server-path markers).
        #[arg(long, requires = "path")]
        write_docs: bool,
        /// The shadelab checkout whose docs/performance.md --write-docs writes.
        #[arg(long, default_value = ".")]
        checkout: PathBuf,
    },
    /// The speed-versus-accuracy study: every configuration of a suite's scenes timed on the
    /// adapter and measured against the f64 ground truth; rows, charts, report (docs/lab.md).
    Lab {
        /// `quick`, `standard`, `full`, another suite under lab/suites/, or a suite file.
        #[arg(long, default_value = "quick")]
        suite: String,
        /// Output folder: results.csv, results.json, charts/, images/, report.html.
        #[arg(long, default_value = "lab-out")]
        out: PathBuf,
        /// The least rounds each configuration is timed, interleaved with the rest of its scene
        /// (default: the suite's; at least 6); rounds go on until every 95 % interval is within
        /// ±5 % of its median or the suite's `max_rounds`.
        #[arg(long)]
        runs: Option<usize>,
        #[arg(long)]
        adapter: Option<String>,
        /// Only the scenes whose name matches this regular expression.
        #[arg(long)]
        only: Option<String>,
        /// Regenerate the documents made from this run: the README's lab section (and its
        /// charts in docs/images/lab/), or docs/stability.md for the stability suite.
        #[arg(long)]
        write_docs: bool,
        /// Fit auto's model on this run's rows and write it to lab/auto-model.json.
        #[arg(long)]
        refit: bool,
        /// Fit auto's model on the rows of an earlier run's results.json and write it to
        /// lab/auto-model.json, without measuring anything.
        #[arg(long, conflicts_with_all = ["refit", "write_docs"])]
        refit_from: Option<PathBuf>,
        /// Judge this auto model (a file like lab/auto-model.json) on the held-out scenes
        /// instead of the one built in: how a refitted model is tried before it ships.
        #[arg(long)]
        model: Option<PathBuf>,
        /// The charts' x axis: `time` (frame_ms with its interval) or `work` (the
        /// deterministic work of a frame: invocations × naga stage sizes).
        #[arg(long, value_enum, default_value = "time")]
        x: shadelab::lab::results::XAxis,
        /// The shadelab checkout whose lab/ (suites, scenes, auto-model.json) this reads and
        /// --refit writes, and whose README.md, docs/ and tests/it/stability.rs --write-docs
        /// reads and writes: nothing is looked for anywhere else.
        #[arg(long, default_value = ".")]
        checkout: PathBuf,
    },
    /// The accuracy suite of the source tree: every scene in tests/scenes/ against its golden,
    /// the f64 reference (exact, and as drawn for flat and Gouraud), and the general shader,
    /// with the bounds of tests/accuracy.json; exit 1 naming each that fails.
    Accuracy {
        /// Write the measured values into tests/accuracy.json and the README's table.
        #[arg(long)]
        write_docs: bool,
        /// The shadelab checkout whose tests/ (scenes, goldens, accuracy.json) this reads, and
        /// whose tests/accuracy.json and README.md --write-docs writes.
        #[arg(long, default_value = ".")]
        checkout: PathBuf,
    },
    /// Compare two same-size PNGs: max/mean abs, RMSE, PSNR, share over 1 and 2, FLIP.
    Compare {
        reference: PathBuf,
        test: PathBuf,
        /// Write a heatmap of the largest channel difference.
        #[arg(long)]
        diff: Option<PathBuf>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Serve the playground and the HTTP API (docs/server.md).
    Serve(shadelab::server::ServeArgs),
    /// A render worker of `serve`, speaking its pipe protocol on stdin/stdout (internal).
    #[command(hide = true)]
    Worker(shadelab::server::WorkerArgs),
}

/// A failure and the exit status it maps to.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

impl Failure {
    fn bad_input(error: impl Into<anyhow::Error>) -> Self {
        Self {
            code: 2,
            error: error.into(),
        }
    }
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(error: E) -> Self {
        Self {
            code: 1,
            error: error.into(),
        }
    }
}

/// libwayland, which the Vulkan loader probes for its window-system extensions when wgpu opens
/// an instance, prints "error: XDG_RUNTIME_DIR is invalid or not set in the environment." to
/// stderr whenever that variable is unset (every headless server, every CI machine): not an
/// error for anyone rendering off-screen. Pointing it at a private directory of our own before
/// any thread starts keeps the line off stderr; nothing of ours reads the directory.
fn quiet_graphics_stack() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    // One per user (not per process: nothing is left behind per run).
    use std::os::unix::fs::MetadataExt as _;
    let uid = std::fs::metadata("/proc/self").map_or(0, |m| m.uid());
    let dir = std::env::temp_dir().join(format!("shadelab-runtime-{uid}"));
    let dir = if std::fs::create_dir_all(&dir).is_ok() {
        use std::os::unix::fs::PermissionsExt as _;
        let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        dir
    } else {
        std::env::temp_dir()
    };
    // Single-threaded here: nothing else reads or writes the environment yet.
    std::env::set_var("XDG_RUNTIME_DIR", &dir);
}

fn main() -> ExitCode {
    quiet_graphics_stack();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

/// `"auto"` resolved as `shadelab render` draws it: the model's proposal checked against the
/// f64 ground truth on this adapter (`lab::auto_fit::checked`), one line per auto object and the
/// measured frame; a scene without auto comes back as it is.
fn auto_checked(
    renderer: &mut shadelab::gpu::native::NativeRenderer,
    scene: shadelab::scene::Scene,
) -> Result<shadelab::scene::Scene, Failure> {
    if !scene.uses_auto() {
        return Ok(scene);
    }
    let model = shadelab::auto::AutoModel::builtin();
    let checked = match shadelab::lab::auto_fit::checked_on(
        renderer,
        &scene,
        model,
        &shadelab::texture::NoAssets,
        None,
    ) {
        Ok(checked) => checked,
        // A scene the truth or the GPU cannot draw: the model's choice goes on to the render,
        // which names what is wrong with it.
        Err(e) => {
            eprintln!("warning: auto: the model's choice could not be checked ({e:#}); it is drawn unchecked");
            let (resolved, choices) = shadelab::auto::resolve(&scene, model);
            for choice in &choices {
                eprintln!("{choice}");
            }
            return Ok(resolved);
        }
    };
    for choice in &checked.choices {
        eprintln!("{choice}");
    }
    eprintln!(
        "auto check: frame FLIP {:.4} measured against the f64 ground truth (budget {}; {} \
         resolutions drawn to find the cheapest within it)",
        checked.flip_mean, scene.render.error_budget, checked.measured
    );
    if !checked.within_budget {
        eprintln!(
            "warning: render.error_budget: nothing auto measured meets the budget {}; it draws \
             the most accurate it measured (FLIP {:.4})",
            scene.render.error_budget, checked.flip_mean
        );
    }
    Ok(checked.scene)
}

fn run(command: Command) -> Result<(), Failure> {
    match command {
        Command::Render {
            scene,
            output,
            adapter,
            general_shader,
        } => {
            let start = Instant::now();
            let scene = load_scene(&scene)?;
            let mut renderer = shadelab::gpu::native::NativeRenderer::new(adapter.as_deref())?;
            let opened = start.elapsed();
            eprintln!(
                "adapter: {}",
                shadelab::gpu::native::describe(renderer.adapter_info())
            );
            let scene = auto_checked(&mut renderer, scene)?;
            let options = shadelab::gpu::RenderOptions {
                general_shader,
                ..Default::default()
            };
            let (image, timings) = renderer.render_with(&scene, options).map_err(|e| {
                if e.is_bad_input() {
                    Failure::bad_input(e)
                } else {
                    Failure::from(e)
                }
            })?;
            save_png(&image, &output)?;
            for w in &timings.warnings {
                eprintln!("warning: {}: {}", w.path, w.message);
            }
            eprintln!(
                "timings: device {:.1} ms, encode {:.1} ms, gpu+readback {:.1} ms, total {:.1} ms",
                ms(opened),
                ms(timings.encode),
                ms(timings.gpu_and_readback),
                ms(start.elapsed())
            );
            Ok(())
        }
        Command::Reference { scene, output } => {
            let start = Instant::now();
            let scene = load_scene(&scene)?;
            let image = shadelab::reference::render(&scene).map_err(Failure::bad_input)?;
            save_png(&image, &output)?;
            eprintln!("timings: reference {:.1} ms", ms(start.elapsed()));
            Ok(())
        }
        Command::Bench {
            runs,
            adapter,
            path,
            write_docs,
            checkout,
        } => {
            let report = if path {
                let mut gpu = shadelab::gpu::native::NativeRenderer::new(adapter.as_deref())?;
                let table = shadelab::bench::server_path(&mut gpu, runs.max(1))?;
                if write_docs {
                    shadelab::bench::write_server_path_docs(
                        &checkout,
                        &table,
                        runs.max(1),
                        &shadelab::gpu::native::describe(gpu.adapter_info()),
                    )?;
                    eprintln!("wrote docs/performance.md");
                }
                table
            } else {
                let exe = std::env::current_exe()?;
                shadelab::bench::run(&exe, runs.max(1), adapter.as_deref())?
            };
            print!("{report}");
            Ok(())
        }
        Command::Lab {
            suite,
            out,
            runs,
            adapter,
            only,
            write_docs,
            refit,
            refit_from,
            model,
            x,
            checkout,
        } => match refit_from {
            Some(results) => refit_from_file(&results, &checkout),
            None => lab(
                suite, out, runs, adapter, only, write_docs, refit, model, x, checkout,
            ),
        },
        Command::Accuracy {
            write_docs,
            checkout,
        } => {
            let progress = |name: &str| eprintln!("accuracy: {name}");
            match shadelab::accuracy::run(&checkout, write_docs, &progress) {
                Ok(table) => {
                    println!("{table}");
                    Ok(())
                }
                Err(report) => Err(Failure {
                    code: 1,
                    error: anyhow::anyhow!(report),
                }),
            }
        }
        Command::Compare {
            reference,
            test,
            diff,
            json,
        } => {
            let a = load_png(&reference)?;
            let b = load_png(&test)?;
            let metrics = shadelab::metrics::compare(&a, &b).map_err(Failure::bad_input)?;
            if let Some(path) = diff {
                let heat = shadelab::metrics::diff_heatmap(&a, &b).map_err(Failure::bad_input)?;
                save_png(&heat, &path)?;
            }
            if json {
                println!("{}", serde_json::to_string(&metrics)?);
            } else {
                println!("{metrics}");
            }
            Ok(())
        }
        Command::Serve(args) => Ok(shadelab::server::serve(args)?),
        Command::Worker(args) => Ok(shadelab::server::run_worker(args)?),
    }
}

/// `shadelab lab --refit-from results.json`: auto's model fitted on a run's rows.
fn refit_from_file(path: &Path, checkout: &Path) -> Result<(), Failure> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading {}", path.display()))
        .map_err(Failure::bad_input)?;
    let results: shadelab::lab::results::LabResults = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a lab run's results.json", path.display()))
        .map_err(Failure::bad_input)?;
    let written = shadelab::lab::write_refit(&results, checkout)?;
    eprintln!(
        "lab: refitted auto's model on the {} rows of {}: {}",
        results.rows.len(),
        path.display(),
        written.display()
    );
    Ok(())
}

/// `shadelab lab`: exit 0 when every bound holds, 1 naming each that fails (or when
/// interrupted: the rows so far are written), 2 for bad arguments or a bad suite.
#[allow(clippy::too_many_arguments)]
fn lab(
    suite: String,
    out: PathBuf,
    runs: Option<usize>,
    adapter: Option<String>,
    only: Option<String>,
    write_docs: bool,
    refit: bool,
    model: Option<PathBuf>,
    x_axis: shadelab::lab::results::XAxis,
    checkout: PathBuf,
) -> Result<(), Failure> {
    use shadelab::lab;
    let model = model
        .map(|path| {
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("--model: reading {}", path.display()))?;
            serde_json::from_str::<shadelab::auto::AutoModel>(&text)
                .with_context(|| format!("--model: {} is not an auto model", path.display()))
        })
        .transpose()
        .map_err(Failure::bad_input)?;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let only = only
        .map(|r| regex::Regex::new(&r))
        .transpose()
        .map_err(|e| Failure::bad_input(anyhow::anyhow!("--only: {e}")))?;
    if let Some(n) = runs.filter(|&n| n < lab::suite::MIN_RUNS) {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "--runs: expected at least {} (fewer rounds have no 95 % interval of the median), got {n}",
            lab::suite::MIN_RUNS
        )));
    }
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // The first Ctrl-C measures no more configurations, times the scene's measured ones (the
    // least rounds an interval needs) and writes what is done;
    // a second one quits at once.
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nlab: interrupted; timing what this scene measured so far (6 rounds at least) and writing the rows (Ctrl-C again to quit now)");
    })
    .context("installing the Ctrl-C handler")?;
    let options = lab::run::Options {
        suite: suite.clone(),
        out: out.clone(),
        runs,
        adapter,
        only,
        model,
        x_axis,
        // As a user types it: `shadelab lab …`, not the binary's path on this machine.
        command: std::iter::once("shadelab".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" "),
        checkout: checkout.clone(),
    };
    let results = lab::run::run(&options, &stop).map_err(|e| {
        if e.downcast_ref::<lab::suite::SuiteError>().is_some() {
            Failure::bad_input(e)
        } else {
            Failure::from(e)
        }
    })?;
    let written = lab::write_outputs(&out, &results)?;
    eprintln!(
        "lab: {} rows in {:.1} s; wrote {}",
        results.rows.len(),
        results.seconds,
        written.join(", ")
    );
    eprintln!(
        "lab: methods: {}",
        lab::results::MethodSeparation::of(&results.rows)
    );
    if refit && results.complete {
        let path = lab::write_refit(&results, &checkout)?;
        eprintln!("lab: refitted auto's model: {}", path.display());
    }
    if write_docs && results.complete {
        for path in lab::write_docs(&out, &results, &checkout)? {
            eprintln!("lab: regenerated {}", path.display());
        }
    }
    for b in &results.bounds {
        eprintln!(
            "lab: {} {} — {}",
            if b.holds { "holds:" } else { "FAILS:" },
            b.name,
            b.measured
        );
    }
    if !results.complete {
        return Err(Failure::from(anyhow::anyhow!(
            "interrupted: {} whole rows kept in {}",
            results.rows.len(),
            out.display()
        )));
    }
    let failed = results.failed_bounds();
    if !failed.is_empty() {
        return Err(Failure::from(anyhow::anyhow!(
            "{} of {} bounds fail: {}",
            failed.len(),
            results.bounds.len(),
            failed.join("; ")
        )));
    }
    Ok(())
}

/// Reads and validates a scene; every problem is bad input (exit 2), listed with its path.
fn load_scene(source: &str) -> Result<Scene, Failure> {
    let text = if source == "-" {
        let mut s = String::new();
        std::io::stdin()
            .read_to_string(&mut s)
            .map_err(|e| Failure::bad_input(anyhow::anyhow!("reading stdin: {e}")))?;
        s
    } else {
        std::fs::read_to_string(source)
            .map_err(|e| Failure::bad_input(anyhow::anyhow!("reading {source}: {e}")))?
    };
    let scene = scene::parse_scene(&text).map_err(|errors| {
        let lines: Vec<String> = errors
            .0
            .iter()
            .map(|e| format!("  {}: {}", e.path, e.message))
            .collect();
        Failure::bad_input(anyhow::anyhow!(
            "invalid scene {source}:\n{}",
            lines.join("\n")
        ))
    })?;
    for w in scene::warnings(&scene) {
        eprintln!("warning: {}: {}", w.path, w.message);
    }
    Ok(scene)
}

fn load_png(path: &Path) -> Result<image::RgbaImage, Failure> {
    let img = image::open(path)
        .map_err(|e| Failure::bad_input(anyhow::anyhow!("reading {}: {e}", path.display())))?;
    Ok(img.to_rgba8())
}

fn save_png(image: &image::RgbaImage, path: &Path) -> Result<(), Failure> {
    image
        .save_with_format(path, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
