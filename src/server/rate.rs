//! Per-client rate limiting: a token bucket for each client address.
//!
//! A bucket holds up to `burst` tokens and refills at `rate` a second; each limited request
//! takes one. An empty bucket answers with the seconds until the next token (429 with
//! `Retry-After`). The client is the peer address, unless the peer is a trusted proxy
//! (`--trust-proxy`): then it is `X-Forwarded-For`'s right-most address that is not itself a
//! trusted proxy (the one the nearest trusted proxy saw), so a client cannot choose its bucket by
//! writing the header itself; from an untrusted peer the header is ignored.

use axum::http::HeaderMap;
use ipnet::IpNet;
use std::collections::HashMap;
use std::net::IpAddr;
use std::sync::Mutex;
use std::time::Instant;

/// Buckets kept before full (idle) ones are dropped.
const MAX_TRACKED_CLIENTS: usize = 10_000;

pub struct RateLimiter {
    rate: f64,
    burst: f64,
    buckets: Mutex<HashMap<IpAddr, Bucket>>,
    trusted: Vec<IpNet>,
}

#[derive(Clone, Copy)]
struct Bucket {
    tokens: f64,
    last: Instant,
}

impl RateLimiter {
    /// `rate` tokens a second (0 or less: unlimited), up to `burst` at once.
    pub fn new(rate: f64, burst: u32) -> Self {
        Self {
            rate,
            burst: burst.max(1) as f64,
            buckets: Mutex::new(HashMap::new()),
            trusted: Vec::new(),
        }
    }

    /// Believes `X-Forwarded-For` from peers in `proxies` (see the module comment).
    pub fn trusting(mut self, proxies: Vec<IpNet>) -> Self {
        self.trusted = proxies;
        self
    }

    fn is_trusted(&self, ip: IpAddr) -> bool {
        let ip = ip.to_canonical();
        self.trusted.iter().any(|net| net.contains(&ip))
    }

    /// The address a request is limited under: `peer`, or, when `peer` is a trusted proxy, the
    /// right-most `X-Forwarded-For` entry (over every such header, in order) that is not a
    /// trusted proxy. If every entry is trusted, the left-most; an entry that is not an address
    /// stops the walk at the trusted hop to its right (a trusted proxy wrote nothing better).
    pub fn client(&self, peer: IpAddr, headers: &HeaderMap) -> IpAddr {
        if !self.is_trusted(peer) {
            return peer;
        }
        let hops: Vec<&str> = headers
            .get_all("x-forwarded-for")
            .iter()
            .filter_map(|v| v.to_str().ok())
            .flat_map(|v| v.split(','))
            .map(str::trim)
            .collect();
        let mut client = peer;
        for hop in hops.iter().rev() {
            let Some(ip) = parse_hop(hop) else {
                break;
            };
            client = ip;
            if !self.is_trusted(ip) {
                break;
            }
        }
        client
    }

    /// Takes a token for `client`, or says how many seconds until one is available.
    pub fn check(&self, client: IpAddr, now: Instant) -> Result<(), u64> {
        if !(self.rate > 0.0) {
            return Ok(());
        }
        let Ok(mut buckets) = self.buckets.lock() else {
            return Ok(());
        };
        if buckets.len() >= MAX_TRACKED_CLIENTS && !buckets.contains_key(&client) {
            let (rate, burst) = (self.rate, self.burst);
            buckets.retain(|_, b| {
                b.tokens + now.saturating_duration_since(b.last).as_secs_f64() * rate < burst
            });
        }
        let bucket = buckets.entry(client).or_insert(Bucket {
            tokens: self.burst,
            last: now,
        });
        let elapsed = now.saturating_duration_since(bucket.last).as_secs_f64();
        bucket.tokens = (bucket.tokens + elapsed * self.rate).min(self.burst);
        bucket.last = now;
        if bucket.tokens >= 1.0 {
            bucket.tokens -= 1.0;
            Ok(())
        } else {
            Err(((1.0 - bucket.tokens) / self.rate).ceil().max(1.0) as u64)
        }
    }
}

