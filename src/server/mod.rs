//! `shadelab serve`: the playground's home, the reference renderer for anyone who POSTs a
//! scene, and the store behind shareable URLs (see `docs/server.md`).
//!
//! - the routes, each a thin layer over the scene parser, the store and the pool, cut by
//!   resource: [`render`] (`/api/render`, `/api/reference`, `/api/explain`, and the cache-or-worker
//!   path every image takes), [`compare`], [`scenes`], [`assets`], [`status`] (health, info,
//!   metrics), [`page`] (`/` and `/s/{id}`), [`lab`] and [`lab_chart`] (the Lab tab's);
//! - [`state`]: what every route shares; [`extract`]: `Posted<T>`, the one way a route takes a
//!   JSON body (the `Content-Type`, the body limit, the parse off the async threads);
//!   [`respond`]: the headers routes share (ETags, immutable caching);
//! - [`input`]: request bodies to validated scenes, one status per kind of fault;
//! - [`pool`] and [`worker`]: renders in separate `shadelab worker` processes over pipes
//!   ([`protocol`]), each with a deadline, so a hung or crashing render costs one worker;
//! - [`store`]: scenes and assets in SQLite (the data directory) or PostgreSQL, the render
//!   cache in the data directory;
//! - [`rate`], [`telemetry`]: per-client token buckets; Prometheus metrics;
//! - [`config`]: the command line and the limits; [`error`]: the JSON error body every route
//!   answers with, and the answers to unknown routes and methods;
//! - [`site`]: the embedded page, wasm and bundles (precompressed copies served as asked);
//! - this module: start-up, the router, and the middleware every request passes (request id,
//!   tracing span, metrics, security headers, same-origin and rate checks).

pub mod assets;
pub mod compare;
pub mod config;
pub mod error;
pub mod extract;
pub mod input;
pub mod lab;
pub mod lab_chart;
pub mod page;
pub mod pool;
pub mod protocol;
pub mod rate;
pub mod render;
pub mod respond;
pub mod scenes;
pub mod site;
pub mod state;
pub mod status;
pub mod store;
pub mod telemetry;
pub mod worker;

pub use config::{Limits, ServeArgs};
pub use worker::WorkerArgs;

use anyhow::Context as _;
use axum::extract::{ConnectInfo, DefaultBodyLimit, MatchedPath, Request, State};
use axum::http::{header, HeaderValue, Method, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use base64::Engine as _;
use error::ApiError;
use sha2::Digest as _;
use state::AppState;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tracing::Instrument as _;

/// The page served at `/` and `/s/{id}` when the static directory has no `index.html`.
pub const FALLBACK_INDEX: &str = include_str!("../../static/index.html");

/// The Content-Security-Policy of every response: only this origin's scripts (and WASM), no
/// inline script or style, no plugins, requests only to this origin.
pub const CONTENT_SECURITY_POLICY: &str =
    "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; \
     style-src 'self'; img-src 'self' data: blob:; connect-src 'self'; worker-src 'self' blob:; \
     object-src 'none'; base-uri 'none'; form-action 'self'";

/// The WGSL the renderer compiles; part of the renderer version (add new shader files here).
const WGSL_SOURCES: &[&str] = &[crate::gpu::shader::PHONG_WGSL];

/// What produced a render: the crate version and a hash of the shader sources and adapter.
/// A change to any of them changes every render cache key and ETag.
pub fn renderer_version(adapter: &str) -> String {
    let mut hash = sha2::Sha256::new();
    for source in WGSL_SOURCES {
        hash.update(source.as_bytes());
        hash.update([0]);
    }
    hash.update(adapter.as_bytes());
    let digest = hash.finalize();
    let short = base64::engine::general_purpose::URL_SAFE_NO_PAD.encode(&digest[..9]);
    format!("{}-{short}", env!("CARGO_PKG_VERSION"))
}

/// Runs the server until SIGINT or SIGTERM.
pub fn serve(args: ServeArgs) -> anyhow::Result<()> {
    init_tracing();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        // naga's validation recurses with the shader's nesting (bounded by its parser); give
        // the blocking threads that run it room.
        .thread_stack_size(8 << 20)
        .build()
        .context("starting the async runtime")?;
    runtime.block_on(run(args))
}

/// The hidden `shadelab worker` subcommand.
pub fn run_worker(args: WorkerArgs) -> anyhow::Result<()> {
    worker::run(args)
}

fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_env("SHADELAB_LOG")
        .unwrap_or_else(|_| EnvFilter::new("shadelab=info,tower_http=warn"));
    let subscriber = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .finish();
    // `log` records (wgpu's) go to env_logger, which main installed; a second call is a no-op.
    let _ = tracing::subscriber::set_global_default(subscriber);
}

