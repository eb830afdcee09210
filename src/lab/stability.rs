//! Where methods fail: the stability cases (`lab/stability/*.json`, measured by
//! `lab/suites/stability.json`) and the generator of `docs/stability.md` from a run of them.
//!
//! The case table ([`cases`], `lab/stability-cases.json`) holds what no measurement can say: each case's title, what it
//! tests, why a method fails there and what to pick instead, and which tests in
//! `tests/stability.rs` hold it. Everything else in the document comes from the run: the
//! numbers (each row's), the verdicts (computed by [`breaks`]), the pictures (composed from
//! the run's images), the quoted bounds (read from `tests/stability.rs` itself) and the
//! refusals (parsed now).

use crate::lab::results::{method_name, specular_name, LabResults, Row};
use anyhow::{bail, Context};
use image::RgbaImage;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A test in `tests/stability.rs` that holds part of a case, and the constants it bounds by.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Assertion {
    /// The test function's name.
    pub test: String,
    /// What it asserts, in words.
    pub asserts: String,
    /// The `const` items of `tests/stability.rs` it compares against; the document quotes
    /// each one's value and the measurement written beside it.
    pub bounds: Vec<String>,
}

/// One stability case of `docs/stability.md`.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// The picture's file stem (`docs/images/stability/ID.png`) and the heading's anchor.
    pub id: String,
    pub title: String,
    /// What the case tests.
    pub shows: String,
    /// Row scene names (file stems of `lab/stability/*.json`) that belong to the case.
    pub scenes: Vec<String>,
    /// Scenes under `lab/stability/` that the format refuses; the document quotes the error.
    pub refused: Vec<String>,
    pub assertions: Vec<Assertion>,
    /// Why a method breaks here (hand-written; the verdict says which and where).
    pub why: String,
    /// What a user should pick instead.
    pub instead: String,
}

/// The cases, in the document's order: `lab/stability-cases.json`, the prose no measurement
/// can give, built into the binary (a test guards that it parses).
pub fn cases() -> &'static [Case] {
    static CASES: std::sync::OnceLock<Vec<Case>> = std::sync::OnceLock::new();
    CASES.get_or_init(|| {
        serde_json::from_str(include_str!("../../lab/stability-cases.json"))
            .unwrap_or_else(|e| panic!("lab/stability-cases.json does not parse: {e}"))
    })
}

/// A row breaks when its error inside the surfaces (pixels at least 2 from a silhouette) is
/// over the budget in mean FLIP, or when more than this share (%) of those pixels are off by
/// more than one unit: a visible defect that a low mean could hide. Silhouettes are left out
/// because a tessellated outline differs from the exact one under every method alike.
pub const INTERIOR_LIMIT_PCT: f64 = 5.0;

/// Why `row` breaks under `budget`, or `None` when it holds.
pub fn breaks(row: &Row, budget: f64) -> Option<String> {
    let mut why = Vec::new();
    if row.flip_interior > budget {
        why.push(format!("FLIP {:.4}", row.flip_interior));
    }
    if row.pct_over_1_interior > INTERIOR_LIMIT_PCT {
        why.push(format!("{:.1} % over 1", row.pct_over_1_interior));
    }
    (!why.is_empty()).then(|| why.join(", "))
}

/// The mesh column: `S×R`, a plane's subdivisions, or `—` for meshes the lab does not tessellate.
fn mesh_label(row: &Row) -> String {
    match (row.segments, row.rings) {
        (Some(s), Some(r)) => format!("{s}×{r}"),
        (Some(s), None) => format!("{s}"),
        _ => "—".into(),
    }
}

/// One configuration, as the verdict names it.
fn config_label(row: &Row) -> String {
    let mut parts = vec![row.scene.clone()];
    if row.segments.is_some() {
        parts.push(mesh_label(row));
    }
    if row.msaa != 1 {
        parts.push(format!("MSAA {}", row.msaa));
    }
    if !row.variant.is_empty() {
        parts.push(row.variant.clone());
    }
    parts.join(" ")
}

/// The header of each case's table; [`table_row`] writes the cells in this order.
pub const TABLE_HEADER: &str = "| scene | method | mesh | specular | msaa | variant | flip_mean | max_abs | pct_over_1 | flip_interior | pct_over_1_interior | frame_ms | verdict |";

