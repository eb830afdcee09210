//! `shadelab lab` end to end, the binary spawned as a user runs it: the quick suite keeps every
//! bound it states (exit 0), writes every output and each is valid (the PNGs decode, the CSV has
//! every configuration, the JSON parses and matches it, the charts hold as many markers as they
//! have rows, checked from their data, the report names only files that exist), a bound that
//! cannot hold exits 1 naming it, bad arguments and bad suites exit 2 naming what is wrong, and
//! Ctrl-C keeps a consistent partial result.

use crate::lab_support::chart_pixels;

use shadelab::lab::chart::method_colour;
use shadelab::lab::results::{LabResults, CSV_COLUMNS};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shadelab"))
}

fn out_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/output/lab")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn lab(args: &[&str], out: &Path) -> Output {
    bin()
        .arg("lab")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .expect("spawn shadelab lab")
}

/// The configurations the quick suite asks for, counted from the suite file itself (not from
/// the run), so a runner that silently skipped some would be caught.
fn expected_configurations(suite: &Path) -> usize {
    let suite: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(suite).unwrap()).unwrap();
    let len = |s: &serde_json::Value, key: &str, default: usize| {
        s.get(key)
            .and_then(|v| v.as_array())
            .map_or(default, |a| a.len().max(1))
    };
    suite["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            len(s, "methods", 3)
                * len(s, "tessellations", 1)
                * len(s, "specular", 1)
                * len(s, "msaa", 1)
                * len(s, "variants", 1)
        })
        .sum()
}

/// Checks one output folder; returns the run's results.
fn check_outputs(out: &Path) -> LabResults {
    let json = std::fs::read_to_string(out.join("results.json")).expect("results.json");
    let results: LabResults = serde_json::from_str(&json).expect("results.json parses");
    let mut csv = csv::Reader::from_path(out.join("results.csv")).expect("results.csv");
    let header: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header, CSV_COLUMNS, "the contract's columns, in order");
    let records: Vec<csv::StringRecord> = csv.records().map(|r| r.unwrap()).collect();
    assert_eq!(
        records.len(),
        results.rows.len(),
        "the CSV and the JSON hold the same rows"
    );
    for (record, row) in records.iter().zip(&results.rows) {
        assert_eq!(&record[0], row.scene);
        let flip: f64 = record[11].parse().unwrap();
        assert!((flip - row.flip_mean).abs() < 1e-6, "{record:?}");
        for path in [&row.image, &row.diff] {
            let image = image::open(out.join(path))
                .unwrap_or_else(|e| panic!("{path} does not decode: {e}"));
            assert!(image.width() > 0 && image.height() > 0);
        }
        assert!(row.flip_mean.is_finite() && row.frame_ms > 0.0, "{row:?}");
    }
    check_charts(out, &results);
    let html = std::fs::read_to_string(out.join("report.html")).expect("report.html");
    let links = shadelab::lab::report::check_links(out, &html)
        .unwrap_or_else(|problems| panic!("report.html: {problems:?}"));
    assert!(links >= 2 * results.rows.len(), "{links} links");
    results
}

