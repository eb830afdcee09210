//! The store suite: the same checks, run against the embedded SQLite records and against a
//! throwaway PostgreSQL cluster (`pg_support`), so `--store postgres://…` keeps every guarantee
//! the default keeps: byte-exact rows, first write wins, idempotent concurrent writes (one row),
//! durability across reopening, and a newer schema refused with both versions named. Then the
//! PostgreSQL-only behaviour: a database that goes away is `Unavailable` within a bounded time,
//! and the same store works again once it is back.

use crate::pg_support;

use pg_support::PgCluster;
use shadelab::server::store::{
    self, CacheChoice, CachedRender, Records, Store, StoreError, StoreSpec,
};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

static FRESH: AtomicUsize = AtomicUsize::new(0);

/// One store, new and empty: where its records are and its data directory (the render cache).
struct Fresh {
    spec: StoreSpec,
    dir: PathBuf,
    /// The negative control's fault, wrapped around the real records.
    fault: Option<Fault>,
    /// The render cache with these records: local beside SQLite, shared in PostgreSQL.
    cache: CacheChoice,
}

type Fault = fn(Box<dyn Records>) -> Box<dyn Records>;

impl Fresh {
    fn open(&self) -> Result<Store, StoreError> {
        self.open_budget(1 << 20)
    }

    fn open_budget(&self, cache_budget: u64) -> Result<Store, StoreError> {
        match self.fault {
            Some(fault) => {
                let records = fault(store::open_records(&self.spec, &self.dir)?);
                Store::with_records(records, &self.dir, cache_budget)
            }
            None => Store::open_with(&self.spec, self.cache, &self.dir, cache_budget),
        }
    }

    fn store(&self) -> Store {
        self.open()
            .unwrap_or_else(|e| panic!("opening {:?}: {e}", self.spec))
    }
}

/// What differs between the two databases: making an empty store, and writing a schema version
/// behind the store's back (to see a newer schema refused).
trait Backend {
    fn fresh(&self) -> Fresh;
    fn set_schema_version(&self, fresh: &Fresh, version: i64);
    fn known_version(&self) -> i64;
}

