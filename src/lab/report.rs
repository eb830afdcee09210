//! DIR/report.html: one self-contained page of a lab run, for opening from disk. Inline CSS,
//! no scripts, nothing fetched: the run's metadata, its bounds, the charts, per scene its
//! table of rows with each frame's and diff heatmap's thumbnail, the feature costs and
//! `"auto"` on the held-out scenes. Every path in it is relative to DIR. See `docs/lab.md`.

use crate::lab::chart::{scene_chart_name, scenes_of};
use crate::lab::results::{method_name, specular_name, LabResults, Row};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `s` safe inside HTML text and attribute values.
/// `12.30 [12.10, 12.60]`: a median and its 95 % interval, ms.
pub fn interval_ms(t: &crate::timing::Estimate) -> String {
    format!("{:.2} [{:.2}, {:.2}]", t.median, t.lo, t.hi)
}

pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em;color:#222;max-width:1400px}\
table{border-collapse:collapse;margin:0.5em 0 1.5em}\
th,td{border:1px solid #ccc;padding:2px 6px;text-align:right;font-size:13px}\
th{background:#f3f3f3}td.l,th.l{text-align:left}\
tr.pareto td{background:#eef7f0}\
.holds{color:#1a7f37;font-weight:bold}.fails{color:#c62828;font-weight:bold}\
img.thumb{width:96px;height:auto;image-rendering:pixelated;vertical-align:middle}\
img.chart{max-width:100%;height:auto}\
figure{display:inline-block;margin:0 1em 1em 0}figcaption{font-size:13px}";

/// A path relative to `out_dir` for `path` (already relative, or under `out_dir`), with `/`
/// separators; `None` when the file does not exist.
fn relative(out_dir: &Path, path: &Path) -> Option<String> {
    let rel = if path.is_absolute() {
        path.strip_prefix(out_dir).ok()?.to_path_buf()
    } else {
        path.to_path_buf()
    };
    if !out_dir.join(&rel).is_file() {
        return None;
    }
    let parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    Some(parts.join("/"))
}

/// A thumbnail linked to the full image, or a dash where the file is missing.
fn thumb(out_dir: &Path, path: &str, alt: &str) -> String {
    match relative(out_dir, Path::new(path)) {
        Some(rel) => {
            let rel = escape(&rel);
            format!(
                "<a href=\"{rel}\"><img class=\"thumb\" src=\"{rel}\" alt=\"{}\"></a>",
                escape(alt)
            )
        }
        None => "—".to_string(),
    }
}

fn opt_u32(v: Option<u32>) -> String {
    v.map_or("—".into(), |v| v.to_string())
}

fn psnr(db: f64) -> String {
    if db.is_infinite() {
        "∞".into()
    } else {
        format!("{db:.1}")
    }
}

/// The ground-truth images of `scene` the runner wrote (`images/<scene>-<key>-truth.png`).
fn truths(out_dir: &Path, scene: &str) -> Vec<String> {
    let prefix = format!("{scene}-");
    let mut found: Vec<String> = std::fs::read_dir(out_dir.join("images"))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .filter(|n| {
            // `<scene>-<key>-truth.png` with a numeric key: `sphere-` must not take
            // `sphere-point-000-truth.png`.
            n.strip_prefix(&prefix)
                .and_then(|rest| rest.strip_suffix("-truth.png"))
                .is_some_and(|key| !key.is_empty() && key.bytes().all(|b| b.is_ascii_digit()))
        })
        .map(|n| format!("images/{n}"))
        .collect();
    found.sort();
    found
}

fn row_cells(out_dir: &Path, r: &Row) -> String {
    format!(
        "<td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}×{}</td><td>{}</td><td class=\"l\">{}</td>\
         <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.5}</td><td>{}</td><td>{}</td><td>{:.2}</td>\
         <td>{:.5}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{}</td>",
        method_name(r.method),
        specular_name(r.specular),
        opt_u32(r.segments),
        opt_u32(r.rings),
        r.msaa,
        escape(&r.variant),
        r.triangles,
        interval_ms(&r.timing()),
        r.work.map_or("—".into(), |w| w.to_string()),
        r.gpu_ms.map_or("—".into(), |g| format!("{g:.2}")),
        r.flip_mean,
        psnr(r.psnr_db),
        r.max_abs,
        r.pct_over_1,
        r.flip_interior,
        r.pct_over_1_interior,
        match (r.pareto, r.pareto_tie) {
            (true, true) => "✓ tie",
            (true, false) => "✓",
            _ => "",
        },
        thumb(out_dir, &r.image, "frame"),
        thumb(out_dir, &r.diff, "diff heatmap"),
    )
}

const ROW_HEADER: &str = "<tr><th class=\"l\">method</th><th class=\"l\">specular</th>\
<th>segments×rings</th><th>msaa</th><th class=\"l\">variant</th><th>triangles</th>\
<th>frame_ms [95 %]</th><th>work</th><th>gpu_ms</th><th>flip_mean</th><th>psnr_db</th><th>max_abs</th>\
<th>pct_over_1</th><th>flip_interior</th><th>pct_over_1_interior</th><th>Pareto</th>\
<th>frame</th><th>diff</th></tr>";

fn chart_figure(out_dir: &Path, charts: &[PathBuf], stem: &str, alt: &str) -> String {
    charts
        .iter()
        .find(|p| p.file_stem().is_some_and(|s| s == stem))
        .and_then(|p| relative(out_dir, p))
        .map_or(String::new(), |rel| {
            format!(
                "<p><img class=\"chart\" src=\"{}\" alt=\"{}\"></p>\n",
                escape(&rel),
                escape(alt)
            )
        })
}

/// Writes DIR/report.html from the run's results and the charts [`write_charts`] wrote
/// (absolute or relative to `out_dir`); returns its path.
///
/// [`write_charts`]: crate::lab::chart::write_charts
pub fn write_report(
    out_dir: &Path,
    results: &LabResults,
    charts: &[PathBuf],
) -> std::io::Result<PathBuf> {
    let path = out_dir.join("report.html");
    std::fs::write(&path, render(out_dir, results, charts))?;
    Ok(path)
}

/// The report's HTML.
pub fn render(out_dir: &Path, results: &LabResults, charts: &[PathBuf]) -> String {
    let e = escape;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>shadelab lab: {suite}</title><style>{STYLE}</style></head><body>\n\
         <h1>shadelab lab: suite {suite}</h1>\n<table>\n",
        suite = e(&results.suite)
    );
    let versions: Vec<String> = results
        .versions
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    for (k, v) in [
        ("command", results.command.clone()),
        ("suite", results.suite.clone()),
        ("machine", results.machine.clone()),
        ("adapter", results.adapter.clone()),
        ("versions", versions.join(", ")),
        (
            "timing",
            format!(
                "each scene's configurations, its floor and an A/A copy interleaved in shuffled \
                 rounds after {} warm-up rounds; {} to {} rounds, until every 95 % interval of the \
                 median is within ±{:.0} %",
                results.plan.warmup_rounds,
                results.plan.min_rounds,
                results.plan.max_rounds,
                results.plan.target * 100.0
            ),
        ),
        (
            "A/A control",
            results.aa_control.as_ref().map_or("none".into(), |aa| {
                format!(
                    "{} (the widest apart of {} scenes): {} and {} ms, ratio {:.3}; {}",
                    aa.configuration,
                    results.timings.len(),
                    interval_ms(&aa.a),
                    interval_ms(&aa.b),
                    aa.ratio,
                    if results.timings.iter().all(|t| t.aa.agree) {
                        "every scene's two copies agree".to_string()
                    } else {
                        format!(
                            "too noisy to rank: {}",
                            results
                                .timings
                                .iter()
                                .filter(|t| !t.aa.agree)
                                .map(|t| t.scene.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    }
                )
            }),
        ),
        ("machine load", results.load.summary()),
        ("error budget (mean FLIP)", results.budget.to_string()),
        (
            "run",
            if results.complete {
                "complete".into()
            } else {
                "interrupted: the rows are the configurations that finished".into()
            },
        ),
        ("seconds", format!("{:.1}", results.seconds)),
        ("configurations", results.rows.len().to_string()),
    ] {
        let _ = writeln!(
            h,
            "<tr><th class=\"l\">{k}</th><td class=\"l\">{}</td></tr>",
            e(&v)
        );
    }
    h += "</table>\n";

    if !results.bounds.is_empty() {
        h += "<h2>Bounds</h2>\n<table><tr><th class=\"l\">bound</th><th class=\"l\">verdict</th>\
              <th class=\"l\">measured</th></tr>\n";
        for b in &results.bounds {
            let (class, word) = if b.holds {
                ("holds", "holds")
            } else {
                ("fails", "FAILS")
            };
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td class=\"l {class}\">{word}</td><td class=\"l\">{}</td></tr>",
                e(&b.name),
                e(&b.measured)
            );
        }
        h += "</table>\n";
    }

    h += "<h2>Every scene</h2>\n";
    h += &chart_figure(
        out_dir,
        charts,
        "overall",
        "error against time, every scene",
    );

    if !results.auto.is_empty() {
        h += "<h2>\"auto\" on the held-out scenes, against the cheapest that meets the budget</h2>\n\
              <p>The cheapest: exhaustive search over method × tessellation, each frame measured \
              against the f64 ground truth; auto and the cheapest timed interleaved in one run \
              (median [95 % interval]).</p>\n<table><tr><th class=\"l\">scene</th>\
              <th class=\"l\">auto chose</th><th>predicted FLIP</th><th>achieved FLIP</th>\
              <th>budget</th><th>within</th><th>auto ms</th><th class=\"l\">cheapest</th>\
              <th>its FLIP</th><th>its ms</th><th>auto / cheapest</th></tr>\n";
        for a in &results.auto {
            let within = a.flip_mean <= a.budget;
            let (cheapest, flip, ms) = match &a.cheapest {
                Some(c) => (
                    e(&c.configuration),
                    format!("{:.5}", c.flip_mean),
                    interval_ms(&c.timing),
                ),
                None => ("none meets it".into(), "—".into(), "—".into()),
            };
            let _ =
                writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{:.5}</td><td>{:.5}</td>\
                 <td>{}</td><td class=\"{}\">{}</td><td>{}</td><td class=\"l\">{cheapest}</td>\
                 <td>{flip}</td><td>{ms}</td><td class=\"{}\">{}</td></tr>",
                e(&a.scene),
                a.choices.iter().map(|c| e(c)).collect::<Vec<_>>().join("<br>"),
                a.predicted_flip,
                a.flip_mean,
                a.budget,
                if within { "holds" } else { "fails" },
                if within { "yes" } else { "NO" },
                interval_ms(&a.timing),
                if a.over_regret_bound { "fails" } else { "holds" },
                a.auto_over_cheapest
                    .map_or("—".into(), |r| format!("{r:.2}×")),
            );
        }
        h += "</table>\n";
    }

    if !results.features.is_empty() {
        h += "<h2>What each feature costs</h2>\n<table><tr><th class=\"l\">feature</th>\
              <th>count</th><th>specialised ms</th><th>general ms</th><th>general / specialised</th>\
              <th>specialised work</th><th>general work</th></tr>\n";
        for f in &results.features {
            let work = |w: Option<u64>| w.map_or("—".to_string(), |w| w.to_string());
            let _ = writeln!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.2}×</td>\
                 <td>{}</td><td>{}</td></tr>",
                e(&f.feature),
                f.count,
                interval_ms(&f.specialised),
                interval_ms(&f.general),
                f.general_ms / f.specialised_ms,
                work(f.specialised_work),
                work(f.general_work)
            );
        }
        h += "</table>\n";
        h += &chart_figure(out_dir, charts, "features", "feature costs");
    }

    for (scene, indices) in scenes_of(&results.rows) {
        let _ = writeln!(h, "<h2 id=\"scene-{0}\">{0}</h2>", e(scene));
        h += &chart_figure(out_dir, charts, &scene_chart_name(scene), scene);
        for truth in truths(out_dir, scene) {
            let _ = writeln!(
                h,
                "<figure>{}<figcaption>ground truth ({})</figcaption></figure>",
                thumb(out_dir, &truth, "ground truth"),
                e(&truth)
            );
        }
        h += "<table>";
        h += ROW_HEADER;
        h += "\n";
        for i in indices {
            let r = &results.rows[i];
            let class = if r.pareto { " class=\"pareto\"" } else { "" };
            let _ = writeln!(h, "<tr{class}>{}</tr>", row_cells(out_dir, r));
        }
        h += "</table>\n";
    }
    h += "<p>Pareto rows (shaded, ✓): no other configuration of the same scene is faster beyond \
          both 95 % intervals and at least as accurate (FLIP); a tie (✓ tie) is on the front only \
          because its interval overlaps that of a more accurate row at least as fast. Errors are against the f64 ground truth over the \
          whole frame; the interior columns leave out the pixels within 2 of a silhouette.</p>\n\
          </body></html>\n";
    h
}

/// What is wrong with a report's links: every `src`/`href` must be a relative path naming a
/// file in `out_dir` (no `http://`, `https://`, `//` or other URL anywhere).
pub fn check_links(out_dir: &Path, html: &str) -> Result<usize, Vec<String>> {
    let mut problems = Vec::new();
    for scheme in ["http://", "https://"] {
        if html.contains(scheme) {
            problems.push(format!("the page names an {scheme} URL"));
        }
    }
    let attr = regex::Regex::new(r#"(?:src|href)\s*=\s*"([^"]*)""#).expect("a valid pattern");
    let mut links = 0;
    for cap in attr.captures_iter(html) {
        links += 1;
        let link = cap[1].replace("&amp;", "&");
        if link.contains(':') || link.starts_with('/') || link.starts_with('#') {
            if !link.starts_with('#') {
                problems.push(format!("{link}: not a relative path"));
            }
            continue;
        }
        if !out_dir.join(&link).is_file() {
            problems.push(format!("{link}: no such file in {}", out_dir.display()));
        }
    }
    if problems.is_empty() {
        Ok(links)
    } else {
        Err(problems)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab::chart::write_charts;
    use crate::lab::results::{AutoEvaluation, BoundResult, FeatureCost};

    fn fixture(dir: &Path) -> LabResults {
        let mut rows = crate::lab::chart::tests::rows();
        rows[0].scene = "sphere <&> \"quoted\"".into();
        rows.truncate(8);
        crate::lab::results::mark_pareto(&mut rows);
        std::fs::create_dir_all(dir.join("images")).unwrap();
        let png = |rel: &str, shade: u8| {
            image::RgbImage::from_pixel(8, 8, image::Rgb([shade, 0, 0]))
                .save(dir.join(rel))
                .unwrap();
        };
        for (i, r) in rows.iter_mut().enumerate() {
            r.image = format!("images/row{i}.png");
            r.diff = format!("images/row{i}-diff.png");
            png(&r.image, 10 * i as u8);
            png(&r.diff, 200);
        }
        png("images/sphere-001-truth.png", 128);
        // Another scene's truth whose name starts with this scene's: not this scene's.
        png("images/sphere-point-000-truth.png", 128);
        LabResults {
            command: "shadelab lab --suite quick".into(),
            suite: "quick".into(),
            complete: false,
            machine: "host, 2 CPUs".into(),
            adapter: "llvmpipe (LLVM 17)".into(),
            versions: [("wgpu".to_string(), "30".to_string())]
                .into_iter()
                .collect(),
            runs: 3,
            budget: 0.005,
            seconds: 12.5,
            rows,
            features: vec![FeatureCost {
                feature: "spot lights".into(),
                count: 16,
                specialised_ms: 4.0,
                general_ms: 6.0,
                specialised: crate::timing::Estimate::exact(4.0),
                general: crate::timing::Estimate::exact(6.0),
                specialised_work: Some(1000),
                general_work: Some(1500),
            }],
            bounds: vec![
                BoundResult {
                    name: "phong from 64 segments on sphere: flip_mean ≤ 0.005".into(),
                    holds: true,
                    measured: "worst 0.0021 at 64×32".into(),
                },
                BoundResult {
                    name: "gouraud falls".into(),
                    holds: false,
                    measured: "rose 9 % at 32×16".into(),
                },
            ],
            auto: vec![AutoEvaluation {
                scene: "two-spheres".into(),
                budget: 0.005,
                choices: vec!["objects[0]: gouraud 64×32".into()],
                predicted_flip: 0.003,
                flip_mean: 0.004,
                frame_ms: 2.0,
                timing: crate::timing::Estimate::exact(2.0),
                cheapest: Some(crate::lab::results::Cheapest {
                    configuration: "phong 24x12".into(),
                    flip_mean: 0.0045,
                    frame_ms: 1.8,
                    timing: crate::timing::Estimate::exact(1.8),
                }),
                auto_over_cheapest: Some(2.0 / 1.8),
                over_regret_bound: false,
                searched: 20,
                checked: 9,
            }],
            ..crate::lab::results::sample_results(Vec::new())
        }
    }

    #[test]
    fn the_report_is_self_contained_and_every_link_resolves() {
        let dir = std::env::temp_dir().join(format!("shadelab-report-{}", std::process::id()));
        let sample = std::env::var("SHADELAB_CHART_SAMPLE").ok();
        let _ = std::fs::remove_dir_all(&dir);
        let results = fixture(&dir);
        let charts = write_charts(&dir, &results).unwrap();
        let path = write_report(&dir, &results, &charts).unwrap();
        let html = std::fs::read_to_string(&path).unwrap();

        // Every link names a file in DIR: 8 rows × (frame + diff) × (href + src), the truth's
        // href + src, and the overall, two scene and feature charts.
        let links = check_links(&dir, &html).unwrap();
        assert_eq!(links, 8 * 2 * 2 + 2 + 4);
        assert!(!html.contains("http://") && !html.contains("https://"));
        assert!(!html.contains("<script"));
        // Every row is in its scene's table, escaped.
        assert_eq!(
            html.matches("class=\"thumb\" src=\"images/row").count(),
            2 * results.rows.len()
        );
        let pareto = results.rows.iter().filter(|r| r.pareto).count();
        assert!(pareto > 0);
        assert_eq!(html.matches("<tr class=\"pareto\">").count(), pareto);
        for r in &results.rows {
            assert!(
                html.contains(&format!("src=\"{}\"", r.image)),
                "{}",
                r.image
            );
            assert!(html.contains(&format!("src=\"{}\"", r.diff)), "{}", r.diff);
        }
        assert!(html.contains("sphere &lt;&amp;&gt; &quot;quoted&quot;"));
        assert!(!html.contains("sphere <&>"));
        assert!(html.contains("FAILS") && html.contains("holds"));
        assert!(html.contains("interrupted"));
        // auto against the exhaustive cheapest: 2.0 ms over 1.8 ms.
        assert!(
            html.contains("1.11×") && html.contains("phong 24x12"),
            "auto / cheapest"
        );
        assert!(html.contains("images/sphere-001-truth.png"));
        assert!(!html.contains("sphere-point-000-truth.png"));

        if let Some(sample) = &sample {
            std::fs::write(format!("{sample}/report.html"), &html).unwrap();
        }
        // Negative controls: a missing image and a fetched URL are both caught.
        std::fs::remove_file(dir.join(&results.rows[3].diff)).unwrap();
        let problems = check_links(&dir, &html).unwrap_err();
        assert_eq!(problems.len(), 2, "{problems:?}"); // its href and its src
        assert!(problems[0].contains(&results.rows[3].diff));
        let fetched = html.replace("</body>", "<img src=\"https://cdn.example/x.png\"></body>");
        assert!(check_links(&dir, &fetched)
            .unwrap_err()
            .iter()
            .any(|p| p.contains("https://")));
        // And a report written now leaves the missing file out instead of linking it.
        let again = render(&dir, &results, &charts);
        assert_eq!(check_links(&dir, &again), Ok(links - 2));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
