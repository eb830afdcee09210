//! The embedded store: SQLite (bundled) in the data directory.
//!
//! `shadelab.sqlite3` holds what users gave us — scenes (the posted body, byte for byte, under
//! its content id) and uploaded assets (under the hash of their bytes) — in WAL mode with
//! `synchronous=FULL`: a write is on disk before it is acknowledged, so nothing acknowledged
//! is lost to a crash or `kill -9`. Rows are only ever inserted, never changed.
//!
//! `render-cache.sqlite3` holds rendered PNGs, keyed by route kind, scene id and renderer
//! version. It is a cache: `synchronous=NORMAL`, bounded in bytes, oldest entries evicted, and
//! losing it costs only re-renders.

use rusqlite::{params, Connection, OptionalExtension};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database: {0}")]
    Sqlite(#[from] rusqlite::Error),
    #[error("creating the data directory {0}: {1}")]
    Dir(String, std::io::Error),
    #[error("a database lock was poisoned by a panic")]
    Poisoned,
}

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

pub struct Store {
    db: Mutex<Connection>,
    cache: Mutex<Connection>,
    cache_budget: u64,
    cache_used: AtomicU64,
}

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS scenes (
    id TEXT PRIMARY KEY,
    body BLOB NOT NULL,
    created_at INTEGER NOT NULL
);
CREATE TABLE IF NOT EXISTS assets (
    id TEXT PRIMARY KEY,
    mime TEXT NOT NULL,
    bytes BLOB NOT NULL,
    created_at INTEGER NOT NULL
);
PRAGMA user_version = 1;
";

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

fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

fn open(path: &Path, synchronous: &str) -> Result<Connection, StoreError> {
    let conn = Connection::open(path)?;
    // `journal_mode` answers with the mode it set; WAL persists in the file.
    let mode: String = conn.query_row("PRAGMA journal_mode = WAL", [], |r| r.get(0))?;
    if !mode.eq_ignore_ascii_case("wal") {
        log::warn!("{}: journal_mode is {mode}, not WAL", path.display());
    }
    conn.pragma_update(None, "synchronous", synchronous)?;
    conn.busy_timeout(std::time::Duration::from_secs(10))?;
    Ok(conn)
}

impl Store {
    pub fn open(dir: &Path, cache_budget: u64) -> Result<Self, StoreError> {
        std::fs::create_dir_all(dir).map_err(|e| StoreError::Dir(dir.display().to_string(), e))?;
        let db = open(&dir.join("shadelab.sqlite3"), "FULL")?;
        db.execute_batch(SCHEMA)?;
        let cache = open(&dir.join("render-cache.sqlite3"), "NORMAL")?;
        cache.execute_batch(CACHE_SCHEMA)?;
        let used: i64 = cache.query_row(
            "SELECT COALESCE(SUM(LENGTH(png)), 0) FROM renders_v3",
            [],
            |r| r.get(0),
        )?;
        Ok(Self {
            db: Mutex::new(db),
            cache: Mutex::new(cache),
            cache_budget,
            cache_used: AtomicU64::new(used.max(0) as u64),
        })
    }

    fn db(&self) -> Result<std::sync::MutexGuard<'_, Connection>, StoreError> {
        self.db.lock().map_err(|_| StoreError::Poisoned)
    }

    fn cache(&self) -> Result<std::sync::MutexGuard<'_, Connection>, StoreError> {
        self.cache.lock().map_err(|_| StoreError::Poisoned)
    }

    /// Stores a scene body under its id unless one is there; `true` if this call stored it.
    /// Returns only once the row is durable.
    pub fn put_scene(&self, id: &str, body: &[u8]) -> Result<bool, StoreError> {
        let n = self.db()?.execute(
            "INSERT OR IGNORE INTO scenes (id, body, created_at) VALUES (?1, ?2, ?3)",
            params![id, body, now()],
        )?;
        Ok(n == 1)
    }

    pub fn get_scene(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(self
            .db()?
            .query_row("SELECT body FROM scenes WHERE id = ?1", [id], |r| r.get(0))
            .optional()?)
    }

    pub fn put_asset(&self, id: &str, mime: &str, bytes: &[u8]) -> Result<bool, StoreError> {
        let n = self.db()?.execute(
            "INSERT OR IGNORE INTO assets (id, mime, bytes, created_at) VALUES (?1, ?2, ?3, ?4)",
            params![id, mime, bytes, now()],
        )?;
        Ok(n == 1)
    }

    /// The asset's MIME type and bytes.
    pub fn get_asset(&self, id: &str) -> Result<Option<(String, Vec<u8>)>, StoreError> {
        Ok(self
            .db()?
            .query_row("SELECT mime, bytes FROM assets WHERE id = ?1", [id], |r| {
                Ok((r.get(0)?, r.get(1)?))
            })
            .optional()?)
    }

    pub fn has_asset(&self, id: &str) -> Result<bool, StoreError> {
        Ok(self
            .db()?
            .query_row("SELECT 1 FROM assets WHERE id = ?1", [id], |_| Ok(()))
            .optional()?
            .is_some())
    }

    /// Scenes and assets stored, for `/api/info` and the metrics.
    pub fn counts(&self) -> Result<(u64, u64), StoreError> {
        let db = self.db()?;
        let scenes: i64 = db.query_row("SELECT COUNT(*) FROM scenes", [], |r| r.get(0))?;
        let assets: i64 = db.query_row("SELECT COUNT(*) FROM assets", [], |r| r.get(0))?;
        Ok((scenes.max(0) as u64, assets.max(0) as u64))
    }

    pub fn cached_render(&self, key: &str) -> Result<Option<CachedRender>, StoreError> {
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
    pub fn put_render(&self, key: &str, render: &CachedRender) -> Result<(), StoreError> {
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

    pub fn cache_bytes(&self) -> u64 {
        self.cache_used.load(Ordering::SeqCst)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> std::path::PathBuf {
        let dir =
            std::env::temp_dir().join(format!("shadelab-store-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn scenes_are_kept_byte_for_byte_and_first_write_wins() {
        let dir = temp_dir("scenes");
        let store = Store::open(&dir, 1 << 20).unwrap();
        assert!(store.put_scene("abc", b"{ \"x\": 1 }").unwrap());
        assert!(!store.put_scene("abc", b"{\"x\":1}").unwrap());
        assert_eq!(store.get_scene("abc").unwrap().unwrap(), b"{ \"x\": 1 }");
        assert_eq!(store.get_scene("nope").unwrap(), None);
        drop(store);
        let store = Store::open(&dir, 1 << 20).unwrap();
        assert_eq!(store.get_scene("abc").unwrap().unwrap(), b"{ \"x\": 1 }");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_render_cache_stays_within_its_budget() {
        let dir = temp_dir("cache");
        let store = Store::open(&dir, 250).unwrap();
        let render = |n: u8| CachedRender {
            png: vec![n; 100],
            render_ms: 1.0,
            adapter: "test".into(),
            warnings: "[]".into(),
            auto: String::new(),
        };
        for n in 0..5 {
            store.put_render(&format!("k{n}"), &render(n)).unwrap();
            assert!(store.cache_bytes() <= 250);
        }
        assert_eq!(store.cached_render("k0").unwrap(), None, "oldest evicted");
        assert_eq!(store.cached_render("k4").unwrap(), Some(render(4)));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
