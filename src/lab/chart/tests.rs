//! The charts' unit tests: markers, fronts, budget and floor lines, labels and legends drawn
//! where the specs say, checked from the pixels (`tests/lab_support/chart_pixels.rs`), with
//! negative controls; sidecars and file names.

use super::*;
use crate::lab::results::{method_name, FeatureCost, LabResults, Row};
use crate::scene::SpecularModel;

#[path = "../../../tests/lab_support/chart_pixels.rs"]
mod chart_pixels;
use super::draw::{tick_label, tick_range, ticks};
use chart_pixels::{check_markers, close};

/// A row of `scene` drawn with `method` on a `segments` × `segments / 2` sphere.
pub(crate) fn row(
    scene: &str,
    method: Shading,
    segments: u32,
    frame_ms: f64,
    flip_mean: f64,
) -> Row {
    Row {
        triangles: u64::from(segments * segments),
        frame_ms,
        frame_ms_lo: frame_ms,
        frame_ms_hi: frame_ms,
        flip_mean,
        max_abs: 10,
        pct_over_1: 1.0,
        mean_abs: 0.5,
        pct_over_2: 0.5,
        flip_interior: flip_mean,
        pct_over_1_interior: 0.5,
        image: format!("images/{scene}-{segments}.png"),
        diff: format!("images/{scene}-{segments}-diff.png"),
        ..crate::lab::results::sample_row(scene, method, Some(segments))
    }
}

/// Three methods × four tessellations of one scene, spread apart so no two markers touch;
/// Phong at 64 reaches FLIP 0 (drawn at the floor). Pareto marked by the lab's own rule.
pub(crate) fn rows() -> Vec<Row> {
    let mut rows = Vec::new();
    for (k, method) in Shading::ALL.into_iter().enumerate() {
        for (j, segments) in [8u32, 16, 32, 64].into_iter().enumerate() {
            let ms = 1.0 * 2.2f64.powi(j as i32) * (1.0 + 0.35 * k as f64);
            let flip = match (method, segments) {
                (Shading::Phong, 64) => 0.0,
                _ => 0.2 / 3f64.powi(j as i32) / (1.0 + 1.5 * k as f64),
            };
            rows.push(row("sphere", method, segments, ms, flip));
        }
    }
    crate::lab::results::mark_pareto(&mut rows);
    rows
}

fn spec<'a>(markers: &'a [Marker], budget: Option<f64>) -> ChartSpec<'a> {
    ChartSpec {
        title: "test chart",
        x_label: X_LABEL,
        y_label: Y_LABEL,
        markers,
        budget,
        floor_ms: None,
        note: None,
        width: WIDTH,
        scale: 1.0,
    }
}

fn decode(chart: &Chart) -> image::RgbImage {
    image::load_from_memory(&chart.png).unwrap().to_rgb8()
}

/// The share of `pixels` of the chart's PNG that are `colour` (a line's run across the plot).
fn colour_share(chart: &Chart, colour: [u8; 3], pixels: impl Iterator<Item = (u32, u32)>) -> f64 {
    let image = decode(chart);
    let (mut hits, mut all) = (0, 0);
    for (x, y) in pixels {
        all += 1;
        hits += usize::from(close(image.get_pixel(x, y).0, colour));
    }
    hits as f64 / all as f64
}

#[test]
fn the_png_decodes_at_the_stated_size() {
    let rows = rows();
    let markers = markers_of(&rows, &(0..rows.len()).collect::<Vec<_>>());
    let chart = error_time_chart(&spec(&markers, Some(0.005))).unwrap();
    let image = decode(&chart);
    assert_eq!((image.width(), image.height()), (chart.width, chart.height));
    assert_eq!((chart.width, chart.height), (WIDTH, HEIGHT));
    // Negative control: a truncated PNG does not decode.
    assert!(image::load_from_memory(&chart.png[..chart.png.len() / 2]).is_err());
}

