//! The persistent job queue (SQLite). Jobs, their bundles and their finished work survive a
//! restart: every finished tile of the iteration being rendered is stored as it arrives, and
//! after each completed iteration the job's running sums (the film, exact f64) replace them in
//! one transaction, so a crash at any point leaves the last checkpoint whole. A job that was
//! preparing or rendering when the coordinator stopped is queued again on start and resumes
//! from its checkpoint: it prepares its current iteration again (deterministic) and renders
//! only the tiles not stored.

use rusqlite::{params, Connection, OptionalExtension};
use std::path::Path;
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobState {
    Queued,
    Preparing,
    Rendering,
    Done,
    Failed,
    Cancelled,
}

impl JobState {
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Preparing => "preparing",
            JobState::Rendering => "rendering",
            JobState::Done => "done",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }
    pub fn parse(s: &str) -> JobState {
        match s {
            "queued" => JobState::Queued,
            "preparing" => JobState::Preparing,
            "rendering" => JobState::Rendering,
            "done" => JobState::Done,
            "cancelled" => JobState::Cancelled,
            _ => JobState::Failed,
        }
    }
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobState::Done | JobState::Failed | JobState::Cancelled
        )
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct JobRow {
    pub id: i64,
    pub name: String,
    pub priority: i32,
    pub state: JobState,
    pub error: String,
    pub tiles_done: u32,
    pub tiles_total: u32,
    pub created: f64,
    pub updated: f64,
    pub phase_seconds_json: String,
    pub effects_json: String,
    pub output_exr: String,
    pub output_png: String,
    pub integrator: String,
    pub iterations_done: u32,
    /// The iteration budget (0: the scene's, resolved when the job starts, or a time budget).
    pub iterations_total: u32,
    pub time_budget: f64,
    /// Seconds of rendering spent so far, across restarts (what a time budget counts).
    pub elapsed: f64,
    pub radius: f64,
    /// The user who submitted it ("" without authentication).
    pub owner: String,
}

pub struct Db {
    conn: Mutex<Connection>,
    /// Bumped after every write, so watchers wait for a change instead of polling.
    changes: tokio::sync::watch::Sender<u64>,
}

pub fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

const COLUMNS: &str = "id, name, priority, state, error, tiles_done, tiles_total, created, updated, phase_seconds, effects, output_exr, output_png, integrator, iterations_done, iterations_total, time_budget, elapsed, radius, owner";

/// Columns added after the first release, with their definitions: added to older databases.
const ADDED_COLUMNS: &[(&str, &str)] = &[
    ("integrator", "TEXT NOT NULL DEFAULT ''"),
    ("iterations_done", "INTEGER NOT NULL DEFAULT 0"),
    ("iterations_total", "INTEGER NOT NULL DEFAULT 0"),
    ("time_budget", "REAL NOT NULL DEFAULT 0"),
    ("elapsed", "REAL NOT NULL DEFAULT 0"),
    ("radius", "REAL NOT NULL DEFAULT 0"),
    ("owner", "TEXT NOT NULL DEFAULT ''"),
];

/// A job's last checkpoint: its running film after `iterations_done` iterations.
pub struct Checkpoint {
    pub iterations_done: u32,
    pub elapsed: f64,
    pub film: Vec<u8>,
}

fn row(r: &rusqlite::Row) -> rusqlite::Result<JobRow> {
    Ok(JobRow {
        id: r.get(0)?,
        name: r.get(1)?,
        priority: r.get(2)?,
        state: JobState::parse(&r.get::<_, String>(3)?),
        error: r.get(4)?,
        tiles_done: r.get(5)?,
        tiles_total: r.get(6)?,
        created: r.get(7)?,
        updated: r.get(8)?,
        phase_seconds_json: r.get(9)?,
        effects_json: r.get(10)?,
        output_exr: r.get(11)?,
        output_png: r.get(12)?,
        integrator: r.get(13)?,
        iterations_done: r.get(14)?,
        iterations_total: r.get(15)?,
        time_budget: r.get(16)?,
        elapsed: r.get(17)?,
        radius: r.get(18)?,
        owner: r.get(19)?,
    })
}

impl Db {
    pub fn open(path: &Path) -> rusqlite::Result<Db> {
        Self::open_limited(path, None)
    }

