//! What the server says about itself: `GET /api/health` (for a proxy or an orchestrator),
//! `/api/info` (version, adapter, limits, workers, queue, store, lab) and `/api/metrics`
//! (Prometheus text, [`super::telemetry`]).

use super::state::{blocking, AppRef, AppState};
use super::telemetry::Snapshot;
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::json;

pub async fn health(State(state): AppRef) -> Response {
    let alive = state
        .telemetry
        .workers_alive
        .load(std::sync::atomic::Ordering::SeqCst);
    // The store answers, or 503 with the reason: a proxy or an orchestrator takes this
    // instance out while its database is away.
    let store = state.store.clone();
    let store_error = match blocking(move || store.ping()).await {
        Ok(Ok(())) => None,
        Ok(Err(e)) => Some(e.to_string()),
        Err(e) => Some(e.error),
    };
    let status = match (&store_error, alive) {
        (Some(_), _) => "unavailable",
        (None, 0) => "degraded",
        (None, _) => "ok",
    };
    let code = if store_error.is_some() {
        StatusCode::SERVICE_UNAVAILABLE
    } else {
        StatusCode::OK
    };
    let records = state.store.records();
    (
        code,
        Json(json!({
            "status": status,
            "workers_alive": alive,
            "store": { "kind": records.kind(), "ok": store_error.is_none(), "error": store_error },
        })),
    )
        .into_response()
}

async fn snapshot(state: &AppState) -> Snapshot {
    let store = state.store.clone();
    let (scenes, assets) = blocking(move || store.counts())
        .await
        .ok()
        .and_then(Result::ok)
        .unwrap_or_default();
    Snapshot {
        queue_depth: state.pool.queue_depth(),
        queue_capacity: state.pool.capacity(),
        workers: state.pool.workers(),
        scenes,
        assets,
        cache_bytes: state.store.cache_bytes(),
    }
}

pub async fn info(State(state): AppRef) -> Response {
    let s = snapshot(&state).await;
    let t = &state.telemetry;
    use std::sync::atomic::Ordering::SeqCst;
    Json(json!({
        "name": "shadelab",
        "version": env!("CARGO_PKG_VERSION"),
        "renderer_version": state.renderer_version,
        "scene_format_version": 1,
        "adapter": state.pool.adapter(),
        "limits": state.limits,
        "workers": {
            "slots": s.workers,
            "alive": t.workers_alive.load(SeqCst),
            "busy": t.workers_busy.load(SeqCst),
        },
        "queue": { "depth": s.queue_depth, "capacity": s.queue_capacity },
        "store": {
            "kind": state.store.records().kind(),
            "render_cache": state.store.cache().kind(),
            "scenes": s.scenes,
            "assets": s.assets,
            "render_cache_bytes": s.cache_bytes,
        },
        "lab": super::lab::info(&state),
    }))
    .into_response()
}

pub async fn metrics(State(state): AppRef) -> Response {
    let s = snapshot(&state).await;
    let text = state.telemetry.render_prometheus(&s);
    (
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        text,
    )
        .into_response()
}
