//! The lab's charts, drawn with tiny-skia and written as PNG: error (mean FLIP against the f64
//! ground truth) against frame time on log axes, one marker shape and colour per method, the
//! Pareto front and the error budget; and what each feature costs in the specialised pipeline
//! and in the general shader. Beside each PNG a JSON sidecar lists its markers in PNG pixels
//! so the playground can make it interactive. See `docs/lab.md`, "Charts and report".

mod labels;
mod text;

pub use labels::{first_overlap, LabelBox};

use crate::lab::results::{method_name, specular_name, FeatureCost, LabResults, Row, XAxis};
use crate::scene::Shading;
use serde::Serialize;
use std::path::{Path, PathBuf};
use text::{Align, Fonts};
use tiny_skia::{
    Color, FillRule, LineCap, Paint, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform,
};

/// One configuration on an error/time chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Marker {
    pub method: Shading,
    pub x_ms: f64,
    pub y_flip: f64,
    pub label: String,
    /// On its scene's Pareto front: the chart's stepped front line goes through it.
    pub pareto: bool,
    /// On the front by a tie (its interval overlaps a more accurate one's): its ring dashed.
    pub tie: bool,
    /// The 95 % interval of `x_ms`, drawn as a horizontal error bar.
    pub interval: Option<(f64, f64)>,
    /// Index into the rows it came from.
    pub row: usize,
}

impl Marker {
    /// A marker with no interval, not on a front.
    pub fn new(method: Shading, x_ms: f64, y_flip: f64, label: String, row: usize) -> Self {
        Self {
            method,
            x_ms,
            y_flip,
            label,
            pareto: false,
            tie: false,
            interval: None,
            row,
        }
    }
}

pub struct ChartSpec<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub markers: &'a [Marker],
    /// The error budget (mean FLIP), drawn as a dashed horizontal line.
    pub budget: Option<f64>,
    /// The floor (ms): the scene drawn with a constant fragment shader, a dashed vertical
    /// line — what no configuration's frame of that geometry can go below.
    pub floor_ms: Option<f64>,
    /// A warning written across the top of the plot (`too noisy to rank: …`).
    pub note: Option<&'a str>,
    /// The chart's width in chart units, the CSS pixels it is shown at ([`WIDTH`] for the
    /// lab's files; [`MIN_WIDTH`] to [`MAX_WIDTH`]). Below [`NARROW`] the legend goes under
    /// the plot instead of beside it.
    pub width: u32,
    /// PNG pixels per chart unit: the device pixel ratio of the screen it is shown on (1 for
    /// the lab's files), so that it is shown at its own pixels.
    pub scale: f32,
}

/// One marker's label as drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawnLabel {
    /// Index into `spec.markers`.
    pub marker: usize,
    pub text: String,
    /// The box its text fills, in PNG pixels.
    pub rect: LabelBox,
}

/// A drawn chart.
#[derive(Clone, Debug)]
pub struct Chart {
    pub png: Vec<u8>,
    pub width: u32,
    pub height: u32,
    /// Marker centres in PNG pixels, same order as `spec.markers` (for the feature chart: each
    /// bar's centre, specialised then general, feature by feature).
    pub marker_centres: Vec<(f32, f32)>,
    /// Where the plot is and how values map into it.
    pub plot: Plot,
    /// The floor line's x in PNG pixels, when there is one.
    pub floor_x: Option<f32>,
    /// PNG pixels per chart unit (`spec.scale`).
    pub scale: f32,
    /// The markers' labels as laid out (none overlapping another or a marker), PNG pixels.
    pub labels: Vec<DrawnLabel>,
    /// How many markers that would be labelled had no clear place for it (left off).
    pub labels_left_off: usize,
    /// The budget line's own label, PNG pixels.
    pub budget_label: Option<LabelBox>,
}

/// The plot area in PNG pixels and its two axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plot {
    pub left: f32,
    pub top: f32,
    pub right: f32,
    pub bottom: f32,
    /// The values keep this far (px) from the plot's edges, so an edge marker shows whole.
    pub pad: f32,
    pub x: Axis,
    pub y: Axis,
}

