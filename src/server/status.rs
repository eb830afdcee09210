//! What the server says about itself: `GET /api/health` (for a proxy or an orchestrator),
//! `/api/info` (version, adapter, limits, workers, queue, store, lab) and `/api/metrics`
//! (Prometheus text, [`super::telemetry`]).

use super::state::{blocking, AppRef, AppState};
use super::telemetry::Snapshot;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::json;

pub async fn health(State(state): AppRef) -> Response {
    let alive = state
        .telemetry
        .workers_alive
        .load(std::sync::atomic::Ordering::SeqCst);
    Json(json!({
        "status": if alive > 0 { "ok" } else { "degraded" },
        "workers_alive": alive,
    }))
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
        "store": { "scenes": s.scenes, "assets": s.assets, "render_cache_bytes": s.cache_bytes },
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