async fn run(args: ServeArgs) -> anyhow::Result<()> {
    let spec = store::StoreSpec::parse(args.store.as_deref())?;
    // Blocking: the PostgreSQL driver runs its own runtime, which may not start inside this one.
    let (data, cache_bytes, cache) = (args.data.clone(), args.cache_bytes, args.render_cache);
    let store = Arc::new(
        tokio::task::spawn_blocking(move || {
            store::Store::open_with(&spec, cache, &data, cache_bytes)
        })
        .await
        .context("opening the store")?
        .with_context(|| format!("opening the store (data directory {})", args.data.display()))?,
    );
    let listener = tokio::net::TcpListener::bind(args.addr)
        .await
        .with_context(|| format!("binding {}", args.addr))?;
    let addr = listener.local_addr()?;
    let telemetry = Arc::new(telemetry::Telemetry::default());
    let limits = args.limits();
    let pool = pool::Pool::start(
        pool::PoolConfig {
            exe: worker_executable()?,
            adapter: args.adapter.clone(),
            workers: limits.workers,
            queue: limits.queue_length,
            deadline: args.render_timeout,
            auto_check: args.auto_check,
            max_jobs_per_worker: args.worker_max_jobs.max(1),
        },
        telemetry.clone(),
    )
    .await?;
    let state = Arc::new(AppState {
        store,
        renderer_version: renderer_version(pool.adapter()),
        pool,
        rate: rate::RateLimiter::new(args.rate, args.burst).trusting(args.trust_proxy.clone()),
        limits,
        telemetry,
        site: args.site(),
        lab_dir: match args.lab_dir().map_err(anyhow::Error::msg)? {
            Some(dir) => Some(
                dir.canonicalize()
                    .with_context(|| format!("the lab directory {}", dir.display()))?,
            ),
            None => None,
        },
    });
    tracing::info!(
        %addr,
        adapter = state.pool.adapter(),
        workers = state.limits.workers,
        data = %args.data.display(),
        store = %format!("{} {}", state.store.records().kind(), state.store.records().location()),
        site = %state.site.describe(),
        lab = %state.lab_dir.as_ref().map_or("none".into(), |d| d.display().to_string()),
        "shadelab serving"
    );
    if !state.site.has(site::RENDERER_WASM) {
        tracing::warn!(
            "the site ({}) has no {}: the page will load but cannot render; run \
             scripts/build-web (and rebuild, for the embedded site)",
            state.site.describe(),
            site::RENDERER_WASM
        );
    }
    // The readiness signal scripts and tests wait for: workers are up and the port is open.
    println!("shadelab: listening on http://{addr}");
    use std::io::Write as _;
    let _ = std::io::stdout().flush();
    axum::serve(
        listener,
        router(state).into_make_service_with_connect_info::<SocketAddr>(),
    )
    .with_graceful_shutdown(shutdown_signal())
    .await
    .context("serving")?;
    tracing::info!("shut down");
    Ok(())
}