    /// Opens the database; with `max_bytes`, writes that would grow the file past it fail
    /// (SQLite's "database or disk is full"), as a full disk would.
    pub fn open_limited(path: &Path, max_bytes: Option<u64>) -> rusqlite::Result<Db> {
        let conn = Connection::open(path)?;
        conn.busy_timeout(std::time::Duration::from_secs(5))?;
        conn.execute_batch(
            "PRAGMA journal_mode = WAL;
             PRAGMA synchronous = NORMAL;
             CREATE TABLE IF NOT EXISTS jobs (
               id INTEGER PRIMARY KEY AUTOINCREMENT,
               name TEXT NOT NULL,
               priority INTEGER NOT NULL,
               state TEXT NOT NULL,
               error TEXT NOT NULL DEFAULT '',
               tiles_done INTEGER NOT NULL DEFAULT 0,
               tiles_total INTEGER NOT NULL DEFAULT 0,
               created REAL NOT NULL,
               updated REAL NOT NULL,
               phase_seconds TEXT NOT NULL DEFAULT '{}',
               effects TEXT NOT NULL DEFAULT '[]',
               output_exr TEXT NOT NULL DEFAULT '',
               output_png TEXT NOT NULL DEFAULT '',
               bundle BLOB NOT NULL
             );
             -- Large values live in tables of their own: SQLite walks a row's overflow pages
             -- to reach the columns after a blob, and the jobs row is updated per tile.
             CREATE TABLE IF NOT EXISTS bundles (
               job INTEGER PRIMARY KEY,
               data BLOB NOT NULL
             );
             CREATE TABLE IF NOT EXISTS checkpoints (
               job INTEGER PRIMARY KEY,
               film BLOB NOT NULL
             );
             CREATE TABLE IF NOT EXISTS tiles (
               job INTEGER NOT NULL,
               iteration INTEGER NOT NULL,
               tile INTEGER NOT NULL,
               data BLOB NOT NULL,
               PRIMARY KEY (job, iteration, tile)
             );",
        )?;
        let have: Vec<String> = conn
            .prepare("SELECT name FROM pragma_table_info('jobs')")?
            .query_map([], |r| r.get(0))?
            .collect::<rusqlite::Result<_>>()?;
        for (name, def) in ADDED_COLUMNS {
            if !have.iter().any(|h| h == name) {
                conn.execute_batch(&format!("ALTER TABLE jobs ADD COLUMN {name} {def}"))?;
            }
        }
        // Bundles of databases from before the bundles table move there.
        conn.execute_batch(
            "INSERT OR IGNORE INTO bundles (job, data) SELECT id, bundle FROM jobs WHERE length(bundle) > 0;
             UPDATE jobs SET bundle = X'' WHERE length(bundle) > 0;",
        )?;
        if let Some(max) = max_bytes {
            let page: u64 = conn.query_row("PRAGMA page_size", [], |r| r.get(0))?;
            conn.query_row(
                &format!("PRAGMA max_page_count = {}", (max / page).max(1)),
                [],
                |_| Ok(()),
            )?;
        }
        // Jobs interrupted by a stop start over.
        conn.execute(
            "UPDATE jobs SET state = 'queued', tiles_done = 0, updated = ?1 WHERE state IN ('preparing', 'rendering')",
            params![now()],
        )?;
        Ok(Db {
            conn: Mutex::new(conn),
            changes: tokio::sync::watch::Sender::new(0),
        })
    }

    fn c(&self) -> std::sync::MutexGuard<'_, Connection> {
        self.conn.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Runs one write and tells the watchers; returns the rows changed.
    fn write(&self, sql: &str, params: impl rusqlite::Params) -> rusqlite::Result<usize> {
        let n = self.c().execute(sql, params)?;
        self.changes.send_modify(|v| *v = v.wrapping_add(1));
        Ok(n)
    }

    /// A receiver that sees a change after each write to the queue.
    pub fn subscribe(&self) -> tokio::sync::watch::Receiver<u64> {
        self.changes.subscribe()
    }

    #[allow(clippy::too_many_arguments)]
    pub fn insert(
        &self,
        name: &str,
        priority: i32,
        bundle: &[u8],
        state: JobState,
        error: &str,
        iterations: u32,
        time_budget: f64,
        owner: &str,
    ) -> rusqlite::Result<i64> {
        let id = {
            let mut c = self.c();
            let tx = c.transaction()?;
            tx.execute(
                "INSERT INTO jobs (name, priority, state, error, created, updated, bundle, iterations_total, time_budget, owner) VALUES (?1, ?2, ?3, ?4, ?5, ?5, X'', ?6, ?7, ?8)",
                params![name, priority, state.as_str(), error, now(), iterations, time_budget, owner],
            )?;
            let id = tx.last_insert_rowid();
            tx.execute(
                "INSERT INTO bundles (job, data) VALUES (?1, ?2)",
                params![id, bundle],
            )?;
            tx.commit()?;
            id
        };
        self.changes.send_modify(|v| *v = v.wrapping_add(1));
        Ok(id)
    }