fn temp_dir(name: &str) -> PathBuf {
    let n = FRESH.fetch_add(1, Ordering::SeqCst);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("store-suite")
        .join(format!("{name}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create a test directory");
    dir
}

struct Sqlite;

impl Backend for Sqlite {
    fn fresh(&self) -> Fresh {
        Fresh {
            spec: StoreSpec::Sqlite,
            dir: temp_dir("sqlite"),
            fault: None,
            cache: CacheChoice::Local,
        }
    }

    fn set_schema_version(&self, fresh: &Fresh, version: i64) {
        let db = rusqlite::Connection::open(fresh.dir.join("shadelab.sqlite3")).unwrap();
        db.pragma_update(None, "user_version", version).unwrap();
    }

    fn known_version(&self) -> i64 {
        shadelab::server::store::sqlite::SCHEMA_VERSION
    }
}

struct Postgres {
    cluster: PgCluster,
}

impl Backend for Postgres {
    fn fresh(&self) -> Fresh {
        let n = FRESH.fetch_add(1, Ordering::SeqCst);
        Fresh {
            spec: StoreSpec::Postgres(self.cluster.create_db(&format!("suite_{n}"))),
            dir: temp_dir("postgres"),
            fault: None,
            cache: CacheChoice::Shared,
        }
    }

    fn set_schema_version(&self, fresh: &Fresh, version: i64) {
        let StoreSpec::Postgres(url) = &fresh.spec else {
            unreachable!()
        };
        let mut db = postgres::Client::connect(url, postgres::NoTls).unwrap();
        db.execute(
            "DELETE FROM shadelab_schema WHERE version > $1",
            &[&version],
        )
        .unwrap();
        db.execute(
            "INSERT INTO shadelab_schema (version) VALUES ($1) ON CONFLICT DO NOTHING",
            &[&version],
        )
        .unwrap();
    }

    fn known_version(&self) -> i64 {
        shadelab::server::store::postgres::schema_version()
    }
}

fn scenes_are_kept_byte_for_byte_and_first_write_wins(b: &dyn Backend) {
    let fresh = b.fresh();
    let store = fresh.store();
    assert!(store.put_scene("abc", b"{ \"x\": 1 }").unwrap());
    assert!(
        !store.put_scene("abc", b"{\"x\":1}").unwrap(),
        "second write"
    );
    assert_eq!(store.get_scene("abc").unwrap().unwrap(), b"{ \"x\": 1 }");
    assert_eq!(store.get_scene("nope").unwrap(), None);
    // Every byte value, a NUL among them.
    let binary: Vec<u8> = (0..=255).collect();
    assert!(store.put_scene("bin", &binary).unwrap());
    assert_eq!(store.get_scene("bin").unwrap().unwrap(), binary);
    drop(store);
    let store = fresh.store();
    assert_eq!(
        store.get_scene("abc").unwrap().unwrap(),
        b"{ \"x\": 1 }",
        "after reopening"
    );
}

fn assets_are_kept_with_their_type(b: &dyn Backend) {
    let fresh = b.fresh();
    let store = fresh.store();
    // 4 MiB, every byte position distinct enough to catch a truncation or a shift.
    let big: Vec<u8> = (0..4u32 << 20)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    assert!(!store.has_asset("asset:big").unwrap());
    assert!(store.put_asset("asset:big", "image/png", &big).unwrap());
    assert!(store.has_asset("asset:big").unwrap());
    assert!(!store
        .put_asset("asset:big", "image/jpeg", b"other")
        .unwrap());
    let (mime, bytes) = store.get_asset("asset:big").unwrap().unwrap();
    assert_eq!(mime, "image/png", "the first write's type stays");
    assert!(bytes == big, "the bytes read back differ from those stored");
    assert_eq!(store.get_asset("asset:none").unwrap(), None);
    assert!(!store.has_asset("asset:none").unwrap());
}

fn counts_count_rows(b: &dyn Backend) {
    let store = b.fresh().store();
    assert_eq!(store.counts().unwrap(), (0, 0));
    for n in 0..3 {
        store.put_scene(&format!("s{n}"), b"{}").unwrap();
    }
    store.put_scene("s0", b"{}").unwrap();
    store.put_asset("a", "image/png", b"png").unwrap();
    assert_eq!(store.counts().unwrap(), (3, 1));
    store.ping().unwrap();
}

/// Eight stores opened at once on one empty database (eight servers starting together: the
/// migrations apply once), each storing the same scene at the same moment: one call stores it,
/// every call can read it, one row results.
fn concurrent_writes_of_one_scene_store_one_row(b: &dyn Backend) {
    let fresh = Arc::new(b.fresh());
    fresh.store(); // the data directory's render cache, made once
    let barrier = Arc::new(std::sync::Barrier::new(8));
    let threads: Vec<_> = (0..8)
        .map(|_| {
            let (fresh, barrier) = (fresh.clone(), barrier.clone());
            std::thread::spawn(move || {
                barrier.wait();
                let store = fresh.store();
                barrier.wait();
                let stored = store.put_scene("same", b"{\"same\":true}").unwrap();
                (stored, store.get_scene("same").unwrap())
            })
        })
        .collect();
    let results: Vec<_> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    assert_eq!(
        results.iter().filter(|r| r.0).count(),
        1,
        "exactly one call stored it"
    );
    for (_, body) in &results {
        assert_eq!(body.as_deref(), Some(&b"{\"same\":true}"[..]));
    }
    assert_eq!(fresh.store().counts().unwrap(), (1, 0));
}

fn a_newer_schema_is_refused_with_both_versions(b: &dyn Backend) {
    let fresh = b.fresh();
    let store = fresh.store();
    store.put_scene("kept", b"{}").unwrap();
    drop(store);
    // Control: the known version opens.
    b.set_schema_version(&fresh, b.known_version());
    fresh.store();
    let newer = b.known_version() + 1;
    b.set_schema_version(&fresh, newer);
    let err = match fresh.open() {
        Ok(_) => panic!("a store with schema {newer} opened"),
        Err(e) => e,
    };
    assert!(
        matches!(err, StoreError::NewerSchema { found, known } if found == newer && known == b.known_version()),
        "{err:?}"
    );
    let text = err.to_string();
    assert!(
        text.contains(&newer.to_string()) && text.contains(&b.known_version().to_string()),
        "{text}"
    );
}

/// The render cache (local with SQLite, shared with PostgreSQL): bounded by its budget, the
/// oldest evicted first, what it holds read back whole; its size survives reopening.
fn the_render_cache_stays_within_its_budget(b: &dyn Backend) {
    let fresh = b.fresh();
    let store = fresh.open_budget(250).unwrap();
    let render = |n: u8| CachedRender {
        png: vec![n; 100],
        render_ms: 1.5,
        adapter: "test".into(),
        warnings: "[]".into(),
        auto: String::new(),
    };
    assert_eq!(store.cached_render("k0").unwrap(), None);
    for n in 0..5 {
        store.put_render(&format!("k{n}"), &render(n)).unwrap();
        assert!(store.cache_bytes() <= 250, "{} bytes", store.cache_bytes());
    }
    assert_eq!(store.cache_bytes(), 200);
    assert_eq!(store.cached_render("k0").unwrap(), None, "oldest evicted");
    assert_eq!(store.cached_render("k2").unwrap(), None, "oldest evicted");
    assert_eq!(store.cached_render("k4").unwrap(), Some(render(4)));
    assert_eq!(store.cached_render("k3").unwrap(), Some(render(3)));
    // Larger than the whole budget: not cached, nothing evicted.
    let huge = CachedRender {
        png: vec![9; 300],
        ..render(9)
    };
    store.put_render("huge", &huge).unwrap();
    assert_eq!(store.cached_render("huge").unwrap(), None);
    assert_eq!(store.cached_render("k4").unwrap(), Some(render(4)));
    drop(store);
    assert_eq!(
        fresh.open_budget(250).unwrap().cache_bytes(),
        200,
        "after reopening"
    );
}

type Check = fn(&dyn Backend);

const SUITE: &[(&str, Check)] = &[
    (
        "scenes_are_kept_byte_for_byte_and_first_write_wins",
        scenes_are_kept_byte_for_byte_and_first_write_wins,
    ),
    (
        "assets_are_kept_with_their_type",
        assets_are_kept_with_their_type,
    ),
    ("counts_count_rows", counts_count_rows),
    (
        "concurrent_writes_of_one_scene_store_one_row",
        concurrent_writes_of_one_scene_store_one_row,
    ),
    (
        "the_render_cache_stays_within_its_budget",
        the_render_cache_stays_within_its_budget,
    ),
    (
        "a_newer_schema_is_refused_with_both_versions",
        a_newer_schema_is_refused_with_both_versions,
    ),
];

fn run_suite(backend: &dyn Backend, name: &str) {
    for (check_name, check) in SUITE {
        eprintln!("store suite on {name}: {check_name}");
        check(backend);
    }
}

#[test]
fn sqlite_passes_the_store_suite() {
    run_suite(&Sqlite, "sqlite");
}

#[test]
fn postgres_passes_the_store_suite() {
    run_suite(
        &Postgres {
            cluster: PgCluster::start(),
        },
        "postgres",
    );
}

/// The negative control: records that report every scene write as new (a store that cannot
/// tell a first write from a repeat, as `INSERT` without `ON CONFLICT DO NOTHING` semantics
/// would) fail the suite's write checks.
struct ClaimsEveryWrite(Box<dyn Records>);

impl Records for ClaimsEveryWrite {
    fn put_scene(&self, id: &str, body: &[u8]) -> Result<bool, StoreError> {
        self.0.put_scene(id, body).map(|_| true)
    }
    fn get_scene(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        self.0.get_scene(id)
    }
    fn put_asset(&self, id: &str, mime: &str, bytes: &[u8]) -> Result<bool, StoreError> {
        self.0.put_asset(id, mime, bytes)
    }
    fn get_asset(&self, id: &str) -> Result<Option<(String, Vec<u8>)>, StoreError> {
        self.0.get_asset(id)
    }
    fn has_asset(&self, id: &str) -> Result<bool, StoreError> {
        self.0.has_asset(id)
    }
    fn counts(&self) -> Result<(u64, u64), StoreError> {
        self.0.counts()
    }
    fn ping(&self) -> Result<(), StoreError> {
        self.0.ping()
    }
    fn kind(&self) -> &'static str {
        "faulty"
    }
    fn location(&self) -> String {
        self.0.location()
    }
}

