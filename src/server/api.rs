//! The HTTP routes of `docs/server.md`: a thin layer over the scene parser, the store and the
//! worker pool. Handlers check and parse; workers render; the store keeps.

use super::config::Limits;
use super::error::ApiError;
use super::input::{self, Validated};
use super::pool::Pool;
use super::protocol::{AssetKind, Detail, Reply, Request};
use super::rate::RateLimiter;
use super::store::{CachedRender, Store};
use super::telemetry::{Snapshot, Telemetry};
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use base64::Engine as _;
use serde_json::json;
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

/// `Cache-Control` of the id routes: the content behind an id never changes.
const IMMUTABLE: &str = "public, max-age=31536000, immutable";

/// Runs CPU-bound work (parsing, naga validation, SQLite) off the async threads.
pub(super) async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f).await.map_err(|e| {
        tracing::error!("a blocking task failed: {e}");
        ApiError::internal("a server task failed")
    })
}

/// Whether `If-None-Match` names `etag` (or `*`).
fn not_modified(headers: &HeaderMap, etag: &str) -> bool {
    let Some(value) = headers
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
    else {
        return false;
    };
    value
        .split(',')
        .map(str::trim)
        .any(|tag| tag == "*" || tag.strip_prefix("W/").unwrap_or(tag) == etag)
}

/// JSON with every character outside printable ASCII written as `\uXXXX` (surrogate pairs
/// beyond the BMP), so that it is a valid header value whatever the messages hold
/// (`x-warnings`: `JSON.parse` reads it back unchanged).
pub(crate) fn ascii_json(value: &serde_json::Value) -> String {
    let mut out = String::new();
    for c in value.to_string().chars() {
        if c.is_ascii() && !c.is_ascii_control() {
            out.push(c);
        } else {
            let mut units = [0u16; 2];
            for unit in c.encode_utf16(&mut units) {
                out.push_str(&format!("\\u{unit:04x}"));
            }
        }
    }
    out
}

fn header_value(text: &str) -> HeaderValue {
    HeaderValue::from_str(text).unwrap_or_else(|_| HeaderValue::from_static("unknown"))
}

fn not_modified_response(etag: &str) -> Response {
    let mut response = StatusCode::NOT_MODIFIED.into_response();
    response
        .headers_mut()
        .insert(header::ETAG, header_value(etag));
    response
        .headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static(IMMUTABLE));
    response
}

/// Whether the client asked to bypass the render cache (`Cache-Control: no-cache`).
fn bypass_cache(headers: &HeaderMap) -> bool {
    headers
        .get(header::CACHE_CONTROL)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.contains("no-cache") || v.contains("no-store"))
}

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
    cache_hit: bool,
}

impl AppState {
    fn etag(&self, kind: ImageKind, id: &str) -> String {
        format!("\"{}-{id}-{}\"", kind.name(), self.renderer_version)
    }