/// Every chart's sidecar lists as many markers as the rows it draws (overall: every row; a
/// scene's chart: that scene's), each naming its row's method, and the PNG shows a marker of
/// that method's colour at each listed centre (or, where markers overlap, not the background).
fn check_charts(out: &Path, results: &LabResults) {
    use chart_pixels::close;
    use shadelab::lab::chart::scene_chart_name;
    let mut charts = vec![("overall".to_string(), results.rows.len())];
    let mut scenes: Vec<&str> = results.rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    for scene in scenes {
        let count = results.rows.iter().filter(|r| r.scene == scene).count();
        charts.push((scene_chart_name(scene), count));
    }
    for (name, count) in charts {
        let sidecar: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("charts/{name}.json"))).unwrap(),
        )
        .unwrap_or_else(|e| panic!("charts/{name}.json: {e}"));
        let png = image::open(out.join(format!("charts/{name}.png")))
            .unwrap_or_else(|e| panic!("charts/{name}.png: {e}"))
            .to_rgb8();
        assert_eq!(
            (u64::from(png.width()), u64::from(png.height())),
            (
                sidecar["width"].as_u64().unwrap(),
                sidecar["height"].as_u64().unwrap()
            )
        );
        let markers = sidecar["markers"].as_array().unwrap();
        assert_eq!(markers.len(), count, "{name}: a marker a row");
        // A scene's chart draws its floor (measured, positive) where its sidecar says, in the
        // floor's colour; the overall chart, of many scenes, has none.
        let floor = results
            .floors
            .iter()
            .find(|f| scene_chart_name(&f.scene) == name);
        if name == "overall" {
            assert!(sidecar.get("floor").is_none());
        } else {
            let floor = floor.unwrap_or_else(|| panic!("{name}: no floor measured"));
            assert!(
                floor.frame_ms.is_finite() && floor.frame_ms > 0.0,
                "{floor:?}"
            );
            assert!((sidecar["floor"]["ms"].as_f64().unwrap() - floor.frame_ms).abs() < 1e-9);
            let x = sidecar["floor"]["x"].as_f64().unwrap() as u32;
            let on = (0..png.height())
                .filter(|&y| close(png.get_pixel(x, y).0, shadelab::lab::chart::FLOOR_COLOUR))
                .count();
            assert!(on > 100, "{name}: {on} floor pixels in column {x}");
        }
        let centres: Vec<(f64, f64)> = markers
            .iter()
            .map(|m| (m["x"].as_f64().unwrap(), m["y"].as_f64().unwrap()))
            .collect();
        for (i, m) in markers.iter().enumerate() {
            let row = &results.rows[m["row"].as_u64().unwrap() as usize];
            assert_eq!(
                m["method"].as_str().unwrap(),
                shadelab::lab::results::method_name(row.method)
            );
            let (x, y) = centres[i];
            let px = png.get_pixel(x as u32, y as u32).0;
            let covered = centres[i + 1..]
                .iter()
                .any(|&(u, v)| (u - x).hypot(v - y) < 14.0);
            if covered {
                // Something is drawn here: a later marker's fill, or (a marker is outlined in
                // the background colour, 1 px) its outline with a fill beside it.
                let drawn = (-1i64..=1)
                    .flat_map(|dx| (-1i64..=1).map(move |dy| (dx, dy)))
                    .any(|(dx, dy)| {
                        let (u, v) = ((x as i64 + dx) as u32, (y as i64 + dy) as u32);
                        png.get_pixel(u, v).0 != shadelab::lab::chart::BACKGROUND
                    });
                assert!(drawn, "{name}: marker {i} is not drawn");
            } else {
                assert!(
                    close(px, method_colour(row.method)),
                    "{name}: marker {i} at ({x}, {y}) is {px:?}"
                );
            }
        }
    }
}