/// The binary workers run: this very executable. `/proc/self/exe` names the running file even
/// if its path has since been replaced (a rebuild while serving), so server and workers always
/// speak the same protocol.
fn worker_executable() -> anyhow::Result<std::path::PathBuf> {
    let proc_exe = std::path::PathBuf::from("/proc/self/exe");
    if proc_exe.exists() {
        return Ok(proc_exe);
    }
    std::env::current_exe().context("finding the shadelab binary for workers")
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    tokio::select! { _ = ctrl_c => {}, _ = term => {} }
}

pub fn router(state: Arc<AppState>) -> Router {
    let body_limit = DefaultBodyLimit::max(state.limits.max_body_bytes as usize);
    let asset_limit = DefaultBodyLimit::max(state.limits.max_asset_bytes as usize);
    // The playground's files (`site`): the built ones (wasm, glue, editor bundle) as the brotli
    // or gzip copies `scripts/build-web` writes beside them, when the client accepts them; the
    // rest (the app scripts, the page, styles) compressed as they are sent. Either way with
    // `Content-Encoding` and `Vary: accept-encoding` (docs/server.md).
    fn vary<S>(
        service: S,
    ) -> tower_http::set_header::SetResponseHeader<
        tower_http::compression::Compression<S>,
        HeaderValue,
    > {
        tower_http::set_header::SetResponseHeader::if_not_present(
            tower_http::compression::Compression::new(service),
            header::VARY,
            HeaderValue::from_static("accept-encoding"),
        )
    }
    let cache = || tower::ServiceBuilder::new().layer(middleware::from_fn(static_cache_control));
    // The page itself (and a shared scene's page) is compressed as it is sent, like the files.
    let page = || tower_http::compression::CompressionLayer::new();
    let router = Router::new()
        .route("/", get(page::index).layer(page()))
        .route("/s/{id}", get(page::shared_scene).layer(page()))
        .route("/api/health", get(status::health))
        .route("/api/info", get(status::info))
        .route("/api/metrics", get(status::metrics))
        .route("/api/render", post(render::render).layer(body_limit))
        .route(render::LINKED_PATH, get(render::linked))
        .route("/api/reference", post(render::reference).layer(body_limit))
        .route("/api/explain", post(render::explain).layer(body_limit))
        .route("/api/compare", post(compare::compare).layer(body_limit))
        .route("/api/scenes", post(scenes::post_scene).layer(body_limit))
        .route("/api/scenes/{id}", get(scenes::get_scene))
        .route("/api/scenes/{id}/render.png", get(scenes::scene_render))
        .route(
            "/api/scenes/{id}/reference.png",
            get(scenes::scene_reference),
        )
        .route("/api/assets", post(assets::post_asset).layer(asset_limit))
        .route("/api/assets/{id}", get(assets::get_asset))
        .route("/api/lab", get(lab::lab_index))
        .route(
            "/api/lab/chart",
            post(lab_chart::lab_chart).layer(body_limit),
        )
        .route("/lab/{*path}", get(lab::lab_file))
        .route("/api/{*rest}", axum::routing::any(error::not_found))
        .method_not_allowed_fallback(error::method_not_allowed);
    let router = match &state.site {
        site::Site::Dir(dir) => router.fallback_service(
            cache().service(vary(
                tower_http::services::ServeDir::new(dir)
                    .append_index_html_on_directories(false)
                    .precompressed_br()
                    .precompressed_gzip()
                    .not_found_service(get(error::not_found).post(error::not_found)),
            )),
        ),
        site::Site::Embedded => router.fallback_service(cache().service(vary(tower::service_fn(
            |request: Request| async move {
                Ok::<_, std::convert::Infallible>(site::serve_embedded(request).await)
            },
        )))),
    };
    router
        .layer(middleware::from_fn_with_state(
            state.clone(),
            lingering_limit,
        ))
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        .layer(middleware::from_fn_with_state(state.clone(), observe))
        .with_state(state)
}

