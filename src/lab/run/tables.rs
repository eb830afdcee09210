//! A run's tables: `results.csv` (one line a row, in [`CSV_COLUMNS`] order) and `results.json`.

use crate::lab::results::{method_name, specular_name, LabResults, Row, CSV_COLUMNS};
use anyhow::Context;
use std::path::Path;

/// The CSV fields of a row, in [`CSV_COLUMNS`] order: empty for a missing value, `inf` for an
/// exact match's PSNR.
pub(super) fn csv_fields(r: &Row) -> Vec<String> {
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
        format!("{:.3}", r.frame_ms_lo),
        format!("{:.3}", r.frame_ms_hi),
        r.rounds.to_string(),
        r.pareto_tie.to_string(),
        r.vertex_invocations
            .map_or(String::new(), |v| v.to_string()),
        r.fragment_invocations
            .map_or(String::new(), |v| v.to_string()),
        r.work.map_or(String::new(), |v| v.to_string()),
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