#[test]
fn the_chart_has_as_many_markers_as_rows_checked_from_its_pixels() {
    let rows = rows();
    let all: Vec<usize> = (0..rows.len()).collect();
    let markers = markers_of(&rows, &all);
    assert_eq!(markers.len(), rows.len());
    assert!(
        markers.iter().any(|m| m.y_flip == 0.0),
        "an exact match is in the fixture"
    );
    let chart = error_time_chart(&spec(&markers, Some(0.005))).unwrap();
    check_markers(&chart, &markers).unwrap();
    // Every marker stands alone in this fixture, so each centre is checked strictly.
    for (i, &c) in chart.marker_centres.iter().enumerate() {
        for &d in &chart.marker_centres[i + 1..] {
            assert!(
                (d.0 - c.0).hypot(d.1 - c.1) >= 2.0 * MARKER_RADIUS + 2.0,
                "{c:?} {d:?}"
            );
        }
    }

    // Negative controls. A chart drawn without one marker, checked against the full list and
    // the full chart's centres: the dropped centre reads background.
    let dropped = 5;
    let fewer: Vec<Marker> = markers
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != dropped)
        .map(|(_, m)| m.clone())
        .collect();
    let without = error_time_chart(&spec(&fewer, Some(0.005))).unwrap();
    assert_eq!(
        without.plot, chart.plot,
        "same axes, so the centres compare"
    );
    let forged = Chart {
        marker_centres: chart.marker_centres.clone(),
        ..without.clone()
    };
    let err = check_markers(&forged, &markers).unwrap_err();
    assert!(err.contains(&format!("marker {dropped} ")), "{err}");
    let c = chart.marker_centres[dropped];
    assert_eq!(
        decode(&without).get_pixel(c.0 as u32, c.1 as u32).0,
        BACKGROUND
    );
    // A marker list with one dropped does not match the chart's centres.
    assert!(check_markers(&chart, &fewer).is_err());
    // A marker said to be another method fails on its colour.
    let mut relabelled = markers.clone();
    relabelled[0].method = Shading::Phong;
    assert_eq!(markers[0].method, Shading::Flat);
    assert!(check_markers(&chart, &relabelled)
        .unwrap_err()
        .contains("marker 0 "));
}

#[test]
fn the_budget_line_runs_across_the_plot_on_its_pixel_row() {
    let rows = rows();
    let markers = markers_of(&rows, &(0..rows.len()).collect::<Vec<_>>());
    let budget = 0.005;
    let share = |chart: &Chart| {
        let y = chart.plot.y_px(budget).floor() as u32;
        let row = (chart.plot.left.ceil() as u32..chart.plot.right.floor() as u32).map(|x| (x, y));
        colour_share(chart, BUDGET_COLOUR, row)
    };
    let with = error_time_chart(&spec(&markers, Some(budget))).unwrap();
    let without = error_time_chart(&spec(&markers, None)).unwrap();
    assert_eq!(
        with.plot, without.plot,
        "the budget lies inside the markers' range"
    );
    // Measured: 0.672 (dashes of 9 on, 4 off: 9/13 = 0.69, less where markers sit on it);
    // without a budget 0.
    let (on, off) = (share(&with), share(&without));
    assert!(on > 0.65, "{on}");
    // Negative control: no budget, no budget colour on that row.
    assert!(off < 0.01, "{off}");
}

