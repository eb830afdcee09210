//! The error/time chart: mean FLIP against frame time (or work) on log axes, a marker per
//! configuration in its method's shape and colour, the stepped Pareto front, the error budget
//! and the floor as dashed lines, labels placed clear of the markers, and the legend.

use super::draw::{
    check_positive, dashed, draw_marker, legend_name, line, method_colour, paint, stroke,
    tick_label, tick_range, ticks, whisker, Canvas,
};
use super::labels::{self, LabelBox};
use super::text::{axis_name, legend_text, title, x_tick, Align, Fonts};
use super::{
    Axis, Chart, ChartError, ChartSpec, DrawnLabel, Marker, Plot, BUDGET_COLOUR, BUDGET_LABEL_SIZE,
    FLIP_FLOOR, FLOOR_COLOUR, FRONT_COLOUR, GRID_MAJOR, GRID_MINOR, HEIGHT, INK, LABEL_ALL_UP_TO,
    LABEL_SIZE, LEGEND_WIDTH, MARKER_RADIUS, MAX_SCALE, MAX_WIDTH, MIN_WIDTH, MUTED, NARROW,
    NOTE_COLOUR,
};
use crate::scene::Shading;
use tiny_skia::{LineCap, PathBuilder, Rect, Stroke, StrokeDash};

