//! The accuracy suite: every scene in `tests/scenes/` (found on disk, never listed) drawn on the
//! GPU and compared with its golden image, with the f64 reference, and with the unspecialised
//! shader, and its float output checked for NaN and Inf. The bounds, with why each is what it
//! is and the value last measured beside it, live in one file (`tests/accuracy.json`) that the
//! golden test asserts and `shadelab accuracy` reports; `shadelab accuracy --write-docs`
//! rewrites the measured values there and the README's accuracy table, so neither is typed.

use crate::gpu::native::NativeRenderer;
use crate::gpu::RenderOptions;
use crate::metrics::{self, Metrics, Tolerance};
use crate::scene::{self, Scene};
use image::RgbaImage;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// `tests/accuracy.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsFile {
    /// GPU vs its golden image: the same WGSL on the same kind of adapter.
    pub golden: Stated,
    /// The unspecialised sixteen-slot shader vs the scene's specialised one.
    pub general: Stated,
    /// One entry per scene file, by its path under `tests/scenes/` without `.json`.
    pub scenes: BTreeMap<String, SceneBounds>,
}

/// A bound (over the pixels away from silhouettes: `max_abs` there is the worst pixel) and
/// the reason it is what it is.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stated {
    pub bound: Tolerance,
    pub why: String,
}

/// The comparisons one scene makes with the f64 reference.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneBounds {
    /// Pixels closer than this to a silhouette of the reference are left out (the GPU draws
    /// tessellated meshes, the exact reference exact surfaces).
    pub mask_radius: u32,
    /// Against the ground truth (every object per-fragment Phong on its exact surface).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exact: Option<Stated>,
    /// Against the reference drawing each object by its own method over the same tessellated
    /// mesh (`reference::Methods::AsDrawn`): the oracle for flat and Gouraud.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub as_drawn: Option<Stated>,
    /// What `shadelab accuracy --write-docs` last measured (never typed).
    #[serde(default)]
    pub measured: BTreeMap<String, Summary>,
}

/// The metrics a bound can state, as measured (rounded for reading).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    pub max_abs: u8,
    pub mean_abs: f64,
    pub pct_over_1: f64,
    pub pct_over_2: f64,
    pub flip_mean: f64,
}

impl Summary {
    pub fn of(m: &Metrics) -> Self {
        let round = |x: f64, digits: i32| {
            let f = 10f64.powi(digits);
            (x * f).round() / f
        };
        Self {
            max_abs: m.max_abs,
            mean_abs: round(m.mean_abs, 4),
            pct_over_1: round(m.pct_over_1, 3),
            pct_over_2: round(m.pct_over_2, 3),
            flip_mean: round(m.flip_mean, 5),
        }
    }
}

/// The `tests/` of the checkout `checkout` (the one the command line names: `shadelab accuracy
/// --checkout DIR`, by default the current directory). Nothing here looks for a source tree.
pub fn tests_dir(checkout: &Path) -> PathBuf {
    checkout.join("tests")
}

/// `TESTS/accuracy.json`, the bounds file of the `tests/` folder `tests`.
pub fn bounds_path(tests: &Path) -> PathBuf {
    tests.join("accuracy.json")
}

pub fn read_bounds(path: &Path) -> Result<BoundsFile, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Every file under `dir` ending in `.ext`, as its path relative to `dir` without the
/// extension (`maps/bump-bricks-plane`), sorted.
pub fn names(dir: &Path, ext: &str) -> Vec<String> {
    fn walk(root: &Path, dir: &Path, ext: &str, out: &mut Vec<String>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                walk(root, &path, ext, out);
            } else if path.extension().is_some_and(|e| e == ext) {
                if let Ok(rel) = path.with_extension("").strip_prefix(root) {
                    out.push(rel.to_string_lossy().replace('\\', "/"));
                }
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, ext, &mut out);
    out.sort();
    out
}