fn table_row(row: &Row, budget: f64) -> String {
    let verdict = if breaks(row, budget).is_some() {
        "breaks"
    } else {
        "holds"
    };
    format!(
        "| {} | {} | {} | {} | {} | {} | {:.4} | {} | {:.2} | {:.4} | {:.2} | {:.2} | {} |",
        row.scene,
        method_name(row.method),
        mesh_label(row),
        specular_name(row.specular),
        row.msaa,
        if row.variant.is_empty() {
            "—"
        } else {
            &row.variant
        },
        row.flip_mean,
        row.max_abs,
        row.pct_over_1,
        row.flip_interior,
        row.pct_over_1_interior,
        row.frame_ms,
        verdict
    )
}

/// The verdict of a case, computed from its rows: per method, the configurations that break
/// and why, or that it held everywhere measured.
fn verdict(rows: &[&Row], budget: f64) -> String {
    let mut by_method: BTreeMap<crate::scene::Shading, (usize, Vec<String>)> = BTreeMap::new();
    for row in rows {
        let entry = by_method.entry(row.method).or_default();
        entry.0 += 1;
        if let Some(why) = breaks(row, budget) {
            entry.1.push(format!("{} ({why})", config_label(row)));
        }
    }
    let mut out = String::new();
    for (method, (count, broken)) in by_method {
        let name = method_name(method);
        if broken.is_empty() && count == 1 {
            let _ = writeln!(out, "- **{name} holds** in the one configuration measured.");
        } else if broken.is_empty() {
            let _ = writeln!(
                out,
                "- **{name} holds** in all {count} configurations measured."
            );
        } else {
            let _ = writeln!(
                out,
                "- **{name} breaks** in {} of {count} configurations: {}.",
                broken.len(),
                broken.join("; ")
            );
        }
    }
    out
}

/// The command line as a user types it: the binary's path shortened to `shadelab`.
fn command_line(command: &str) -> String {
    match command.split_once(' ') {
        Some((program, rest)) if program.ends_with("shadelab") => format!("shadelab {rest}"),
        _ => command.to_string(),
    }
}

/// The checkout: where `lab/` and `tests/stability.rs` are (`suite::checkout_root`, the current
/// directory).
fn source_root() -> PathBuf {
    super::suite::checkout_root()
}

/// `const NAME: T = VALUE; // comment` in `source`: the value and the comment after it (the
/// measurement the project's rule puts beside every bound).
pub fn quote_const(source: &str, name: &str) -> Option<(String, String)> {
    let key = format!("const {name}:");
    let line = source.lines().find(|l| l.trim_start().starts_with(&key))?;
    let (_, rest) = line.split_once('=')?;
    let (value, comment) = match rest.split_once(';') {
        Some((v, c)) => (v, c),
        None => (rest, ""),
    };
    let comment = comment.trim().trim_start_matches("//").trim();
    Some((value.trim().to_string(), comment.to_string()))
}

/// The errors the format gives for the scene `lab/stability/NAME.json`, one `path: message` a
/// line; an error when the scene parses after all (the case would be lying).
pub fn refusal(name: &str) -> anyhow::Result<String> {
    let path = source_root()
        .join("lab/stability")
        .join(format!("{name}.json"));
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    match crate::scene::parse_scene(&text) {
        Ok(_) => bail!("{} parses, but its case says it is refused", path.display()),
        Err(errors) => Ok(errors
            .0
            .iter()
            .map(|e| format!("{}: {}", e.path, e.message))
            .collect::<Vec<_>>()
            .join("\n")),
    }
}

/// The ground truth image the run wrote for each row: `images/SCENE-GGG-truth.png`, where GGG
/// counts the run's reference groups (one per scene, specular model, MSAA and variant), whose
/// rows the runner writes consecutively and in that order.
fn truth_images(results: &LabResults) -> Vec<String> {
    let mut g: usize = 0;
    let mut last: Option<(&str, crate::scene::SpecularModel, u32, &str)> = None;
    results
        .rows
        .iter()
        .map(|r| {
            let key = (r.scene.as_str(), r.specular, r.msaa, r.variant.as_str());
            if let Some(previous) = last {
                if previous != key {
                    g += 1;
                }
            }
            last = Some(key);
            format!("images/{}-{g:03}-truth.png", r.scene)
        })
        .collect()
}

fn open(path: &Path) -> anyhow::Result<RgbaImage> {
    Ok(image::open(path)
        .with_context(|| format!("reading the run's image {}", path.display()))?
        .to_rgba8())
}