    pub fn get(&self, id: i64) -> rusqlite::Result<Option<JobRow>> {
        self.c()
            .query_row(
                &format!("SELECT {COLUMNS} FROM jobs WHERE id = ?1"),
                params![id],
                row,
            )
            .optional()
    }

    pub fn list(&self) -> rusqlite::Result<Vec<JobRow>> {
        let c = self.c();
        let mut st = c.prepare(&format!("SELECT {COLUMNS} FROM jobs ORDER BY id"))?;
        let rows = st.query_map([], row)?.collect();
        rows
    }

    /// A time-budget job planned into a one-iteration job: its scene with the planned
    /// settings replaces the submitted one, and the time budget is spent.
    pub fn replan(&self, id: i64, bundle: &[u8]) -> rusqlite::Result<()> {
        let mut c = self.c();
        let tx = c.transaction()?;
        tx.execute(
            "UPDATE bundles SET data = ?2 WHERE job = ?1",
            params![id, bundle],
        )?;
        tx.execute(
            "UPDATE jobs SET time_budget = 0, iterations_total = 1, updated = ?2 WHERE id = ?1",
            params![id, now()],
        )?;
        tx.commit()
    }

    /// The submitted scene replaced by a chosen one (`auto`'s winner), the budget kept.
    pub fn set_bundle(&self, id: i64, bundle: &[u8]) -> rusqlite::Result<()> {
        self.c().execute(
            "UPDATE bundles SET data = ?2 WHERE job = ?1",
            params![id, bundle],
        )?;
        Ok(())
    }

    pub fn bundle(&self, id: i64) -> rusqlite::Result<Vec<u8>> {
        self.c().query_row(
            "SELECT data FROM bundles WHERE job = ?1",
            params![id],
            |r| r.get(0),
        )
    }

    /// Highest priority first, FIFO within a priority.
    pub fn next_queued(&self) -> rusqlite::Result<Option<i64>> {
        self.c()
            .query_row(
                "SELECT id FROM jobs WHERE state = 'queued' ORDER BY priority DESC, id ASC LIMIT 1",
                [],
                |r| r.get(0),
            )
            .optional()
    }

