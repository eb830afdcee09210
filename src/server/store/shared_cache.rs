//! The render cache shared by every server on one PostgreSQL store (`--render-cache shared`):
//! the `renders` table, bounded by `--cache-bytes` over all servers, oldest rows evicted first.
//! Like the local cache it is only a cache: writes are best effort (`ON CONFLICT DO NOTHING`;
//! the same key always holds the same PNG) and a database away costs re-renders, not answers.

use super::cache::CachedRender;
use super::postgres::{classify, pool_error, Pool};
use super::{now, Cache, StoreError};
use std::sync::atomic::{AtomicU64, Ordering};

pub struct SharedCache {
    pool: Pool,
    budget: u64,
    /// The table's size as this server last saw it (`/api/info` reads it outside a blocking
    /// task, so it cannot ask the database).
    used: AtomicU64,
}

impl SharedCache {
    pub fn new(pool: Pool, budget: u64) -> Result<Self, StoreError> {
        let cache = Self {
            pool,
            budget,
            used: AtomicU64::new(0),
        };
        cache.refresh_size()?;
        Ok(cache)
    }

    fn refresh_size(&self) -> Result<(), StoreError> {
        let used: i64 = self
            .pool
            .get()
            .map_err(pool_error)?
            .query_one("SELECT COALESCE(SUM(bytes), 0)::BIGINT FROM renders", &[])
            .map_err(classify)?
            .get(0);
        self.used.store(used.max(0) as u64, Ordering::SeqCst);
        Ok(())
    }
}

impl Cache for SharedCache {
    fn get(&self, key: &str) -> Result<Option<CachedRender>, StoreError> {
        let row = self
            .pool
            .get()
            .map_err(pool_error)?
            .query_opt(
                "SELECT png, render_ms, adapter, warnings, auto FROM renders WHERE key = $1",
                &[&key],
            )
            .map_err(classify)?;
        Ok(row.map(|r| CachedRender {
            png: r.get(0),
            render_ms: r.get(1),
            adapter: r.get(2),
            warnings: r.get(3),
            auto: r.get(4),
        }))
    }

    /// Inserts, then deletes the oldest rows past the budget in one statement (the newest rows
    /// whose running total fits are kept), so servers writing at once cannot overshoot for long.
    fn put(&self, key: &str, render: &CachedRender) -> Result<(), StoreError> {
        let size = render.png.len() as i64;
        if size as u64 > self.budget {
            return Ok(());
        }
        let mut conn = self.pool.get().map_err(pool_error)?;
        conn.execute(
            "INSERT INTO renders (key, png, render_ms, adapter, warnings, auto, bytes, created_at)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8) ON CONFLICT (key) DO NOTHING",
            &[
                &key,
                &render.png,
                &render.render_ms,
                &render.adapter,
                &render.warnings,
                &render.auto,
                &size,
                &now(),
            ],
        )
        .map_err(classify)?;
        conn.execute(
            "DELETE FROM renders WHERE seq IN (
                 SELECT seq FROM (
                     SELECT seq, SUM(bytes) OVER (ORDER BY seq DESC) AS newer FROM renders
                 ) t WHERE newer > $1::BIGINT
             )",
            &[&(self.budget.min(i64::MAX as u64) as i64)],
        )
        .map_err(classify)?;
        drop(conn);
        self.refresh_size()
    }

    fn bytes(&self) -> u64 {
        self.used.load(Ordering::SeqCst)
    }

    fn kind(&self) -> &'static str {
        "shared"
    }
}