/// The rows a picture strip shows for one scene: per method, the first measured configuration
/// at the coarsest mesh (where failures show), one sample and the first variant.
fn shown_rows<'a>(rows: &[&'a Row]) -> Vec<&'a Row> {
    let mut shown: BTreeMap<crate::scene::Shading, &'a Row> = BTreeMap::new();
    for row in rows {
        let key = |r: &Row| (r.msaa != 1, r.segments.unwrap_or(0), r.variant.clone());
        shown
            .entry(row.method)
            .and_modify(|best| {
                if key(row) < key(best) {
                    *best = row;
                }
            })
            .or_insert(row);
    }
    shown.into_values().collect()
}

const GAP: u32 = 4;
const STRIP_BACKGROUND: image::Rgba<u8> = image::Rgba([40, 40, 40, 255]);

/// Composes the case's picture: one line per scene, ground truth | each method's frame | each
/// method's diff heatmap, copied from the run's images.
fn compose_strip(
    lab_out: &Path,
    per_scene: &[(String, Vec<&Row>)],
    truth_of: &dyn Fn(&Row) -> String,
) -> anyhow::Result<(RgbaImage, Vec<String>)> {
    let mut lines: Vec<Vec<RgbaImage>> = Vec::new();
    let mut captions = Vec::new();
    for (scene, rows) in per_scene {
        let shown = shown_rows(rows);
        let Some(first) = shown.first() else {
            continue;
        };
        let mut line = vec![open(&lab_out.join(truth_of(first)))?];
        for row in &shown {
            line.push(open(&lab_out.join(&row.image))?);
        }
        for row in &shown {
            line.push(open(&lab_out.join(&row.diff))?);
        }
        let methods: Vec<String> = shown
            .iter()
            .map(|r| {
                let config = config_label(r);
                let config = config.strip_prefix(scene.as_str()).unwrap_or(&config);
                format!("{}{config}", method_name(r.method))
            })
            .collect();
        captions.push(format!(
            "`{scene}`: ground truth | {} | their error heatmaps",
            methods.join(" | ")
        ));
        lines.push(line);
    }
    let width = lines
        .iter()
        .map(|l| l.iter().map(|i| i.width() + GAP).sum::<u32>() + GAP)
        .max()
        .unwrap_or(1);
    let height = lines
        .iter()
        .map(|l| l.iter().map(|i| i.height()).max().unwrap_or(0) + GAP)
        .sum::<u32>()
        + GAP;
    let mut canvas = RgbaImage::from_pixel(width, height, STRIP_BACKGROUND);
    let mut y = GAP;
    for line in &lines {
        let mut x = GAP;
        for img in line {
            image::imageops::overlay(&mut canvas, img, x as i64, y as i64);
            x += img.width() + GAP;
        }
        y += line.iter().map(|i| i.height()).max().unwrap_or(0) + GAP;
    }
    Ok((canvas, captions))
}