/// An axis from `lo` to `hi`; for a log axis both are log10 of the values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl Axis {
    /// Where `v` falls along the axis, 0 at `lo` and 1 at `hi`.
    fn fraction(&self, v: f64) -> f64 {
        let v = if self.log { v.log10() } else { v };
        (v - self.lo) / (self.hi - self.lo)
    }
}

impl Plot {
    /// The plot with every pixel coordinate times `s` (the axes' mapping follows).
    pub fn scaled(&self, s: f32) -> Self {
        Plot {
            left: self.left * s,
            top: self.top * s,
            right: self.right * s,
            bottom: self.bottom * s,
            pad: self.pad * s,
            ..*self
        }
    }
    pub fn x_px(&self, v: f64) -> f32 {
        self.left
            + self.pad
            + (self.x.fraction(v) as f32) * (self.right - self.left - 2.0 * self.pad)
    }
    pub fn y_px(&self, v: f64) -> f32 {
        self.bottom
            - self.pad
            - (self.y.fraction(v) as f32) * (self.bottom - self.top - 2.0 * self.pad)
    }
    pub fn contains(&self, (x, y): (f32, f32)) -> bool {
        (self.left..=self.right).contains(&x) && (self.top..=self.bottom).contains(&y)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    #[error("chart font: {0}")]
    Font(String),
    #[error("nothing to chart: {0}")]
    Empty(&'static str),
    #[error("marker {label:?} (row {row}): {what} is {value}, not a positive finite number")]
    BadValue {
        label: String,
        row: usize,
        what: &'static str,
        value: f64,
    },
    #[error("a {0}×{1} chart cannot be drawn")]
    Size(u32, u32),
    #[error("encoding the chart's PNG: {0}")]
    Png(String),
    #[error("writing {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// FLIP below this is drawn at it: a log axis has no zero, and an exact match must still show.
pub const FLIP_FLOOR: f64 = 1e-5;

/// The lab's charts' width (chart units).
pub const WIDTH: u32 = 860;
/// Narrowest and widest an error/time chart is drawn (chart units).
pub const MIN_WIDTH: u32 = 320;
pub const MAX_WIDTH: u32 = 2400;
/// The largest `scale` asked for (device pixel ratios beyond are drawn at 4).
pub const MAX_SCALE: f32 = 4.0;
/// Below this width the legend goes under the plot.
pub const NARROW: u32 = 640;
/// The legend's column beside the plot.
const LEGEND_WIDTH: f32 = 230.0;
const HEIGHT: u32 = 520;
/// The size of a marker's label and of the budget's.
const LABEL_SIZE: f32 = 10.0;
const BUDGET_LABEL_SIZE: f32 = 11.0;
const MARKER_RADIUS: f32 = 5.0;
/// Above this many markers only the Pareto rows are labelled (the rest would be a smudge).
const LABEL_ALL_UP_TO: usize = 30;

pub const BACKGROUND: [u8; 3] = [255, 255, 255];
pub const BUDGET_COLOUR: [u8; 3] = [106, 61, 154];
pub const FLOOR_COLOUR: [u8; 3] = [200, 90, 0];
const FRONT_COLOUR: [u8; 3] = [34, 34, 34];
/// A warning across a chart (`too noisy to rank`).
const NOTE_COLOUR: [u8; 3] = [190, 30, 30];
const INK: [u8; 3] = [34, 34, 34];
const MUTED: [u8; 3] = [90, 90, 90];
const GRID_MAJOR: [u8; 3] = [200, 200, 200];
const GRID_MINOR: [u8; 3] = [235, 235, 235];
pub const SPECIALISED_COLOUR: [u8; 3] = [0, 121, 140];
pub const GENERAL_COLOUR: [u8; 3] = [160, 160, 160];

/// Each method's marker colour.
pub fn method_colour(method: Shading) -> [u8; 3] {
    match method {
        Shading::Flat => [209, 73, 91],
        Shading::Gouraud => [237, 174, 73],
        Shading::Phong => [0, 121, 140],
    }
}

/// Each method's name on the legend.
fn legend_name(method: Shading) -> &'static str {
    match method {
        Shading::Flat => "flat (square)",
        Shading::Gouraud => "Gouraud (triangle)",
        Shading::Phong => "Phong per fragment (circle)",
    }
}

fn paint(rgb: [u8; 3]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
    p.anti_alias = true;
    p
}

/// A 2 px line dashed `on` px, gap `off` px (the budget and the floor).
fn dashed(on: f32, off: f32) -> Stroke {
    Stroke {
        width: 2.0,
        dash: StrokeDash::new(vec![on, off], 0.0),
        ..Stroke::default()
    }
}

fn stroke(width: f32) -> Stroke {
    Stroke {
        width,
        ..Stroke::default()
    }
}

/// A straight segment (snapped to pixel centres when `crisp`, so that a 1 px line is one row).
fn line(canvas: &mut Canvas, (x0, y0): (f32, f32), (x1, y1): (f32, f32), rgb: [u8; 3], s: &Stroke) {
    let mut pb = PathBuilder::new();
    pb.move_to(x0, y0);
    pb.line_to(x1, y1);
    if let Some(path) = pb.finish() {
        canvas.stroke(&path, &paint(rgb), s);
    }
}

/// The marker shape of `method` centred at (`x`, `y`).
fn marker_path(method: Shading, x: f32, y: f32, r: f32) -> Option<tiny_skia::Path> {
    match method {
        Shading::Flat => Rect::from_ltrb(x - r, y - r, x + r, y + r).map(PathBuilder::from_rect),
        Shading::Gouraud => {
            // Centred on its centroid: the centre pixel is well inside.
            let r = r * 1.35;
            let mut pb = PathBuilder::new();
            pb.move_to(x, y - r);
            pb.line_to(x + r * 0.866, y + r * 0.5);
            pb.line_to(x - r * 0.866, y + r * 0.5);
            pb.close();
            pb.finish()
        }
        Shading::Phong => PathBuilder::from_circle(x, y, r),
    }
}

fn draw_marker(canvas: &mut Canvas, method: Shading, (x, y): (f32, f32), r: f32) {
    if let Some(path) = marker_path(method, x, y, r) {
        let p = paint(method_colour(method));
        canvas.fill(&path, &p);
        canvas.stroke(&path, &paint(BACKGROUND), &stroke(1.0));
    }
}

/// The 1-2-5 values (`m × 10^e`) from `lo` to `hi`, both in log10.
fn ticks(lo: f64, hi: f64) -> Vec<(u32, i32)> {
    let mut out = Vec::new();
    for e in lo.floor() as i32..=hi.ceil() as i32 {
        for m in [1u32, 2, 5] {
            let v = (m as f64).log10() + e as f64;
            if v >= lo - 1e-9 && v <= hi + 1e-9 {
                out.push((m, e));
            }
        }
    }
    out
}

/// The log10 range of the 1-2-5 ticks just around `values` (all positive).
fn tick_range(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let lo = values.clone().fold(f64::INFINITY, f64::min).log10();
    let hi = values.fold(f64::NEG_INFINITY, f64::max).log10();
    let all = ticks(lo.floor(), hi.ceil());
    let at = |(m, e): (u32, i32)| (m as f64).log10() + e as f64;
    let below = all.iter().copied().map(at).filter(|&v| v <= lo + 1e-9);
    let above = all.iter().copied().map(at).filter(|&v| v >= hi - 1e-9);
    let (lo, hi) = (
        below.fold(lo.floor(), f64::max),
        above.fold(hi.ceil(), f64::min),
    );
    if hi > lo {
        (lo, hi)
    } else {
        (lo, lo + 1.0)
    }
}

/// `m × 10^e` written out in decimals: `5`, `20`, `0.05`, `0.0002`.
fn tick_label(m: u32, e: i32) -> String {
    if e >= 0 {
        format!("{}", m as u64 * 10u64.pow(e as u32))
    } else {
        format!("0.{}{m}", "0".repeat((-e - 1) as usize))
    }
}

/// `Ok` for a finite positive `value`, else the error naming what it is and where.
fn check_positive(
    label: &str,
    row: usize,
    what: &'static str,
    value: f64,
) -> Result<(), ChartError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ChartError::BadValue {
            label: label.to_string(),
            row,
            what,
            value,
        })
    }
}