struct Faulty;

impl Backend for Faulty {
    fn fresh(&self) -> Fresh {
        Fresh {
            fault: Some(|records| Box::new(ClaimsEveryWrite(records))),
            ..Sqlite.fresh()
        }
    }

    fn set_schema_version(&self, fresh: &Fresh, version: i64) {
        Sqlite.set_schema_version(fresh, version)
    }

    fn known_version(&self) -> i64 {
        Sqlite.known_version()
    }
}

#[test]
fn the_suite_fails_records_that_claim_every_write() {
    for (name, check) in [
        SUITE[0],
        (
            "concurrent_writes_of_one_scene_store_one_row",
            concurrent_writes_of_one_scene_store_one_row as Check,
        ),
    ] {
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| check(&Faulty)));
        assert!(outcome.is_err(), "{name} passed faulty records");
    }
    // The checks that do not look at what a write reports still pass: the fault is that one.
    counts_count_rows(&Faulty);
}

/// The database stopped under an open store: calls fail as `Unavailable` (the routes' 503)
/// within a bounded time, not an error that looks like data loss and not a hang; started again,
/// the same store works without being reopened.
#[test]
fn postgres_going_away_is_unavailable_then_the_store_recovers() {
    let mut cluster = PgCluster::start();
    let fresh = Fresh {
        spec: StoreSpec::Postgres(cluster.create_db("outage")),
        dir: temp_dir("outage"),
        fault: None,
        cache: CacheChoice::Local,
    };
    let store = fresh.store();
    assert!(store.put_scene("before", b"{}").unwrap());
    cluster.stop_server();
    for attempt in 0..3 {
        let started = Instant::now();
        let put = store.put_scene(&format!("during{attempt}"), b"{}");
        let elapsed = started.elapsed();
        eprintln!("put_scene while down, attempt {attempt}: {elapsed:?}");
        assert!(matches!(put, Err(StoreError::Unavailable(_))), "{put:?}");
        // The pool's 3 s connection wait; measured 3.000–3.003 s.
        assert!(elapsed < Duration::from_millis(3500), "took {elapsed:?}");
        assert!(matches!(store.ping(), Err(StoreError::Unavailable(_))));
        assert!(matches!(
            store.get_scene("before"),
            Err(StoreError::Unavailable(_))
        ));
    }
    // Control for the classification: a reopen while down fails the same way, naming why.
    match fresh.open() {
        Err(StoreError::Unavailable(why)) => assert!(!why.is_empty()),
        Err(e) => panic!("opening while down: {e:?}"),
        Ok(_) => panic!("opened while the database was down"),
    }
    cluster.start_server();
    let deadline = Instant::now() + Duration::from_secs(30);
    while store.ping().is_err() {
        assert!(Instant::now() < deadline, "the store did not recover");
        std::thread::sleep(Duration::from_millis(100));
    }
    assert!(store.put_scene("after", b"{}").unwrap());
    assert_eq!(
        store.get_scene("before").unwrap().as_deref(),
        Some(&b"{}"[..])
    );
    assert_eq!(
        store.counts().unwrap(),
        (2, 0),
        "nothing written while down"
    );
}