/// An `X-Forwarded-For` entry: an address, optionally with a port (`1.2.3.4:5`, `[::1]:5`).
fn parse_hop(hop: &str) -> Option<IpAddr> {
    hop.parse::<IpAddr>()
        .ok()
        .or_else(|| hop.parse::<std::net::SocketAddr>().ok().map(|s| s.ip()))
        .map(|ip| ip.to_canonical())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_bucket_empties_and_refills() {
        let limiter = RateLimiter::new(2.0, 3);
        let ip: IpAddr = [10, 0, 0, 1].into();
        let other: IpAddr = [10, 0, 0, 2].into();
        let t0 = Instant::now();
        for _ in 0..3 {
            assert_eq!(limiter.check(ip, t0), Ok(()));
        }
        assert_eq!(limiter.check(ip, t0), Err(1));
        assert_eq!(limiter.check(other, t0), Ok(()), "buckets are per client");
        assert_eq!(limiter.check(ip, t0 + Duration::from_millis(500)), Ok(()));
        assert!(limiter.check(ip, t0 + Duration::from_millis(500)).is_err());
    }

    #[test]
    fn rate_zero_is_unlimited() {
        let limiter = RateLimiter::new(0.0, 1);
        let ip: IpAddr = [127, 0, 0, 1].into();
        for _ in 0..100 {
            assert_eq!(limiter.check(ip, Instant::now()), Ok(()));
        }
    }
}

#[cfg(test)]
mod proxy_tests {
    use super::*;
    use axum::http::HeaderValue;

    fn headers(values: &[&str]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for v in values {
            h.append("x-forwarded-for", HeaderValue::from_str(v).unwrap());
        }
        h
    }

    fn ip(s: &str) -> IpAddr {
        s.parse().unwrap()
    }

    fn limiter() -> RateLimiter {
        RateLimiter::new(1.0, 1).trusting(vec![
            "127.0.0.1/32".parse().unwrap(),
            "10.0.0.0/8".parse().unwrap(),
        ])
    }

    #[test]
    fn an_untrusted_peer_is_keyed_on_itself_whatever_its_header_says() {
        let l = limiter();
        let forged = headers(&["1.2.3.4"]);
        assert_eq!(l.client(ip("203.0.113.9"), &forged), ip("203.0.113.9"));
        // Control: the same header from a trusted peer is believed.
        assert_eq!(l.client(ip("127.0.0.1"), &forged), ip("1.2.3.4"));
        // No ranges trusted (the default): the header is never read.
        let plain = RateLimiter::new(1.0, 1);
        assert_eq!(plain.client(ip("127.0.0.1"), &forged), ip("127.0.0.1"));
    }

    #[test]
    fn the_rightmost_untrusted_hop_is_the_client() {
        let l = limiter();
        // The client wrote "6.6.6.6" itself; nginx appended what it saw (198.51.100.7); an
        // inner trusted proxy (10.1.2.3) appended nginx's address.
        let h = headers(&["6.6.6.6, 198.51.100.7", "10.1.2.3"]);
        assert_eq!(l.client(ip("127.0.0.1"), &h), ip("198.51.100.7"));
        // Every hop trusted: the left-most.
        assert_eq!(
            l.client(ip("127.0.0.1"), &headers(&["10.0.0.5, 10.0.0.6"])),
            ip("10.0.0.5")
        );
        // Garbage to the left of a trusted hop: that trusted hop.
        assert_eq!(
            l.client(ip("127.0.0.1"), &headers(&["nonsense, 10.0.0.6"])),
            ip("10.0.0.6")
        );
        // No header from a trusted peer: the peer.
        assert_eq!(
            l.client(ip("127.0.0.1"), &HeaderMap::new()),
            ip("127.0.0.1")
        );
        // Ports and IPv4-mapped IPv6 addresses.
        assert_eq!(
            l.client(ip("::ffff:127.0.0.1"), &headers(&["[2001:db8::1]:443"])),
            ip("2001:db8::1")
        );
        assert_eq!(
            l.client(ip("127.0.0.1"), &headers(&["198.51.100.7:5000"])),
            ip("198.51.100.7")
        );
    }

    #[test]
    fn a_forged_header_does_not_escape_the_limit() {
        let l = limiter();
        let peer = ip("203.0.113.9");
        let t0 = Instant::now();
        // A new forged address on every request, from an untrusted peer: one bucket.
        assert_eq!(l.check(l.client(peer, &headers(&["1.1.1.1"])), t0), Ok(()));
        assert!(l.check(l.client(peer, &headers(&["2.2.2.2"])), t0).is_err());
        // Control: through a trusted proxy, two real clients get two buckets.
        let proxy = ip("127.0.0.1");
        assert_eq!(
            l.check(l.client(proxy, &headers(&["198.51.100.1"])), t0),
            Ok(())
        );
        assert_eq!(
            l.check(l.client(proxy, &headers(&["198.51.100.2"])), t0),
            Ok(())
        );
        // And a client behind the proxy that forges a left-hand entry stays in its own bucket.
        let forged = headers(&["9.9.9.9, 198.51.100.1"]);
        assert!(l.check(l.client(proxy, &forged), t0).is_err());
    }
}