/// How the scene files, the golden images and the bounds file's entries fail to match one to
/// one: each message names the file that lacks its partner.
pub fn pairing_errors(scenes: &[String], goldens: &[String], bounds: &BoundsFile) -> Vec<String> {
    let mut errors = Vec::new();
    for s in scenes {
        if !goldens.contains(s) {
            errors.push(format!(
                "tests/scenes/{s}.json has no golden (tests/golden/{s}.png); render it with \
                 SHADELAB_UPDATE_GOLDEN=1 cargo test --test it golden::"
            ));
        }
        if !bounds.scenes.contains_key(s) {
            errors.push(format!(
                "tests/scenes/{s}.json has no entry in tests/accuracy.json (its bounds)"
            ));
        }
    }
    for g in goldens {
        if !scenes.contains(g) {
            errors.push(format!(
                "tests/golden/{g}.png has no scene (tests/scenes/{g}.json)"
            ));
        }
    }
    for b in bounds.scenes.keys() {
        if !scenes.contains(b) {
            errors.push(format!(
                "tests/accuracy.json has bounds for {b}, which has no scene file"
            ));
        }
    }
    errors
}

/// Reads and validates `TESTS/scenes/NAME.json`.
pub fn load_scene(tests: &Path, name: &str) -> Result<Scene, String> {
    let path = tests.join("scenes").join(format!("{name}.json"));
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    scene::parse_scene(&text).map_err(|e| format!("{name}: {e}"))
}

/// One comparison's images and metrics (over the mask).
pub struct Compared {
    pub expected: RgbaImage,
    pub metrics: Metrics,
}

/// What one scene measured.
pub struct Measured {
    pub image: RgbaImage,
    /// Against the golden image over the whole frame, when there is one.
    pub golden: Option<Metrics>,
    pub exact: Option<Compared>,
    pub as_drawn: Option<Compared>,
    /// The general shader's frame against the specialised one, over the mask.
    pub general: Metrics,
    /// Channels of the unclamped float result that are NaN or infinite.
    pub non_finite: usize,
}

/// Draws and measures one scene (its bounds say which comparisons it makes).
pub fn measure(
    gpu: &mut NativeRenderer,
    scene: &Scene,
    bounds: &SceneBounds,
    golden: Option<&RgbaImage>,
) -> Result<Measured, String> {
    let image = gpu.render(scene).map_err(|e| e.to_string())?;
    let exact_linear = crate::reference::render_linear(scene).map_err(|e| e.to_string())?;
    let (w, h) = (scene.image.width, scene.image.height);
    let mask = crate::reference::silhouette_mask(&exact_linear.ids, w, h, bounds.mask_radius);
    if !mask.iter().any(|&m| m) {
        return Err(format!(
            "the mask (radius {}) leaves no pixel to compare",
            bounds.mask_radius
        ));
    }
    // The same rasteriser on both sides: silhouettes included.
    let golden = match golden {
        Some(g) => Some(metrics::compare(g, &image).map_err(|e| e.to_string())?),
        None => None,
    };
    let compare = |expected: RgbaImage| -> Result<Compared, String> {
        let metrics =
            metrics::compare_masked(&expected, &image, &mask).map_err(|e| e.to_string())?;
        Ok(Compared { expected, metrics })
    };
    // Single-sampled, the exact reference's image is the encoding of the linear one the mask
    // came from: trace once. 4× MSAA traces the samples again.
    let exact = match &bounds.exact {
        Some(_) if scene.render.msaa != 4 => {
            Some(compare(exact_linear.encode(scene.render.encoding))?)
        }
        Some(_) => Some(compare(
            crate::reference::render(scene).map_err(|e| e.to_string())?,
        )?),
        None => None,
    };
    let as_drawn = match &bounds.as_drawn {
        Some(_) => Some(compare(
            crate::reference::render_as_drawn(scene).map_err(|e| e.to_string())?,
        )?),
        None => None,
    };
    let general_options = RenderOptions {
        general_shader: true,
        ..RenderOptions::default()
    };
    let (general_image, _) = gpu
        .render_with(scene, general_options)
        .map_err(|e| e.to_string())?;
    let general =
        metrics::compare_masked(&image, &general_image, &mask).map_err(|e| e.to_string())?;
    let float = gpu.render_float(scene).map_err(|e| e.to_string())?;
    let non_finite = float
        .iter()
        .flat_map(|p| &p[..3])
        .filter(|c| !c.is_finite())
        .count();
    Ok(Measured {
        image,
        golden,
        exact,
        as_drawn,
        general,
        non_finite,
    })
}

