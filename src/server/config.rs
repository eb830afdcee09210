//! `shadelab serve`'s options and the limits they set, all reported by `GET /api/info`.

use serde::Serialize;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Clone, Debug, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on; loopback by default. Port 0 picks a free port (the bound address
    /// is printed on stdout).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Directory of the embedded database (created if missing).
    #[arg(long, default_value = "shadelab-data")]
    pub data: PathBuf,
    /// Where scenes and assets are kept: a `postgres://user@host:port/db` URL (several servers
    /// share one database; docs/deploy.md), or unset for SQLite in `--data`. The render cache
    /// stays in `--data` either way.
    #[arg(long, env = "SHADELAB_STORE")]
    pub store: Option<String>,
    /// Where rendered PNGs are cached: `local` (a SQLite file in `--data`, per server) or
    /// `shared` (the `--store` PostgreSQL database, one cache for every server on it).
    #[arg(long, value_enum, default_value_t)]
    pub render_cache: super::store::CacheChoice,
    /// Proxies whose `X-Forwarded-For` is believed, e.g. `127.0.0.1/32,10.0.0.0/8`: a request
    /// from a peer in these ranges is rate limited under the header's right-most address not
    /// in them. Unset: every request is limited under its peer address.
    #[arg(long, value_delimiter = ',', value_parser = parse_cidr)]
    pub trust_proxy: Vec<ipnet::IpNet>,
    /// Directory of the static site (index.html, the web build in pkg/), read as it is on
    /// every request (development). Default: the site embedded in this binary when it was built.
    #[arg(long = "static")]
    pub static_dir: Option<PathBuf>,
    /// Adapter the workers open (as `shadelab render --adapter`).
    #[arg(long)]
    pub adapter: Option<String>,
    /// Render workers (concurrent renders). Default: the machine's available parallelism.
    #[arg(long)]
    pub workers: Option<usize>,
    /// Deadline of one render, e.g. `10s`, `2500ms`; the worker is killed and replaced past it.
    #[arg(long, value_parser = parse_duration, default_value = "10s")]
    pub render_timeout: Duration,
    /// The longest a render of a scene with `"auto"` spends checking the model's choice
    /// against the ground truth before it draws the model's choice unchecked (such a render
    /// is not cached, so a later request checks again). Keep it below `--render-timeout`.
    #[arg(long, value_parser = parse_duration, default_value = "4s")]
    pub auto_check: Duration,
    /// Renders waiting for a worker; beyond this, 503 with Retry-After.
    #[arg(long, default_value_t = 32)]
    pub queue: usize,
    /// Largest request body (scene JSON, compare requests), e.g. `32MiB`.
    #[arg(long, value_parser = parse_bytes, default_value = "32MiB")]
    pub max_body: u64,
    /// Largest uploaded asset.
    #[arg(long, value_parser = parse_bytes, default_value = "16MiB")]
    pub max_asset: u64,
    /// Largest image the server renders, in pixels (width × height).
    #[arg(long, default_value_t = 2048 * 2048)]
    pub max_image_pixels: u64,
    /// Largest triangle count the server renders (the scene format allows more).
    #[arg(long, default_value_t = 2_000_000)]
    pub max_triangles: u64,
    /// Sustained POST requests per second per client address (token bucket); 0 turns it off.
    #[arg(long, default_value_t = 20.0)]
    pub rate: f64,
    /// Burst of POST requests per client address (the bucket's size).
    #[arg(long, default_value_t = 60)]
    pub burst: u32,
    /// Bytes of rendered PNGs kept in the render cache.
    #[arg(long, value_parser = parse_bytes, default_value = "256MiB")]
    pub cache_bytes: u64,
    /// A worker is replaced by a fresh process after this many jobs (bounds what a long-lived
    /// device accumulates, such as pipelines for many custom shaders).
    #[arg(long, default_value_t = 500)]
    pub worker_max_jobs: u64,
    /// A `shadelab lab` output directory to serve read-only at `/lab/` (the playground's Lab
    /// tab). Default: `./lab-out` if it exists, else none.
    #[arg(long)]
    pub lab: Option<PathBuf>,
    /// Serve no lab directory, even if `./lab-out` exists.
    #[arg(long, conflicts_with = "lab")]
    pub no_lab: bool,
}

/// Every limit the server enforces, as `/api/info` reports them.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub max_body_bytes: u64,
    pub max_asset_bytes: u64,
    pub max_image_pixels: u64,
    pub max_image_side: u32,
    pub max_triangles: u64,
    pub max_lights: usize,
    pub max_objects: usize,
    pub max_shader_bytes: usize,
    pub max_texture_side: u32,
    pub workers: usize,
    pub queue_length: usize,
    pub render_timeout_ms: u64,
    pub rate_per_second: f64,
    pub rate_burst: u32,
    pub cache_bytes: u64,
    /// `--trust-proxy`'s ranges (empty: none trusted).
    pub trusted_proxies: Vec<String>,
}