/// A pixmap and the transform from chart units (the layout's CSS pixels) to its pixels.
pub(crate) struct Canvas {
    pixmap: Pixmap,
    /// Chart units to PNG pixels: a scale of the device pixel ratio.
    pub(crate) t: Transform,
}

impl Canvas {
    /// A `width` × `height` chart (in chart units) drawn at `scale` PNG pixels a unit.
    fn new(width: u32, height: u32, scale: f32) -> Result<Self, ChartError> {
        let (w, h) = (
            (width as f32 * scale).round() as u32,
            (height as f32 * scale).round() as u32,
        );
        let mut pixmap = Pixmap::new(w, h).ok_or(ChartError::Size(w, h))?;
        let [r, g, b] = BACKGROUND;
        pixmap.fill(Color::from_rgba8(r, g, b, 255));
        Ok(Canvas {
            pixmap,
            t: Transform::from_scale(scale, scale),
        })
    }

    fn stroke(&mut self, path: &tiny_skia::Path, paint: &Paint, stroke: &Stroke) {
        self.pixmap.stroke_path(path, paint, stroke, self.t, None);
    }

    pub(crate) fn fill(&mut self, path: &tiny_skia::Path, paint: &Paint) {
        self.fill_with(path, paint, self.t);
    }

    /// Fills `path` under `t` (already including the canvas's own transform).
    pub(crate) fn fill_with(&mut self, path: &tiny_skia::Path, paint: &Paint, t: Transform) {
        self.pixmap
            .fill_path(path, paint, FillRule::Winding, t, None);
    }

