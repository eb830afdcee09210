//! The stability document's unit tests: a synthetic run's document holds every case, picture
//! and number (negative controls: tampered rows, a missing case, a missing image); the scenes
//! and the case table agree; every quoted test and bound exists; the checked-in document is
//! current (negative control: a doctored copy is reported stale).

use super::pictures::truth_images;
use super::*;
use crate::lab::results::LabResults;
use crate::scene::Shading;
use image::RgbaImage;

/// The checkout the tests run in (cargo's package root).
fn checkout() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn sources() -> Sources {
    Sources::in_checkout(checkout()).unwrap()
}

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
        machine: "test machine".into(),
        adapter: "test adapter".into(),
        ..crate::lab::results::sample_results(rows)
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
    write_doc(&results, &out, &sources(), &doc, &images).unwrap();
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
    let err = write_doc(&missing, &out, &sources(), &doc, &images).unwrap_err();
    assert!(err.to_string().contains("double-sided"), "{err}");
    // A missing run image is an error naming it.
    std::fs::remove_file(out.join(&results.rows[0].image)).unwrap();
    let err = write_doc(&results, &out, &sources(), &doc, &images).unwrap_err();
    assert!(
        format!("{err:#}").contains(&results.rows[0].image),
        "{err:#}"
    );
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&docs);
}

#[test]
fn every_stability_scene_belongs_to_one_case_and_the_suite() {
    let dir = checkout().join("lab/stability");
    let suite = std::fs::read_to_string(checkout().join("lab/suites/stability.json")).unwrap();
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
            refusal(&sources().lab, name).unwrap();
        }
    }
    // Negative control: a scene that parses is not a refusal.
    assert!(refusal(&sources().lab, "shininess-1").is_err());
}

#[test]
fn every_quoted_test_and_bound_exists() {
    let tests = sources().tests;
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

#[test]
fn the_checked_in_document_is_current() {
    let sources = sources();
    let path = checkout().join("docs/stability.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    assert_eq!(stale_sections(&doc, &sources), Vec::<String>::new());
    // Negative controls: a doctored copy of the document (a quoted bound's value changed) is
    // reported stale, and so is the document when a bound of the tests changes under it.
    let case = cases()
        .iter()
        .find(|c| c.assertions.iter().any(|a| !a.bounds.is_empty()));
    let case = case.expect("a case quotes a bound");
    let bound = case
        .assertions
        .iter()
        .flat_map(|a| &a.bounds)
        .next()
        .unwrap();
    let (value, _) = quote_const(&sources.tests, bound).unwrap();
    let quoted = format!("`{bound} = {value}`");
    assert!(doc.contains(&quoted), "{quoted}");
    let doctored = doc.replacen(&quoted, &format!("`{bound} = {value}1`"), 1);
    let stale = stale_sections(&doctored, &sources);
    assert!(
        stale.len() == 1 && stale[0].ends_with(": tests and bounds: stale"),
        "{stale:?}"
    );
    let moved = Sources {
        tests: sources.tests.replacen(
            &format!("const {bound}:"),
            &format!("const {bound}: f64 = 0.0; // moved\nconst {bound}_OLD:"),
            1,
        ),
        lab: sources.lab.clone(),
    };
    assert!(!stale_sections(&doc, &moved).is_empty());
    // A paragraph of prose edited by hand in the document is stale too.
    let edited = doc.replacen(case.why.as_str(), "edited by hand", 1);
    assert!(stale_sections(&edited, &sources)
        .iter()
        .any(|s| s.contains("why and what instead")));
}
