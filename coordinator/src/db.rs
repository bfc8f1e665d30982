//! The persistent job queue (SQLite). Jobs and their bundles survive a restart;
//! a job that was preparing or rendering when the coordinator stopped is queued
//! again on start and re-run from the photon pass (deterministic, so the image is
//! the same); its finished tiles are not kept.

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

const COLUMNS: &str = "id, name, priority, state, error, tiles_done, tiles_total, created, updated, phase_seconds, effects, output_exr, output_png";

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
    })
}

impl Db {
    pub fn open(path: &Path) -> rusqlite::Result<Db> {
        let conn = Connection::open(path)?;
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
             );",
        )?;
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

    pub fn insert(
        &self,
        name: &str,
        priority: i32,
        bundle: &[u8],
        state: JobState,
        error: &str,
    ) -> rusqlite::Result<i64> {
        let id = {
            let c = self.c();
            c.execute(
                "INSERT INTO jobs (name, priority, state, error, created, updated, bundle) VALUES (?1, ?2, ?3, ?4, ?5, ?5, ?6)",
                params![name, priority, state.as_str(), error, now(), bundle],
            )?;
            c.last_insert_rowid()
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

    pub fn bundle(&self, id: i64) -> rusqlite::Result<Vec<u8>> {
        self.c()
            .query_row("SELECT bundle FROM jobs WHERE id = ?1", params![id], |r| {
                r.get(0)
            })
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

    /// Raises a job's finished-tile count to `done`, never lowers it: lanes finishing
    /// tiles concurrently may report their counts out of order.
    pub fn raise_progress(&self, id: i64, done: u32) -> rusqlite::Result<()> {
        self.write(
            "UPDATE jobs SET tiles_done = MAX(tiles_done, ?2), updated = ?3 WHERE id = ?1",
            params![id, done, now()],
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
            "UPDATE jobs SET state = 'done', phase_seconds = ?2, output_exr = ?3, output_png = ?4, updated = ?5 WHERE id = ?1",
            params![id, phase_json, exr, png, now()],
        )?;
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
        let id = db.insert("a", 0, b"bundle", JobState::Queued, "").unwrap();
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
        db.raise_progress(id, 3).unwrap();
        seen(&mut rx, "raise_progress");
        db.raise_progress(id, 2).unwrap();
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
}
