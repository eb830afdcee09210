//! The lab's charts, drawn with tiny-skia and written as PNG: error (mean FLIP against the f64
//! ground truth) against frame time on log axes, one marker shape and colour per method, the
//! Pareto front and the error budget; and what each feature costs in the specialised pipeline
//! and in the general shader. Beside each PNG a JSON sidecar lists its markers in PNG pixels
//! so the playground can make it interactive. See `docs/lab.md`, "Charts and report".
//!
//! The files: `draw.rs` (primitives), `error_time.rs` (the error/time chart and its legend),
//! `features.rs` (the feature chart), `files.rs` (rows to markers, the files and their
//! sidecars), `labels.rs` (placing labels clear of each other), `text.rs` (the font). This file
//! holds the types they share. The pixel checks of drawn charts are the tests'
//! (`tests/lab_support/chart_pixels.rs`).

mod draw;
mod error_time;
mod features;
mod files;
mod labels;
mod text;

pub use draw::method_colour;
pub use error_time::error_time_chart;
pub use features::feature_cost_chart;
pub use files::{
    markers_of, row_label, scene_chart_name, scenes_of, write_charts, WORK_X_LABEL, X_LABEL,
    Y_LABEL,
};
pub use labels::{first_overlap, LabelBox};

use crate::scene::Shading;
use std::path::PathBuf;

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
/// A marker's radius (chart units); the tests' pixel checks know how far it reaches.
pub const MARKER_RADIUS: f32 = 5.0;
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

#[cfg(test)]
pub(crate) mod tests;
