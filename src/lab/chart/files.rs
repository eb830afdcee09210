//! The lab's chart files: the markers of a run's rows (on the time or the work axis), and
//! `write_charts`, which draws the overall, per-scene and feature charts into `DIR/charts/`
//! with a JSON sidecar beside each PNG that lists its markers in PNG pixels.

use super::features::feature_name;
use super::{error_time_chart, feature_cost_chart, Chart, ChartError, ChartSpec, Marker, WIDTH};
use crate::lab::results::{method_name, specular_name, LabResults, Row, XAxis};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A row's configuration in a few words: `64×32`, `64×32 blinn msaa4 bump` (the specular
/// model when Blinn, MSAA when above 1, the variant when there is one; `mesh` when the project
/// does not tessellate the object).
pub fn row_label(row: &Row) -> String {
    let mut words = vec![match (row.segments, row.rings) {
        (Some(s), Some(r)) => format!("{s}×{r}"),
        (Some(s), None) => format!("{s}"),
        _ => "mesh".to_string(),
    }];
    if row.specular != crate::scene::SpecularModel::Phong {
        words.push(specular_name(row.specular).to_string());
    }
    if row.msaa > 1 {
        words.push(format!("msaa{}", row.msaa));
    }
    if !row.variant.is_empty() {
        words.push(row.variant.clone());
    }
    words.join(" ")
}

/// Moves `markers` (of `rows`) onto the work axis: x is each row's deterministic work
/// (`crate::gpu::work`; 1 where the adapter could not count), no interval, and the front by
/// the exact Pareto rule on work.
pub(super) fn on_work_axis(markers: &mut [Marker], rows: &[Row]) {
    let points: Vec<(crate::timing::Estimate, f64)> = markers
        .iter()
        .map(|m| {
            let w = rows[m.row].work.unwrap_or(1) as f64;
            (crate::timing::Estimate::exact(w.max(1.0)), m.y_flip)
        })
        .collect();
    let front = crate::lab::results::pareto_front(&points);
    for ((m, (t, _)), (on, tie)) in markers.iter_mut().zip(&points).zip(front) {
        m.x_ms = t.median;
        m.interval = None;
        m.pareto = on;
        m.tie = tie;
    }
}

/// The markers of `rows[i]` for each `i` of `indices`: frame time, mean FLIP, the row's
/// Pareto flag, `row` = `i`.
pub fn markers_of(rows: &[Row], indices: &[usize]) -> Vec<Marker> {
    indices
        .iter()
        .filter_map(|&i| rows.get(i).map(|r| (i, r)))
        .map(|(i, r)| Marker {
            method: r.method,
            x_ms: r.frame_ms,
            y_flip: r.flip_mean,
            label: row_label(r),
            pareto: r.pareto,
            tie: r.pareto_tie,
            interval: (r.rounds > 0).then_some((r.frame_ms_lo, r.frame_ms_hi)),
            row: i,
        })
        .collect()
}

/// A chart's sidecar: what the playground needs to make the PNG interactive.
#[derive(Serialize)]
struct Sidecar<'a> {
    width: u32,
    height: u32,
    title: &'a str,
    markers: Vec<SidecarMarker>,
    /// The floor line, when the chart has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    floor: Option<SidecarFloor>,
}

#[derive(Serialize)]
struct SidecarFloor {
    ms: f64,
    /// The line's x in PNG pixels.
    x: f32,
}

