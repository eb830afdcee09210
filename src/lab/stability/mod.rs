//! Where methods fail: the stability cases (`lab/stability/*.json`, measured by
//! `lab/suites/stability.json`) and the generator of `docs/stability.md` from a run of them.
//!
//! The case table ([`cases`], `lab/stability-cases.json`) holds what no measurement can say:
//! each case's title, what it tests, why a method fails there and what to pick instead, and which tests in
//! `tests/it/stability.rs` hold it. Everything else in the document comes from the run: the
//! numbers (each row's), the verdicts (computed by [`breaks`]), the pictures (composed from
//! the run's images), the quoted bounds (read from `tests/it/stability.rs` itself) and the
//! refusals (parsed now), all read from the paths the caller gives ([`Sources`]).
//!
//! The files: this one (the case table, the verdicts, the table rows, what is quoted),
//! `pictures.rs` (each case's strip of frames and heatmaps), `doc.rs` (the document, and
//! the check that the checked-in one is current).

mod doc;
mod pictures;

pub use doc::{stale_sections, write_doc};

use crate::lab::results::{method_name, specular_name, Row};
use anyhow::{bail, Context};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A test in `tests/it/stability.rs` that holds part of a case, and the constants it bounds by.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Assertion {
    /// The test function's name.
    pub test: String,
    /// What it asserts, in words.
    pub asserts: String,
    /// The `const` items of `tests/it/stability.rs` it compares against; the document quotes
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
        serde_json::from_str(include_str!("../../../lab/stability-cases.json"))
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
pub(super) fn mesh_label(row: &Row) -> String {
    match (row.segments, row.rings) {
        (Some(s), Some(r)) => format!("{s}×{r}"),
        (Some(s), None) => format!("{s}"),
        _ => "—".into(),
    }
}

/// One configuration, as the verdict names it.
pub(super) fn config_label(row: &Row) -> String {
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

pub(super) fn table_row(row: &Row, budget: f64) -> String {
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
pub(super) fn verdict(rows: &[&Row], budget: f64) -> String {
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
pub(super) fn command_line(command: &str) -> String {
    match command.split_once(' ') {
        Some((program, rest)) if program.ends_with("shadelab") => format!("shadelab {rest}"),
        _ => command.to_string(),
    }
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

/// What the document quotes besides the run, read from the paths it is given: the text of
/// `tests/it/stability.rs` (its tests and bounds) and the `lab/` folder (the refused scenes).
pub struct Sources {
    pub tests: String,
    pub lab: PathBuf,
}

impl Sources {
    /// The sources in the checkout `checkout`: `tests/it/stability.rs` and `lab/`.
    pub fn in_checkout(checkout: &Path) -> anyhow::Result<Self> {
        let path = checkout.join("tests/it/stability.rs");
        let tests = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        Ok(Sources {
            tests,
            lab: super::suite::lab_dir(checkout),
        })
    }
}

/// The errors the format gives for the scene `LAB/stability/NAME.json`, one `path: message` a
/// line; an error when the scene parses after all (the case would be lying).
pub fn refusal(lab: &Path, name: &str) -> anyhow::Result<String> {
    let path = lab.join("stability").join(format!("{name}.json"));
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

#[cfg(test)]
mod tests;
