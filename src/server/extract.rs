//! [`Posted`]: the one way a route takes a JSON body. It checks the `Content-Type` (415), reads
//! the body within the API's limit (413; the router's lingering limit has already drained an
//! oversized one) and parses it off the async threads with the request type's
//! [`ParseBody::parse`] (400 / 422 with the JSON path), so a handler starts from the parsed request.

use super::error::ApiError;
use super::input::{self, ParseBody};
use super::state::{blocking, AppState};
use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use std::sync::Arc;

/// A request body of type `T`, parsed.
pub struct Posted<T>(pub T);

impl<T: ParseBody> FromRequest<Arc<AppState>> for Posted<T> {
    type Rejection = ApiError;

    async fn from_request(request: Request, state: &Arc<AppState>) -> Result<Self, ApiError> {
        input::require_json(request.headers())?;
        let body = Bytes::from_request(request, state).await;
        let bytes = input::body(body, state.limits.max_body_bytes)?;
        let limits = state.limits.clone();
        blocking(move || T::parse(bytes, &limits))
            .await?
            .map(Posted)
    }
}
