//! The scene routes: `POST /api/scenes` stores a scene under its content id (201 new, 200
//! already stored); `GET /api/scenes/{id}` serves the stored bytes; `…/render.png` and
//! `…/reference.png` its images, immutable under the renderer's version.

use super::error::ApiError;
use super::extract::Posted;
use super::input::{self, ToStore};
use super::render::{image_response, ImageKind};
use super::respond::{header_value, not_modified, not_modified_response, IMMUTABLE};
use super::state::{blocking, AppRef, AppState};
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::json;
use std::sync::Arc;

/// Stores a scene: 201 when this request stored it, 200 when it was stored already.
pub async fn post_scene(
    State(state): AppRef,
    Posted(ToStore { bytes, v }): Posted<ToStore>,
) -> Result<Response, ApiError> {
    state.require_assets(&v).await?;
    let warnings = crate::scene::warnings(&v.scene);
    let store = state.store.clone();
    let id = v.id.clone();
    let created = blocking(move || store.put_scene(&id, &bytes)).await??;
    tracing::info!(id = %v.id, created, "scene stored");
    let status = if created {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    let body = json!({
        "id": v.id,
        "url": format!("/s/{}", v.id),
        "warnings": warnings,
    });
    let mut response = (status, Json(body)).into_response();
    response.headers_mut().insert(
        header::LOCATION,
        header_value(&format!("/api/scenes/{}", v.id)),
    );
    Ok(response)
}

pub(super) async fn stored_scene(state: &AppState, id: &str) -> Result<Vec<u8>, ApiError> {
    if !input::is_scene_id(id) {
        return Err(ApiError::not_found(
            "no such scene (a scene id is 16 base64url characters)",
        ));
    }
    let store = state.store.clone();
    let key = id.to_string();
    blocking(move || store.get_scene(&key))
        .await??
        .ok_or_else(|| ApiError::not_found("no scene is stored under this id"))
}

pub async fn get_scene(
    State(state): AppRef,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let body = stored_scene(&state, &id).await?;
    // Rows are never changed: the id names these bytes for good.
    let etag = format!("\"{id}\"");
    if not_modified(&headers, &etag) {
        return Ok(not_modified_response(&etag));
    }
    let mut response = (StatusCode::OK, body).into_response();
    let h = response.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("application/json"),
    );
    h.insert(header::ETAG, header_value(&etag));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static(IMMUTABLE));
    Ok(response)
}

async fn stored_image(
    state: Arc<AppState>,
    kind: ImageKind,
    id: String,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let body = stored_scene(&state, &id).await?;
    let etag = state.etag(kind, &id);
    if not_modified(&headers, &etag) {
        return Ok(not_modified_response(&etag));
    }
    let limits = state.limits.clone();
    let v = blocking(move || input::scene_request(&body, Some(&limits))).await??;
    image_response(&state, kind, &headers, &id, &v, true).await
}

pub async fn scene_render(
    State(state): AppRef,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    stored_image(state, ImageKind::Render, id, headers).await
}

pub async fn scene_reference(
    State(state): AppRef,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    stored_image(state, ImageKind::Reference, id, headers).await
}
