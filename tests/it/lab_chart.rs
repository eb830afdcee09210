//! The lab's charts and report on a real run: `shadelab lab --suite quick --only sphere-point`
//! spawned as a user runs it, then every chart checked from its files (the PNG decodes at its
//! sidecar's size, a marker per row of its scene, each marker's pixel its method's colour) and
//! the report's every link a file in the output folder. Negative controls: a sidecar with one
//! marker dropped no longer covers the rows, and a deleted frame breaks the report's links.

use crate::lab_support::chart_pixels;

use chart_pixels::check_chart_file;
use shadelab::lab::chart::{scene_chart_name, scenes_of};
use shadelab::lab::report::check_links;
use shadelab::lab::results::LabResults;
use std::path::PathBuf;

#[test]
fn a_real_runs_charts_hold_a_marker_per_row_and_its_report_every_file() {
    let out = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/output/lab_chart");
    let _ = std::fs::remove_dir_all(&out);
    std::fs::create_dir_all(&out).unwrap();
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_shadelab"))
        .args([
            "lab",
            "--suite",
            "quick",
            "--only",
            "^sphere-point$",
            "--out",
        ])
        .arg(&out)
        .status()
        .expect("spawn shadelab lab");
    assert!(status.success(), "{status}");
    let results: LabResults =
        serde_json::from_slice(&std::fs::read(out.join("results.json")).unwrap()).unwrap();
    assert!(!results.rows.is_empty());

    let charts = out.join("charts");
    let overall = check_chart_file(&charts.join("overall.png")).unwrap();
    assert_eq!(
        overall,
        (0..results.rows.len()).collect::<Vec<_>>(),
        "every row, in order"
    );
    for (scene, indices) in scenes_of(&results.rows) {
        let png = charts.join(format!("{}.png", scene_chart_name(scene)));
        assert_eq!(check_chart_file(&png).unwrap(), indices, "{scene}");
    }

    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let links = check_links(&out, &html).unwrap();
    // Each row's frame and diff (link and thumbnail), the charts, the ground truths.
    assert!(links >= 4 * results.rows.len() + 2, "{links}");
    for row in &results.rows {
        assert!(
            html.contains(&format!("src=\"{}\"", row.image)),
            "{}",
            row.image
        );
    }

    // Negative controls. A sidecar without its last marker no longer lists every row.
    let json = charts.join("overall.json");
    let mut sidecar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    sidecar["markers"].as_array_mut().unwrap().pop();
    std::fs::write(&json, serde_json::to_vec(&sidecar).unwrap()).unwrap();
    // (When the dropped marker was drawn over another one, as two runs' timings can put
    // them, that one's pixel check fails instead: refused either way.)
    let dropped = check_chart_file(&charts.join("overall.png"));
    assert!(
        !matches!(&dropped, Ok(rows) if rows.len() == results.rows.len()),
        "{dropped:?}"
    );
    // A marker moved to where nothing was drawn fails on its pixel.
    sidecar["markers"][0]["x"] = serde_json::json!(2.0);
    sidecar["markers"][0]["y"] = serde_json::json!(2.0);
    std::fs::write(&json, serde_json::to_vec(&sidecar).unwrap()).unwrap();
    assert!(check_chart_file(&charts.join("overall.png")).is_err());
    // A frame the report shows, deleted, is caught by the same link check.
    std::fs::remove_file(out.join(&results.rows[0].image)).unwrap();
    assert!(check_links(&out, &html).is_err());
}