    fn fill_rect(&mut self, rect: Rect, paint: &Paint) {
        self.pixmap.fill_rect(rect, paint, self.t, None);
    }

    fn size(&self) -> (u32, u32) {
        (self.pixmap.width(), self.pixmap.height())
    }

    fn encode(&self) -> Result<Vec<u8>, ChartError> {
        self.pixmap
            .encode_png()
            .map_err(|e| ChartError::Png(e.to_string()))
    }
}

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
        line(
            &mut canvas,
            (px, plot.top),
            (px, plot.bottom),
            colour,
            &stroke(1.0),
        );
        fonts.draw(
            &mut canvas,
            &tick_label(m, e),
            px,
            plot.bottom + 17.0,
            12.0,
            Align::Centre,
            0.0,
            &paint(INK),
        );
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
    fonts.draw(
        &mut canvas,
        spec.title,
        plot.left,
        26.0,
        17.0,
        Align::Left,
        0.0,
        &paint(INK),
    );
    fonts.draw(
        &mut canvas,
        spec.x_label,
        (plot.left + plot.right) / 2.0,
        plot.bottom + 40.0,
        13.0,
        Align::Centre,
        0.0,
        &paint(INK),
    );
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

    // The legend.
    let (lx, legend_top) = legend_at;
    let mut ly = legend_top;
    for method in Shading::ALL {
        draw_marker(&mut canvas, method, (lx + 6.0, ly), MARKER_RADIUS);
        fonts.draw(
            &mut canvas,
            legend_name(method),
            lx + 18.0,
            ly + 4.0,
            12.0,
            Align::Left,
            0.0,
            &paint(INK),
        );
        ly += 22.0;
    }
    if has_front {
        line(
            &mut canvas,
            (lx, ly),
            (lx + 12.0, ly),
            FRONT_COLOUR,
            &stroke(1.5),
        );
        fonts.draw(
            &mut canvas,
            "Pareto front (ringed:",
            lx + 18.0,
            ly + 4.0,
            12.0,
            Align::Left,
            0.0,
            &paint(INK),
        );
        legend_lines(
            &mut canvas,
            &fonts,
            &[
                "nothing faster beyond",
                "the intervals is as",
                "good; dashed: a tie)",
            ],
            (lx + 18.0, ly + 19.0),
        );
        ly += 70.0;
    }
    if let Some(b) = spec.budget {
        let dashed = dashed(5.0, 3.0);
        line(
            &mut canvas,
            (lx, ly),
            (lx + 12.0, ly),
            BUDGET_COLOUR,
            &dashed,
        );
        fonts.draw(
            &mut canvas,
            &format!("budget: FLIP {b}"),
            lx + 18.0,
            ly + 4.0,
            12.0,
            Align::Left,
            0.0,
            &paint(INK),
        );
        ly += 22.0;
    }
    if let Some(f) = spec.floor_ms {
        let dashed = dashed(5.0, 3.0);
        line(
            &mut canvas,
            (lx + 6.0, ly - 6.0),
            (lx + 6.0, ly + 6.0),
            FLOOR_COLOUR,
            &dashed,
        );
        legend_lines(
            &mut canvas,
            &fonts,
            &[
                &format!("floor: {f:.1} ms"),
                "(constant fragment",
                "shader, cheapest mesh)",
            ],
            (lx + 18.0, ly + 4.0),
        );
        ly += 52.0;
    }
    debug_assert!(
        (ly - legend_top - entries).abs() < 0.5,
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

/// The heights of the error/time chart's legend (what `error_time_chart` draws): its entries
/// from the first line's centre, and its notes under them (beside them on a narrow chart).
fn legend_heights(front: bool, budget: bool, floor: bool) -> (f32, f32) {
    let entries = 3.0 * 22.0
        + if front { 70.0 } else { 0.0 }
        + if budget { 22.0 } else { 0.0 }
        + if floor { 52.0 } else { 0.0 };
    (entries, 8.0 + 5.0 * 15.0)
}

/// An interval from `a` to `b` at height `y`: a horizontal line with end ticks `half` px up
/// and down.
fn whisker(canvas: &mut Canvas, (a, b): (f32, f32), y: f32, half: f32, rgb: [u8; 3], width: f32) {
    line(canvas, (a, y), (b, y), rgb, &stroke(width));
    for x in [a, b] {
        line(canvas, (x, y - half), (x, y + half), rgb, &stroke(width));
    }
}

/// Legend text, one line every 15 px from `(x, y)`.
fn legend_lines(canvas: &mut Canvas, fonts: &Fonts, lines: &[&str], (x, y): (f32, f32)) {
    for (i, text) in lines.iter().enumerate() {
        fonts.draw(
            canvas,
            text,
            x,
            y + 15.0 * i as f32,
            12.0,
            Align::Left,
            0.0,
            &paint(INK),
        );
    }
}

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
fn on_work_axis(markers: &mut [Marker], rows: &[Row]) {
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

/// `point lights ×4`; a map or a plain scene without a count (its count is always 1).
fn feature_name(f: &FeatureCost) -> String {
    if f.feature.contains("light") {
        format!("{} ×{}", f.feature, f.count)
    } else {
        f.feature.clone()
    }
}

/// The 1-2-5 step that divides `0..max` into at most about six intervals.
fn nice_step(max: f64) -> f64 {
    let raw = max / 6.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p)
}

/// What a feature costs: per (feature, count) a pair of horizontal bars, frame time in the
/// scene's specialised pipeline and in the general sixteen-slot shader, on a linear axis from
/// 0. `marker_centres` holds each bar's centre, specialised then general, in `features` order.
pub fn feature_cost_chart(features: &[FeatureCost]) -> Result<Chart, ChartError> {
    if features.is_empty() {
        return Err(ChartError::Empty("a feature chart without features"));
    }
    for (i, f) in features.iter().enumerate() {
        for (what, v) in [("specialised", f.specialised_ms), ("general", f.general_ms)] {
            let label = format!("{} ×{} ({what})", f.feature, f.count);
            check_positive(&label, i, "the time (ms)", v)?;
        }
    }
    let fonts = Fonts::load()?;
    const ROW: f32 = 34.0;
    const BAR: f32 = 12.0;
    let height = 44 + 70 + (ROW * features.len() as f32) as u32;
    let max = features
        .iter()
        .map(|f| {
            f.specialised
                .hi
                .max(f.general.hi)
                .max(f.specialised_ms.max(f.general_ms))
        })
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let step = nice_step(max);
    let hi = (max / step).ceil() * step;
    let plot = Plot {
        left: 190.0,
        top: 44.0,
        right: WIDTH as f32 - 180.0,
        bottom: height as f32 - 70.0,
        pad: 0.0,
        x: Axis {
            lo: 0.0,
            hi,
            log: false,
        },
        y: Axis {
            lo: 0.0,
            hi: features.len() as f64,
            log: false,
        },
    };
    let mut canvas = Canvas::new(WIDTH, height, 1.0)?;
    let crisp = |v: f32| v.floor() + 0.5;
    let mut v = 0.0;
    while v <= hi + step * 1e-6 {
        let px = crisp(plot.x_px(v));
        line(
            &mut canvas,
            (px, plot.top),
            (px, plot.bottom),
            GRID_MAJOR,
            &stroke(1.0),
        );
        fonts.draw(
            &mut canvas,
            &format!("{}", (v * 1e6).round() / 1e6),
            px,
            plot.bottom + 17.0,
            12.0,
            Align::Centre,
            0.0,
            &paint(INK),
        );
        v += step;
    }
    fonts.draw(
        &mut canvas,
        "What each feature costs: the specialised pipeline against the general shader",
        20.0,
        26.0,
        17.0,
        Align::Left,
        0.0,
        &paint(INK),
    );
    fonts.draw(
        &mut canvas,
        "frame time, ms (median; whiskers: its 95 % interval; every bar timed interleaved)",
        (plot.left + plot.right) / 2.0,
        height as f32 - 22.0,
        13.0,
        Align::Centre,
        0.0,
        &paint(INK),
    );
    let mut centres = Vec::with_capacity(features.len() * 2);
    for (i, f) in features.iter().enumerate() {
        let top = plot.top + ROW * i as f32 + (ROW - 2.0 * BAR) / 2.0;
        let name = feature_name(f);
        fonts.draw(
            &mut canvas,
            &name,
            plot.left - 8.0,
            top + BAR + 4.0,
            12.0,
            Align::Right,
            0.0,
            &paint(INK),
        );
        for (k, (ms, interval, colour)) in [
            (f.specialised_ms, f.specialised, SPECIALISED_COLOUR),
            (f.general_ms, f.general, GENERAL_COLOUR),
        ]
        .into_iter()
        .enumerate()
        {
            let y = top + BAR * k as f32;
            // At least 3 px, so that a tiny cost still shows as a bar.
            let right = plot.x_px(ms).max(plot.left + 3.0);
            if let Some(rect) = Rect::from_ltrb(plot.left, y, right, y + BAR - 1.0) {
                canvas.fill_rect(rect, &paint(colour));
            }
            // The 95 % interval: a whisker across the bar's end, in ink.
            let mut text_x = right + 4.0;
            if interval.lo.is_finite() && interval.hi > interval.lo {
                let (a, b) = (plot.x_px(interval.lo), plot.x_px(interval.hi));
                let mid = y + (BAR - 1.0) / 2.0;
                whisker(&mut canvas, (a, b), mid, 3.0, INK, 1.0);
                text_x = text_x.max(b + 4.0);
            }
            fonts.draw(
                &mut canvas,
                &format!("{ms:.2}"),
                text_x,
                y + BAR - 2.0,
                10.0,
                Align::Left,
                0.0,
                &paint(MUTED),
            );
            centres.push(((plot.left + right) / 2.0, y + (BAR - 1.0) / 2.0));
        }
    }
    let lx = plot.right + 48.0;
    for (k, (name, colour)) in [
        ("specialised pipeline", SPECIALISED_COLOUR),
        ("general 16-slot shader", GENERAL_COLOUR),
    ]
    .into_iter()
    .enumerate()
    {
        let ly = plot.top + 10.0 + 22.0 * k as f32;
        if let Some(rect) = Rect::from_xywh(lx, ly - 6.0, 12.0, 12.0) {
            canvas.fill_rect(rect, &paint(colour));
        }
        fonts.draw(
            &mut canvas,
            name,
            lx + 18.0,
            ly + 4.0,
            12.0,
            Align::Left,
            0.0,
            &paint(INK),
        );
    }
    Ok(Chart {
        png: canvas.encode()?,
        width: WIDTH,
        height,
        marker_centres: centres,
        plot,
        floor_x: None,
        scale: 1.0,
        labels: Vec::new(),
        labels_left_off: 0,
        budget_label: None,
    })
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

/// Checks a drawn error/time chart against the markers it was drawn from, from its pixels: as
/// many centres as markers, each inside the plot, and the PNG's pixel there the method's colour
/// (where a later marker lies within two radii and may cover it: anything but background).
pub fn check_markers(chart: &Chart, markers: &[Marker]) -> Result<(), String> {
    if chart.marker_centres.len() != markers.len() {
        return Err(format!(
            "{} marker centres for {} markers",
            chart.marker_centres.len(),
            markers.len()
        ));
    }
    let image = decode_sized(&chart.png, chart.width, chart.height)?;
    for (i, (m, &c)) in markers.iter().zip(&chart.marker_centres).enumerate() {
        if !chart.plot.contains(c) {
            return Err(format!(
                "marker {i} ({}) at {c:?} is outside the plot",
                m.label
            ));
        }
    }
    let colours: Vec<[u8; 3]> = markers.iter().map(|m| method_colour(m.method)).collect();
    check_pixels(&image, &chart.marker_centres, &colours)
}

/// Checks a written error/time chart from its files: `name.png` decodes at the size its
/// `name.json` sidecar states, and at each of the sidecar's markers the pixel is its method's
/// colour (as [`check_markers`]). Returns the markers' rows, in order.
pub fn check_chart_file(png: &Path) -> Result<Vec<usize>, String> {
    let json = png.with_extension("json");
    let read = |p: &Path| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()));
    let sidecar: serde_json::Value =
        serde_json::from_slice(&read(&json)?).map_err(|e| format!("{}: {e}", json.display()))?;
    let size = |k: &str| {
        sidecar[k]
            .as_u64()
            .and_then(|v| u32::try_from(v).ok())
            .ok_or(format!("{}: no {k}", json.display()))
    };
    let image = decode_sized(&read(png)?, size("width")?, size("height")?)?;
    let markers = sidecar["markers"]
        .as_array()
        .ok_or(format!("{}: no markers", json.display()))?;
    let mut rows = Vec::new();
    let mut centres = Vec::new();
    let mut colours = Vec::new();
    for (i, m) in markers.iter().enumerate() {
        let bad = || format!("{}: markers[{i}] is malformed: {m}", json.display());
        let method = Shading::ALL
            .into_iter()
            .find(|&s| m["method"] == method_name(s))
            .ok_or_else(bad)?;
        let (x, y) = (
            m["x"].as_f64().ok_or_else(bad)?,
            m["y"].as_f64().ok_or_else(bad)?,
        );
        rows.push(m["row"].as_u64().ok_or_else(bad)? as usize);
        centres.push((x as f32, y as f32));
        colours.push(method_colour(method));
    }
    check_pixels(&image, &centres, &colours).map_err(|e| format!("{}: {e}", png.display()))?;
    Ok(rows)
}

