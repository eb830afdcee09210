//! The API's error answer: a status and `{"error": "...", "details": [{"path", "message"}]}`
//! (shader diagnostics add `line` and `column`), plus `Retry-After` when waiting helps.

use super::pool::JobError;
use super::protocol::Detail;
use super::store::StoreError;
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

#[derive(Debug)]
pub struct ApiError {
    pub status: StatusCode,
    pub error: String,
    pub details: Vec<Detail>,
    pub retry_after_secs: Option<u64>,
}

#[derive(Serialize)]
struct Body<'a> {
    error: &'a str,
    details: &'a [Detail],
}

impl ApiError {
    pub fn new(status: StatusCode, error: impl Into<String>, details: Vec<Detail>) -> Self {
        Self {
            status,
            error: error.into(),
            details,
            retry_after_secs: None,
        }
    }

    /// One detail at `path`.
    pub fn at(
        status: StatusCode,
        error: impl Into<String>,
        path: &str,
        message: impl Into<String>,
    ) -> Self {
        Self::new(status, error, vec![Detail::new(path, message)])
    }

    pub fn invalid(error: impl Into<String>, details: Vec<Detail>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, error, details)
    }

    pub fn not_found(what: &str) -> Self {
        Self::at(StatusCode::NOT_FOUND, "not found", "$", what)
    }

    pub fn internal(message: impl Into<String>) -> Self {
        Self::at(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal error",
            "$",
            message,
        )
    }

    pub fn retry_after(mut self, secs: u64) -> Self {
        self.retry_after_secs = Some(secs.max(1));
        self
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&Body {
            error: &self.error,
            details: &self.details,
        })
        .unwrap_or_default();
        let mut response = (
            self.status,
            [(header::CONTENT_TYPE, "application/json")],
            body,
        )
            .into_response();
        if let Some(secs) = self.retry_after_secs {
            response
                .headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(secs));
        }
        response
    }
}

impl From<StoreError> for ApiError {
    fn from(e: StoreError) -> Self {
        if let StoreError::Unavailable(why) = &e {
            // The database is down or unreachable: retrying helps, and a proxy or an
            // orchestrator takes this instance out meanwhile (`/api/health` says the same).
            tracing::warn!("store: {e}");
            return ApiError::at(
                StatusCode::SERVICE_UNAVAILABLE,
                "store unavailable",
                "$",
                format!("the database did not answer ({why}); nothing was changed"),
            )
            .retry_after(5);
        }
        tracing::error!("store: {e}");
        ApiError::internal("the store failed; nothing was changed")
    }
}

impl From<JobError> for ApiError {
    fn from(e: JobError) -> Self {
        match e {
            JobError::Busy { retry_after_secs } => ApiError::at(
                StatusCode::SERVICE_UNAVAILABLE,
                "busy",
                "$",
                "every render worker is busy and the queue is full; retry after the number \
                 of seconds in Retry-After",
            )
            .retry_after(retry_after_secs),
            // The scene's own cost: retrying will not help, and it is not the server's fault.
            JobError::Deadline { limit } => ApiError::at(
                StatusCode::UNPROCESSABLE_ENTITY,
                "render deadline exceeded",
                "$",
                format!(
                    "the render ran past its {} s deadline; the worker was stopped and replaced \
                     (a custom shader that never finishes, or a scene too costly to draw)",
                    limit.as_secs_f64()
                ),
            ),
            JobError::Crashed(why) => ApiError::at(
                StatusCode::INTERNAL_SERVER_ERROR,
                "render worker crashed",
                "$",
                format!("{why}; the worker was replaced and other requests were not affected"),
            ),
            JobError::Protocol(why) => ApiError::at(
                StatusCode::INTERNAL_SERVER_ERROR,
                "render worker failed",
                "$",
                format!("{why}; the worker was replaced"),
            ),
            JobError::Closed => ApiError::at(
                StatusCode::SERVICE_UNAVAILABLE,
                "shutting down",
                "$",
                "the server is shutting down",
            )
            .retry_after(5),
        }
    }
}

/// The fallback of unknown routes and files.
pub async fn not_found() -> ApiError {
    ApiError::not_found("no such route or file")
}

/// The answer to a known route asked with a method it does not take.
pub async fn method_not_allowed() -> ApiError {
    ApiError::at(
        StatusCode::METHOD_NOT_ALLOWED,
        "method not allowed",
        "$",
        "this route does not take that method; see docs/server.md",
    )
}