#[test]
fn the_floor_line_runs_down_the_plot_on_its_pixel_column() {
    let rows = rows();
    let markers = markers_of(&rows, &(0..rows.len()).collect::<Vec<_>>());
    let fastest = markers.iter().map(|m| m.x_ms).fold(f64::INFINITY, f64::min);
    // Below every marker, as a floor is: the axis grows to hold it.
    let floor = fastest / 3.0;
    let with_floor = |floor_ms| {
        error_time_chart(&ChartSpec {
            floor_ms,
            ..spec(&markers, None)
        })
        .unwrap()
    };
    let share = |chart: &Chart, x: f32| {
        let column = (chart.plot.top.ceil() as u32..chart.plot.bottom.floor() as u32)
            .map(|y| (x.floor() as u32, y));
        colour_share(chart, FLOOR_COLOUR, column)
    };
    let chart = with_floor(Some(floor));
    let x = chart.floor_x.expect("a floor line");
    assert!((x - (chart.plot.x_px(floor).floor() + 0.5)).abs() < 1e-3);
    assert!(chart.plot.x.lo <= floor.log10(), "the axis holds the floor");
    // Measured: 0.696 (dashes of 9 on, 4 off: 9/13 = 0.69).
    let on = share(&chart, x);
    assert!(on > 0.65, "{on}");
    // Negative controls: without a floor, no floor colour in that column and no line; a floor
    // twice as slow sits elsewhere.
    let without = with_floor(None);
    assert!(without.floor_x.is_none());
    assert!(share(&without, x) < 0.01);
    let moved = with_floor(Some(floor * 2.0));
    assert!((moved.floor_x.unwrap() - x).abs() > 10.0);
    assert!(share(&moved, x) < 0.01);
    // A floor that is not a positive time is refused.
    assert!(error_time_chart(&ChartSpec {
        floor_ms: Some(f64::NAN),
        ..spec(&markers, None)
    })
    .is_err());
}

#[test]
fn ten_times_the_time_sits_one_decade_to_the_right() {
    let m = |x_ms, row| Marker {
        method: Shading::Gouraud,
        x_ms,
        y_flip: 0.01,
        label: String::new(),
        pareto: false,
        tie: false,
        interval: None,
        row,
    };
    let markers = [m(0.7, 0), m(7.0, 1), m(20.0, 2)];
    let chart = error_time_chart(&spec(&markers, None)).unwrap();
    let p = chart.plot;
    let decade = (p.right - p.left - 2.0 * p.pad) / (p.x.hi - p.x.lo) as f32;
    let (a, b) = (chart.marker_centres[0], chart.marker_centres[1]);
    assert!(
        (b.0 - a.0 - decade).abs() < 1.0,
        "{} vs {decade}",
        b.0 - a.0
    );
    assert!((b.1 - a.1).abs() < 1e-3);
    // The axis spans whole 1-2-5 ticks around the values: 0.5 to 20 ms.
    assert!((10f64.powf(chart.plot.x.lo) - 0.5).abs() < 1e-9);
    assert!((10f64.powf(chart.plot.x.hi) - 20.0).abs() < 1e-9);
    // Negative control: 2× the time is not a decade.
    let c = chart.marker_centres[2];
    assert!((c.0 - b.0 - decade).abs() > 10.0);
    // And the pixels agree: Gouraud's colour at the tenfold marker.
    check_markers(&chart, &markers).unwrap();
}

#[test]
fn bad_values_are_errors_naming_the_marker() {
    let m = Marker {
        method: Shading::Flat,
        x_ms: 0.0,
        y_flip: 0.1,
        label: "8×4".into(),
        pareto: false,
        tie: false,
        interval: None,
        row: 3,
    };
    let err = error_time_chart(&spec(std::slice::from_ref(&m), None))
        .unwrap_err()
        .to_string();
    assert!(err.contains("8×4") && err.contains("row 3"), "{err}");
    let nan = Marker {
        x_ms: 1.0,
        y_flip: f64::NAN,
        ..m
    };
    assert!(error_time_chart(&spec(&[nan], None)).is_err());
    assert!(matches!(
        error_time_chart(&spec(&[], None)),
        Err(ChartError::Empty(_))
    ));
}

#[test]
fn ticks_are_one_two_five_and_cover_the_values() {
    assert_eq!(tick_label(5, -1), "0.5");
    assert_eq!(tick_label(2, -4), "0.0002");
    assert_eq!(tick_label(1, 0), "1");
    assert_eq!(tick_label(5, 1), "50");
    let (lo, hi) = tick_range([4.1, 16.3].into_iter());
    assert!((10f64.powf(lo) - 2.0).abs() < 1e-9, "{}", 10f64.powf(lo));
    assert!((10f64.powf(hi) - 20.0).abs() < 1e-9, "{}", 10f64.powf(hi));
    assert_eq!(ticks(lo, hi), vec![(2, 0), (5, 0), (1, 1), (2, 1)]);
    // A single value still gets a range.
    let (lo, hi) = tick_range([3.0].into_iter());
    assert!(hi > lo);
}