#[derive(Serialize)]
struct SidecarMarker {
    /// Index into `results.rows` (for `features.json`: into `results.features`).
    row: usize,
    x: f32,
    y: f32,
    /// `flat` / `gouraud` / `phong` (for `features.json`: `specialised` / `general`).
    method: &'static str,
    label: String,
    pareto: bool,
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ChartError> {
    std::fs::write(path, bytes).map_err(|source| ChartError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Writes `name.png` and `name.json` in `dir`; returns the PNG's path.
fn write_chart(
    dir: &Path,
    name: &str,
    title: &str,
    chart: &Chart,
    markers: Vec<SidecarMarker>,
    floor_ms: Option<f64>,
) -> Result<PathBuf, ChartError> {
    let png = dir.join(format!("{name}.png"));
    write_file(&png, &chart.png)?;
    let sidecar = Sidecar {
        width: chart.width,
        height: chart.height,
        title,
        markers,
        floor: floor_ms
            .zip(chart.floor_x)
            .map(|(ms, x)| SidecarFloor { ms, x }),
    };
    let json = serde_json::to_vec_pretty(&sidecar).map_err(|e| ChartError::Png(e.to_string()))?;
    write_file(&dir.join(format!("{name}.json")), &json)?;
    Ok(png)
}

/// A scene's chart file name: the scene's stem with anything but letters, digits, `-` and `_`
/// replaced, and never `overall` or `features`.
pub fn scene_chart_name(scene: &str) -> String {
    let name: String = scene
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if name == "overall" || name == "features" || name.is_empty() {
        format!("scene-{name}")
    } else {
        name
    }
}

/// The scenes of `rows` in the order they first appear, each with its rows' indices.
pub fn scenes_of(rows: &[Row]) -> Vec<(&str, Vec<usize>)> {
    let mut out: Vec<(&str, Vec<usize>)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        match out.iter_mut().find(|(s, _)| *s == r.scene) {
            Some((_, v)) => v.push(i),
            None => out.push((&r.scene, vec![i])),
        }
    }
    out
}

/// The x axis of `--x work`.
pub const WORK_X_LABEL: &str =
    "work: shader invocations × naga expressions and statements (deterministic)";
pub const X_LABEL: &str =
    "frame time, ms (median, 95 % interval; record, submit, read back; interleaved)";
pub const Y_LABEL: &str = "mean FLIP against the f64 ground truth";

/// Writes DIR/charts/overall.png (every row; no Pareto front, since fronts are per scene),
/// DIR/charts/<scene>.png per scene (its front), DIR/charts/features.png when there are
/// feature costs, and beside each a `.json` sidecar:
/// `{"width","height","title","markers":[{"row","x","y","method","label","pareto"}]}`.
/// Returns the PNGs' paths, overall first, then the scenes, then features.
pub fn write_charts(out_dir: &Path, results: &LabResults) -> Result<Vec<PathBuf>, ChartError> {
    let dir = out_dir.join("charts");
    std::fs::create_dir_all(&dir).map_err(|source| ChartError::Write {
        path: dir.clone(),
        source,
    })?;
    let rows = &results.rows;
    let by_work = results.x_axis == XAxis::Work;
    let x_label = if by_work { WORK_X_LABEL } else { X_LABEL };
    let sidecar = |markers: &[Marker], chart: &Chart| -> Vec<SidecarMarker> {
        markers
            .iter()
            .zip(&chart.marker_centres)
            .map(|(m, &(x, y))| SidecarMarker {
                row: m.row,
                x,
                y,
                method: method_name(m.method),
                label: m.label.clone(),
                pareto: m.pareto,
            })
            .collect()
    };
    // One error/time chart and its sidecar, named `name`, with its scene's floor if any.
    let draw = |name: &str,
                title: &str,
                markers: &[Marker],
                floor_ms: Option<f64>,
                note: Option<&str>|
     -> Result<PathBuf, ChartError> {
        let chart = error_time_chart(&ChartSpec {
            title,
            x_label,
            y_label: Y_LABEL,
            markers,
            budget: Some(results.budget),
            floor_ms,
            note,
            width: WIDTH,
            scale: 1.0,
        })?;
        write_chart(
            &dir,
            name,
            title,
            &chart,
            sidecar(markers, &chart),
            floor_ms,
        )
    };
    let mut written = Vec::new();
    if !rows.is_empty() {
        let all: Vec<usize> = (0..rows.len()).collect();
        // Each row's flag says it is on its own scene's front; on one chart of every scene a
        // line through them all would be a front of nothing.
        let mut markers = markers_of(rows, &all);
        if by_work {
            on_work_axis(&mut markers, rows);
        }
        for m in &mut markers {
            m.pareto = false;
        }
        let title = format!(
            "All scenes of suite {} ({} configurations; Pareto fronts per scene)",
            results.suite,
            rows.len()
        );
        written.push(draw("overall", &title, &markers, None, None)?);
    }
    for (scene, indices) in scenes_of(rows) {
        let mut markers = markers_of(rows, &indices);
        if by_work {
            on_work_axis(&mut markers, rows);
        }
        // A scene whose A/A control failed draws no front: its times cannot rank it.
        let noisy = results
            .timings
            .iter()
            .find(|t| t.scene == scene && !t.ranked)
            .map(|t| {
                format!(
                    "too noisy to rank: the A/A control's copies differ ({:.3}×)",
                    t.aa.ratio
                )
            });
        if noisy.is_some() {
            for m in &mut markers {
                m.pareto = false;
            }
        }
        let title = format!(
            "{scene}: error against time ({} configurations)",
            markers.len()
        );
        let floor = results
            .floors
            .iter()
            .find(|f| f.scene == scene && !by_work)
            .map(|f| f.frame_ms);
        written.push(draw(
            &scene_chart_name(scene),
            &title,
            &markers,
            floor,
            noisy.as_deref(),
        )?);
    }
    if !results.features.is_empty() {
        let chart = feature_cost_chart(&results.features)?;
        let markers = results
            .features
            .iter()
            .enumerate()
            .flat_map(|(i, f)| {
                [("specialised", f.specialised_ms), ("general", f.general_ms)]
                    .map(|(method, ms)| (i, f, method, ms))
            })
            .zip(&chart.marker_centres)
            .map(|((i, f, method, ms), &(x, y))| SidecarMarker {
                row: i,
                x,
                y,
                method,
                label: format!("{}: {ms:.2} ms", feature_name(f)),
                pareto: false,
            })
            .collect();
        written.push(write_chart(
            &dir,
            "features",
            "feature costs",
            &chart,
            markers,
            None,
        )?);
    }
    Ok(written)
}