impl ServeArgs {
    pub fn worker_count(&self) -> usize {
        self.workers
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(2, |n| n.get()))
            .max(1)
    }

    pub fn limits(&self) -> Limits {
        use crate::scene::*;
        Limits {
            max_body_bytes: self.max_body,
            max_asset_bytes: self.max_asset,
            max_image_pixels: self.max_image_pixels,
            max_image_side: MAX_IMAGE_SIDE,
            max_triangles: self.max_triangles.min(MAX_TRIANGLES),
            max_lights: MAX_LIGHTS,
            max_objects: MAX_OBJECTS,
            max_shader_bytes: MAX_SHADER_BYTES,
            max_texture_side: MAX_TEXTURE_SIDE,
            workers: self.worker_count(),
            queue_length: self.queue,
            render_timeout_ms: self.render_timeout.as_millis() as u64,
            rate_per_second: self.rate,
            rate_burst: self.burst,
            cache_bytes: self.cache_bytes,
            trusted_proxies: self.trust_proxy.iter().map(ToString::to_string).collect(),
        }
    }

    pub fn site(&self) -> super::site::Site {
        match &self.static_dir {
            Some(dir) => super::site::Site::Dir(dir.clone()),
            None => super::site::Site::Embedded,
        }
    }
}

impl ServeArgs {
    /// The lab output directory served at `/lab/`: `--lab DIR` (which must be a directory),
    /// else `./lab-out` when it is one, else none.
    pub fn lab_dir(&self) -> Result<Option<PathBuf>, String> {
        match &self.lab {
            Some(dir) if dir.is_dir() => Ok(Some(dir.clone())),
            Some(dir) => Err(format!(
                "--lab {}: not a directory (make one with `shadelab lab --suite quick --out {}`)",
                dir.display(),
                dir.display()
            )),
            None if self.no_lab => Ok(None),
            None => {
                let local = PathBuf::from("lab-out");
                Ok(local.is_dir().then_some(local))
            }
        }
    }
}

/// `10.0.0.0/8`, `::1/128`, or a bare address (one host: `/32` or `/128`).
pub fn parse_cidr(text: &str) -> Result<ipnet::IpNet, String> {
    let text = text.trim();
    text.parse::<ipnet::IpNet>()
        .or_else(|_| text.parse::<std::net::IpAddr>().map(ipnet::IpNet::from))
        .map_err(|_| {
            format!("expected an address range such as `10.0.0.0/8` or `127.0.0.1`, got `{text}`")
        })
}

/// `10s`, `2500ms`, `1.5s`, `2m`, or a bare number of seconds.
pub fn parse_duration(text: &str) -> Result<Duration, String> {
    let text = text.trim();
    let (number, scale) = if let Some(n) = text.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = text.strip_suffix('s') {
        (n, 1.0)
    } else if let Some(n) = text.strip_suffix('m') {
        (n, 60.0)
    } else {
        (text, 1.0)
    };
    let value: f64 = number
        .trim()
        .parse()
        .map_err(|_| format!("expected a duration such as `10s` or `500ms`, got `{text}`"))?;
    let secs = value * scale;
    if !(secs > 0.0 && secs <= 86_400.0) {
        return Err(format!(
            "the duration must be above 0 and at most a day, got `{text}`"
        ));
    }
    Ok(Duration::from_secs_f64(secs))
}

/// `1048576`, `64KiB`, `32MiB`, `1GiB` (also `K`, `M`, `G`, `KB`, `MB`, `GB` as powers of 1024).
pub fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: u64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1,
        "k" | "kb" | "kib" => 1 << 10,
        "m" | "mb" | "mib" => 1 << 20,
        "g" | "gb" | "gib" => 1 << 30,
        _ => return Err(format!("expected a size such as `32MiB`, got `{text}`")),
    };
    number
        .parse::<u64>()
        .ok()
        .and_then(|n| n.checked_mul(scale))
        .filter(|&n| n > 0)
        .ok_or_else(|| format!("expected a positive size such as `32MiB`, got `{text}`"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_and_sizes_parse() {
        assert_eq!(parse_duration("3s"), Ok(Duration::from_secs(3)));
        assert_eq!(parse_duration("250ms"), Ok(Duration::from_millis(250)));
        assert_eq!(parse_duration("2"), Ok(Duration::from_secs(2)));
        assert!(parse_duration("0s").is_err());
        assert!(parse_duration("soon").is_err());
        assert_eq!(parse_bytes("64KiB"), Ok(65536));
        assert_eq!(parse_bytes("32MiB"), Ok(32 << 20));
        assert_eq!(parse_bytes("100"), Ok(100));
        assert!(parse_bytes("0").is_err());
        assert!(parse_bytes("12 parsecs").is_err());
        assert_eq!(parse_cidr("10.0.0.0/8").unwrap().to_string(), "10.0.0.0/8");
        assert_eq!(parse_cidr("127.0.0.1").unwrap().to_string(), "127.0.0.1/32");
        assert!(parse_cidr("10.0.0.0/33").is_err());
        assert!(parse_cidr("proxy").is_err());
    }
}
