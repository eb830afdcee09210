//! The feature chart: what each feature costs, per (feature, count) a pair of horizontal bars,
//! the frame time in the scene's specialised pipeline and in the general sixteen-slot shader,
//! with their 95 % intervals as whiskers.

use super::draw::{check_positive, paint, whisker, Canvas};
use super::text::{axis_name, legend_text, title, x_tick, Align, Fonts};
use super::{
    Axis, Chart, ChartError, Plot, GENERAL_COLOUR, GRID_MAJOR, INK, MUTED, SPECIALISED_COLOUR,
    WIDTH,
};
use crate::lab::results::FeatureCost;
use tiny_skia::Rect;

/// `point lights ×4`; a map or a plain scene without a count (its count is always 1).
pub(super) fn feature_name(f: &FeatureCost) -> String {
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
        let label = format!("{}", (v * 1e6).round() / 1e6);
        x_tick(&mut canvas, &fonts, &plot, px, &label, GRID_MAJOR);
        v += step;
    }
    let heading = "What each feature costs: the specialised pipeline against the general shader";
    title(&mut canvas, &fonts, heading, 20.0);
    axis_name(
        &mut canvas,
        &fonts,
        "frame time, ms (median; whiskers: its 95 % interval; every bar timed interleaved)",
        ((plot.left + plot.right) / 2.0, height as f32 - 22.0),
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
        legend_text(&mut canvas, &fonts, &[name], (lx + 18.0, ly + 4.0));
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
