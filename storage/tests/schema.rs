//! Every old schema version, upgraded, is the same as a new database; newer ones are refused.

use plasys_storage::{schema, Database, StorageError};
use rusqlite::Connection;
use std::path::Path;

/// A structural description of a database's schema: tables with columns, foreign keys,
/// indexes with their columns, plus the version pragmas.
fn describe(path: &Path) -> Vec<String> {
    let c = Connection::open(path).expect("open raw");
    let mut out = Vec::new();
    let app: i32 = c
        .pragma_query_value(None, "application_id", |r| r.get(0))
        .expect("app id");
    let ver: u32 = c
        .pragma_query_value(None, "user_version", |r| r.get(0))
        .expect("version");
    out.push(format!("application_id={app:#x} user_version={ver}"));
    let mut stmt = c
        .prepare(
            "SELECT type, name, tbl_name FROM sqlite_master
             WHERE name NOT LIKE 'sqlite_%' ORDER BY type, name",
        )
        .expect("master");
    let objects: Vec<(String, String, String)> = stmt
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
        .expect("q")
        .collect::<Result<_, _>>()
        .expect("rows");
    for (kind, name, table) in objects {
        out.push(format!("{kind} {name} on {table}"));
        let pragmas: &[&str] = match kind.as_str() {
            "table" => &["table_xinfo", "foreign_key_list", "index_list"],
            "index" => &["index_xinfo"],
            _ => &[],
        };
        for pragma in pragmas {
            let mut stmt = c
                .prepare(&format!("SELECT * FROM pragma_{pragma}(?1)"))
                .expect("pragma");
            let n = stmt.column_count();
            let rows: Vec<String> = stmt
                .query_map([&name], |r| {
                    let cells: Vec<String> = (0..n)
                        .map(|i| match r.get_ref(i) {
                            Ok(v) => format!("{v:?}"),
                            Err(e) => e.to_string(),
                        })
                        .collect();
                    Ok(cells.join("|"))
                })
                .expect("q")
                .collect::<Result<_, _>>()
                .expect("rows");
            for row in rows {
                out.push(format!("  {pragma}: {row}"));
            }
        }
    }
    // CHECK constraints and defaults live only in the SQL text: compare it with whitespace and
    // comments removed.
    let mut stmt = c
        .prepare("SELECT name, sql FROM sqlite_master WHERE sql NOT NULL ORDER BY name")
        .expect("sql");
    let sql: Vec<(String, String)> = stmt
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))
        .expect("q")
        .collect::<Result<_, _>>()
        .expect("rows");
    for (name, text) in sql {
        let normal: String = text
            .lines()
            .map(|l| l.split("--").next().unwrap_or(""))
            .collect::<String>()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
            .replace(" ,", ",");
        out.push(format!("sql {name}: {normal}"));
    }
    out
}

/// The frozen creation script of each released version (tests/schema_history/vN.sql).
fn history(version: u32) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/schema_history")
        .join(format!("v{version}.sql"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn every_old_version_upgrades_to_the_new_schema() {
    let dir = tempfile::tempdir().expect("tempdir");
    let new = dir.path().join("new.db");
    drop(Database::open(&new).expect("new db"));
    let want = describe(&new);
    assert!(want[0].contains(&format!("user_version={}", schema::VERSION)));
    for version in 1..=schema::VERSION {
        let old = dir.path().join(format!("v{version}.db"));
        {
            let c = Connection::open(&old).expect("raw");
            c.execute_batch(&history(version)).expect("old schema");
            c.pragma_update(None, "application_id", schema::APPLICATION_ID)
                .expect("id");
            c.pragma_update(None, "user_version", version)
                .expect("version");
        }
        drop(Database::open(&old).expect("upgrade"));
        let got = describe(&old);
        assert_eq!(got, want, "schema after upgrading from v{version}");
    }
    // The newest frozen file must be the current schema (freeze it when bumping VERSION).
    let frozen = dir.path().join("frozen.db");
    {
        let c = Connection::open(&frozen).expect("raw");
        c.execute_batch(&history(schema::VERSION)).expect("sql");
        c.pragma_update(None, "application_id", schema::APPLICATION_ID)
            .expect("id");
        c.pragma_update(None, "user_version", schema::VERSION)
            .expect("v");
    }
    assert_eq!(describe(&frozen), want);
}

#[test]
fn upgrade_refuses_unknown_versions() {
    let mut c = Connection::open_in_memory().expect("mem");
    let tx = c.transaction().expect("tx");
    assert!(schema::upgrade_from(&tx, schema::VERSION + 1).is_err());
    assert!(schema::upgrade_from(&tx, 0).is_err());
}

#[test]
fn new_database_is_stamped_and_in_wal_mode() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("sub/dir/plasys.db");
    drop(Database::open(&path).expect("creates parent dirs"));
    let bytes = std::fs::read(&path).expect("read");
    assert_eq!(&bytes[..16], b"SQLite format 3\0");
    // Application id and version are in the file header itself (offsets 68 and 60).
    assert_eq!(
        i32::from_be_bytes([bytes[68], bytes[69], bytes[70], bytes[71]]),
        schema::APPLICATION_ID
    );
    assert_eq!(
        u32::from_be_bytes([bytes[60], bytes[61], bytes[62], bytes[63]]),
        schema::VERSION
    );
    let c = Connection::open(&path).expect("raw");
    let mode: String = c
        .pragma_query_value(None, "journal_mode", |r| r.get(0))
        .expect("mode");
    assert_eq!(mode, "wal");
    // Foreign keys are enforced on our connections: a frame for a missing trip is refused.
    let mut db = Database::open(&path).expect("open");
    let err = db
        .write(|tx| {
            tx.execute(
                "INSERT INTO frames (trip_id, arrival_s, data) VALUES (42, 0.0, x'00')",
                [],
            )
        })
        .expect_err("foreign key enforced");
    assert_eq!(
        err.sqlite_error_code(),
        Some(rusqlite::ErrorCode::ConstraintViolation)
    );
    let err = db.trip_row(42).expect_err("no trip");
    assert!(matches!(
        err,
        StorageError::NotFound {
            what: "trip",
            id: 42
        }
    ));
}
