//! The render cache: rendered PNGs in `render-cache.sqlite3` in the data directory, keyed by
//! route kind, scene id and renderer version, local to each server whichever database holds
//! the records. It is a cache: `synchronous=NORMAL`, bounded in bytes, oldest entries evicted,
//! and losing it costs only re-renders.

use super::sqlite::open_wal;
use super::{now, Cache, StoreError};
use rusqlite::{params, Connection, OptionalExtension};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// A rendered PNG and how it was made.
#[derive(Clone, Debug, PartialEq)]
pub struct CachedRender {
    pub png: Vec<u8>,
    pub render_ms: f64,
    pub adapter: String,
    /// What the render met but drew anyway (a glTF's skipped primitives, ignored extensions):
    /// a JSON array of `{"path", "message"}`.
    pub warnings: String,
    /// What `"auto"` drew, the `x-auto` header's JSON (`lab::auto_fit::checked`'s choices); empty
    /// for a scene without auto.
    pub auto: String,
}

pub struct RenderCache {
    cache: Mutex<Connection>,
    cache_budget: u64,
    cache_used: AtomicU64,
}

/// `renders_v3` adds what auto drew (`renders_v2` each render's warnings); the older tables
/// are dropped, which costs only re-renders.
const CACHE_SCHEMA: &str = "
DROP TABLE IF EXISTS renders;
DROP TABLE IF EXISTS renders_v2;
CREATE TABLE IF NOT EXISTS renders_v3 (
    key TEXT PRIMARY KEY,
    png BLOB NOT NULL,
    render_ms REAL NOT NULL,
    adapter TEXT NOT NULL,
    warnings TEXT NOT NULL,
    auto TEXT NOT NULL,
    created_at INTEGER NOT NULL
);
";

impl RenderCache {
    pub fn open(path: &Path, cache_budget: u64) -> Result<Self, StoreError> {
        let cache = open_wal(path, "NORMAL")?;
        cache.execute_batch(CACHE_SCHEMA)?;
        let used: i64 = cache.query_row(
            "SELECT COALESCE(SUM(LENGTH(png)), 0) FROM renders_v3",
            [],
            |r| r.get(0),
        )?;
        Ok(Self {
            cache: Mutex::new(cache),
            cache_budget,
            cache_used: AtomicU64::new(used.max(0) as u64),
        })
    }

    fn cache(&self) -> Result<std::sync::MutexGuard<'_, Connection>, StoreError> {
        self.cache.lock().map_err(|_| StoreError::Poisoned)
    }

    fn get_local(&self, key: &str) -> Result<Option<CachedRender>, StoreError> {
        Ok(self
            .cache()?
            .query_row(
                "SELECT png, render_ms, adapter, warnings, auto FROM renders_v3 WHERE key = ?1",
                [key],
                |r| {
                    Ok(CachedRender {
                        png: r.get(0)?,
                        render_ms: r.get(1)?,
                        adapter: r.get(2)?,
                        warnings: r.get(3)?,
                        auto: r.get(4)?,
                    })
                },
            )
            .optional()?)
    }

    /// Caches a render, then evicts the oldest entries while the cache is over its budget.
    fn put_local(&self, key: &str, render: &CachedRender) -> Result<(), StoreError> {
        let size = render.png.len() as u64;
        if size > self.cache_budget {
            return Ok(());
        }
        let cache = self.cache()?;
        let n = cache.execute(
            "INSERT OR IGNORE INTO renders_v3 (key, png, render_ms, adapter, warnings, auto, created_at)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
            params![
                key,
                render.png,
                render.render_ms,
                render.adapter,
                render.warnings,
                render.auto,
                now()
            ],
        )?;
        if n == 1 {
            self.cache_used.fetch_add(size, Ordering::SeqCst);
        }
        while self.cache_used.load(Ordering::SeqCst) > self.cache_budget {
            let oldest: Option<(String, i64)> = cache
                .query_row(
                    "SELECT key, LENGTH(png) FROM renders_v3 ORDER BY rowid LIMIT 1",
                    [],
                    |r| Ok((r.get(0)?, r.get(1)?)),
                )
                .optional()?;
            let Some((key, len)) = oldest else {
                self.cache_used.store(0, Ordering::SeqCst);
                break;
            };
            cache.execute("DELETE FROM renders_v3 WHERE key = ?1", [&key])?;
            self.cache_used.fetch_sub(
                (len.max(0) as u64).min(self.cache_used.load(Ordering::SeqCst)),
                Ordering::SeqCst,
            );
        }
        Ok(())
    }
}

impl Cache for RenderCache {
    fn get(&self, key: &str) -> Result<Option<CachedRender>, StoreError> {
        self.get_local(key)
    }

    fn put(&self, key: &str, render: &CachedRender) -> Result<(), StoreError> {
        self.put_local(key, render)
    }

    fn bytes(&self) -> u64 {
        self.cache_used.load(Ordering::SeqCst)
    }

    fn kind(&self) -> &'static str {
        "local"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_render_cache_stays_within_its_budget() {
        let dir = std::env::temp_dir().join(format!("shadelab-cache-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let cache = RenderCache::open(&dir.join("c.sqlite3"), 250).unwrap();
        let render = |n: u8| CachedRender {
            png: vec![n; 100],
            render_ms: 1.0,
            adapter: "test".into(),
            warnings: "[]".into(),
            auto: String::new(),
        };
        for n in 0..5 {
            cache.put(&format!("k{n}"), &render(n)).unwrap();
            assert!(cache.bytes() <= 250);
        }
        assert_eq!(cache.get("k0").unwrap(), None, "oldest evicted");
        assert_eq!(cache.get("k4").unwrap(), Some(render(4)));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
