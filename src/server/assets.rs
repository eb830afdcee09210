//! The asset routes: `POST /api/assets` takes a PNG, JPEG or glTF (raw bytes, its
//! `Content-Type` naming which), has a worker check it, and stores it under the hash of its
//! bytes; `GET /api/assets/{id}` serves it, immutable.

use super::error::ApiError;
use super::input;
use super::protocol::{AssetKind, Detail, Reply, Request};
use super::render::failure;
use super::respond::{header_value, not_modified, not_modified_response, IMMUTABLE};
use super::state::{blocking, AppRef};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use base64::Engine as _;
use serde_json::json;

/// Uploads a PNG, JPEG or glTF asset (raw bytes, `Content-Type` naming which), stored by the hash
/// of its bytes: 201 when stored now, 200 when it was there already.
pub async fn post_asset(
    State(state): AppRef,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let media = input::media_type(&headers);
    let Some(kind) = media.as_deref().and_then(AssetKind::from_mime) else {
        return Err(ApiError::at(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported media type",
            "$",
            "expected Content-Type image/png, image/jpeg, model/gltf+json or model/gltf-binary",
        ));
    };
    let bytes = input::body(body, state.limits.max_asset_bytes)?;
    if bytes.is_empty() {
        return Err(ApiError::invalid(
            "empty asset",
            vec![Detail::new("$", "the body is empty")],
        ));
    }
    let hashed = bytes.clone();
    let id = blocking(move || {
        use sha2::Digest as _;
        base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(sha2::Sha256::digest(&hashed))
    })
    .await?;
    let store = state.store.clone();
    let key = id.clone();
    let exists = blocking(move || store.has_asset(&key)).await??;
    // Checked even when the bytes are stored already: the same bytes may be claimed as another
    // type (a JPEG sent as image/png is refused however often it is sent), and the answer
    // carries the summary and warnings either way.
    let outcome = state
        .pool
        .submit(&Request::CheckAsset { kind }, vec![bytes.to_vec()])
        .await?;
    let (summary, warnings) = match outcome.reply {
        Reply::AssetChecked { summary, warnings } => (Some(summary), warnings),
        other => return Err(failure(other)),
    };
    let store = state.store.clone();
    let key = id.clone();
    let created = if exists {
        false
    } else {
        blocking(move || store.put_asset(&key, kind.mime(), &bytes)).await??
    };
    tracing::info!(id = %id, created, "asset stored");
    let status = if created {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    Ok((
        status,
        Json(json!({
            "id": format!("asset:{id}"),
            "url": format!("/api/assets/{id}"),
            "mime": kind.mime(),
            "summary": summary,
            "warnings": warnings,
        })),
    )
        .into_response())
}

pub async fn get_asset(
    State(state): AppRef,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let id = id.strip_prefix("asset:").unwrap_or(&id).to_string();
    if !input::is_asset_id(&id) {
        return Err(ApiError::not_found("no such asset"));
    }
    let etag = format!("\"{id}\"");
    if not_modified(&headers, &etag) {
        return Ok(not_modified_response(&etag));
    }
    let store = state.store.clone();
    let Some((mime, bytes)) = blocking(move || store.get_asset(&id)).await?? else {
        return Err(ApiError::not_found("no asset is stored under this id"));
    };
    let mut response = (StatusCode::OK, bytes).into_response();
    let h = response.headers_mut();
    h.insert(header::CONTENT_TYPE, header_value(&mime));
    h.insert(header::ETAG, header_value(&etag));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static(IMMUTABLE));
    Ok(response)
}
