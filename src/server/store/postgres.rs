//! The shared records: PostgreSQL (`--store postgres://…`), for several servers behind one
//! proxy (docs/deploy.md).
//!
//! The sync `postgres` driver and an `r2d2` pool: every store call already runs in a blocking
//! task, so a blocking client fits without a second async stack. Each session sets
//! `synchronous_commit=on` (a row is on the primary's disk before its 201) and a statement
//! timeout; the pool waits a bounded time for a connection. A database that does not answer
//! is [`StoreError::Unavailable`] (the routes answer 503) and the pool reconnects by itself once
//! it is back. Writes are `INSERT … ON CONFLICT DO NOTHING` under content ids, so two servers
//! storing one scene at once both answer its id and one row results.
//!
//! Migrations are numbered; those applied are rows of `shadelab_schema`, run at start under an
//! advisory lock (servers starting together apply each once). A database whose schema is newer
//! than this build's is refused.

use super::{now, Records, StoreError};
use postgres::error::SqlState;
use postgres::NoTls;
use r2d2_postgres::PostgresConnectionManager;
use std::time::Duration;

/// How long a call waits for a pooled connection (or a new one) before answering 503.
const CONNECTION_TIMEOUT: Duration = Duration::from_secs(3);
/// How long `/api/health` waits.
const PING_TIMEOUT: Duration = Duration::from_secs(2);
/// Connecting to the server, per attempt.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// The longest one statement may run (a large asset's insert is well under it).
const STATEMENT_TIMEOUT_MS: u64 = 10_000;
const POOL_SIZE: u32 = 8;
/// `pg_advisory_xact_lock`'s key while migrating ("shadelab" in ASCII, truncated).
const MIGRATION_LOCK: i64 = 0x7368_6164_656c_6162;

/// Each migration once, in order; the version is recorded in `shadelab_schema`. Append only.
const MIGRATIONS: &[(i64, &str)] = &[
    (
        1,
        "CREATE TABLE scenes (
         id TEXT PRIMARY KEY,
         body BYTEA NOT NULL,
         created_at BIGINT NOT NULL
     );
     CREATE TABLE assets (
         id TEXT PRIMARY KEY,
         mime TEXT NOT NULL,
         bytes BYTEA NOT NULL,
         created_at BIGINT NOT NULL
     );",
    ),
    // The shared render cache (`--render-cache shared`); `seq` orders eviction.
    (
        2,
        "CREATE TABLE renders (
         key TEXT PRIMARY KEY,
         png BYTEA NOT NULL,
         render_ms DOUBLE PRECISION NOT NULL,
         adapter TEXT NOT NULL,
         warnings TEXT NOT NULL,
         auto TEXT NOT NULL,
         bytes BIGINT NOT NULL,
         created_at BIGINT NOT NULL,
         seq BIGSERIAL NOT NULL
     );
     CREATE INDEX renders_seq ON renders (seq);",
    ),
];

/// The newest schema version this build knows.
pub fn schema_version() -> i64 {
    MIGRATIONS.last().map_or(0, |m| m.0)
}

pub(super) type Pool = r2d2::Pool<PostgresConnectionManager<NoTls>>;

pub struct PostgresRecords {
    pool: Pool,
    location: String,
}

/// A driver error as the routes see it: no answer (or a server going away, or a timeout) is
/// `Unavailable`; an answer with another SQL state is `Database`.
pub(super) fn classify(e: postgres::Error) -> StoreError {
    let unavailable = match e.code() {
        // No SQL state: the connection failed, closed or timed out, unless the driver itself
        // refused a value (a conversion: a bug here, not an outage).
        None => {
            let text = e.to_string();
            e.is_closed()
                || has_io_source(&e)
                || text.contains("connect")
                || text.contains("timed out")
                || text.contains("timeout")
        }
        Some(code) => [
            SqlState::QUERY_CANCELED,
            SqlState::ADMIN_SHUTDOWN,
            SqlState::CRASH_SHUTDOWN,
            SqlState::CANNOT_CONNECT_NOW,
            SqlState::TOO_MANY_CONNECTIONS,
            SqlState::CONNECTION_FAILURE,
        ]
        .contains(code),
    };
    let text = match e.as_db_error() {
        Some(db) => format!("{} ({})", db.message(), db.code().code()),
        None => {
            let mut text = e.to_string();
            let mut source = std::error::Error::source(&e);
            while let Some(s) = source {
                text.push_str(&format!(": {s}"));
                source = s.source();
            }
            text
        }
    };
    if unavailable {
        StoreError::Unavailable(text)
    } else {
        StoreError::Database(text)
    }
}

fn has_io_source(e: &postgres::Error) -> bool {
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        if s.is::<std::io::Error>() {
            return true;
        }
        source = s.source();
    }
    false
}

pub(super) fn pool_error(e: r2d2::Error) -> StoreError {
    StoreError::Unavailable(e.to_string())
}

/// `host:port/db` (or the socket directory), never the password.
fn describe(config: &postgres::Config) -> String {
    let host = match config.get_hosts().first() {
        Some(postgres::config::Host::Tcp(h)) => h.clone(),
        Some(postgres::config::Host::Unix(p)) => p.display().to_string(),
        None => "localhost".into(),
    };
    let port = config.get_ports().first().copied().unwrap_or(5432);
    let db = config
        .get_dbname()
        .or(config.get_user())
        .unwrap_or("postgres");
    format!("{host}:{port}/{db}")
}