#[test]
fn the_pareto_front_is_drawn_through_the_front_and_only_there() {
    let rows = rows();
    let markers = markers_of(&rows, &(0..rows.len()).collect::<Vec<_>>());
    let front: Vec<&Marker> = markers.iter().filter(|m| m.pareto).collect();
    assert!(front.len() >= 2, "the fixture has a front");
    let chart = error_time_chart(&spec(&markers, None)).unwrap();
    if let Ok(dir) = std::env::var("SHADELAB_CHART_SAMPLE") {
        std::fs::write(format!("{dir}/sample-chart.png"), &chart.png).unwrap();
    }
    let mut flat = markers.clone();
    for m in &mut flat {
        m.pareto = false;
    }
    let no_front = error_time_chart(&spec(&flat, None)).unwrap();
    // Between two front markers (by time) the line runs level at the faster one's error:
    // take the widest such step and count the dark pixels along it.
    let mut front: Vec<(f32, f32)> = markers
        .iter()
        .zip(&chart.marker_centres)
        .filter(|(m, _)| m.pareto)
        .map(|(_, &c)| c)
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (a, b) = front
        .windows(2)
        .map(|w| (w[0], w[1]))
        .max_by(|p, q| (p.1 .0 - p.0 .0).total_cmp(&(q.1 .0 - q.0 .0)))
        .unwrap();
    let span = (
        (a.0 + 2.0 * MARKER_RADIUS + 4.0) as u32,
        (b.0 - 2.0 * MARKER_RADIUS - 4.0) as u32,
    );
    assert!(span.1 > span.0 + 20, "{span:?}");
    let dark = |chart: &Chart| {
        let image = decode(chart);
        (span.0..span.1)
            .filter(|&x| image.get_pixel(x, a.1 as u32).0.iter().all(|&c| c < 120))
            .count()
    };
    let (with, without) = (dark(&chart), dark(&no_front));
    assert!(
        with as u32 >= (span.1 - span.0) * 9 / 10,
        "{with} of {span:?}"
    );
    // Negative control: no Pareto rows, no front line.
    assert!(without < 3, "{without}");
}

#[test]
fn the_feature_chart_has_a_bar_per_feature_and_count() {
    let feature = |feature: &str, count, s, g| FeatureCost {
        feature: feature.into(),
        count,
        specialised_ms: s,
        general_ms: g,
        specialised: crate::timing::Estimate::exact(s),
        general: crate::timing::Estimate::exact(g),
        specialised_work: None,
        general_work: None,
    };
    let features = vec![
        feature("point lights", 1, 2.0, 3.1),
        feature("point lights", 4, 2.6, 3.4),
        feature("point lights", 16, 5.0, 5.5),
        feature("bump map", 1, 2.2, 3.3),
    ];
    let check = |chart: &Chart, features: &[FeatureCost]| -> Result<(), String> {
        if chart.marker_centres.len() != 2 * features.len() {
            return Err(format!(
                "{} bars for {} features",
                chart.marker_centres.len(),
                features.len()
            ));
        }
        let image = decode(chart);
        for (i, &(x, y)) in chart.marker_centres.iter().enumerate() {
            let want = if i % 2 == 0 {
                SPECIALISED_COLOUR
            } else {
                GENERAL_COLOUR
            };
            let got = image.get_pixel(x as u32, y as u32).0;
            if !close(got, want) {
                return Err(format!("bar {i} at ({x}, {y}) is {got:?}"));
            }
        }
        Ok(())
    };
    let chart = feature_cost_chart(&features).unwrap();
    let image = decode(&chart);
    assert_eq!((image.width(), image.height()), (chart.width, chart.height));
    check(&chart, &features).unwrap();
    // A bar is as long as its time: the general 16-light bar ends at 5.5 ms.
    let (x, y) = chart.marker_centres[5];
    assert!(((x - chart.plot.left) * 2.0 - (chart.plot.x_px(5.5) - chart.plot.left)).abs() < 1.0);
    let _ = y;
    // Negative controls: one feature fewer than the chart's, and a chart without one.
    assert!(check(&chart, &features[1..]).is_err());
    let smaller = feature_cost_chart(&features[..3]).unwrap();
    let forged = Chart {
        marker_centres: chart.marker_centres.clone(),
        ..smaller
    };
    assert!(check(&forged, &features).is_err());
}