/// Error against time on log axes (1-2-5 ticks): a marker per configuration (its method's shape
/// and colour), the stepped Pareto front through the `pareto` markers sorted by time, the
/// budget as a dashed line, a legend. FLIP below [`FLIP_FLOOR`] is drawn at it (said on the
/// chart); a time that is not positive, or a FLIP that is not finite, is an error.
pub fn error_time_chart(spec: &ChartSpec) -> Result<Chart, ChartError> {
    if spec.markers.is_empty() {
        return Err(ChartError::Empty("an error/time chart without markers"));
    }
    for m in spec.markers {
        check_positive(&m.label, m.row, "the time (ms)", m.x_ms)?;
        if !m.y_flip.is_finite() || m.y_flip < 0.0 {
            return Err(ChartError::BadValue {
                label: m.label.clone(),
                row: m.row,
                what: "the FLIP",
                value: m.y_flip,
            });
        }
    }
    if let Some(b) = spec.budget {
        check_positive("budget", 0, "the budget", b)?;
    }
    if let Some(f) = spec.floor_ms {
        check_positive("floor", 0, "the floor (ms)", f)?;
    }
    let fonts = Fonts::load()?;
    let flip = |m: &Marker| m.y_flip.max(FLIP_FLOOR);
    let (x0, x1) = tick_range(
        spec.markers
            .iter()
            .flat_map(|m| {
                let (lo, hi) = m.interval.unwrap_or((m.x_ms, m.x_ms));
                [m.x_ms, lo, hi]
            })
            .filter(|v| *v > 0.0 && v.is_finite())
            .chain(spec.floor_ms),
    );
    let (y0, y1) = tick_range(
        spec.markers
            .iter()
            .map(flip)
            .chain(spec.budget.map(|b| b.max(FLIP_FLOOR))),
    );
    let width = spec.width.clamp(MIN_WIDTH, MAX_WIDTH);
    let scale = if spec.scale.is_finite() {
        spec.scale.clamp(1.0, MAX_SCALE)
    } else {
        1.0
    };
    let narrow = width < NARROW;
    let label_all = spec.markers.len() <= LABEL_ALL_UP_TO;
    let has_front = spec.markers.iter().any(|m| m.pareto && !m.tie);
    // Beside the plot, or under it (below the x axis's name) on a narrow chart.
    // A narrow chart's plot is less tall too (at most 0.6 of its width), so that the whole
    // chart fits a laptop's window.
    let plot_bottom = if narrow {
        44.0 + (0.6 * width as f32)
            .min(HEIGHT as f32 - 62.0 - 44.0)
            .round()
    } else {
        HEIGHT as f32 - 62.0
    };
    let (entries, notes) =
        legend_heights(has_front, spec.budget.is_some(), spec.floor_ms.is_some());
    // (where the legend starts, where its notes start, the chart's height)
    let (legend_at, notes_at, height) = if narrow {
        let top = plot_bottom + 62.0 + 6.0;
        let notes_x = (width as f32 / 2.0 + 10.0).max(230.0);
        (
            (20.0, top),
            (notes_x, top - 6.0),
            (top + entries.max(notes)) as u32,
        )
    } else {
        let (x, top) = (width as f32 - LEGEND_WIDTH + 18.0, 54.0);
        ((x, top), (x, top + entries), HEIGHT)
    };
    let plot = Plot {
        left: 84.0,
        top: 44.0,
        right: width as f32 - if narrow { 16.0 } else { LEGEND_WIDTH },
        bottom: plot_bottom,
        pad: 12.0,
        x: Axis {
            lo: x0,
            hi: x1,
            log: true,
        },
        y: Axis {
            lo: y0,
            hi: y1,
            log: true,
        },
    };
    let mut canvas = Canvas::new(width, height, scale)?;

    // Grid and ticks at 1, 2 and 5 × each power of ten, snapped to pixel centres.
    let crisp = |v: f32| v.floor() + 0.5;
    for (m, e) in ticks(x0, x1) {
        let v = m as f64 * 10f64.powi(e);
        let px = crisp(plot.x_px(v));
        let colour = if m == 1 { GRID_MAJOR } else { GRID_MINOR };
        x_tick(&mut canvas, &fonts, &plot, px, &tick_label(m, e), colour);
    }
    for (m, e) in ticks(y0, y1) {
        let v = m as f64 * 10f64.powi(e);
        let py = crisp(plot.y_px(v));
        let colour = if m == 1 { GRID_MAJOR } else { GRID_MINOR };
        line(
            &mut canvas,
            (plot.left, py),
            (plot.right, py),
            colour,
            &stroke(1.0),
        );
        fonts.draw(
            &mut canvas,
            &tick_label(m, e),
            plot.left - 6.0,
            py + 4.0,
            12.0,
            Align::Right,
            0.0,
            &paint(INK),
        );
    }
    if let Some(frame) = Rect::from_ltrb(plot.left, plot.top, plot.right, plot.bottom) {
        canvas.stroke(&PathBuilder::from_rect(frame), &paint(MUTED), &stroke(1.0));
    }
    title(&mut canvas, &fonts, spec.title, plot.left);
    let x_name_at = ((plot.left + plot.right) / 2.0, plot.bottom + 40.0);
    axis_name(&mut canvas, &fonts, spec.x_label, x_name_at);
    fonts.draw(
        &mut canvas,
        spec.y_label,
        24.0,
        (plot.top + plot.bottom) / 2.0,
        13.0,
        Align::Centre,
        -90.0,
        &paint(INK),
    );

    // The budget: a dashed line across the plot on one pixel row (2 px wide, centred on it).
    let budget_y = spec
        .budget
        .map(|b| plot.y_px(b.max(FLIP_FLOOR)).floor() + 0.5);
    if let Some(py) = budget_y {
        let dashed = dashed(9.0, 4.0);
        line(
            &mut canvas,
            (plot.left, py),
            (plot.right, py),
            BUDGET_COLOUR,
            &dashed,
        );
    }

    // The floor: a dashed line down the plot on one pixel column.
    let floor_x = spec.floor_ms.map(|f| plot.x_px(f).floor() + 0.5);
    if let Some(px) = floor_x {
        let dashed = dashed(9.0, 4.0);
        line(
            &mut canvas,
            (px, plot.top),
            (px, plot.bottom),
            FLOOR_COLOUR,
            &dashed,
        );
    }

    let centres: Vec<(f32, f32)> = spec
        .markers
        .iter()
        .map(|m| (plot.x_px(m.x_ms), plot.y_px(flip(m))))
        .collect();

    // The Pareto front: a staircase through the front's markers by time. Between two of them
    // the best error reachable is the faster one's.
    // Ties are ringed (dashed) but the staircase runs through the rows nothing ties with.
    let mut front: Vec<usize> = (0..spec.markers.len())
        .filter(|&i| spec.markers[i].pareto && !spec.markers[i].tie)
        .collect();
    front.sort_by(|&a, &b| {
        let (ma, mb) = (&spec.markers[a], &spec.markers[b]);
        ma.x_ms
            .total_cmp(&mb.x_ms)
            .then(mb.y_flip.total_cmp(&ma.y_flip))
    });
    if let Some((&first, rest)) = front.split_first() {
        let mut pb = PathBuilder::new();
        let (x, mut y) = centres[first];
        pb.move_to(x, y);
        for &i in rest {
            let (nx, ny) = centres[i];
            pb.line_to(nx, y);
            pb.line_to(nx, ny);
            y = ny;
        }
        // The front goes on to the right edge: nothing slower does better.
        pb.line_to(plot.right, y);
        if let Some(path) = pb.finish() {
            let s = Stroke {
                width: 1.5,
                line_cap: LineCap::Butt,
                ..Stroke::default()
            };
            canvas.stroke(&path, &paint(FRONT_COLOUR), &s);
        }
    }

    // Each time's 95 % interval: a horizontal bar with end ticks, under the markers.
    for (m, &(_, y)) in spec.markers.iter().zip(&centres) {
        let Some((lo, hi)) = m.interval else {
            continue;
        };
        if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
            continue;
        }
        let span = (plot.x_px(lo), plot.x_px(hi));
        whisker(&mut canvas, span, y, 3.5, method_colour(m.method), 1.2);
    }

    if let Some(note) = spec.note {
        fonts.draw(
            &mut canvas,
            note,
            plot.left + 8.0,
            plot.top + 18.0,
            13.0,
            Align::Left,
            0.0,
            &paint(NOTE_COLOUR),
        );
    }

    // Labels first, markers last. The budget's label at the line's right end (above it, or
    // under it where the plot's top is too close), clear of every marker; then each marker's
    // (the Pareto rows first), clear of the markers, the budget's label and each other.
    let footprint = |m: &Marker, &c: &(f32, f32)| {
        LabelBox::around(c, MARKER_RADIUS * 1.35 + if m.pareto { 4.5 } else { 1.0 })
    };
    let markers_clear: Vec<LabelBox> = spec
        .markers
        .iter()
        .zip(&centres)
        .map(|(m, c)| footprint(m, c))
        .collect();
    let inner = LabelBox {
        left: plot.left + 2.0,
        top: plot.top + 2.0,
        right: plot.right - 2.0,
        bottom: plot.bottom - 2.0,
    };
    let mut keep_clear = markers_clear.clone();
    if let Some(note) = spec.note {
        let e = fonts.extent(note, 13.0);
        keep_clear.push(labels::text_box((plot.left + 8.0, plot.top + 18.0), e));
    }
    let budget_label = match (spec.budget, budget_y) {
        (Some(b), Some(py)) => {
            let text = format!("budget {b}");
            let (w, a, d) = fonts.extent(&text, BUDGET_LABEL_SIZE);
            let x = plot.right - 6.0 - w;
            [py - 4.0 - d, py + 4.0 + a]
                .into_iter()
                .chain([1.0, 2.0, 3.0].map(|k| py - 4.0 - d - k * (a + d + 2.0)))
                .map(|y| (y, labels::text_box((x, y), (w, a, d))))
                .find(|(_, r)| r.inside(&inner) && !markers_clear.iter().any(|m| m.intersects(r)))
                .map(|(y, r)| {
                    fonts.draw(
                        &mut canvas,
                        &text,
                        x,
                        y,
                        BUDGET_LABEL_SIZE,
                        Align::Left,
                        0.0,
                        &paint(BUDGET_COLOUR),
                    );
                    r
                })
        }
        _ => None,
    };
    keep_clear.extend(budget_label);
    let mut wanted: Vec<usize> = (0..spec.markers.len())
        .filter(|&i| label_all || spec.markers[i].pareto)
        .collect();
    wanted.sort_by_key(|&i| !spec.markers[i].pareto);
    let placed = labels::place(
        &wanted
            .iter()
            .map(|&i| (centres[i], fonts.extent(&spec.markers[i].label, LABEL_SIZE)))
            .collect::<Vec<_>>(),
        MARKER_RADIUS * 1.35,
        &keep_clear,
        inner,
    );
    let mut drawn_labels = Vec::new();
    for (&i, p) in wanted.iter().zip(&placed) {
        let Some(p) = p else { continue };
        let text = &spec.markers[i].label;
        fonts.draw(
            &mut canvas,
            text,
            p.x,
            p.y,
            LABEL_SIZE,
            Align::Left,
            0.0,
            &paint(MUTED),
        );
        drawn_labels.push(DrawnLabel {
            marker: i,
            text: text.clone(),
            rect: p.rect.scaled(scale),
        });
    }
    let labels_left_off = wanted.len() - drawn_labels.len();
    for (m, &c) in spec.markers.iter().zip(&centres) {
        if m.pareto {
            if let Some(ring) = PathBuilder::from_circle(c.0, c.1, MARKER_RADIUS + 3.5) {
                let s = if m.tie {
                    Stroke {
                        width: 1.2,
                        dash: StrokeDash::new(vec![2.5, 2.0], 0.0),
                        ..Stroke::default()
                    }
                } else {
                    stroke(1.2)
                };
                canvas.stroke(&ring, &paint(FRONT_COLOUR), &s);
            }
        }
        draw_marker(&mut canvas, m.method, c, MARKER_RADIUS);
    }

    // The legend: a symbol and its lines of text per entry, in the order of `legend_heights`.
    let mut legend = Legend::new(&fonts, legend_at);
    for method in Shading::ALL {
        legend.entry(&mut canvas, &[legend_name(method)], ENTRY, |c, (x, y)| {
            draw_marker(c, method, (x + 6.0, y), MARKER_RADIUS)
        });
    }
    if has_front {
        let lines = [
            "Pareto front (ringed:",
            "nothing faster beyond",
            "the intervals is as",
            "good; dashed: a tie)",
        ];
        legend.entry(&mut canvas, &lines, FRONT_ENTRY, |c, (x, y)| {
            line(c, (x, y), (x + 12.0, y), FRONT_COLOUR, &stroke(1.5))
        });
    }
    if let Some(b) = spec.budget {
        let text = format!("budget: FLIP {b}");
        legend.entry(&mut canvas, &[&text], ENTRY, |c, (x, y)| {
            line(c, (x, y), (x + 12.0, y), BUDGET_COLOUR, &dashed(5.0, 3.0))
        });
    }
    if let Some(f) = spec.floor_ms {
        let first = format!("floor: {f:.1} ms");
        let lines = [
            first.as_str(),
            "(constant fragment",
            "shader, cheapest mesh)",
        ];
        legend.entry(&mut canvas, &lines, FLOOR_ENTRY, |c, (x, y)| {
            let dashed = dashed(5.0, 3.0);
            line(
                c,
                (x + 6.0, y - 6.0),
                (x + 6.0, y + 6.0),
                FLOOR_COLOUR,
                &dashed,
            )
        });
    }
    debug_assert!(
        (legend.height() - entries).abs() < 0.5,
        "legend_heights is the legend drawn"
    );
    let (lx, mut ly) = notes_at;
    ly += 8.0;
    for note in [
        "bars: 95 % interval of",
        "the median time",
        "FLIP below 0.00001 is",
        "drawn at 0.00001",
        match (label_all, has_front, labels_left_off) {
            (true, _, 0) => "labels: segments×rings",
            (true, _, _) => "crowded labels left off",
            (false, true, _) => "labels: Pareto rows only",
            (false, false, _) => "too many markers to label",
        },
    ] {
        fonts.draw(
            &mut canvas,
            note,
            lx,
            ly,
            11.0,
            Align::Left,
            0.0,
            &paint(MUTED),
        );
        ly += 15.0;
    }

    let (png_width, png_height) = canvas.size();
    Ok(Chart {
        png: canvas.encode()?,
        width: png_width,
        height: png_height,
        marker_centres: centres
            .iter()
            .map(|&(x, y)| (x * scale, y * scale))
            .collect(),
        plot: plot.scaled(scale),
        floor_x: floor_x.map(|x| x * scale),
        scale,
        labels: drawn_labels,
        labels_left_off,
        budget_label: budget_label.map(|r| r.scaled(scale)),
    })
}