    /// A job's priority; only a queued job's order changes with it.
    pub fn set_priority(&self, id: i64, priority: i32) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET priority = ?2, updated = ?3 WHERE id = ?1",
            params![id, priority, now()],
        )?;
        Ok(())
    }

    pub fn set_state(&self, id: i64, state: JobState, error: &str) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET state = ?2, error = ?3, updated = ?4 WHERE id = ?1",
            params![id, state.as_str(), error, now()],
        )?;
        Ok(())
    }

    /// Moves a job from `from` to `to` only if it is still in `from` (cancellation races).
    pub fn transition(&self, id: i64, from: &[JobState], to: JobState) -> rusqlite::Result<bool> {
        let list: Vec<String> = from.iter().map(|s| format!("'{}'", s.as_str())).collect();
        let n = self.write(
            &format!(
                "UPDATE jobs SET state = ?2, updated = ?3 WHERE id = ?1 AND state IN ({})",
                list.join(",")
            ),
            params![id, to.as_str(), now()],
        )?;
        Ok(n == 1)
    }

    /// Starts a job's tile count at 0 of `total`.
    pub fn start_progress(&self, id: i64, total: u32) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET tiles_done = 0, tiles_total = ?2, updated = ?3 WHERE id = ?1",
            params![id, total, now()],
        )?;
        Ok(())
    }

    pub fn set_effects(&self, id: i64, effects_json: &str) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET effects = ?2 WHERE id = ?1",
            params![id, effects_json],
        )?;
        Ok(())
    }

    pub fn finish(&self, id: i64, phase_json: &str, exr: &str, png: &str) -> rusqlite::Result<()> {
        self.write(
            // All tiles are done: the lane that finished the last one may not have reported
            // it before the phase closed its store.
            "UPDATE jobs SET state = 'done', tiles_done = tiles_total, phase_seconds = ?2, output_exr = ?3, output_png = ?4, updated = ?5 WHERE id = ?1",
            params![id, phase_json, exr, png, now()],
        )?;
        // The image files hold the result now.
        let _ = self.c().execute_batch(&format!(
            "DELETE FROM tiles WHERE job = {id}; DELETE FROM checkpoints WHERE job = {id};"
        ));
        Ok(())
    }

    /// What a starting job resolved: its integrator and iteration budget.
    pub fn set_plan(
        &self,
        id: i64,
        integrator: &str,
        iterations_total: u32,
    ) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET integrator = ?2, iterations_total = ?3, updated = ?4 WHERE id = ?1",
            params![id, integrator, iterations_total, now()],
        )?;
        Ok(())
    }

    /// The iteration now rendering: its merge radius, and its tile count at `tiles_done`.
    pub fn start_iteration(
        &self,
        id: i64,
        radius: f64,
        tiles_done: u32,
        tiles_total: u32,
    ) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET radius = ?2, tiles_done = ?3, tiles_total = ?4, updated = ?5 WHERE id = ?1",
            params![id, radius, tiles_done, tiles_total, now()],
        )?;
        Ok(())
    }

    /// Stores finished tiles of `iteration` (wire bytes; second copies ignored) and raises the
    /// finished-tile count to `done`, in one transaction.
    pub fn store_batch(
        &self,
        id: i64,
        iteration: u32,
        tiles: &[(u32, Vec<u8>)],
        done: u32,
    ) -> rusqlite::Result<()> {
        {
            let mut c = self.c();
            let tx = c.transaction()?;
            for (tile, data) in tiles {
                tx.execute(
                    "INSERT OR IGNORE INTO tiles (job, iteration, tile, data) VALUES (?1, ?2, ?3, ?4)",
                    params![id, iteration, tile, data],
                )?;
            }
            tx.execute(
                "UPDATE jobs SET tiles_done = MAX(tiles_done, ?2), updated = ?3 WHERE id = ?1",
                params![id, done, now()],
            )?;
            tx.commit()?;
        }
        self.changes.send_modify(|v| *v = v.wrapping_add(1));
        Ok(())
    }

    /// The stored tiles of `iteration`, by tile index.
    pub fn tiles(&self, id: i64, iteration: u32) -> rusqlite::Result<Vec<(u32, Vec<u8>)>> {
        let c = self.c();
        let mut st = c.prepare(
            "SELECT tile, data FROM tiles WHERE job = ?1 AND iteration = ?2 ORDER BY tile",
        )?;
        let rows = st
            .query_map(params![id, iteration], |r| Ok((r.get(0)?, r.get(1)?)))?
            .collect();
        rows
    }

    /// Replaces the job's checkpoint with its film after `iterations_done` iterations and
    /// drops the tiles that film contains, in one transaction: a crash leaves either the old
    /// checkpoint with its tiles or the new one.
    pub fn checkpoint(
        &self,
        id: i64,
        iterations_done: u32,
        elapsed: f64,
        film: &[u8],
    ) -> rusqlite::Result<()> {
        {
            let mut c = self.c();
            let tx = c.transaction()?;
            tx.execute(
                "INSERT OR REPLACE INTO checkpoints (job, film) VALUES (?1, ?2)",
                params![id, film],
            )?;
            tx.execute(
                "UPDATE jobs SET iterations_done = ?2, elapsed = ?3, updated = ?4 WHERE id = ?1",
                params![id, iterations_done, elapsed, now()],
            )?;
            tx.execute(
                "DELETE FROM tiles WHERE job = ?1 AND iteration < ?2",
                params![id, iterations_done],
            )?;
            tx.commit()?;
        }
        self.changes.send_modify(|v| *v = v.wrapping_add(1));
        Ok(())
    }

    /// The job's last checkpoint, if it has completed an iteration.
    pub fn load_checkpoint(&self, id: i64) -> rusqlite::Result<Option<Checkpoint>> {
        self.c()
            .query_row(
                "SELECT j.iterations_done, j.elapsed, c.film FROM jobs j JOIN checkpoints c ON c.job = j.id WHERE j.id = ?1",
                params![id],
                |r| {
                    Ok(Checkpoint {
                        iterations_done: r.get(0)?,
                        elapsed: r.get(1)?,
                        film: r.get(2)?,
                    })
                },
            )
            .optional()
    }

    /// Where the job's image is, once it has one (after its first iteration).
    /// Where the job's image of `iterations` iterations is.
    pub fn set_outputs(
        &self,
        id: i64,
        exr: &str,
        png: &str,
        iterations: u32,
    ) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET output_exr = ?2, output_png = ?3, iterations_done = ?4 WHERE id = ?1",
            params![id, exr, png, iterations],
        )?;
        Ok(())
    }

    /// Ends a job (failed or cancelled), dropping its stored tiles and checkpoint (a cancelled
    /// job's image files were written from it).
    pub fn end(
        &self,
        id: i64,
        state: JobState,
        error: &str,
        phase_json: &str,
    ) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET state = ?2, error = ?3, phase_seconds = CASE WHEN ?4 = '' THEN phase_seconds ELSE ?4 END, updated = ?5 WHERE id = ?1",
            params![id, state.as_str(), error, phase_json, now()],
        )?;
        let _ = self.c().execute_batch(&format!(
            "DELETE FROM tiles WHERE job = {id}; DELETE FROM checkpoints WHERE job = {id};"
        ));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_write_notifies_the_watchers_reads_do_not_and_progress_never_falls() {
        let dir = std::env::temp_dir().join(format!("pf-db-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let db = Db::open(&dir.join("jobs.sqlite")).unwrap();
        let mut rx = db.subscribe();
        fn seen(rx: &mut tokio::sync::watch::Receiver<u64>, what: &str) {
            assert!(rx.has_changed().unwrap(), "{what} did not notify");
            rx.borrow_and_update();
        }
        let id = db
            .insert("a", 0, b"bundle", JobState::Queued, "", 0, 0.0, "")
            .unwrap();
        seen(&mut rx, "insert");
        db.get(id).unwrap();
        db.list().unwrap();
        db.next_queued().unwrap();
        assert!(!rx.has_changed().unwrap(), "a read notified");
        assert!(db
            .transition(id, &[JobState::Queued], JobState::Preparing)
            .unwrap());
        seen(&mut rx, "transition");
        db.start_progress(id, 4).unwrap();
        seen(&mut rx, "start_progress");
        db.store_batch(id, 0, &[], 3).unwrap();
        seen(&mut rx, "store_batch");
        db.store_batch(id, 0, &[], 2).unwrap();
        assert_eq!(
            db.get(id).unwrap().unwrap().tiles_done,
            3,
            "progress went down"
        );
        db.set_effects(id, "[]").unwrap();
        seen(&mut rx, "set_effects");
        db.set_state(id, JobState::Rendering, "").unwrap();
        seen(&mut rx, "set_state");
        db.finish(id, "{}", "a.exr", "a.png").unwrap();
        seen(&mut rx, "finish");
        drop(db);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_checkpoint_that_cannot_be_written_leaves_the_previous_one_and_its_tiles() {
        let dir = std::env::temp_dir().join(format!("pf-db-full-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("jobs.sqlite");
        let db = Db::open_limited(&path, Some(256 << 10)).unwrap();
        let id = db
            .insert("a", 0, b"bundle", JobState::Queued, "", 4, 0.0, "")
            .unwrap();
        db.checkpoint(id, 1, 1.5, &[7u8; 1000]).unwrap();
        db.store_batch(id, 1, &[(0, vec![1u8; 100]), (3, vec![2u8; 100])], 2)
            .unwrap();
        db.store_batch(id, 1, &[(3, vec![9u8; 100])], 2).unwrap(); // a duplicate: the first copy stays
                                                                   // The next checkpoint does not fit (a full disk): the write fails, nothing changes.
        let e = db.checkpoint(id, 2, 3.0, &vec![8u8; 1 << 20]).unwrap_err();
        assert!(e.to_string().contains("full"), "{e}");
        drop(db);
        // Reopened as after a crash: the old checkpoint and its iteration's tiles are whole.
        let db = Db::open(&path).unwrap();
        let c = db.load_checkpoint(id).unwrap().unwrap();
        assert_eq!((c.iterations_done, c.elapsed), (1, 1.5));
        assert_eq!(c.film, vec![7u8; 1000]);
        assert_eq!(
            db.tiles(id, 1).unwrap(),
            vec![(0, vec![1u8; 100]), (3, vec![2u8; 100])]
        );
        // A checkpoint that fits drops the tiles it contains.
        db.checkpoint(id, 2, 3.0, &[8u8; 1000]).unwrap();
        assert!(db.tiles(id, 1).unwrap().is_empty());
        assert_eq!(db.load_checkpoint(id).unwrap().unwrap().iterations_done, 2);
        drop(db);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