/// How much of an oversized body is read and thrown away before the 413 is sent, and for how
/// long: nginx's lingering close. A client that writes its whole body before reading (Python's
/// `urllib`, many SDKs) otherwise meets a closed socket mid-write and sees a broken pipe or a
/// reset instead of the answer.
const LINGER_BYTES: u64 = 64 * 1024 * 1024;
const LINGER_TIME: std::time::Duration = std::time::Duration::from_secs(10);

/// The body limit of every request that carries one (`/api/assets`'s for uploads, the API's
/// for the rest), enforced here so that an oversized body can be drained before the answer: a
/// body within its limit is read whole and handed on (the routes read it whole anyway); one over
/// it is read on and discarded up to [`LINGER_BYTES`] more or [`LINGER_TIME`], then answered 413
/// with `Connection: close` (docs/server.md#limits).
async fn lingering_limit(
    State(state): State<Arc<AppState>>,
    request: Request,
    next: Next,
) -> Response {
    use http_body_util::BodyExt as _;
    if matches!(
        *request.method(),
        Method::GET | Method::HEAD | Method::OPTIONS
    ) {
        return next.run(request).await;
    }
    let limit = if request.uri().path() == "/api/assets" {
        state.limits.max_asset_bytes
    } else {
        state.limits.max_body_bytes
    };
    let declared = request
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok());
    let (parts, mut body) = request.into_parts();
    let mut kept: Vec<u8> = Vec::new();
    let mut over = declared.is_some_and(|n| n > limit);
    // The linger's clock starts when the body is known to be over its limit.
    let mut deadline = over.then(|| tokio::time::Instant::now() + LINGER_TIME);
    let mut drained = 0u64;
    loop {
        let next_frame = match deadline {
            Some(at) => match tokio::time::timeout_at(at, body.frame()).await {
                Ok(frame) => frame,
                Err(_) => break,
            },
            None => body.frame().await,
        };
        let frame = match next_frame {
            None => break,
            Some(Err(_)) if over => break,
            Some(Err(e)) => {
                return ApiError::at(
                    StatusCode::BAD_REQUEST,
                    "unreadable body",
                    "$",
                    e.to_string(),
                )
                .into_response()
            }
            Some(Ok(frame)) => frame,
        };
        let Ok(data) = frame.into_data() else {
            continue;
        };
        if !over && (kept.len() + data.len()) as u64 <= limit {
            kept.extend_from_slice(&data);
            continue;
        }
        if !over {
            over = true;
            kept = Vec::new();
            deadline = Some(tokio::time::Instant::now() + LINGER_TIME);
        }
        drained += data.len() as u64;
        if drained > LINGER_BYTES {
            break;
        }
    }
    if over {
        let mut response = input::too_large(limit).into_response();
        response
            .headers_mut()
            .insert(header::CONNECTION, HeaderValue::from_static("close"));
        return response;
    }
    next.run(Request::from_parts(parts, axum::body::Body::from(kept)))
        .await
}

/// A content-hashed copy `scripts/build-web` wrote (`name-<16 hex>.js|.wasm`): its bytes never
/// change under its name.
fn is_hashed_copy(path: &str) -> bool {
    let file = path.rsplit('/').next().unwrap_or("");
    let Some((stem, ext)) = file.rsplit_once('.') else {
        return false;
    };
    let Some((_, hash)) = stem.rsplit_once('-') else {
        return false;
    };
    matches!(ext, "js" | "wasm")
        && hash.len() == 16
        && hash
            .bytes()
            .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
}

/// Static files: a hashed copy is cached for a year and never revalidated; anything else is
/// revalidated on every use (`no-cache`: the ETag / Last-Modified answer is a 304 when it has
/// not changed), so a new build is seen on the next load (docs/server.md#caching).
async fn static_cache_control(request: Request, next: Next) -> Response {
    let hashed = is_hashed_copy(request.uri().path());
    let mut response = next.run(request).await;
    if response.status().is_success() || response.status() == StatusCode::NOT_MODIFIED {
        let value = if hashed {
            "public, max-age=31536000, immutable"
        } else {
            "no-cache"
        };
        response
            .headers_mut()
            .insert(header::CACHE_CONTROL, HeaderValue::from_static(value));
    }
    response
}