#[test]
fn write_charts_writes_every_chart_and_its_sidecar() {
    let sample = std::env::var("SHADELAB_CHART_SAMPLE").ok();
    let dir = match &sample {
        Some(d) => std::path::PathBuf::from(d),
        None => std::env::temp_dir().join(format!("shadelab-charts-{}", std::process::id())),
    };
    let _ = std::fs::remove_dir_all(&dir);
    let mut rows = rows();
    let mut second: Vec<Row> = rows
        .iter()
        .take(6)
        .cloned()
        .map(|mut r| {
            r.scene = "torus".into();
            r
        })
        .collect();
    rows.append(&mut second);
    crate::lab::results::mark_pareto(&mut rows);
    let results = LabResults {
        adapter: "lavapipe".into(),
        features: [
            ("point lights", 1, 2.0, 3.0),
            ("point lights", 16, 6.5, 7.0),
            ("bump map", 1, 2.4, 3.1),
        ]
        .into_iter()
        .map(|(feature, count, specialised_ms, general_ms)| FeatureCost {
            feature: feature.into(),
            count,
            specialised_ms,
            general_ms,
            specialised: crate::timing::Estimate::exact(specialised_ms),
            general: crate::timing::Estimate::exact(general_ms),
            specialised_work: None,
            general_work: None,
        })
        .collect(),
        ..crate::lab::results::sample_results(rows.clone())
    };
    let written = write_charts(&dir, &results).unwrap();
    let names: Vec<String> = written
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["overall.png", "sphere.png", "torus.png", "features.png"]
    );
    let mut seen_rows = 0;
    for png in &written {
        let image = image::open(png).unwrap();
        let sidecar: serde_json::Value =
            serde_json::from_slice(&std::fs::read(png.with_extension("json")).unwrap()).unwrap();
        assert_eq!(sidecar["width"], image.width());
        assert_eq!(sidecar["height"], image.height());
        let markers = sidecar["markers"].as_array().unwrap();
        let stem = png.file_stem().unwrap().to_string_lossy();
        match stem.as_ref() {
            "overall" => assert_eq!(markers.len(), rows.len()),
            "features" => assert_eq!(markers.len(), 2 * results.features.len()),
            scene => {
                for m in markers {
                    let row = &rows[m["row"].as_u64().unwrap() as usize];
                    assert_eq!(row.scene, scene);
                    assert_eq!(m["method"], method_name(row.method));
                    assert_eq!(m["pareto"], row.pareto);
                }
                seen_rows += markers.len();
            }
        }
    }
    // Every row is on exactly one scene chart.
    assert_eq!(seen_rows, rows.len());
    if sample.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn labels_name_the_configuration() {
    let mut r = row("s", Shading::Flat, 64, 1.0, 0.1);
    assert_eq!(row_label(&r), "64×32");
    r.specular = SpecularModel::Blinn;
    r.msaa = 4;
    r.variant = "bump".into();
    assert_eq!(row_label(&r), "64×32 blinn msaa4 bump");
    r.segments = None;
    r.rings = None;
    assert_eq!(row_label(&r), "mesh blinn msaa4 bump");
    assert_eq!(scene_chart_name("overall"), "scene-overall");
    assert_eq!(scene_chart_name("a b/c"), "a_b_c");
}

