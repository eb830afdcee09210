//! The charts' drawing primitives on tiny-skia: a canvas in chart units, paints and strokes,
//! lines, whiskers, the methods' marker shapes and colours, legend text, and the 1-2-5 ticks of
//! a log axis.

use super::{ChartError, BACKGROUND};
use crate::scene::Shading;
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform};

/// Each method's marker colour.
pub fn method_colour(method: Shading) -> [u8; 3] {
    match method {
        Shading::Flat => [209, 73, 91],
        Shading::Gouraud => [237, 174, 73],
        Shading::Phong => [0, 121, 140],
    }
}

/// Each method's name on the legend.
pub(super) fn legend_name(method: Shading) -> &'static str {
    match method {
        Shading::Flat => "flat (square)",
        Shading::Gouraud => "Gouraud (triangle)",
        Shading::Phong => "Phong per fragment (circle)",
    }
}

pub(super) fn paint(rgb: [u8; 3]) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
    p.anti_alias = true;
    p
}

/// A 2 px line dashed `on` px, gap `off` px (the budget and the floor).
pub(super) fn dashed(on: f32, off: f32) -> Stroke {
    Stroke {
        width: 2.0,
        dash: StrokeDash::new(vec![on, off], 0.0),
        ..Stroke::default()
    }
}

pub(super) fn stroke(width: f32) -> Stroke {
    Stroke {
        width,
        ..Stroke::default()
    }
}

/// A straight segment (snapped to pixel centres when `crisp`, so that a 1 px line is one row).
pub(super) fn line(
    canvas: &mut Canvas,
    (x0, y0): (f32, f32),
    (x1, y1): (f32, f32),
    rgb: [u8; 3],
    s: &Stroke,
) {
    let mut pb = PathBuilder::new();
    pb.move_to(x0, y0);
    pb.line_to(x1, y1);
    if let Some(path) = pb.finish() {
        canvas.stroke(&path, &paint(rgb), s);
    }
}

/// The marker shape of `method` centred at (`x`, `y`).
pub(super) fn marker_path(method: Shading, x: f32, y: f32, r: f32) -> Option<tiny_skia::Path> {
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

pub(super) fn draw_marker(canvas: &mut Canvas, method: Shading, (x, y): (f32, f32), r: f32) {
    if let Some(path) = marker_path(method, x, y, r) {
        let p = paint(method_colour(method));
        canvas.fill(&path, &p);
        canvas.stroke(&path, &paint(BACKGROUND), &stroke(1.0));
    }
}

/// The 1-2-5 values (`m × 10^e`) from `lo` to `hi`, both in log10.
pub(super) fn ticks(lo: f64, hi: f64) -> Vec<(u32, i32)> {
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
pub(super) fn tick_range(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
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
pub(super) fn tick_label(m: u32, e: i32) -> String {
    if e >= 0 {
        format!("{}", m as u64 * 10u64.pow(e as u32))
    } else {
        format!("0.{}{m}", "0".repeat((-e - 1) as usize))
    }
}

/// `Ok` for a finite positive `value`, else the error naming what it is and where.
pub(super) fn check_positive(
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
    pub(super) pixmap: Pixmap,
    /// Chart units to PNG pixels: a scale of the device pixel ratio.
    pub(crate) t: Transform,
}

impl Canvas {
    /// A `width` × `height` chart (in chart units) drawn at `scale` PNG pixels a unit.
    pub(super) fn new(width: u32, height: u32, scale: f32) -> Result<Self, ChartError> {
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

    pub(super) fn stroke(&mut self, path: &tiny_skia::Path, paint: &Paint, stroke: &Stroke) {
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

    pub(super) fn fill_rect(&mut self, rect: Rect, paint: &Paint) {
        self.pixmap.fill_rect(rect, paint, self.t, None);
    }

    pub(super) fn size(&self) -> (u32, u32) {
        (self.pixmap.width(), self.pixmap.height())
    }

    pub(super) fn encode(&self) -> Result<Vec<u8>, ChartError> {
        self.pixmap
            .encode_png()
            .map_err(|e| ChartError::Png(e.to_string()))
    }
}

/// An interval from `a` to `b` at height `y`: a horizontal line with end ticks `half` px up
/// and down.
pub(super) fn whisker(
    canvas: &mut Canvas,
    (a, b): (f32, f32),
    y: f32,
    half: f32,
    rgb: [u8; 3],
    width: f32,
) {
    line(canvas, (a, y), (b, y), rgb, &stroke(width));
    for x in [a, b] {
        line(canvas, (x, y - half), (x, y + half), rgb, &stroke(width));
    }
}