/// Every bound of one scene checked against what it measured: the failures, each naming the
/// comparison.
pub fn check(file: &BoundsFile, bounds: &SceneBounds, m: &Measured) -> Vec<String> {
    let mut failures = Vec::new();
    if let Some(g) = &m.golden {
        if let Err(e) = metrics::within(g, &file.golden.bound) {
            failures.push(format!("GPU vs golden: {e}"));
        }
    }
    for (what, stated, compared) in [
        ("exact", &bounds.exact, &m.exact),
        ("as-drawn", &bounds.as_drawn, &m.as_drawn),
    ] {
        if let (Some(stated), Some(c)) = (stated, compared) {
            if let Err(e) = metrics::within(&c.metrics, &stated.bound) {
                failures.push(format!("GPU vs {what} reference: {e}"));
            }
        }
    }
    if let Err(e) = metrics::within(&m.general, &file.general.bound) {
        failures.push(format!("general shader vs specialised: {e}"));
    }
    if m.non_finite > 0 {
        failures.push(format!(
            "{} NaN or infinite channels in the unclamped float result",
            m.non_finite
        ));
    }
    failures
}

/// The measured summaries of a scene, by comparison name.
pub fn summaries(m: &Measured) -> BTreeMap<String, Summary> {
    let mut out = BTreeMap::new();
    if let Some(c) = &m.exact {
        out.insert("exact".to_string(), Summary::of(&c.metrics));
    }
    if let Some(c) = &m.as_drawn {
        out.insert("as_drawn".to_string(), Summary::of(&c.metrics));
    }
    out.insert("general".to_string(), Summary::of(&m.general));
    if let Some(g) = &m.golden {
        out.insert("golden".to_string(), Summary::of(g));
    }
    out
}

const BEGIN: &str = "<!-- accuracy:begin -->";
const END: &str = "<!-- accuracy:end -->";

/// The README's table: one row per scene and comparison, measured beside bound.
pub fn table(file: &BoundsFile, scenes: &BTreeMap<String, Scene>) -> String {
    let mut rows = vec![
        "| scene | methods | vs | mask | max | mean | > 1/255 | > 2/255 | FLIP | bound (max, mean, > 1, > 2, FLIP) |"
            .to_string(),
        "|---|---|---|---|---|---|---|---|---|---|".to_string(),
    ];
    let bound_text = |t: &Tolerance| {
        let f = |x: Option<f64>| x.map_or("–".to_string(), |x| format!("{x}"));
        format!(
            "{}, {}, {} %, {} %, {}",
            t.max_abs.map_or("–".to_string(), |x| x.to_string()),
            f(t.mean_abs),
            f(t.pct_over_1),
            f(t.pct_over_2),
            f(t.flip_mean)
        )
    };
    for (name, b) in &file.scenes {
        let methods = scenes.get(name).map_or(String::new(), |s| {
            let mut m: Vec<&str> = s.objects.iter().map(|o| s.shading_of(o).name()).collect();
            m.sort();
            m.dedup();
            m.join(", ")
        });
        for (what, stated) in [("exact", &b.exact), ("as_drawn", &b.as_drawn)] {
            let (Some(stated), Some(s)) = (stated, b.measured.get(what)) else {
                continue;
            };
            rows.push(format!(
                "| {name} | {methods} | {} | {} px | {} | {:.3} | {:.3} % | {:.3} % | {:.4} | {} |",
                what.replace('_', "-"),
                b.mask_radius,
                s.max_abs,
                s.mean_abs,
                s.pct_over_1,
                s.pct_over_2,
                s.flip_mean,
                bound_text(&stated.bound)
            ));
        }
    }
    let worst = |what: &str| {
        file.scenes
            .values()
            .filter_map(|b| b.measured.get(what).map(|s| s.max_abs))
            .max()
            .unwrap_or(0)
    };
    rows.push(String::new());
    rows.push(format!(
        "GPU vs golden (whole frame, bound {} units): worst pixel {} on any scene; the general \
         shader vs the specialised one (bound {}): worst pixel {}.",
        file.golden
            .bound
            .max_abs
            .map_or("–".into(), |m| m.to_string()),
        worst("golden"),
        file.general
            .bound
            .max_abs
            .map_or("–".into(), |m| m.to_string()),
        worst("general")
    ));
    rows.join("\n")
}