/// The sweep of the playground's default scene as the browser measured it (FLIP from the
/// browser suite's runs, docs/playground.md; frame times all within 2.0–2.9 ms, as SwiftShader
/// gives them): twelve markers crowded into a corner, gouraud 16 beside gouraud 32.
fn sweep_markers() -> Vec<Marker> {
    let flips = [
        (Shading::Flat, [0.0300, 0.0166, 0.0084, 0.0037]),
        (Shading::Gouraud, [0.0283, 0.0262, 0.0051, 0.00185]),
        (Shading::Phong, [0.0041, 0.0019, 0.0012, 0.00099]),
    ];
    let mut markers = Vec::new();
    for (k, (method, flip)) in flips.into_iter().enumerate() {
        for (j, (segments, f)) in [16, 32, 64, 128].into_iter().zip(flip).enumerate() {
            let ms = 2.0 + 0.05 * j as f64 + 0.3 * k as f64;
            let mut m = Marker::new(
                method,
                ms,
                f,
                format!("{} {segments}", method_name(method)),
                markers.len(),
            );
            m.interval = Some((ms * 0.97, ms * 1.03));
            markers.push(m);
        }
    }
    markers
}

/// Issue 24, item 7: the labels of close markers overlapped ("gouraud 16" over "gouraud 32").
/// Laid out, no two drawn labels share a pixel, none covers a marker or the budget's label,
/// all are inside the plot — at the lab's size and at the playground's (594 CSS px at 2×, and
/// 420 px). Control: the old places (right of each marker, 6 px up) for the same markers and
/// texts do overlap, gouraud 16 and 32 among them.
#[test]
fn labels_are_laid_out_so_that_none_overlaps() {
    let markers = sweep_markers();
    let fonts = text::Fonts::load().unwrap();
    for (width, scale) in [(WIDTH, 1.0), (594, 2.0), (420, 1.0)] {
        let chart = error_time_chart(&ChartSpec {
            width,
            scale,
            ..spec(&markers, Some(0.005))
        })
        .unwrap();
        let at = format!("{width} px at {scale}×");
        let boxes: Vec<LabelBox> = chart.labels.iter().map(|l| l.rect).collect();
        assert_eq!(first_overlap(&boxes), None, "{at}: {:#?}", chart.labels);
        let budget = chart.budget_label.expect("the budget is labelled");
        let plot = chart.plot;
        for l in &chart.labels {
            assert!(!l.rect.intersects(&budget), "{at}: {l:?}");
            assert!(
                l.rect.left >= plot.left
                    && l.rect.right <= plot.right
                    && l.rect.top >= plot.top
                    && l.rect.bottom <= plot.bottom,
                "{at}: {l:?}"
            );
            for &c in &chart.marker_centres {
                let footprint = LabelBox::around(c, MARKER_RADIUS * 1.35 * scale);
                assert!(
                    !l.rect.intersects(&footprint),
                    "{at}: {l:?} covers the marker at {c:?}"
                );
            }
        }
        // For a person to look at.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/output/charts");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join(format!("sweep-{width}-{scale}x.png")), &chart.png).unwrap();
        // Measured: all 12 placed at 860 px and at 594 px 2×, 11 (one left off) at 420 px.
        assert!(
            chart.labels.len() >= 11,
            "{at}: {} labelled, {} left off",
            chart.labels.len(),
            chart.labels_left_off
        );
        assert_eq!(
            chart.labels.len() + chart.labels_left_off,
            markers.len(),
            "{at}"
        );
        check_markers(&chart, &markers).unwrap();

        // Control: the old layout of the same markers and texts overlaps.
        let naive: Vec<LabelBox> = markers
            .iter()
            .zip(&chart.marker_centres)
            .map(|(m, &(x, y))| {
                labels::text_box(
                    labels::naive((x / scale, y / scale)),
                    fonts.extent(&m.label, LABEL_SIZE),
                )
                .scaled(scale)
            })
            .collect();
        let (a, b) = first_overlap(&naive).expect("the old layout overlaps");
        eprintln!(
            "{at}: {} labels placed, {} left off; the old layout overlapped {} / {}",
            chart.labels.len(),
            chart.labels_left_off,
            markers[a].label,
            markers[b].label
        );
        let g16 = markers
            .iter()
            .position(|m| m.label == "gouraud 16")
            .unwrap();
        let g32 = markers
            .iter()
            .position(|m| m.label == "gouraud 32")
            .unwrap();
        assert!(naive[g16].intersects(&naive[g32]), "{at}: the issue's pair");
    }
}

