//! The image routes — `POST /api/render`, `/api/reference`, `/api/explain`, and `GET
//! /api/render.png?scene=…` for a `#scene=` link's scene — and the path every image takes,
//! posted, stored or linked: the render cache, else a worker (and then the cache), with the
//! headers that say how it was made.

use super::error::ApiError;
use super::extract::Posted;
use super::input::{ExplainRequest, ToRender, Validated};
use super::protocol::{Detail, Reply, Request};
use super::respond::{
    ascii_json, bypass_cache, header_value, not_modified, not_modified_response, IMMUTABLE,
};
use super::state::{blocking, AppRef, AppState};
use super::store::CachedRender;
use axum::extract::{Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::json;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageKind {
    Render,
    Reference,
}

impl ImageKind {
    fn name(self) -> &'static str {
        match self {
            ImageKind::Render => "render",
            ImageKind::Reference => "reference",
        }
    }
}

pub(super) struct Rendered {
    pub(super) image: CachedRender,
    pub(super) cache_hit: bool,
}

impl AppState {
    pub(super) fn etag(&self, kind: ImageKind, id: &str) -> String {
        format!("\"{}-{id}-{}\"", kind.name(), self.renderer_version)
    }

    /// The bytes of every asset a scene names, or 422 at the first missing one.
    pub(super) async fn load_assets(
        &self,
        v: &Validated,
    ) -> Result<(Vec<String>, Vec<Vec<u8>>), ApiError> {
        let store = self.store.clone();
        let wanted = v.assets.clone();
        blocking(move || {
            let mut names = Vec::new();
            let mut blobs = Vec::new();
            for (src, path) in wanted {
                let id = src.strip_prefix("asset:").unwrap_or(&src);
                match store.get_asset(id)? {
                    Some((_, bytes)) => {
                        names.push(src);
                        blobs.push(bytes);
                    }
                    None => return Err(unknown_asset(&src, path)),
                }
            }
            Ok((names, blobs))
        })
        .await?
    }

    /// Fails if any asset the scene names is not in the store.
    pub(super) async fn require_assets(&self, v: &Validated) -> Result<(), ApiError> {
        let store = self.store.clone();
        let wanted = v.assets.clone();
        blocking(move || {
            for (src, path) in wanted {
                let id = src.strip_prefix("asset:").unwrap_or(&src);
                if !store.has_asset(id)? {
                    return Err(unknown_asset(&src, path));
                }
            }
            Ok(())
        })
        .await?
    }