/// `path` relative to `base` when it lies under it, else as given.
fn relative(path: &Path, base: &Path) -> String {
    path.strip_prefix(base)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Writes `doc` (markdown) and one picture per case into `images` from a stability run's
/// results and the images the run left in `lab_out/images/`. Every case must have rows
/// (a case without measurements is an error, not an empty section).
pub fn write_doc(
    results: &LabResults,
    lab_out: &Path,
    doc: &Path,
    images: &Path,
) -> anyhow::Result<()> {
    let tests_path = source_root().join("tests/stability.rs");
    let tests = std::fs::read_to_string(&tests_path)
        .with_context(|| format!("reading {}", tests_path.display()))?;
    std::fs::create_dir_all(images).with_context(|| format!("creating {}", images.display()))?;
    let doc_dir = doc.parent().unwrap_or(Path::new(""));
    let budget = results.budget;
    let truths = truth_images(results);
    let truth_of = |row: &Row| -> String {
        results
            .rows
            .iter()
            .position(|r| std::ptr::eq(r, row))
            .map(|i| truths[i].clone())
            .unwrap_or_default()
    };

    let mut out = String::new();
    let _ = writeln!(out, "# Where methods fail\n");
    let _ = writeln!(
        out,
        "Generated by `{}` on {} ({}; adapter {}; suite `{}`{}). Do not edit: the numbers, \
         pictures, verdicts and quoted bounds come from that run, `tests/stability.rs` and the \
         case table in `lab/stability-cases.json`. The scenes are `lab/stability/*.json`.\n",
        command_line(&results.command),
        jiff::Timestamp::now().strftime("%Y-%m-%d %H:%M UTC"),
        results.machine,
        results.adapter,
        results.suite,
        if results.complete {
            ""
        } else {
            "; **interrupted: partial results**"
        }
    );
    let _ = writeln!(
        out,
        "Each case shows every method's error against the f64 ground truth. `flip_mean`, \
         `max_abs` and `pct_over_1` cover the whole frame; the `_interior` columns count only \
         pixels at least 2 pixels from a silhouette. `frame_ms` is the median of at least {} interleaved rounds. \
         The method varies on the case's first object (`objects[0]`); other objects keep the \
         scene's own. A configuration **breaks** when, inside the surfaces, its mean FLIP \
         (`flip_interior`) is over the budget ({budget}) or more than {INTERIOR_LIMIT_PCT} % of its \
         pixels (`pct_over_1_interior`) are off by more than one unit. The silhouettes are left \
         out of the verdict because a tessellated outline differs from the exact one under every \
         method alike; `flip_mean` includes them (it is what `\"auto\"` budgets). The tests named \
         under each case hold the assertions on the real GPU and the real reference; each bound \
         is quoted with the value measured when it was set.\n",
        results.runs
    );
    for (i, case) in cases().iter().enumerate() {
        let _ = writeln!(out, "- [{}. {}](#{})", i + 1, case.title, case.id);
    }
    out.push('\n');

    for (i, case) in cases().iter().enumerate() {
        let rows: Vec<&Row> = results
            .rows
            .iter()
            .filter(|r| case.scenes.contains(&r.scene))
            .collect();
        if rows.is_empty() {
            bail!(
                "case `{}`: the run has no rows of its scenes {:?}",
                case.id,
                case.scenes
            );
        }
        let _ = writeln!(
            out,
            "<a id=\"{}\"></a>\n## {}. {}\n",
            case.id,
            i + 1,
            case.title
        );
        let _ = writeln!(out, "**What it tests.** {}\n", case.shows);

        let per_scene: Vec<(String, Vec<&Row>)> = case
            .scenes
            .iter()
            .map(|s| {
                (
                    s.to_string(),
                    rows.iter().copied().filter(|r| r.scene == *s).collect(),
                )
            })
            .collect();
        let (strip, captions) = compose_strip(lab_out, &per_scene, &truth_of)?;
        let picture = images.join(format!("{}.png", case.id));
        strip
            .save(&picture)
            .with_context(|| format!("writing {}", picture.display()))?;
        let _ = writeln!(out, "![{}]({})\n", case.title, relative(&picture, doc_dir));
        for caption in &captions {
            let _ = writeln!(out, "- {caption}");
        }
        out.push('\n');

        let _ = writeln!(out, "{TABLE_HEADER}");
        let _ = writeln!(out, "|{}", "---|".repeat(13));
        for row in &rows {
            let _ = writeln!(out, "{}", table_row(row, budget));
        }
        out.push('\n');

        for name in &case.refused {
            let errors = refusal(name.as_str())?;
            let _ = writeln!(
                out,
                "`lab/stability/{name}.json` is refused before anything renders:\n\n```text\n{errors}\n```\n"
            );
        }

        let _ = writeln!(out, "**Held by the tests** (`tests/stability.rs`):\n");
        for a in &case.assertions {
            if !tests.contains(&format!("fn {}(", a.test)) {
                bail!(
                    "case `{}`: tests/stability.rs has no test `{}`",
                    case.id,
                    a.test
                );
            }
            let mut bounds = Vec::new();
            for b in &a.bounds {
                let (value, measured) = quote_const(&tests, b.as_str()).with_context(|| {
                    format!("case `{}`: tests/stability.rs has no `const {b}`", case.id)
                })?;
                bounds.push(if measured.is_empty() {
                    format!("`{b} = {value}`")
                } else {
                    format!("`{b} = {value}` ({measured})")
                });
            }
            let bounds = if bounds.is_empty() {
                String::new()
            } else {
                format!(" Bounds: {}.", bounds.join("; "))
            };
            let _ = writeln!(out, "- `{}`: {}.{bounds}", a.test, a.asserts);
        }
        out.push('\n');

        let _ = writeln!(
            out,
            "**Verdict** (from the numbers above):\n\n{}",
            verdict(&rows, budget)
        );
        let _ = writeln!(out, "**Why.** {}\n", case.why);
        let _ = writeln!(out, "**Pick instead.** {}\n", case.instead);
    }
    if let Some(parent) = doc.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    std::fs::write(doc, out).with_context(|| format!("writing {}", doc.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Shading;

    fn temp_dir(what: &str) -> PathBuf {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "shadelab-stability-{what}-{}-{nanos}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn row(scene: &str, method: Shading, segments: Option<u32>, k: f64) -> Row {
        let stem = format!("{scene}-{}-{}", method_name(method), segments.unwrap_or(0));
        Row {
            triangles: 100,
            frame_ms: 1.25 + k,
            flip_mean: 0.001 * k,
            max_abs: (10.0 * k) as u8,
            pct_over_1: 0.5 * k,
            mean_abs: 0.1,
            pct_over_2: 0.1,
            flip_interior: 0.0009 * k,
            pct_over_1_interior: 1.5 * k,
            extent_px: 100.0,
            image: format!("images/{stem}.png"),
            diff: format!("images/{stem}-diff.png"),
            ..crate::lab::results::sample_row(scene, method, segments)
        }
    }

    /// A synthetic run of every case's scenes, with its images written to `out`.
    fn synthetic(out: &Path) -> LabResults {
        let mut rows = Vec::new();
        let mut k = 0.5;
        for case in cases() {
            for scene in &case.scenes {
                for method in Shading::ALL {
                    for segments in [Some(8), Some(32)] {
                        rows.push(row(scene, method, segments, k));
                        k += 0.37;
                    }
                }
            }
        }
        std::fs::create_dir_all(out.join("images")).unwrap();
        let tile = RgbaImage::from_pixel(8, 6, image::Rgba([200, 100, 50, 255]));
        for r in &rows {
            tile.save(out.join(&r.image)).unwrap();
            tile.save(out.join(&r.diff)).unwrap();
        }
        let results = LabResults {
            command: "shadelab lab --suite stability --write-docs".into(),
            suite: "stability".into(),
            complete: true,
            machine: "test machine".into(),
            adapter: "test adapter".into(),
            versions: Default::default(),
            runs: 3,
            budget: 0.005,
            seconds: 1.0,
            rows,
            features: vec![],
            bounds: vec![],
            auto: vec![],
            floors: Vec::new(),
            aa_control: None,
            timings: Vec::new(),
            plan: crate::timing::Plan::LAB,
            load: Default::default(),
            x_axis: Default::default(),
        };
        for truth in truth_images(&results) {
            tile.save(out.join(truth)).unwrap();
        }
        results
    }

    /// Every table line of `doc` matches a row of `results` in every number it prints (to the
    /// precision printed), and every row appears once.
    fn check_numbers(doc: &str, results: &LabResults) -> Result<(), String> {
        let mut seen = 0;
        for line in doc.lines() {
            let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
            if cells.len() != 13 || cells[0] == "scene" || cells[0].starts_with("---") {
                continue;
            }
            let num = |i: usize| -> Result<f64, String> {
                cells[i].parse::<f64>().map_err(|e| format!("{line}: {e}"))
            };
            let matching: Vec<&Row> = results
                .rows
                .iter()
                .filter(|r| {
                    r.scene == cells[0]
                        && method_name(r.method) == cells[1]
                        && mesh_label(r) == cells[2]
                        && r.msaa.to_string() == cells[4]
                })
                .collect();
            let [r] = matching.as_slice() else {
                return Err(format!("{line}: {} rows match", matching.len()));
            };
            let close = |printed: f64, actual: f64, half_ulp: f64| {
                (printed - actual).abs() <= half_ulp * 1.0001
            };
            if !(close(num(6)?, r.flip_mean, 5e-5)
                && num(7)? == r.max_abs as f64
                && close(num(8)?, r.pct_over_1, 5e-3)
                && close(num(9)?, r.flip_interior, 5e-5)
                && close(num(10)?, r.pct_over_1_interior, 5e-3)
                && close(num(11)?, r.frame_ms, 5e-3))
            {
                return Err(format!("{line}: differs from {r:?}"));
            }
            let verdict = if breaks(r, results.budget).is_some() {
                "breaks"
            } else {
                "holds"
            };
            if cells[12] != verdict {
                return Err(format!("{line}: verdict should be {verdict}"));
            }
            seen += 1;
        }
        if seen != results.rows.len() {
            return Err(format!(
                "{seen} table lines for {} rows",
                results.rows.len()
            ));
        }
        Ok(())
    }

    #[test]
    fn the_doc_has_every_case_its_images_and_the_rows_numbers() {
        let out = temp_dir("run");
        let docs = temp_dir("docs");
        let results = synthetic(&out);
        let doc = docs.join("stability.md");
        let images = docs.join("images/stability");
        write_doc(&results, &out, &doc, &images).unwrap();
        let text = std::fs::read_to_string(&doc).unwrap();
        for case in cases() {
            assert!(text.contains(case.title.as_str()), "{} missing", case.id);
            assert!(text.contains(case.why.as_str()), "{}: no why", case.id);
            for a in &case.assertions {
                assert!(text.contains(&format!("`{}`", a.test)), "{}", a.test);
            }
        }
        assert!(text.contains("shadelab lab --suite stability --write-docs"));
        // Every picture the doc links exists and decodes.
        let mut pictures = 0;
        for link in text.split("](").skip(1) {
            let target = &link[..link.find(')').unwrap()];
            if target.ends_with(".png") {
                image::open(docs.join(target)).unwrap_or_else(|e| panic!("{target}: {e}"));
                pictures += 1;
            }
        }
        assert_eq!(pictures, cases().len());
        check_numbers(&text, &results).unwrap();
        // The refused scene's error is quoted from the parser.
        assert!(
            text.contains("materials.shiny.shininess"),
            "no refusal quoted"
        );
        // Verdicts are computed: the synthetic rows rise past the budget, so some break.
        assert!(text.contains("breaks") && text.contains("holds"));

        // Negative controls: a row changed after the doc was written no longer matches, and a
        // run missing a case is refused rather than documented as empty.
        let mut tampered = results.clone();
        tampered.rows[3].flip_mean += 0.001;
        assert!(check_numbers(&text, &tampered).is_err());
        let mut dropped = results.clone();
        dropped.rows[5].max_abs = dropped.rows[5].max_abs.wrapping_add(1);
        assert!(check_numbers(&text, &dropped).is_err());
        let mut missing = results.clone();
        missing.rows.retain(|r| r.scene != "double-sided");
        let err = write_doc(&missing, &out, &doc, &images).unwrap_err();
        assert!(err.to_string().contains("double-sided"), "{err}");
        // A missing run image is an error naming it.
        std::fs::remove_file(out.join(&results.rows[0].image)).unwrap();
        let err = write_doc(&results, &out, &doc, &images).unwrap_err();
        assert!(
            format!("{err:#}").contains(&results.rows[0].image),
            "{err:#}"
        );
        let _ = std::fs::remove_dir_all(&out);
        let _ = std::fs::remove_dir_all(&docs);
    }

    #[test]
    fn every_stability_scene_belongs_to_one_case_and_the_suite() {
        let dir = source_root().join("lab/stability");
        let suite =
            std::fs::read_to_string(source_root().join("lab/suites/stability.json")).unwrap();
        let suite: serde_json::Value = serde_json::from_str(&suite).unwrap();
        let in_suite: Vec<String> = suite["scenes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["scene"].as_str().unwrap().to_string())
            .collect();
        let mut files = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "json") {
                files.push(path.file_stem().unwrap().to_string_lossy().to_string());
            }
        }
        assert!(!files.is_empty());
        for name in &files {
            let owners = cases()
                .iter()
                .filter(|c| c.scenes.iter().any(|s| s == name))
                .count();
            assert_eq!(owners, 1, "{name} belongs to {owners} cases");
            assert!(
                in_suite.contains(&format!("stability/{name}")),
                "{name} is not in the suite"
            );
            let text = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
            crate::scene::parse_scene(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        for case in cases() {
            for scene in &case.scenes {
                assert!(
                    files.iter().any(|f| f == scene),
                    "{}: no {scene}.json",
                    case.id
                );
            }
            for name in &case.refused {
                refusal(name).unwrap();
            }
        }
        // Negative control: a scene that parses is not a refusal.
        assert!(refusal("shininess-1").is_err());
    }

    #[test]
    fn every_quoted_test_and_bound_exists() {
        let tests = std::fs::read_to_string(source_root().join("tests/stability.rs")).unwrap();
        for case in cases() {
            for a in &case.assertions {
                assert!(tests.contains(&format!("fn {}(", a.test)), "{}", a.test);
                for b in &a.bounds {
                    let (value, measured) =
                        quote_const(&tests, b.as_str()).unwrap_or_else(|| panic!("no const {b}"));
                    assert!(!value.is_empty() && measured.contains("measured"), "{b}");
                }
            }
        }
        // Negative control: a constant that is not there is not quoted.
        assert!(quote_const(&tests, "NO_SUCH_BOUND").is_none());
        assert_eq!(
            quote_const("const A: f64 = 0.5; // measured 0.4", "A"),
            Some(("0.5".into(), "measured 0.4".into()))
        );
    }
}