static REQUEST_COUNTER: AtomicU64 = AtomicU64::new(0);

fn request_id() -> String {
    static SEED: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    let seed = *SEED.get_or_init(|| {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        (nanos ^ ((std::process::id() as u64) << 40)) & 0xffff_ffff_0000_0000
    });
    format!(
        "{:016x}",
        seed | REQUEST_COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// Request id, tracing span and log line, metrics, and the security headers of every answer.
async fn observe(State(state): State<Arc<AppState>>, request: Request, next: Next) -> Response {
    let start = Instant::now();
    let id = request_id();
    let method = request.method().clone();
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "static".to_string(), |p| p.as_str().to_string());
    let span =
        tracing::info_span!("request", id = %id, method = %method, path = %request.uri().path());
    let mut response = next.run(request).instrument(span.clone()).await;
    let status = response.status();
    let seconds = start.elapsed().as_secs_f64();
    state
        .telemetry
        .request(&route, method.as_str(), status.as_u16(), seconds);
    span.in_scope(|| {
        tracing::info!(
            status = status.as_u16(),
            ms = format_args!("{:.1}", seconds * 1e3),
            route = %route,
            "answered"
        )
    });
    let h = response.headers_mut();
    if let Ok(v) = HeaderValue::from_str(&id) {
        h.insert("x-request-id", v);
    }
    // A handler may state a stricter policy of its own (the lab's report: no scripts at all,
    // its own inline styles); every other answer gets the site's.
    if !h.contains_key(header::CONTENT_SECURITY_POLICY) {
        h.insert(
            header::CONTENT_SECURITY_POLICY,
            HeaderValue::from_static(CONTENT_SECURITY_POLICY),
        );
    }
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    h.insert(
        "cross-origin-opener-policy",
        HeaderValue::from_static("same-origin"),
    );
    response
}

/// Same-origin only: a request that carries an `Origin` other than this server's is refused
/// (403), so other sites' pages can neither read nor drive the API; no CORS headers are ever
/// sent. Then the per-client token bucket for requests that change or compute something.
async fn guard(State(state): State<Arc<AppState>>, request: Request, next: Next) -> Response {
    if let Some(origin) = request.headers().get(header::ORIGIN) {
        let host = request
            .headers()
            .get(header::HOST)
            .and_then(|h| h.to_str().ok())
            .map(str::to_string)
            .or_else(|| request.uri().authority().map(|a| a.to_string()));
        let same = match (origin.to_str(), host) {
            (Ok(origin), Some(host)) => {
                origin == format!("http://{host}") || origin == format!("https://{host}")
            }
            _ => false,
        };
        if !same {
            return ApiError::at(
                StatusCode::FORBIDDEN,
                "cross-origin request refused",
                "$",
                "this API answers its own origin's pages only",
            )
            .into_response();
        }
    }
    // Writes and renders: every method but the reads, and a link's render (a GET that renders
    // whatever scene its URL carries).
    let limited = !matches!(
        *request.method(),
        Method::GET | Method::HEAD | Method::OPTIONS
    ) || request.uri().path() == render::LINKED_PATH;
    if limited {
        let client = request
            .extensions()
            .get::<ConnectInfo<SocketAddr>>()
            .map(|c| state.rate.client(c.0.ip(), request.headers()));
        if let Some(client) = client {
            if let Err(retry) = state.rate.check(client, Instant::now()) {
                state.telemetry.rate_limited.fetch_add(1, Ordering::Relaxed);
                return ApiError::at(
                    StatusCode::TOO_MANY_REQUESTS,
                    "rate limited",
                    "$",
                    format!(
                        "this client is over {} requests a second (burst {}); retry after the \
                         seconds in Retry-After",
                        state.limits.rate_per_second, state.limits.rate_burst
                    ),
                )
                .retry_after(retry)
                .into_response();
            }
        }
    }
    next.run(request).await
}