impl PostgresRecords {
    /// Connects, applies the migrations this build has and the database lacks, and refuses a
    /// database whose schema is newer. Blocks; fails (Unavailable) if the database does not
    /// answer within the connection timeout.
    pub fn open(url: &str) -> Result<Self, StoreError> {
        let mut config: postgres::Config = url
            .parse()
            .map_err(|e: postgres::Error| StoreError::BadSpec(format!("{}: {e}", redact(url))))?;
        let options = format!(
            "{} -c synchronous_commit=on -c statement_timeout={STATEMENT_TIMEOUT_MS}",
            config.get_options().unwrap_or("")
        );
        config
            .options(options.trim())
            .connect_timeout(CONNECT_TIMEOUT)
            .application_name("shadelab");
        let location = describe(&config);
        let pool = r2d2::Pool::builder()
            .max_size(POOL_SIZE)
            .min_idle(Some(1))
            .connection_timeout(CONNECTION_TIMEOUT)
            // A failed connection attempt is the caller's 503 (with the reason); the pool's own
            // log line for each retry would repeat it.
            .error_handler(Box::new(r2d2::NopErrorHandler))
            .build_unchecked(PostgresConnectionManager::new(config, NoTls));
        let records = Self { pool, location };
        records.migrate()?;
        Ok(records)
    }

    /// The pool, for the shared render cache.
    pub(super) fn pool(&self) -> Pool {
        self.pool.clone()
    }

    fn conn(&self) -> Result<r2d2::PooledConnection<PostgresConnectionManager<NoTls>>, StoreError> {
        self.pool.get().map_err(pool_error)
    }

    fn migrate(&self) -> Result<(), StoreError> {
        let mut conn = self.conn()?;
        let mut tx = conn.transaction().map_err(classify)?;
        tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])
            .map_err(classify)?;
        tx.batch_execute(
            "CREATE TABLE IF NOT EXISTS shadelab_schema (
                 version BIGINT PRIMARY KEY,
                 applied_at TIMESTAMPTZ NOT NULL DEFAULT now()
             )",
        )
        .map_err(classify)?;
        let found: i64 = tx
            .query_one(
                "SELECT COALESCE(MAX(version), 0)::BIGINT FROM shadelab_schema",
                &[],
            )
            .map_err(classify)?
            .get(0);
        let known = schema_version();
        if found > known {
            return Err(StoreError::NewerSchema { found, known });
        }
        for (version, sql) in MIGRATIONS.iter().filter(|m| m.0 > found) {
            tx.batch_execute(sql).map_err(classify)?;
            tx.execute(
                "INSERT INTO shadelab_schema (version) VALUES ($1)",
                &[version],
            )
            .map_err(classify)?;
            log::info!("{}: applied schema migration {version}", self.location);
        }
        tx.commit().map_err(classify)
    }
}

/// The URL with any password replaced, for messages.
fn redact(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => {
            let userinfo = &url[scheme + 3..at];
            match userinfo.split_once(':') {
                Some((user, _)) => format!("{}{user}:***{}", &url[..scheme + 3], &url[at..]),
                None => url.to_string(),
            }
        }
        _ => url.to_string(),
    }
}

impl Records for PostgresRecords {
    fn put_scene(&self, id: &str, body: &[u8]) -> Result<bool, StoreError> {
        let n = self
            .conn()?
            .execute(
                "INSERT INTO scenes (id, body, created_at) VALUES ($1, $2, $3)
                 ON CONFLICT (id) DO NOTHING",
                &[&id, &body, &now()],
            )
            .map_err(classify)?;
        Ok(n == 1)
    }

    fn get_scene(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        let row = self
            .conn()?
            .query_opt("SELECT body FROM scenes WHERE id = $1", &[&id])
            .map_err(classify)?;
        Ok(row.map(|r| r.get(0)))
    }

    fn put_asset(&self, id: &str, mime: &str, bytes: &[u8]) -> Result<bool, StoreError> {
        let n = self
            .conn()?
            .execute(
                "INSERT INTO assets (id, mime, bytes, created_at) VALUES ($1, $2, $3, $4)
                 ON CONFLICT (id) DO NOTHING",
                &[&id, &mime, &bytes, &now()],
            )
            .map_err(classify)?;
        Ok(n == 1)
    }

    fn get_asset(&self, id: &str) -> Result<Option<(String, Vec<u8>)>, StoreError> {
        let row = self
            .conn()?
            .query_opt("SELECT mime, bytes FROM assets WHERE id = $1", &[&id])
            .map_err(classify)?;
        Ok(row.map(|r| (r.get(0), r.get(1))))
    }

    fn has_asset(&self, id: &str) -> Result<bool, StoreError> {
        let row = self
            .conn()?
            .query_opt("SELECT 1 FROM assets WHERE id = $1", &[&id])
            .map_err(classify)?;
        Ok(row.is_some())
    }

    fn counts(&self) -> Result<(u64, u64), StoreError> {
        let row = self
            .conn()?
            .query_one(
                "SELECT (SELECT COUNT(*) FROM scenes), (SELECT COUNT(*) FROM assets)",
                &[],
            )
            .map_err(classify)?;
        let (scenes, assets): (i64, i64) = (row.get(0), row.get(1));
        Ok((scenes.max(0) as u64, assets.max(0) as u64))
    }

    fn ping(&self) -> Result<(), StoreError> {
        let mut conn = self.pool.get_timeout(PING_TIMEOUT).map_err(pool_error)?;
        conn.simple_query("SELECT 1").map_err(classify)?;
        Ok(())
    }

    fn kind(&self) -> &'static str {
        "postgres"
    }

    fn location(&self) -> String {
        self.location.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passwords_are_redacted_from_messages() {
        assert_eq!(
            redact("postgres://app:s3cret@db:5432/shadelab"),
            "postgres://app:***@db:5432/shadelab"
        );
        assert_eq!(redact("postgres://app@db/x"), "postgres://app@db/x");
    }
}