/// `shadelab accuracy`: every scene of `CHECKOUT/tests/` measured and checked; the table
/// printed, and with `write_docs` the measured values written into `tests/accuracy.json` and
/// the section of `CHECKOUT/README.md`. `Err` names every failing bound (after writing, so that
/// a run shows where).
pub fn run(checkout: &Path, write_docs: bool, progress: &dyn Fn(&str)) -> Result<String, String> {
    let tests = tests_dir(checkout);
    let mut file = read_bounds(&bounds_path(&tests))?;
    let scene_names = names(&tests.join("scenes"), "json");
    let goldens = names(&tests.join("golden"), "png");
    let mut failures = pairing_errors(&scene_names, &goldens, &file);
    let mut gpu = NativeRenderer::new(None).map_err(|e| e.to_string())?;
    let mut scenes = BTreeMap::new();
    for name in &scene_names {
        let Some(bounds) = file.scenes.get(name).cloned() else {
            continue;
        };
        progress(name);
        let scene = load_scene(&tests, name)?;
        let golden = image::open(tests.join("golden").join(format!("{name}.png")))
            .ok()
            .map(|g| g.to_rgba8());
        let m = measure(&mut gpu, &scene, &bounds, golden.as_ref())
            .map_err(|e| format!("{name}: {e}"))?;
        failures.extend(
            check(&file, &bounds, &m)
                .into_iter()
                .map(|f| format!("{name}: {f}")),
        );
        if let Some(entry) = file.scenes.get_mut(name) {
            entry.measured = summaries(&m);
        }
        scenes.insert(name.clone(), scene);
    }
    let table = table(&file, &scenes);
    if write_docs {
        let json = serde_json::to_string_pretty(&file).map_err(|e| e.to_string())?;
        std::fs::write(bounds_path(&tests), json + "\n").map_err(|e| e.to_string())?;
        let stamp = jiff::Timestamp::now()
            .strftime("%Y-%m-%d %H:%M UTC")
            .to_string();
        crate::lab::docs::write_marked(
            &checkout.join("README.md"),
            BEGIN,
            END,
            &section(&stamp, &table),
        )
        .map_err(|e| e.to_string())?;
    }
    if failures.is_empty() {
        Ok(table)
    } else {
        Err(format!("{table}\n\nfailing:\n{}", failures.join("\n")))
    }
}

/// The README's accuracy section between its markers: the generated-by line (with `stamp`, the
/// time the measurements were taken) and the table.
pub fn section(stamp: &str, table: &str) -> String {
    format!(
        "<!-- generated by `shadelab accuracy --write-docs` on {stamp}; do not edit by hand -->\n{table}"
    )
}

