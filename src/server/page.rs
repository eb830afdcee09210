//! The playground's page: `GET /` and `GET /s/{id}` (a stored scene opened in it), the static
//! `index.html` with the tags that point it at the content-hashed builds `pkg/manifest.json`
//! names. Nothing from the request is written into the page.

use super::error::ApiError;
use super::input;
use super::scenes::stored_scene;
use super::state::{AppRef, AppState};
use axum::extract::{Path, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};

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

/// The page; `preload`, a stored scene's id (checked: 16 base64url characters), adds a
/// `<link rel="preload">` of its render so that the first picture (static/first-picture.js)
/// is on its way while the page's scripts load.
async fn index_html(state: &AppState, preload: Option<&str>) -> Response {
    let mut page = match state.site.read("index.html").await {
        Some(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
        None => super::FALLBACK_INDEX.to_string(),
    };
    if let Some(manifest) = state.site.read("pkg/manifest.json").await {
        if let Some(at) = page.find("</head>") {
            page.insert_str(at, &build_tags(&manifest));
        }
    }
    if let Some(id) = preload.filter(|id| input::is_scene_id(id)) {
        // Before the first script, so the fetch starts before the modules are asked for.
        if let Some(at) = page.find("<script").or_else(|| page.find("</head>")) {
            page.insert_str(at, &preload_tag(id));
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

/// The first picture's preload on `/s/{id}`, before the scripts: the PNG the page's first
/// script shows as an `Image` of the same URL.
fn preload_tag(id: &str) -> String {
    format!(
        "<link rel=\"preload\" as=\"image\" fetchpriority=\"high\" href=\"/api/scenes/{id}/render.png\">\n"
    )
}

pub async fn index(State(state): AppRef) -> Response {
    index_html(&state, None).await
}

/// The playground opened on a stored scene: the same static page (it reads the id from its
/// own URL) with its render preloaded. Nothing from the request is written into it but the id
/// of a scene this server stored (16 base64url characters, checked).
pub async fn shared_scene(
    State(state): AppRef,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    // An unknown id still gets the page (with a 404 status): the page says in one line that
    // no such scene is stored and opens the default scene (`?frame=1`: the line alone), rather
    // than a person meeting raw JSON (docs/playground.md).
    match stored_scene(&state, &id).await {
        Ok(_) => Ok(index_html(&state, Some(&id)).await),
        Err(e) if e.status == StatusCode::NOT_FOUND => {
            let mut page = index_html(&state, None).await;
            *page.status_mut() = StatusCode::NOT_FOUND;
            Ok(page)
        }
        Err(e) => Err(e),
    }
}