fn decode_sized(png: &[u8], width: u32, height: u32) -> Result<image::RgbImage, String> {
    let image = image::load_from_memory(png)
        .map_err(|e| format!("the PNG does not decode: {e}"))?
        .to_rgb8();
    if (image.width(), image.height()) != (width, height) {
        return Err(format!(
            "the PNG is {}×{}, the chart says {width}×{height}",
            image.width(),
            image.height()
        ));
    }
    Ok(image)
}

/// At each centre the pixel is its colour, or, where a later marker lies within two radii and
/// may cover it, anything but background.
fn check_pixels(
    image: &image::RgbImage,
    centres: &[(f32, f32)],
    colours: &[[u8; 3]],
) -> Result<(), String> {
    for (i, (&c, &colour)) in centres.iter().zip(colours).enumerate() {
        if !(c.0 >= 0.0
            && c.1 >= 0.0
            && (c.0 as u32) < image.width()
            && (c.1 as u32) < image.height())
        {
            return Err(format!("marker {i} at {c:?} is outside the image"));
        }
        let px = image.get_pixel(c.0 as u32, c.1 as u32).0;
        let covered = centres[i + 1..]
            .iter()
            .any(|&d| (d.0 - c.0).hypot(d.1 - c.1) < 2.0 * MARKER_RADIUS + 2.0);
        let ok = if covered {
            px != BACKGROUND
        } else {
            close(px, colour)
        };
        if !ok {
            return Err(format!(
                "marker {i} at {c:?}: the pixel is {px:?}, not {colour:?}"
            ));
        }
    }
    Ok(())
}

/// Two colours the same within PNG rounding.
pub fn close(a: [u8; 3], b: [u8; 3]) -> bool {
    a.iter().zip(&b).all(|(x, y)| x.abs_diff(*y) <= 3)
}

#[cfg(test)]
pub(crate) mod tests;
