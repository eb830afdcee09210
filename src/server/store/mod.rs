//! The store: what users gave us (scenes, assets) in one of two databases, and the render
//! cache beside it.
//!
//! - [`Records`] is the one interface to scenes and assets; [`sqlite`] (embedded, the default:
//!   `shadelab.sqlite3` in the data directory) and [`postgres`] (`--store postgres://…`, shared
//!   by several servers) implement it with the same guarantees: a row is durable before the call
//!   returns, content ids make writes idempotent (the first write wins, a second reports
//!   `false`), rows are never changed, and a schema newer than this build knows is refused.
//!   One test suite (`tests/it/store_suite.rs`) runs against both.
//! - [`Cache`], the render cache: rendered PNGs bounded in bytes, oldest evicted (losing it
//!   costs only re-renders): [`cache`], a local SQLite file per server (the default), or
//!   [`shared_cache`], one PostgreSQL table for every server on the store
//!   (`--render-cache shared`).
//!
//! [`Store`] puts the two together under the method names the routes call.

pub mod cache;
pub mod postgres;
pub mod shared_cache;
pub mod sqlite;

pub use cache::{CachedRender, RenderCache};
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// The database did not answer (down, unreachable, or past the statement timeout): the
    /// routes answer 503 and the next call tries again.
    #[error("the database is unavailable: {0}")]
    Unavailable(String),
    /// The database answered with an error that retrying will not fix.
    #[error("database: {0}")]
    Database(String),
    /// The database's schema is newer than this build knows.
    #[error(
        "the database's schema is at version {found}; this shadelab knows versions up to \
         {known}: run a newer shadelab (or point this one at another database)"
    )]
    NewerSchema { found: i64, known: i64 },
    #[error("creating the data directory {0}: {1}")]
    Dir(String, std::io::Error),
    #[error("--store {0}: expected a postgres://… or postgresql://… URL (or no --store: SQLite in the data directory)")]
    BadSpec(String),
    #[error("--render-cache shared keeps the cache in PostgreSQL: it needs --store postgres://…")]
    SharedCacheNeedsPostgres,
    #[error("a database lock was poisoned by a panic")]
    Poisoned,
}

/// Scenes and assets: the interface both databases implement (see the module comment for the
/// guarantees). Every method blocks; the routes call them in blocking tasks.
pub trait Records: Send + Sync {
    /// Stores a scene body under its id unless one is there; `true` if this call stored it.
    /// Returns only once the row is durable.
    fn put_scene(&self, id: &str, body: &[u8]) -> Result<bool, StoreError>;
    fn get_scene(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError>;
    /// Stores an asset unless one is there under `id`; `true` if this call stored it.
    fn put_asset(&self, id: &str, mime: &str, bytes: &[u8]) -> Result<bool, StoreError>;
    /// The asset's MIME type and bytes.
    fn get_asset(&self, id: &str) -> Result<Option<(String, Vec<u8>)>, StoreError>;
    fn has_asset(&self, id: &str) -> Result<bool, StoreError>;
    /// Scenes and assets stored, for `/api/info` and the metrics.
    fn counts(&self) -> Result<(u64, u64), StoreError>;
    /// Whether the database answers now (`/api/health`).
    fn ping(&self) -> Result<(), StoreError>;
    /// `sqlite` or `postgres`.
    fn kind(&self) -> &'static str;
    /// Where the rows are, without credentials (a path, or `host:port/db`).
    fn location(&self) -> String;
}

/// Rendered PNGs under keys (`render|reference / scene id / renderer version`): a key always
/// names the same PNG, so a write is best effort and never replaces.
pub trait Cache: Send + Sync {
    fn get(&self, key: &str) -> Result<Option<CachedRender>, StoreError>;
    /// Caches a render, then evicts the oldest entries while over the budget.
    fn put(&self, key: &str, render: &CachedRender) -> Result<(), StoreError>;
    /// Bytes of PNGs held (as last seen: never blocks).
    fn bytes(&self) -> u64;
    /// `local` or `shared`.
    fn kind(&self) -> &'static str;
}

/// Where the render cache lives: `--render-cache`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum CacheChoice {
    /// A SQLite file in each server's data directory.
    #[default]
    Local,
    /// The store's PostgreSQL database, shared by every server on it.
    Shared,
}

/// Which database holds the records: `--store` (or `SHADELAB_STORE`) as given.
#[derive(Clone, Debug, PartialEq)]
pub enum StoreSpec {
    /// SQLite in the data directory (no `--store`).
    Sqlite,
    /// A PostgreSQL connection URL.
    Postgres(String),
}

impl StoreSpec {
    /// `None` or empty: SQLite; `postgres://…`/`postgresql://…`: PostgreSQL; else an error.
    pub fn parse(text: Option<&str>) -> Result<Self, StoreError> {
        match text.map(str::trim) {
            None | Some("") | Some("sqlite") => Ok(Self::Sqlite),
            Some(url) if url.starts_with("postgres://") || url.starts_with("postgresql://") => {
                Ok(Self::Postgres(url.to_string()))
            }
            Some(other) => Err(StoreError::BadSpec(other.to_string())),
        }
    }
}