#[test]
fn the_quick_suite_keeps_its_bounds_and_writes_every_output() {
    let out = out_dir("quick");
    let o = lab(&["--suite", "quick"], &out);
    let err = stderr(&o);
    // Every bound holds but, on a machine too noisy for them, the timing ones
    // (tests/lab_support/mod.rs says why).
    assert!(
        o.status.success() || crate::lab_support::only_timing_failed(&o, &out),
        "the quick suite's bounds: {err}"
    );
    assert!(err.contains("holds:"), "each bound is reported: {err}");
    let results = check_outputs(&out);
    assert!(results.complete);
    let suite = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("lab/suites/quick.json");
    assert_eq!(
        results.rows.len(),
        expected_configurations(&suite),
        "every configuration the suite names has its row"
    );
    // At least the twelve scenes of the study, every light type among them, every method.
    let mut scenes: Vec<&str> = results.rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    assert!(scenes.len() >= 12, "{scenes:?}");
    for kind in ["directional", "point", "spot"] {
        assert!(
            results.rows.iter().any(|r| r.lights.contains(kind)),
            "{kind}"
        );
    }
    assert!(!results.bounds.is_empty());
    for b in &results.bounds {
        assert!(
            b.holds || b.name.starts_with(shadelab::lab::results::TIMING_BOUND),
            "{b:?}"
        );
    }
    // The timing bounds were judged.
    assert!(
        results.bounds.iter().any(|b| b.name.starts_with(&format!(
            "{}every scene's A/A control agrees",
            shadelab::lab::results::TIMING_BOUND
        ))),
        "{:?}",
        results.bounds
    );
    assert!(
        !results.features.is_empty(),
        "the feature costs were measured"
    );
    // Each scene has a Pareto front, and it holds the scene's fastest and most accurate row.
    for scene in &scenes {
        let rows: Vec<_> = results.rows.iter().filter(|r| r.scene == *scene).collect();
        let fastest = rows
            .iter()
            .min_by(|a, b| a.frame_ms.total_cmp(&b.frame_ms))
            .unwrap();
        assert!(fastest.pareto, "{scene}: the fastest row is on the front");
    }
    check_timing(&results);
    // auto against the exhaustive cheapest on every held-out scene of the suite.
    let heldout = suite_heldout(&suite);
    assert_eq!(
        results.auto.len(),
        heldout,
        "every held-out scene evaluated"
    );
    for a in &results.auto {
        let c = a
            .cheapest
            .as_ref()
            .unwrap_or_else(|| panic!("{a:?}: no cheapest"));
        assert!(c.flip_mean <= a.budget, "{a:?}");
        assert!(a.flip_mean <= a.budget, "{a:?}");
        assert!(a.searched >= 1 && a.timing.rounds >= 8, "{a:?}");
        let ratio = a.auto_over_cheapest.unwrap();
        assert!((ratio - a.frame_ms / c.frame_ms).abs() < 1e-9, "{a:?}");
    }
    for name in [
        "the cheapest configuration that meets the budget",
        "A/A control agrees",
        "below its scene's floor",
    ] {
        assert!(
            results.bounds.iter().any(|b| b.name.contains(name)),
            "the bound {name:?} was checked: {:?}",
            results.bounds
        );
    }
}

/// The held-out scenes a suite file names.
fn suite_heldout(suite: &Path) -> usize {
    let suite: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(suite).unwrap()).unwrap();
    suite["heldout"].as_array().map_or(0, Vec::len)
}

/// Every row's time has its interval around its median and the rounds it took; every scene
/// was timed with its floor and an A/A copy; the load was recorded; the CSV says the same.
fn check_timing(results: &LabResults) {
    for r in &results.rows {
        assert!(
            r.frame_ms_lo <= r.frame_ms && r.frame_ms <= r.frame_ms_hi && r.frame_ms_lo > 0.0,
            "{r:?}"
        );
        assert!(r.rounds >= results.plan.min_rounds, "{r:?}");
        assert!(r.rounds <= results.plan.max_rounds, "{r:?}");
    }
    let mut scenes: Vec<&str> = results.rows.iter().map(|r| r.scene.as_str()).collect();
    scenes.dedup();
    for scene in &scenes {
        let t = results
            .timings
            .iter()
            .find(|t| t.scene == *scene)
            .unwrap_or_else(|| panic!("{scene}: no timing"));
        let rows = results.rows.iter().filter(|r| r.scene == *scene).count();
        assert_eq!(
            t.arms,
            rows + 2,
            "{scene}: its rows, the floor and the A/A copy"
        );
        assert!(
            t.aa.a.rounds == t.aa.b.rounds && t.aa.a.rounds >= 8,
            "{t:?}"
        );
        // The A/A verdict is the data's: agreement is overlapping intervals.
        let overlap = t.aa.a.lo <= t.aa.b.hi && t.aa.b.lo <= t.aa.a.hi;
        assert_eq!(t.aa.agree, overlap, "{scene}: {:?}", t.aa);
        let floor = results.floors.iter().find(|f| f.scene == *scene).unwrap();
        assert!(floor.timing.lo <= floor.frame_ms && floor.frame_ms <= floor.timing.hi);
    }
    let aa = results.aa_control.as_ref().expect("the run's A/A control");
    assert!(aa.ratio > 0.0 && aa.a.median > 0.0, "{aa:?}");
    assert!(results.load.cpus >= 1 && results.load.before[0] >= 0.0);
}

