//! The playground's files: embedded in the binary when it is built (`rust-embed`: the page, the
//! wasm and glue, the bundles, and the brotli and gzip copies `scripts/build-web` wrote beside
//! them), or read from a directory given with `--static DIR` (development: a rebuilt wasm is
//! served without rebuilding the server). Either way a client that accepts brotli or gzip gets
//! the precompressed copy with `Content-Encoding`; the router compresses the rest as it sends it
//! and adds `Vary` (docs/server.md#the-site).

use axum::extract::Request;
use axum::http::{header, HeaderMap, HeaderValue, Method, StatusCode};
use axum::response::{IntoResponse, Response};
use std::borrow::Cow;
use std::path::PathBuf;

#[derive(rust_embed::Embed)]
#[folder = "static/"]
#[exclude = "*.tmp.*"]
struct Embedded;

/// Where the site's files come from.
#[derive(Clone, Debug)]
pub enum Site {
    /// Built into the binary.
    Embedded,
    /// `--static DIR`.
    Dir(PathBuf),
}

/// The file the renderer cannot run without: a site that lacks it was built before
/// `scripts/build-web` ran.
pub const RENDERER_WASM: &str = "pkg/shadelab_web_bg.wasm";

impl Site {
    /// A file of the site by its path below the root (`index.html`, `pkg/manifest.json`).
    pub async fn read(&self, path: &str) -> Option<Cow<'static, [u8]>> {
        match self {
            Site::Embedded => Embedded::get(path).map(|f| f.data),
            Site::Dir(dir) => tokio::fs::read(dir.join(path)).await.ok().map(Cow::Owned),
        }
    }

    pub fn has(&self, path: &str) -> bool {
        match self {
            Site::Embedded => Embedded::get(path).is_some(),
            Site::Dir(dir) => dir.join(path).is_file(),
        }
    }

    /// For the start-up log line.
    pub fn describe(&self) -> String {
        match self {
            Site::Embedded => format!("embedded ({} files)", Embedded::iter().count()),
            Site::Dir(dir) => dir.display().to_string(),
        }
    }
}

/// Which precompressed copy to send: brotli, then gzip, when `Accept-Encoding` accepts it
/// (q = 0 refuses); `None` for the file itself.
fn accepted(headers: &HeaderMap, encoding: &str) -> bool {
    headers
        .get_all(header::ACCEPT_ENCODING)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .any(|item| {
            let mut parts = item.split(';').map(str::trim);
            let name = parts.next().unwrap_or("");
            let refused = parts.any(|p| {
                p.strip_prefix("q=")
                    .and_then(|q| q.parse::<f32>().ok())
                    .is_some_and(|q| q <= 0.0)
            });
            (name.eq_ignore_ascii_case(encoding) || name == "*") && !refused
        })
}

/// A file of the embedded site, as `ServeDir` answers one from a directory: its type, an ETag
/// (its SHA-256) answered 304 on `If-None-Match`, the brotli or gzip copy when accepted, HEAD
/// without the body; anything else is the API's JSON 404.
pub async fn serve_embedded(request: Request) -> Response {
    if !matches!(*request.method(), Method::GET | Method::HEAD) {
        return super::error::method_not_allowed().await.into_response();
    }
    let path = request.uri().path().trim_start_matches('/');
    let Some(file) = Embedded::get(path).filter(|_| !path.is_empty() && !path.ends_with('/'))
    else {
        return super::error::not_found().await.into_response();
    };
    let etag = format!(
        "\"{}\"",
        file.metadata
            .sha256_hash()
            .iter()
            .take(16)
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
    );
    let headers = request.headers();
    let fresh = headers
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.split(',').any(|t| t.trim() == etag || t.trim() == "*"));
    let mut response = if fresh {
        StatusCode::NOT_MODIFIED.into_response()
    } else {
        let copy = [("br", ".br"), ("gzip", ".gz")]
            .into_iter()
            .filter(|(encoding, _)| accepted(headers, encoding))
            .find_map(|(encoding, ext)| {
                Embedded::get(&format!("{path}{ext}")).map(|f| (Some(encoding), f.data))
            });
        let (encoding, data) = copy.unwrap_or((None, file.data));
        let length = HeaderValue::from(data.len());
        let body = if *request.method() == Method::HEAD {
            axum::body::Body::empty()
        } else {
            axum::body::Body::from(data)
        };
        let mut response = (StatusCode::OK, body).into_response();
        // HEAD too: the length of what GET would send.
        response
            .headers_mut()
            .insert(header::CONTENT_LENGTH, length);
        if let Some(encoding) = encoding {
            response
                .headers_mut()
                .insert(header::CONTENT_ENCODING, HeaderValue::from_static(encoding));
        }
        response
    };
    let h = response.headers_mut();
    if let Ok(v) = HeaderValue::from_str(&etag) {
        h.insert(header::ETAG, v);
    }
    if let Ok(v) = HeaderValue::from_str(file.metadata.mimetype()) {
        h.insert(header::CONTENT_TYPE, v);
    }
    response
}