    /// The bytes of every asset a scene names, or 422 at the first missing one.
    async fn load_assets(&self, v: &Validated) -> Result<(Vec<String>, Vec<Vec<u8>>), ApiError> {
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
                    None => {
                        return Err(ApiError::invalid(
                            "unknown asset",
                            vec![Detail::new(
                                path,
                                format!(
                                    "no uploaded asset `{src}`; upload it with POST /api/assets"
                                ),
                            )],
                        ))
                    }
                }
            }
            Ok((names, blobs))
        })
        .await?
    }

    /// Fails if any asset the scene names is not in the store.
    async fn require_assets(&self, v: &Validated) -> Result<(), ApiError> {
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
        let (render_ms, warnings, auto, png) =
            match (outcome.reply, outcome.blobs.into_iter().next()) {
                (
                    Reply::Image {
                        render_ms,
                        warnings,
                        auto,
                    },
                    Some(png),
                ) => (render_ms, warnings, auto, png),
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
        let store = self.store.clone();
        let cached = image.clone();
        // Caching is best effort and off the response's path.
        tokio::task::spawn_blocking(move || {
            if let Err(e) = store.put_render(&key, &cached) {
                tracing::warn!("render cache write failed: {e}");
            }
        });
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
fn failure(reply: Reply) -> ApiError {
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

fn png_response(rendered: Rendered, id: &str, etag: &str, immutable: bool) -> Response {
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
fn auto_header(response: &mut Response, kind: ImageKind, scene: &crate::scene::Scene, auto: &str) {
    if kind != ImageKind::Render || !scene.uses_auto() || auto.is_empty() {
        return;
    }
    response.headers_mut().insert("x-auto", header_value(auto));
}

/// The JSON body of a render-like request as a validated scene, within the render limits.
async fn scene_for_render(
    state: &AppState,
    headers: &HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Validated, ApiError> {
    input::require_json(headers)?;
    let bytes = input::body(body, state.limits.max_body_bytes)?;
    let limits = state.limits.clone();
    blocking(move || input::scene_request(&bytes, Some(&limits))).await?
}

// ---- Routes --------------------------------------------------------------------------------

pub async fn render(
    State(state): AppRef,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    posted_image(state, ImageKind::Render, headers, body).await
}

pub async fn reference(
    State(state): AppRef,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    posted_image(state, ImageKind::Reference, headers, body).await
}

/// `POST /api/render` and `/api/reference`: the posted scene's image of `kind`, from the cache
/// unless the request says `Cache-Control: no-cache`.
async fn posted_image(
    state: Arc<AppState>,
    kind: ImageKind,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let v = scene_for_render(&state, &headers, body).await?;
    let rendered = state.image(kind, &v, !bypass_cache(&headers)).await?;
    let auto = rendered.image.auto.clone();
    let mut response = png_response(rendered, &v.id, &state.etag(kind, &v.id), false);
    auto_header(&mut response, kind, &v.scene, &auto);
    Ok(response)
}

/// `{"scene": {...}, "png": "<base64 PNG, or a data:image/png;base64, URL>"}`.
pub async fn compare(
    State(state): AppRef,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    input::require_json(&headers)?;
    let bytes = input::body(body, state.limits.max_body_bytes)?;
    let limits = state.limits.clone();
    let (v, png) = blocking(move || input::compare_request(&bytes, &limits)).await??;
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

/// `POST /api/explain`, `{"scene": {...}, "x": column, "y": row}`: the f64 ground truth at that
/// pixel, term by term (docs/server.md#explain), computed by a worker like `/api/reference`.
pub async fn explain(
    State(state): AppRef,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    input::require_json(&headers)?;
    let bytes = input::body(body, state.limits.max_body_bytes)?;
    let limits = state.limits.clone();
    let (v, x, y) = blocking(move || input::explain_request(&bytes, &limits)).await??;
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

/// Stores a scene: 201 when this request stored it, 200 when it was stored already.
pub async fn post_scene(
    State(state): AppRef,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    input::require_json(&headers)?;
    let bytes = input::body(body, state.limits.max_body_bytes)?;
    let checked = bytes.clone();
    let v = blocking(move || input::scene_request(&checked, None)).await??;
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

async fn stored_scene(state: &AppState, id: &str) -> Result<Vec<u8>, ApiError> {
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
    let rendered = state.image(kind, &v, !bypass_cache(&headers)).await?;
    let auto = rendered.image.auto.clone();
    let mut response = png_response(rendered, &id, &etag, true);
    auto_header(&mut response, kind, &v.scene, &auto);
    Ok(response)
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

/// What `scripts/build-web` wrote into `pkg/manifest.json`: the content-hashed copies of the
/// built files (docs/server.md#caching), the renderer's per browser path.
#[derive(serde::Deserialize)]
struct Manifest {
    imports: std::collections::BTreeMap<String, String>,
    renderers: std::collections::BTreeMap<String, ManifestRenderer>,
}

#[derive(serde::Deserialize)]
struct ManifestRenderer {
    wasm: String,
    module: String,
}

/// A URL path safe to write into an attribute as it is.
fn plain_path(p: &str) -> bool {
    p.starts_with('/')
        && p.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"/_.-".contains(&b))
}

/// The tags that point the page at the hashed copies the manifest names: one `meta` per
/// renderer build (its glue and its wasm; static/renderer.js fetches the one the browser can
/// run, so nothing is preloaded that is not used) and the editor bundle's name. Empty without
/// a manifest, or with one that is not plain paths and plain build names.
fn build_tags(manifest: &[u8]) -> String {
    let Ok(m) = serde_json::from_slice::<Manifest>(manifest) else {
        return String::new();
    };
    let editor = m.imports.get("/editor.bundle.js");
    let paths = m
        .renderers
        .values()
        .flat_map(|r| [&r.module, &r.wasm])
        .chain(editor);
    let names = m.renderers.keys().all(|k| {
        !k.is_empty()
            && k.bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit())
    });
    if !names || !paths.into_iter().all(|p| plain_path(p)) {
        return String::new();
    }
    let mut tags = String::new();
    for (backend, r) in &m.renderers {
        tags.push_str(&format!(
            "<meta name=\"shadelab-renderer\" data-backend=\"{backend}\" data-module=\"{}\" data-wasm=\"{}\">\n",
            r.module, r.wasm
        ));
    }
    if let Some(editor) = editor {
        tags.push_str(&format!(
            "<meta name=\"shadelab-editor\" content=\"{editor}\">\n"
        ));
    }
    tags
}

async fn index_html(state: &AppState) -> Response {
    let mut page = match state.site.read("index.html").await {
        Some(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
        None => super::FALLBACK_INDEX.to_string(),
    };
    if let Some(manifest) = state.site.read("pkg/manifest.json").await {
        if let Some(at) = page.find("</head>") {
            page.insert_str(at, &build_tags(&manifest));
        }
    }
    let mut response = (StatusCode::OK, page).into_response();
    let h = response.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/html; charset=utf-8"),
    );
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    response
}

pub async fn index(State(state): AppRef) -> Response {
    index_html(&state).await
}

/// The playground opened on a stored scene: the same static page (it reads the id from its
/// own URL); nothing from the request is written into it.
pub async fn shared_scene(
    State(state): AppRef,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    // An unknown id still gets the page (with a 404 status): the page says in one line that
    // no such scene is stored and opens the default scene (`?frame=1`: the line alone), rather
    // than a person meeting raw JSON (docs/playground.md).
    match stored_scene(&state, &id).await {
        Ok(_) => Ok(index_html(&state).await),
        Err(e) if e.status == StatusCode::NOT_FOUND => {
            let mut page = index_html(&state).await;
            *page.status_mut() = StatusCode::NOT_FOUND;
            Ok(page)
        }
        Err(e) => Err(e),
    }
}

pub async fn not_found() -> ApiError {
    ApiError::not_found("no such route or file")
}

pub async fn method_not_allowed() -> ApiError {
    ApiError::at(
        StatusCode::METHOD_NOT_ALLOWED,
        "method not allowed",
        "$",
        "this route does not take that method; see docs/server.md",
    )
}
