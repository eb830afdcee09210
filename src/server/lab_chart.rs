//! `POST /api/lab/chart`: rows of a sweep in, the lab's tiny-skia error-against-time chart
//! ([`crate::lab::chart::error_time_chart`]) and its marker centres out, in the shape of the
//! lab's chart sidecars (`{"png", "width", "height", "markers": [{"row", "x", "y", "method",
//! "label"}]}`).

use super::config::Limits;
use super::error::ApiError;
use super::extract::Posted;
use super::input::ParseBody;
use super::protocol::Detail;
use super::state::blocking;
use axum::body::Bytes;
use axum::response::{IntoResponse, Response};
use axum::Json;
use base64::Engine as _;
use serde_json::{json, Value};

/// One point of `POST /api/lab/chart`.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChartRow {
    method: crate::scene::Shading,
    frame_ms: f64,
    flip_mean: f64,
    #[serde(default)]
    label: String,
    /// The 95 % interval of `frame_ms`, where the sweep timed it (`crate::timing`).
    #[serde(default)]
    frame_ms_lo: Option<f64>,
    #[serde(default)]
    frame_ms_hi: Option<f64>,
}

impl ChartRow {
    fn interval(&self) -> Option<(f64, f64)> {
        self.frame_ms_lo.zip(self.frame_ms_hi)
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChartRequest {
    #[serde(default)]
    title: String,
    rows: Vec<ChartRow>,
    #[serde(default)]
    budget: Option<f64>,
    /// The width to draw at, in CSS pixels: the width the chart is shown at.
    #[serde(default)]
    width: Option<u32>,
    /// PNG pixels per CSS pixel: the page's `devicePixelRatio`.
    #[serde(default)]
    scale: Option<f32>,
}

impl ParseBody for ChartRequest {
    fn parse(bytes: Bytes, _: &Limits) -> Result<Self, ApiError> {
        chart_request(&bytes)
    }
}

/// Most points one chart request may carry.
const MAX_CHART_ROWS: usize = 2000;

fn chart_request(bytes: &[u8]) -> Result<ChartRequest, ApiError> {
    let invalid = |path: String, message: String| {
        ApiError::invalid("invalid chart request", vec![Detail::new(path, message)])
    };
    let request: ChartRequest = serde_json::from_slice(bytes).map_err(|e| {
        invalid(
            "$".into(),
            format!(
                "{e}; expected {{\"title\", \"rows\": [{{\"method\", \"frame_ms\", \"flip_mean\", \
                 \"label\", \"frame_ms_lo\"?, \"frame_ms_hi\"?}}], \"budget\"?, \"width\"?, \"scale\"?}}"
            ),
        )
    })?;
    if request.rows.is_empty() || request.rows.len() > MAX_CHART_ROWS {
        return Err(invalid(
            "rows".into(),
            format!(
                "expected 1 to {MAX_CHART_ROWS} rows, got {}",
                request.rows.len()
            ),
        ));
    }
    for (i, row) in request.rows.iter().enumerate() {
        let optional = [
            ("frame_ms_lo", row.frame_ms_lo),
            ("frame_ms_hi", row.frame_ms_hi),
        ];
        for (name, v) in [
            ("frame_ms", Some(row.frame_ms)),
            ("flip_mean", Some(row.flip_mean)),
        ]
        .into_iter()
        .chain(optional)
        {
            let Some(v) = v else { continue };
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(
                    format!("rows[{i}].{name}"),
                    format!("expected a finite number ≥ 0, got {v}"),
                ));
            }
        }
    }
    if let Some(b) = request.budget {
        if !(b.is_finite() && b > 0.0) {
            return Err(invalid(
                "budget".into(),
                format!("expected a number > 0, got {b}"),
            ));
        }
    }
    use crate::lab::chart::{MAX_SCALE, MAX_WIDTH, MIN_WIDTH};
    if let Some(w) = request.width {
        if !(MIN_WIDTH..=MAX_WIDTH).contains(&w) {
            return Err(invalid(
                "width".into(),
                format!("expected {MIN_WIDTH} to {MAX_WIDTH} (CSS pixels), got {w}"),
            ));
        }
    }
    if let Some(s) = request.scale {
        if !(s.is_finite() && s > 0.0 && s <= 2.0 * MAX_SCALE) {
            return Err(invalid(
                "scale".into(),
                format!(
                    "expected a device pixel ratio above 0 and at most {}, got {s}",
                    2.0 * MAX_SCALE
                ),
            ));
        }
    }
    Ok(request)
}

/// `POST /api/lab/chart`: the lab's error-against-time chart (tiny-skia, the code that draws
/// `shadelab lab`'s charts) of the posted rows, as a PNG and its marker sidecar.
pub async fn lab_chart(Posted(request): Posted<ChartRequest>) -> Result<Response, ApiError> {
    let answer = blocking(move || {
        use crate::lab::chart::{error_time_chart, ChartSpec, Marker, WIDTH};
        let rows = &request.rows;
        // The lab's Pareto rule (`lab::results::pareto_front`), with the rows' intervals
        // where the browser timed them.
        let timing = |r: &ChartRow| {
            let (lo, hi) = r.interval().unwrap_or((r.frame_ms, r.frame_ms));
            crate::timing::Estimate {
                lo,
                hi,
                ..crate::timing::Estimate::exact(r.frame_ms)
            }
        };
        let points: Vec<_> = rows.iter().map(|r| (timing(r), r.flip_mean)).collect();
        let front = crate::lab::results::pareto_front(&points);
        let markers: Vec<Marker> = rows
            .iter()
            .zip(front)
            .enumerate()
            .map(|(i, (r, (pareto, tie)))| Marker {
                method: r.method,
                x_ms: r.frame_ms,
                y_flip: r.flip_mean,
                label: r.label.clone(),
                pareto,
                tie,
                interval: r.interval(),
                row: i,
            })
            .collect();
        let title = if request.title.is_empty() {
            "error against time"
        } else {
            &request.title
        };
        let chart = error_time_chart(&ChartSpec {
            title,
            x_label: "frame time (ms)",
            y_label: "FLIP (mean)",
            markers: &markers,
            budget: request.budget,
            floor_ms: None,
            note: None,
            width: request.width.unwrap_or(WIDTH),
            // Drawn at 1 to 4 PNG pixels a CSS pixel; the answer says which.
            scale: request.scale.unwrap_or(1.0),
        })
        .map_err(|e| {
            ApiError::invalid(
                "the chart could not be drawn",
                vec![Detail::new("rows", e.to_string())],
            )
        })?;
        let sidecar: Vec<Value> = markers
            .iter()
            .zip(&chart.marker_centres)
            .map(|(m, (x, y))| {
                json!({
                    "row": m.row,
                    "x": x,
                    "y": y,
                    "method": crate::lab::results::method_name(m.method),
                    "label": m.label,
                    "pareto": m.pareto,
                    "tie": m.tie,
                })
            })
            .collect();
        Ok::<_, ApiError>(json!({
            "png": base64::engine::general_purpose::STANDARD.encode(&chart.png),
            "width": chart.width,
            "height": chart.height,
            "scale": chart.scale,
            "labels": chart.labels.iter().map(|l| json!({
                "marker": l.marker,
                "text": l.text,
                "rect": [l.rect.left, l.rect.top, l.rect.right, l.rect.bottom],
            })).collect::<Vec<_>>(),
            "markers": sidecar,
        }))
    })
    .await??;
    Ok(Json(answer).into_response())
}
