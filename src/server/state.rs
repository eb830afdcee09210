//! What every route shares: [`AppState`] (the store, the worker pool, the limits, telemetry,
//! the rate limiter, the site) and [`blocking`], the way off the async threads.

use super::config::Limits;
use super::error::ApiError;
use super::pool::Pool;
use super::rate::RateLimiter;
use super::store::Store;
use super::telemetry::Telemetry;
use axum::extract::State;
use std::path::PathBuf;
use std::sync::Arc;

pub struct AppState {
    pub store: Arc<Store>,
    pub pool: Pool,
    pub limits: Limits,
    pub telemetry: Arc<Telemetry>,
    pub rate: RateLimiter,
    /// Names what produced a render: crate version, shader sources and adapter (see
    /// [`super::renderer_version`]). Part of every render cache key and ETag.
    pub renderer_version: String,
    /// The playground's files: embedded, or `--static DIR`.
    pub site: super::site::Site,
    /// The `shadelab lab` output directory served at `/lab/` (canonical path), if any.
    pub lab_dir: Option<PathBuf>,
}

pub type AppRef = State<Arc<AppState>>;

/// Runs CPU-bound work (parsing, naga validation, SQLite) off the async threads.
pub async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f).await.map_err(|e| {
        tracing::error!("a blocking task failed: {e}");
        ApiError::internal("a server task failed")
    })
}
