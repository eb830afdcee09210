//! The playground's Lab routes (`docs/playground.md`, "Lab tab"):
//!
//! - `GET /lab/{path}`: a `shadelab lab` output directory, served read-only (`--lab DIR`);
//! - `GET /api/lab`: what the lab directory holds (its charts' sidecars);
//! - `POST /api/lab/chart`: rows of a sweep in, the lab's tiny-skia chart and its marker
//!   centres out.

use super::error::ApiError;
use super::state::{blocking, AppRef, AppState};
use axum::extract::{Path, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};
use std::path::{Component, PathBuf};

/// Whether this server has `POST /api/lab/chart` (the lab's tiny-skia chart code); the page
/// asks `/api/lab` before drawing a sweep's chart.
const CHART_ROUTE: bool = true;

/// The policy of a served `report.html`: its inline styles and the lab's own images, nothing
/// else (no scripts, no connections, no frames, no forms).
pub const REPORT_POLICY: &str = "default-src 'none'; style-src 'unsafe-inline'; img-src 'self'; \
     base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

/// The content type of a file the lab writes, by its extension; other files are not served.
fn lab_content_type(path: &std::path::Path) -> Option<&'static str> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    Some(match ext.as_str() {
        "png" => "image/png",
        "json" => "application/json",
        "csv" => "text/csv; charset=utf-8",
        "html" => "text/html; charset=utf-8",
        "md" | "txt" => "text/plain; charset=utf-8",
        _ => return None,
    })
}

/// `path` (as the URL gives it, percent-decoded) as a path inside `root`, or why not: only
/// plain names, no `..`, no absolute paths, no hidden files, and after resolving symbolic
/// links still inside `root`.
fn lab_path(root: &std::path::Path, path: &str) -> Result<PathBuf, ApiError> {
    let refused = |why: &str| ApiError::at(StatusCode::BAD_REQUEST, "path refused", "$", why);
    let relative = std::path::Path::new(path);
    let mut clean = PathBuf::new();
    for component in relative.components() {
        match component {
            Component::Normal(name) if !name.to_string_lossy().starts_with('.') => clean.push(name),
            Component::CurDir => {}
            Component::ParentDir => return Err(refused("`..` is not allowed in /lab/ paths")),
            _ => return Err(refused("only plain file names under the lab directory")),
        }
    }
    if path.contains('\\') || path.contains('\0') {
        return Err(refused("only plain file names under the lab directory"));
    }
    let full = root.join(&clean);
    let resolved = full
        .canonicalize()
        .map_err(|_| ApiError::not_found("no such file in the lab directory"))?;
    if !resolved.starts_with(root) {
        return Err(refused("the path leads outside the lab directory"));
    }
    Ok(resolved)
}

/// `GET /lab/{path}`: a file of the served lab directory (results.json, results.csv,
/// report.html, charts/*.png and *.json, images/*.png), `no-cache` (a new run replaces them).
pub async fn lab_file(
    State(state): AppRef,
    Path(path): Path<String>,
) -> Result<Response, ApiError> {
    let Some(root) = state.lab_dir.clone() else {
        return Err(ApiError::not_found(
            "no lab report is served: run `shadelab lab --suite quick`, then \
             `shadelab serve --lab lab-out`",
        ));
    };
    let file = lab_path(&root, &path)?;
    let Some(content_type) = lab_content_type(&file) else {
        return Err(ApiError::not_found(
            "the lab directory serves .png, .json, .csv, .html, .md and .txt files only",
        ));
    };
    let bytes = match tokio::fs::read(&file).await {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::IsADirectory => {
            return Err(ApiError::not_found("a directory, not a file"))
        }
        Err(_) => return Err(ApiError::not_found("no such file in the lab directory")),
    };
    let mut response = (StatusCode::OK, bytes).into_response();
    let h = response.headers_mut();
    h.insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    if content_type.starts_with("text/html") {
        // report.html is one file with its own <style> and no scripts: allow exactly that.
        h.insert(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(REPORT_POLICY),
        );
    }
    Ok(response)
}

/// `GET /api/lab`: whether a lab report is served, and its charts (`charts/*.png`, each with
/// its marker sidecar `charts/NAME.json` when there is one), by name.
pub async fn lab_index(State(state): AppRef) -> Result<Response, ApiError> {
    let Some(root) = state.lab_dir.clone() else {
        return Ok(Json(json!({
            "served": false,
            "chart": CHART_ROUTE,
            "how": "run `shadelab lab --suite quick`, then `shadelab serve --lab lab-out`",
        }))
        .into_response());
    };
    let charts = blocking(move || {
        let mut charts = Vec::new();
        if let Ok(entries) = std::fs::read_dir(root.join("charts")) {
            for entry in entries.flatten() {
                let path = entry.path();
                let (Some(stem), Some("png")) = (
                    path.file_stem().and_then(|s| s.to_str()),
                    path.extension().and_then(|e| e.to_str()),
                ) else {
                    continue;
                };
                if stem.starts_with('.') {
                    continue;
                }
                let sidecar = path.with_extension("json").is_file();
                charts.push(json!({
                    "name": stem,
                    "png": format!("/lab/charts/{stem}.png"),
                    "sidecar": sidecar.then(|| format!("/lab/charts/{stem}.json")),
                }));
            }
        }
        charts.sort_by_key(|c| c["name"].as_str().unwrap_or_default().to_string());
        let has_results = root.join("results.json").is_file();
        (charts, has_results)
    })
    .await?;
    let mut response = Json(json!({
        "served": true,
        "chart": CHART_ROUTE,
        "results": charts.1.then_some("/lab/results.json"),
        "report": "/lab/report.html",
        "charts": charts.0,
    }))
    .into_response();
    response
        .headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    Ok(response)
}

/// What `/api/info` says about the lab directory.
pub fn info(state: &AppState) -> Value {
    match &state.lab_dir {
        Some(_) => json!({ "served": true, "results": "/lab/results.json" }),
        None => json!({ "served": false }),
    }
}
