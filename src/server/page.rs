//! The playground's page: `GET /` and `GET /s/{id}` (a stored scene opened in it), the static
//! `index.html` with the tags that point it at the content-hashed builds `pkg/manifest.json`
//! names, on `/s/{id}` the stored scene's picture (static/first-picture.js), and on `/` the
//! inline script that asks for a `#scene=` link's picture (static/early-picture.js). Nothing
//! from the request is written into the page but the id of a scene this server stored
//! (checked) and whether it asked for the frame alone (`?frame=1`: the body's class).

use super::error::ApiError;
use super::input;
use super::scenes::stored_scene;
use super::state::{blocking, AppRef, AppState};
use axum::extract::{Path, Query, State};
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

/// What the page opens with, where the server knows it: a stored scene's picture (`/s/{id}`)
/// and the frame-only layout (`?frame=1`).
struct Opening {
    /// A stored scene's id (checked: 16 base64url characters) and its image size.
    picture: Option<(String, u32, u32)>,
    frame: bool,
    /// Whether the page carries static/early-picture.js (`/`, where a `#scene=` link opens).
    early: bool,
}

/// The page's one inline script: a `#scene=` link's picture asked for before the style sheet
/// (the file's header says why). Allowed by its hash in the page's Content-Security-Policy.
const EARLY_PICTURE_JS: &str = include_str!("../../static/early-picture.js");

/// The Content-Security-Policy of a page that carries [`EARLY_PICTURE_JS`]: the server's own,
/// with that script's SHA-256 among the allowed scripts (and no other inline script).
fn early_picture_policy() -> &'static str {
    static POLICY: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    POLICY.get_or_init(|| {
        use base64::Engine as _;
        use sha2::Digest as _;
        let hash = base64::engine::general_purpose::STANDARD
            .encode(sha2::Sha256::digest(EARLY_PICTURE_JS.as_bytes()));
        super::CONTENT_SECURITY_POLICY.replacen(
            "script-src 'self' 'wasm-unsafe-eval'",
            &format!("script-src 'self' 'wasm-unsafe-eval' 'sha256-{hash}'"),
            1,
        )
    })
}

/// The page's query, as pairs: any query is accepted (a repeated or unknown parameter is not an
/// error for a page), and `?frame=1` asks for the frame-only page (docs/playground.md), read as
/// the page's script reads it (`URLSearchParams.get`: the first `frame`).
pub type PageQuery = Vec<(String, String)>;

fn frame_only(query: &PageQuery) -> bool {
    query
        .iter()
        .find(|(k, _)| k == "frame")
        .is_some_and(|(_, v)| v == "1")
}

/// The page. With a stored scene's picture it carries, before the first script, a
/// `<link rel="preload">` of its render, and where the frame will be, the `img#first-picture`
/// of it with its label (static/first-picture.js sizes it and takes it away when the live
/// frame is ready): the picture is painted as soon as it and the style sheet have arrived,
/// whatever the scripts are doing. `?frame=1` gives the body its `frame` class here, so that
/// the frame-only layout is the first one painted.
async fn index_html(state: &AppState, opening: &Opening) -> Response {
    let mut page = match state.site.read("index.html").await {
        Some(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
        None => super::FALLBACK_INDEX.to_string(),
    };
    if let Some(manifest) = state.site.read("pkg/manifest.json").await {
        if let Some(at) = page.find("</head>") {
            page.insert_str(at, &build_tags(&manifest));
        }
    }
    if opening.frame {
        page = page.replacen("<body ", "<body class=\"frame\" ", 1);
    }
    if opening.early {
        // Before the style sheet: a script after it would wait for it.
        let at = ["<link rel=\"stylesheet\"", "<script", "</head>"]
            .iter()
            .find_map(|tag| page.find(tag));
        if let Some(at) = at {
            page.insert_str(at, &format!("<script>{EARLY_PICTURE_JS}</script>\n"));
        }
    }
    if let Some((id, width, height)) = &opening.picture {
        if input::is_scene_id(id) {
            // Before the first script, so the fetch starts before the modules are asked for.
            if let Some(at) = page.find("<script").or_else(|| page.find("</head>")) {
                page.insert_str(at, &preload_tag(id));
            }
            // The frame-only page: beside the canvas, at the top left; else in the frame's slot.
            let (anchor, after) = if opening.frame {
                ("<canvas id=\"view\"", "</canvas>")
            } else {
                ("<div id=\"canvas-slot\"", ">")
            };
            if let Some(at) = page.find(anchor) {
                if let Some(end) = page[at..].find(after) {
                    page.insert_str(at + end + after.len(), &picture_tags(id, *width, *height));
                }
            }
        }
    }
    let mut response = (StatusCode::OK, page).into_response();
    let h = response.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/html; charset=utf-8"),
    );
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    if opening.early {
        h.insert(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(early_picture_policy()),
        );
    }
    response
}

