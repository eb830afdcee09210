//! The embedded records: SQLite (bundled), `shadelab.sqlite3` in the data directory.
//!
//! Scenes (the posted body, byte for byte, under its content id) and uploaded assets (under the
//! hash of their bytes), in WAL mode with `synchronous=FULL`: a write is on disk before it is
//! acknowledged, so nothing acknowledged is lost to a crash or `kill -9`. Rows are only ever
//! inserted, never changed. The schema's version is `PRAGMA user_version`; a file from a newer
//! shadelab is refused rather than read.

use super::{now, Records, StoreError};
use rusqlite::{params, Connection, OptionalExtension};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The schema version this build writes and reads.
pub const SCHEMA_VERSION: i64 = 1;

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

/// Opens `path` in WAL mode with the given `synchronous` level.
pub(super) fn open_wal(path: &Path, synchronous: &str) -> Result<Connection, StoreError> {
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

pub struct SqliteRecords {
    db: Mutex<Connection>,
    path: PathBuf,
}

impl SqliteRecords {
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let db = open_wal(path, "FULL")?;
        let found: i64 = db.query_row("PRAGMA user_version", [], |r| r.get(0))?;
        if found > SCHEMA_VERSION {
            return Err(StoreError::NewerSchema {
                found,
                known: SCHEMA_VERSION,
            });
        }
        db.execute_batch(SCHEMA)?;
        Ok(Self {
            db: Mutex::new(db),
            path: path.to_path_buf(),
        })
    }

    fn db(&self) -> Result<std::sync::MutexGuard<'_, Connection>, StoreError> {
        self.db.lock().map_err(|_| StoreError::Poisoned)
    }
}

impl Records for SqliteRecords {
    fn put_scene(&self, id: &str, body: &[u8]) -> Result<bool, StoreError> {
        let n = self.db()?.execute(
            "INSERT OR IGNORE INTO scenes (id, body, created_at) VALUES (?1, ?2, ?3)",
            params![id, body, now()],
        )?;
        Ok(n == 1)
    }

    fn get_scene(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(self
            .db()?
            .query_row("SELECT body FROM scenes WHERE id = ?1", [id], |r| r.get(0))
            .optional()?)
    }

    fn put_asset(&self, id: &str, mime: &str, bytes: &[u8]) -> Result<bool, StoreError> {
        let n = self.db()?.execute(
            "INSERT OR IGNORE INTO assets (id, mime, bytes, created_at) VALUES (?1, ?2, ?3, ?4)",
            params![id, mime, bytes, now()],
        )?;
        Ok(n == 1)
    }

    fn get_asset(&self, id: &str) -> Result<Option<(String, Vec<u8>)>, StoreError> {
        Ok(self
            .db()?
            .query_row("SELECT mime, bytes FROM assets WHERE id = ?1", [id], |r| {
                Ok((r.get(0)?, r.get(1)?))
            })
            .optional()?)
    }

    fn has_asset(&self, id: &str) -> Result<bool, StoreError> {
        Ok(self
            .db()?
            .query_row("SELECT 1 FROM assets WHERE id = ?1", [id], |_| Ok(()))
            .optional()?
            .is_some())
    }

    fn counts(&self) -> Result<(u64, u64), StoreError> {
        let db = self.db()?;
        let scenes: i64 = db.query_row("SELECT COUNT(*) FROM scenes", [], |r| r.get(0))?;
        let assets: i64 = db.query_row("SELECT COUNT(*) FROM assets", [], |r| r.get(0))?;
        Ok((scenes.max(0) as u64, assets.max(0) as u64))
    }

    fn ping(&self) -> Result<(), StoreError> {
        self.db()?.query_row("SELECT 1", [], |_| Ok(()))?;
        Ok(())
    }

    fn kind(&self) -> &'static str {
        "sqlite"
    }

    fn location(&self) -> String {
        self.path.display().to_string()
    }
}