#[test]
fn a_bound_that_cannot_hold_fails_by_name() {
    let out = out_dir("tight-bound");
    let suite = out.join("tight.json");
    std::fs::write(
        &suite,
        r#"{"runs": 6, "size": [64, 64],
            "scenes": [{"scene": "scenes/sphere-point", "methods": ["flat"], "tessellations": [[8, 4]]}],
            "bounds": [{"kind": "within", "scenes": ["sphere-point"], "method": "flat",
                        "metric": "flip_mean", "max": 1e-9, "note": "negative control"}]}"#,
    )
    .unwrap();
    let o = lab(&["--suite", suite.to_str().unwrap()], &out);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("FAILS: flat on sphere-point: flip_mean"),
        "the failing bound is named: {err}"
    );
    // The outputs are still written, and say the bound failed.
    let results = check_outputs(&out);
    assert!(!results.bounds[0].holds);
    // Not a run the tests accept as too noisy: the failing bound is not a timing one.
    assert!(!crate::lab_support::only_timing_failed(&o, &out));
}

#[test]
fn bad_arguments_and_bad_suites_exit_2_naming_the_problem() {
    let out = out_dir("bad");
    let o = lab(&["--only", "("], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--only"), "{}", stderr(&o));
    let o = lab(&["--suite", "no-such-suite"], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no-such-suite.json"), "{}", stderr(&o));
    let o = lab(&["--runs", "0"], &out);
    assert_eq!(o.status.code(), Some(2));
    let typo = out.join("typo.json");
    std::fs::write(
        &typo,
        r#"{"scenes": [{"scene": "scenes/cube", "methdos": ["flat"]}]}"#,
    )
    .unwrap();
    let o = lab(&["--suite", typo.to_str().unwrap()], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("methdos"), "{}", stderr(&o));
    let big = out.join("too-fine.json");
    std::fs::write(
        &big,
        r#"{"scenes": [{"scene": "scenes/sphere-point", "tessellations": [[4096, 2048]]}]}"#,
    )
    .unwrap();
    let o = lab(&["--suite", big.to_str().unwrap()], &out);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("4096"), "{}", stderr(&o));
}

/// The lab reads only the checkout it is given (`--checkout`, default the current directory):
/// run from elsewhere without one it refuses naming the missing folder and the flag; given
/// the checkout, it reads that checkout's suites (the suite path in the error is under it).
#[test]
fn the_lab_reads_the_checkout_it_is_given_and_no_other() {
    let out = out_dir("checkout");
    let elsewhere = out.join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let run = |args: &[&str]| {
        bin()
            .arg("lab")
            .args(args)
            .arg("--out")
            .arg(&out)
            .current_dir(&elsewhere)
            .output()
            .expect("spawn shadelab lab")
    };
    let o = run(&["--suite", "quick"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("lab/suites/ folder") && e.contains("--checkout"),
        "{e}"
    );
    let checkout = env!("CARGO_MANIFEST_DIR");
    let o = run(&["--checkout", checkout, "--suite", "no-such-suite"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    let wanted = Path::new(checkout).join("lab/suites/no-such-suite.json");
    assert!(e.contains(&wanted.display().to_string()), "{e}");
}

#[test]
fn ctrl_c_keeps_whole_rows() {
    let out = out_dir("interrupted");
    let child = bin()
        .args(["lab", "--suite", "quick", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first rows' images, then interrupt as a terminal's Ctrl-C would.
    let images = out.join("images");
    let start = std::time::Instant::now();
    while std::fs::read_dir(&images).map_or(0, |d| d.count()) < 6 {
        assert!(
            start.elapsed().as_secs() < 120,
            "no rows were written in 2 minutes"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    let results = check_outputs(&out);
    assert!(!results.complete, "an interrupted run says so");
    assert!(!results.rows.is_empty());
    let suite = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("lab/suites/quick.json");
    assert!(results.rows.len() < expected_configurations(&suite));
}