/// The chart drawn at the size it is shown: `width` chart units at `scale` PNG pixels each,
/// its sidecar's centres in PNG pixels (each marker's pixel its colour); a narrow one has its
/// legend under the plot, so the plot keeps its width. Control: the lab's default size.
#[test]
fn the_chart_is_drawn_at_the_width_and_scale_asked() {
    let markers = sweep_markers();
    let at = |width, scale| {
        error_time_chart(&ChartSpec {
            width,
            scale,
            ..spec(&markers, Some(0.005))
        })
        .unwrap()
    };
    let lab = at(WIDTH, 1.0);
    assert_eq!((lab.width, lab.height), (WIDTH, HEIGHT));
    let wide = at(594, 2.0);
    let image = decode(&wide);
    assert_eq!((image.width(), image.height()), (1188, wide.height));
    assert_eq!((wide.width, wide.scale), (1188, 2.0));
    check_markers(&wide, &markers).unwrap();
    // Narrow (below 640): the legend under the plot, the plot nearly the chart's width.
    assert!(wide.height > 2 * HEIGHT, "{}", wide.height);
    assert!(
        wide.plot.right - wide.plot.left > 2.0 * 450.0,
        "{:?}",
        wide.plot
    );
    let narrow = at(420, 1.0);
    assert_eq!(narrow.width, 420);
    check_markers(&narrow, &markers).unwrap();
    // The same chart at 2× has its centres where 1× has them, twice as far.
    let one = at(594, 1.0);
    for (a, b) in one.marker_centres.iter().zip(&wide.marker_centres) {
        assert!(
            (a.0 * 2.0 - b.0).abs() < 0.01 && (a.1 * 2.0 - b.1).abs() < 0.01,
            "{a:?} {b:?}"
        );
    }
    // Out of range asks are held to the range.
    assert_eq!(at(10, 1.0).width, MIN_WIDTH);
    assert_eq!(at(WIDTH, 9.0).scale, MAX_SCALE);
}

/// The budget line has its own label, in the budget's colour, by the line; none without one.
#[test]
fn the_budget_line_is_labelled() {
    let markers = sweep_markers();
    let with = error_time_chart(&spec(&markers, Some(0.005))).unwrap();
    let without = error_time_chart(&spec(&markers, None)).unwrap();
    let label = with.budget_label.expect("a label");
    assert!(without.budget_label.is_none());
    let line = with.plot.y_px(0.005);
    assert!(
        (label.bottom - line).abs() < 8.0 || (label.top - line).abs() < 8.0,
        "{label:?} far from the line at {line}"
    );
    // Purple ink (the budget's colour, antialiased: blue well above green) inside the box.
    let purple = |chart: &Chart| {
        let image = decode(chart);
        let (x0, x1, y0, y1) = (
            label.left as u32,
            label.right as u32,
            label.top as u32,
            label.bottom as u32,
        );
        (y0..y1)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let [_, g, b] = image.get_pixel(x, y).0;
                b as i32 - g as i32 > 40
            })
            .count()
    };
    let (on, off) = (purple(&with), purple(&without));
    eprintln!("budget label {label:?}: {on} purple pixels, {off} without a budget");
    // Measured: 114 purple pixels in the label's box, none there without a budget.
    assert!(on > 60, "{on}");
    assert_eq!(off, 0, "control");
}