/// The records `spec` names (SQLite: `shadelab.sqlite3` in `dir`). Blocks.
pub fn open_records(spec: &StoreSpec, dir: &Path) -> Result<Box<dyn Records>, StoreError> {
    Ok(match spec {
        StoreSpec::Sqlite => {
            std::fs::create_dir_all(dir)
                .map_err(|e| StoreError::Dir(dir.display().to_string(), e))?;
            Box::new(sqlite::SqliteRecords::open(&dir.join("shadelab.sqlite3"))?)
        }
        StoreSpec::Postgres(url) => Box::new(postgres::PostgresRecords::open(url)?),
    })
}

/// The records (SQLite or PostgreSQL) and the local render cache.
pub struct Store {
    records: Box<dyn Records>,
    cache: Box<dyn Cache>,
}

impl Store {
    /// SQLite records and the render cache, both in `dir`: the embedded default.
    pub fn open(dir: &Path, cache_budget: u64) -> Result<Self, StoreError> {
        Self::open_spec(&StoreSpec::Sqlite, dir, cache_budget)
    }

    /// The records `spec` names; the render cache in `dir` whichever they are. Blocks (the
    /// PostgreSQL driver runs its own runtime): call it outside async code.
    pub fn open_spec(spec: &StoreSpec, dir: &Path, cache_budget: u64) -> Result<Self, StoreError> {
        Self::open_with(spec, CacheChoice::Local, dir, cache_budget)
    }

    /// The records `spec` names and the render cache `cache` names (local: in `dir`).
    pub fn open_with(
        spec: &StoreSpec,
        cache: CacheChoice,
        dir: &Path,
        cache_budget: u64,
    ) -> Result<Self, StoreError> {
        match (spec, cache) {
            (_, CacheChoice::Local) => {
                Self::with_records(open_records(spec, dir)?, dir, cache_budget)
            }
            (StoreSpec::Sqlite, CacheChoice::Shared) => Err(StoreError::SharedCacheNeedsPostgres),
            (StoreSpec::Postgres(url), CacheChoice::Shared) => {
                let records = postgres::PostgresRecords::open(url)?;
                let cache = shared_cache::SharedCache::new(records.pool(), cache_budget)?;
                Ok(Self {
                    records: Box::new(records),
                    cache: Box::new(cache),
                })
            }
        }
    }

    /// `records` with the render cache in `dir` (the store suite's controls wrap real records).
    pub fn with_records(
        records: Box<dyn Records>,
        dir: &Path,
        cache_budget: u64,
    ) -> Result<Self, StoreError> {
        std::fs::create_dir_all(dir).map_err(|e| StoreError::Dir(dir.display().to_string(), e))?;
        Ok(Self {
            records,
            cache: Box::new(RenderCache::open(
                &dir.join("render-cache.sqlite3"),
                cache_budget,
            )?),
        })
    }

    pub fn records(&self) -> &dyn Records {
        self.records.as_ref()
    }

    pub fn cache(&self) -> &dyn Cache {
        self.cache.as_ref()
    }

    pub fn put_scene(&self, id: &str, body: &[u8]) -> Result<bool, StoreError> {
        self.records.put_scene(id, body)
    }

    pub fn get_scene(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        self.records.get_scene(id)
    }

    pub fn put_asset(&self, id: &str, mime: &str, bytes: &[u8]) -> Result<bool, StoreError> {
        self.records.put_asset(id, mime, bytes)
    }

    pub fn get_asset(&self, id: &str) -> Result<Option<(String, Vec<u8>)>, StoreError> {
        self.records.get_asset(id)
    }

    pub fn has_asset(&self, id: &str) -> Result<bool, StoreError> {
        self.records.has_asset(id)
    }

    pub fn counts(&self) -> Result<(u64, u64), StoreError> {
        self.records.counts()
    }

    /// Whether the records' database answers now.
    pub fn ping(&self) -> Result<(), StoreError> {
        self.records.ping()
    }

    pub fn cached_render(&self, key: &str) -> Result<Option<CachedRender>, StoreError> {
        self.cache.get(key)
    }

    pub fn put_render(&self, key: &str, render: &CachedRender) -> Result<(), StoreError> {
        self.cache.put(key, render)
    }

    pub fn cache_bytes(&self) -> u64 {
        self.cache.bytes()
    }
}

pub(crate) fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn store_specs_parse_and_others_are_refused() {
        assert_eq!(StoreSpec::parse(None).unwrap(), StoreSpec::Sqlite);
        assert_eq!(StoreSpec::parse(Some("")).unwrap(), StoreSpec::Sqlite);
        assert_eq!(
            StoreSpec::parse(Some("postgres://u@h/db")).unwrap(),
            StoreSpec::Postgres("postgres://u@h/db".into())
        );
        let err = StoreSpec::parse(Some("mysql://h/db"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("mysql://h/db") && err.contains("postgres://"),
            "{err}"
        );
    }
}