/// The height of a one-line legend entry (a method, the budget), of the Pareto front's four
/// lines and of the floor's three.
const ENTRY: f32 = 22.0;
const FRONT_ENTRY: f32 = 70.0;
const FLOOR_ENTRY: f32 = 52.0;

/// The heights of the error/time chart's legend (what `error_time_chart` draws): its entries
/// from the first line's centre, and its notes under them (beside them on a narrow chart).
pub(super) fn legend_heights(front: bool, budget: bool, floor: bool) -> (f32, f32) {
    let entries = 3.0 * ENTRY
        + if front { FRONT_ENTRY } else { 0.0 }
        + if budget { ENTRY } else { 0.0 }
        + if floor { FLOOR_ENTRY } else { 0.0 };
    (entries, 8.0 + 5.0 * 15.0)
}

/// The error/time chart's legend column: per entry a symbol, drawn by the caller at the entry's
/// point, and its lines of text 18 px right of it ([`legend_text`]); the next entry `height`
/// px below.
struct Legend<'a> {
    fonts: &'a Fonts,
    x: f32,
    top: f32,
    y: f32,
}

impl<'a> Legend<'a> {
    fn new(fonts: &'a Fonts, (x, top): (f32, f32)) -> Self {
        Legend {
            fonts,
            x,
            top,
            y: top,
        }
    }

    fn entry(
        &mut self,
        canvas: &mut Canvas,
        lines: &[&str],
        height: f32,
        symbol: impl FnOnce(&mut Canvas, (f32, f32)),
    ) {
        symbol(canvas, (self.x, self.y));
        legend_text(canvas, self.fonts, lines, (self.x + 18.0, self.y + 4.0));
        self.y += height;
    }

    /// How far the entries so far reach down from the first one's centre.
    fn height(&self) -> f32 {
        self.y - self.top
    }
}
