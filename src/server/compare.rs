//! `POST /api/compare`, `{"scene", "png", "against"?}`: the posted frame measured against the
//! server's GPU render of the scene (the default; the Validate button) or, with
//! `"against": "reference"`, against the f64 ground truth (the Lab tab), with the metrics and a
//! difference heatmap. The body is parsed once ([`super::input::compare_request`]).

use super::error::ApiError;
use super::extract::Posted;
use super::input::{CompareRequest, Validated};
use super::protocol::{Detail, Reply, Request};
use super::render::{failure, ImageKind};
use super::state::{blocking, AppRef, AppState};
use axum::extract::State;
use axum::response::{IntoResponse, Response};
use axum::Json;
use base64::Engine as _;
use serde_json::json;

pub async fn compare(
    State(state): AppRef,
    Posted(request): Posted<CompareRequest>,
) -> Result<Response, ApiError> {
    let CompareRequest { v, png, reference } = request;
    match reference {
        None => with_server(&state, v, png).await,
        Some(reference) => with_reference(&state, v, reference, png).await,
    }
}

/// The frame against the server's render, both made and compared by a worker.
async fn with_server(state: &AppState, v: Validated, png: Vec<u8>) -> Result<Response, ApiError> {
    let (assets, mut blobs) = state.load_assets(&v).await?;
    blobs.push(png);
    let outcome = state
        .pool
        .submit(
            &Request::Compare {
                scene: v.canonical.clone(),
                assets,
            },
            blobs,
        )
        .await?;
    let mut images = outcome.blobs.into_iter();
    let (Reply::Compared { render_ms, metrics }, Some(server_png), Some(diff_png)) =
        (outcome.reply.clone(), images.next(), images.next())
    else {
        return Err(failure(outcome.reply));
    };
    tracing::info!(id = %v.id, render_ms = format_args!("{render_ms:.1}"), max_abs = metrics.max_abs, "compared");
    let b64 = base64::engine::general_purpose::STANDARD;
    Ok(Json(json!({
        "id": v.id,
        "metrics": metrics,
        "diff_png": b64.encode(diff_png),
        "server_png": b64.encode(server_png),
        "render_ms": render_ms,
        "adapter": state.pool.adapter(),
        "renderer_version": state.renderer_version,
    }))
    .into_response())
}

/// The frame against the ground truth of `reference_v` (the scene shaded and intersected
/// exactly), whose image comes through the render cache like `/api/reference`'s.
async fn with_reference(
    state: &AppState,
    v: Validated,
    reference_v: Validated,
    png: Vec<u8>,
) -> Result<Response, ApiError> {
    let reference = state
        .image(ImageKind::Reference, &reference_v, true)
        .await?;
    let reference_png = reference.image.png;
    let compared = reference_png.clone();
    let (metrics, diff_png) = blocking(move || {
        let decode = |bytes: &[u8], what: &str| {
            image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
                .map(|i| i.to_rgba8())
                .map_err(|e| {
                    ApiError::invalid(
                        "invalid compare request",
                        vec![Detail::new(what, format!("the PNG does not decode: {e}"))],
                    )
                })
        };
        let truth = decode(&compared, "$")?;
        let frame = decode(&png, "png")?;
        let metrics = crate::metrics::compare(&truth, &frame).map_err(|e| {
            ApiError::invalid(
                "invalid compare request",
                vec![Detail::new("png", e.to_string())],
            )
        })?;
        let heatmap = crate::metrics::diff_heatmap(&truth, &frame)
            .map_err(|e| ApiError::internal(format!("diff heatmap: {e}")))?;
        let mut diff = Vec::new();
        heatmap
            .write_to(
                &mut std::io::Cursor::new(&mut diff),
                image::ImageFormat::Png,
            )
            .map_err(|e| ApiError::internal(format!("encoding the heatmap: {e}")))?;
        Ok::<_, ApiError>((metrics, diff))
    })
    .await??;
    tracing::info!(id = %v.id, reference = %reference_v.id, flip_mean = metrics.flip_mean, "compared with the reference");
    let b64 = base64::engine::general_purpose::STANDARD;
    Ok(Json(json!({
        "id": v.id,
        "against": "reference",
        "reference_id": reference_v.id,
        "metrics": metrics,
        "diff_png": b64.encode(diff_png),
        "reference_png": b64.encode(reference_png),
        "render_ms": reference.image.render_ms,
        "renderer_version": state.renderer_version,
    }))
    .into_response())
}