    /// A PNG of the scene from the cache, or from a worker (and then cached).
    pub(super) async fn image(
        &self,
        kind: ImageKind,
        v: &Validated,
        use_cache: bool,
    ) -> Result<Rendered, ApiError> {
        let key = format!("{}/{}/{}", kind.name(), v.id, self.renderer_version);
        if use_cache {
            let store = self.store.clone();
            let k = key.clone();
            let cached = blocking(move || store.cached_render(&k)).await?;
            match cached {
                Ok(Some(image)) => {
                    self.telemetry
                        .cache_hits
                        .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    tracing::info!(kind = kind.name(), id = %v.id, "render cache hit");
                    return Ok(Rendered {
                        image,
                        cache_hit: true,
                    });
                }
                Ok(None) => {}
                Err(e) => tracing::warn!("render cache lookup failed: {e}"),
            }
            self.telemetry
                .cache_misses
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        let (assets, blobs) = self.load_assets(v).await?;
        let request = match kind {
            ImageKind::Render => Request::Render {
                scene: v.canonical.clone(),
                assets,
            },
            ImageKind::Reference => Request::Reference {
                scene: v.canonical.clone(),
                assets,
            },
        };
        let outcome = self.pool.submit(&request, blobs).await?;
        let (render_ms, warnings, auto, unchecked, png) =
            match (outcome.reply, outcome.blobs.into_iter().next()) {
                (
                    Reply::Image {
                        render_ms,
                        warnings,
                        auto,
                        unchecked,
                    },
                    Some(png),
                ) => (render_ms, warnings, auto, unchecked, png),
                (reply, _) => return Err(failure(reply)),
            };
        tracing::info!(
            kind = kind.name(),
            id = %v.id,
            render_ms = format_args!("{render_ms:.1}"),
            worker_ms = format_args!("{:.1}", outcome.worker_ms),
            bytes = png.len(),
            "rendered"
        );
        let image = CachedRender {
            png,
            render_ms,
            adapter: self.pool.adapter().to_string(),
            warnings: ascii_json(&serde_json::to_value(&warnings).unwrap_or_default()),
            auto,
        };
        if unchecked {
            // Auto's choice drawn without its check (`--auto-check` ran out): not kept, so
            // the next request for this scene checks it again.
            tracing::warn!(id = %v.id, "auto's choice drawn unchecked: not cached");
        } else {
            let store = self.store.clone();
            let cached = image.clone();
            // Caching is best effort and off the response's path.
            tokio::task::spawn_blocking(move || {
                if let Err(e) = store.put_render(&key, &cached) {
                    tracing::warn!("render cache write failed: {e}");
                }
            });
        }
        Ok(Rendered {
            image,
            cache_hit: false,
        })
    }
}

fn unknown_asset(src: &str, path: String) -> ApiError {
    ApiError::invalid(
        "unknown asset",
        vec![Detail::new(
            path,
            format!("no uploaded asset `{src}`; upload it with POST /api/assets"),
        )],
    )
}

/// A worker's refusal or failure as the API's error.
pub(super) fn failure(reply: Reply) -> ApiError {
    match reply {
        Reply::Failed {
            bad_input: true,
            error,
            details,
            ..
        } => ApiError::invalid(error, details),
        Reply::Failed { error, details, .. } => {
            ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, error, details)
        }
        other => {
            tracing::error!("unexpected worker reply {other:?}");
            ApiError::internal("the render worker gave an unexpected answer")
        }
    }
}

pub(super) fn png_response(rendered: Rendered, id: &str, etag: &str, immutable: bool) -> Response {
    let Rendered { image, cache_hit } = rendered;
    let mut response = (StatusCode::OK, image.png).into_response();
    let h = response.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static("image/png"));
    h.insert(
        "x-render-ms",
        header_value(&format!("{:.1}", image.render_ms)),
    );
    h.insert("x-adapter", header_value(&image.adapter));
    h.insert(
        "x-cache",
        HeaderValue::from_static(if cache_hit { "hit" } else { "miss" }),
    );
    h.insert("x-scene-id", header_value(id));
    if image.warnings != "[]" && !image.warnings.is_empty() {
        h.insert("x-warnings", header_value(&image.warnings));
    }
    h.insert(header::ETAG, header_value(etag));
    if immutable {
        h.insert(header::CACHE_CONTROL, HeaderValue::from_static(IMMUTABLE));
    }
    response
}

/// `x-auto` on a render of a scene that uses `"auto"`: what it drew per object, as JSON
/// (`[{"object":"objects[0]","method":"phong","segments":64,"rings":32,"predicted_flip":…}]`):
/// the worker's choice after checking the model against the ground truth
/// (`lab::auto_fit::checked`), kept with the cached render.
pub(super) fn auto_header(
    response: &mut Response,
    kind: ImageKind,
    scene: &crate::scene::Scene,
    auto: &str,
) {
    if kind != ImageKind::Render || !scene.uses_auto() || auto.is_empty() {
        return;
    }
    response.headers_mut().insert("x-auto", header_value(auto));
}

pub async fn render(
    State(state): AppRef,
    headers: HeaderMap,
    Posted(ToRender(v)): Posted<ToRender>,
) -> Result<Response, ApiError> {
    image_response(&state, ImageKind::Render, &headers, &v.id, &v, false).await
}