/// The first picture's preload on `/s/{id}`, before the scripts.
fn preload_tag(id: &str) -> String {
    format!(
        "<link rel=\"preload\" as=\"image\" fetchpriority=\"high\" href=\"/api/scenes/{id}/render.png\">\n"
    )
}

/// The first picture on `/s/{id}`: the stored scene's render at the scene's size, labelled as
/// the server's (the same words static/first-picture.js writes for a posted scene's).
fn picture_tags(id: &str, width: u32, height: u32) -> String {
    format!(
        "<img id=\"first-picture\" src=\"/api/scenes/{id}/render.png\" width=\"{width}\" height=\"{height}\" \
         alt=\"the server's render of this scene, shown until the live frame is ready\" data-source=\"server\" \
         elementtiming=\"first-picture\" fetchpriority=\"high\">\
         <span id=\"first-picture-label\" title=\"{LABEL_TITLE}\">{LABEL}</span>"
    )
}

/// The first picture's label and its title: static/first-picture.js writes the same two for a
/// posted scene's picture (the browser suite's first-picture check reads both pages' labels).
const LABEL: &str = "the server's render · starting the live frame…";
const LABEL_TITLE: &str = "Drawn by the server (the same WGSL on its software adapter); the live frame, drawn by this browser, replaces it when it is ready.";

pub async fn index(State(state): AppRef, Query(query): Query<PageQuery>) -> Response {
    let opening = Opening {
        picture: None,
        frame: frame_only(&query),
        early: true,
    };
    index_html(&state, &opening).await
}

/// The playground opened on a stored scene: the same static page (it reads the id from its
/// own URL) with its render preloaded. Nothing from the request is written into it but the id
/// of a scene this server stored (16 base64url characters, checked).
pub async fn shared_scene(
    State(state): AppRef,
    Path(id): Path<String>,
    Query(query): Query<PageQuery>,
) -> Result<Response, ApiError> {
    // An unknown id still gets the page (with a 404 status): the page says in one line that
    // no such scene is stored and opens the default scene (`?frame=1`: the line alone), rather
    // than a person meeting raw JSON (docs/playground.md).
    let frame = frame_only(&query);
    match stored_scene(&state, &id).await {
        Ok(body) => {
            // The picture's size is the scene's (a stored scene parses; one that does not under
            // this server's limits gets no picture, and its render says why).
            let limits = state.limits.clone();
            let size = blocking(move || input::scene_request(&body, Some(&limits)))
                .await
                .ok()
                .and_then(Result::ok)
                .map(|v| (v.scene.image.width, v.scene.image.height));
            let opening = Opening {
                picture: size.map(|(w, h)| (id, w, h)),
                frame,
                early: false,
            };
            Ok(index_html(&state, &opening).await)
        }
        Err(e) if e.status == StatusCode::NOT_FOUND => {
            let opening = Opening {
                picture: None,
                frame,
                early: false,
            };
            let mut page = index_html(&state, &opening).await;
            *page.status_mut() = StatusCode::NOT_FOUND;
            Ok(page)
        }
        Err(e) => Err(e),
    }
}