/// Whether the accuracy section of `readme` (a README's text) is the one `shadelab accuracy
/// --write-docs` writes from the measurements recorded in `tests` (`accuracy.json`, the scenes):
/// the section regenerated (keeping the README's own time stamp) into a copy of the README in
/// `scratch`, and the copy compared with `readme` line by line. `Err` names the first line that
/// differs, or what is missing.
pub fn check_section(readme: &str, tests: &Path, scratch: &Path) -> Result<(), String> {
    let file = read_bounds(&bounds_path(tests))?;
    let mut scenes = BTreeMap::new();
    for name in file.scenes.keys() {
        scenes.insert(name.clone(), load_scene(tests, name)?);
    }
    let stamp = readme
        .split_once("<!-- generated by `shadelab accuracy --write-docs` on ")
        .and_then(|(_, rest)| rest.split_once("; do not edit by hand -->"))
        .map(|(stamp, _)| stamp.to_string())
        .ok_or("the README has no accuracy section's generated-by line")?;
    std::fs::create_dir_all(scratch).map_err(|e| format!("{}: {e}", scratch.display()))?;
    let copy = scratch.join("README.md");
    std::fs::write(&copy, readme).map_err(|e| format!("{}: {e}", copy.display()))?;
    crate::lab::docs::write_marked(&copy, BEGIN, END, &section(&stamp, &table(&file, &scenes)))
        .map_err(|e| format!("{e:#}"))?;
    let regenerated = std::fs::read_to_string(&copy).map_err(|e| e.to_string())?;
    let (mut old, mut new) = (readme.lines(), regenerated.lines());
    for n in 1.. {
        match (old.next(), new.next()) {
            (None, None) => return Ok(()),
            (a, b) if a == b => {}
            (a, b) => {
                return Err(format!(
                    "the README's accuracy section is stale at line {n}: it says {:?}, \
                     `shadelab accuracy --write-docs` writes {:?} from tests/accuracy.json",
                    a.unwrap_or("(nothing)"),
                    b.unwrap_or("(nothing)")
                ))
            }
        }
    }
    unreachable!("the lines run out")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(scenes: &[&str]) -> BoundsFile {
        let stated = || Stated {
            bound: Tolerance::default(),
            why: String::new(),
        };
        BoundsFile {
            golden: stated(),
            general: stated(),
            scenes: scenes
                .iter()
                .map(|s| {
                    (
                        s.to_string(),
                        SceneBounds {
                            mask_radius: 1,
                            exact: None,
                            as_drawn: None,
                            measured: BTreeMap::new(),
                        },
                    )
                })
                .collect(),
        }
    }

    #[test]
    fn pairing_names_each_file_without_its_partner() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert!(
            pairing_errors(&s(&["a", "m/b"]), &s(&["a", "m/b"]), &file(&["a", "m/b"])).is_empty()
        );
        // Negative controls: a scene without a golden, a golden without a scene, bounds
        // without a scene, a scene without bounds.
        let e = pairing_errors(&s(&["a", "new"]), &s(&["a", "old"]), &file(&["a", "gone"]));
        let text = e.join("\n");
        assert_eq!(e.len(), 4, "{text}");
        for needle in [
            "tests/scenes/new.json has no golden",
            "tests/golden/old.png has no scene",
            "bounds for gone",
            "tests/scenes/new.json has no entry",
        ] {
            assert!(text.contains(needle), "{needle}: {text}");
        }
    }

    #[test]
    fn the_readmes_accuracy_section_is_current() {
        let checkout = Path::new(env!("CARGO_MANIFEST_DIR"));
        let readme = std::fs::read_to_string(checkout.join("README.md")).unwrap();
        let scratch =
            std::env::temp_dir().join(format!("shadelab-accuracy-{}", std::process::id()));
        let tests = tests_dir(checkout);
        check_section(&readme, &tests, &scratch).unwrap();
        // Negative controls: a doctored copy (one measured cell changed) is reported stale,
        // naming the line, and so is one whose section was cut short.
        let begin = readme.find(BEGIN).unwrap();
        let row = begin + readme[begin..].find("\n| ").unwrap() + 1;
        let row = row + readme[row..].find('\n').unwrap() + 1; // past the header
        let row = row + readme[row..].find('\n').unwrap() + 1; // past the |---| line
        let line_end = row + readme[row..].find('\n').unwrap();
        let mut doctored = readme.clone();
        doctored.replace_range(row..line_end, "| doctored |");
        let err = check_section(&doctored, &tests, &scratch).unwrap_err();
        assert!(
            err.contains("stale at line") && err.contains("doctored"),
            "{err}"
        );
        let end = readme.find(END).unwrap();
        let cut = format!("{}{}", &readme[..line_end + 1], &readme[end..]);
        assert!(check_section(&cut, &tests, &scratch).is_err());
        let _ = std::fs::remove_dir_all(&scratch);
    }
}