pub async fn reference(
    State(state): AppRef,
    headers: HeaderMap,
    Posted(ToRender(v)): Posted<ToRender>,
) -> Result<Response, ApiError> {
    image_response(&state, ImageKind::Reference, &headers, &v.id, &v, false).await
}

/// The image of `kind` of a validated scene (from the cache unless the request says
/// `Cache-Control: no-cache`) with its headers, under the id the request named it by: what a
/// posted scene (`POST /api/render`, `/api/reference`), a stored one and a link get
/// (`immutable`: the last two, whose URL names the scene).
pub(super) async fn image_response(
    state: &AppState,
    kind: ImageKind,
    headers: &HeaderMap,
    id: &str,
    v: &Validated,
    immutable: bool,
) -> Result<Response, ApiError> {
    let rendered = state.image(kind, v, !bypass_cache(headers)).await?;
    let auto = rendered.image.auto.clone();
    let mut response = png_response(rendered, id, &state.etag(kind, id), immutable);
    auto_header(&mut response, kind, &v.scene, &auto);
    Ok(response)
}

/// The route of [`linked`] (the rate limit, `guard` in mod.rs, names it too).
pub const LINKED_PATH: &str = "/api/render.png";

/// `GET /api/render.png?scene=<payload>`: the render of the scene a `#scene=` link carries, the
/// payload as the link has it (`crate::scene::link`). The page asks for it before its scripts
/// run (static/early-picture.js: a fragment never reaches the server, so the page's first
/// picture of a link cannot be written into the page as a stored scene's is). The URL names the
/// scene, so the answer is cached like a stored scene's render (`ETag`, immutable). Rate
/// limited like a posted render (`guard` in mod.rs).
pub async fn linked(
    State(state): AppRef,
    headers: HeaderMap,
    Query(query): Query<Vec<(String, String)>>,
) -> Result<Response, ApiError> {
    let Some((_, payload)) = query.into_iter().find(|(k, _)| k == "scene") else {
        return Err(ApiError::at(
            StatusCode::BAD_REQUEST,
            "no scene",
            "$",
            "GET /api/render.png needs ?scene= and a #scene= link's payload",
        ));
    };
    let limits = state.limits.clone();
    let v = blocking(move || {
        let text = crate::scene::link::decode_payload(&payload, limits.max_body_bytes as usize)
            .map_err(|e| match e {
                crate::scene::link::LinkError::TooLarge(n) => super::input::too_large(n as u64),
                e => ApiError::at(StatusCode::BAD_REQUEST, "bad link", "$", e.to_string()),
            })?;
        super::input::scene_request(text.as_bytes(), Some(&limits))
    })
    .await??;
    let etag = state.etag(ImageKind::Render, &v.id);
    if not_modified(&headers, &etag) {
        return Ok(not_modified_response(&etag));
    }
    image_response(&state, ImageKind::Render, &headers, &v.id, &v, true).await
}

/// `POST /api/explain`, `{"scene": {...}, "x": column, "y": row}`: the f64 ground truth at that
/// pixel, term by term (docs/server.md#explain), computed by a worker like `/api/reference`.
pub async fn explain(
    State(state): AppRef,
    Posted(ExplainRequest { v, x, y }): Posted<ExplainRequest>,
) -> Result<Response, ApiError> {
    let (assets, blobs) = state.load_assets(&v).await?;
    let request = Request::Explain {
        scene: v.canonical.clone(),
        assets,
        x,
        y,
    };
    let outcome = state.pool.submit(&request, blobs).await?;
    let Reply::Explained {
        render_ms,
        mut explanation,
    } = outcome.reply
    else {
        return Err(failure(outcome.reply));
    };
    tracing::info!(id = %v.id, x, y, render_ms = format_args!("{render_ms:.1}"), "explained");
    if let Some(object) = explanation.as_object_mut() {
        object.insert("id".into(), json!(v.id));
        object.insert("render_ms".into(), json!(render_ms));
    }
    Ok(Json(explanation).into_response())
}
