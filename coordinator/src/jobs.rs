//! What a user may do to the queue, whichever door they came in by (gRPC or HTTP): submit,
//! cancel, reprioritise. Each checks the caller's role here, once.

use crate::runner::check_limits;
use crate::*;
use photonfarm_core::integrators::auto;
use photonfarm_proto::auth::Principal;

pub(crate) fn db_err(e: rusqlite::Error) -> Status {
    Status::internal(format!("job database: {e}"))
}

/// A job as submitted, by gRPC or HTTP.
#[derive(Default)]
pub(crate) struct Submission {
    pub priority: i32,
    pub name: String,
    pub bundle: Vec<u8>,
    pub iterations: u32,
    pub time_seconds: f64,
}

pub(crate) fn too_big(limits: &Limits) -> Status {
    Status::resource_exhausted(format!(
        "bundle exceeds this coordinator's limit of {} bytes",
        limits.bundle.max_bytes
    ))
}

impl Inner {
    pub(crate) fn row(&self, id: i64) -> Result<JobRow, Status> {
        self.db
            .get(id)
            .map_err(db_err)?
            .ok_or_else(|| Status::not_found(format!("no job {id}")))
    }

    /// Queues a job, or records it failed with the parser's or the limits' message.
    pub(crate) async fn submit(&self, p: &Principal, job: Submission) -> Result<JobRow, Status> {
        p.may(Role::Submitter)?;
        let limits = self.cfg.limits;
        if job.bundle.len() > limits.bundle.max_bytes {
            return Err(too_big(&limits));
        }
        let Submission {
            priority,
            mut name,
            bundle: data,
            iterations,
            time_seconds,
        } = job;
        if !(time_seconds.is_finite() && time_seconds >= 0.0) {
            return Err(Status::invalid_argument(format!(
                "time budget {time_seconds} s is not a duration"
            )));
        }
        if iterations > 0 && time_seconds > 0.0 {
            return Err(Status::invalid_argument(
                "a job has an iteration budget or a time budget, not both",
            ));
        }
        let bundle = SceneBundle::decode(&data, &limits.bundle)
            .map_err(|e| Status::invalid_argument(e.to_string()))?;
        if name.is_empty() {
            name = bundle.scene_name.clone();
        }
        // Validate before any work; an invalid scene becomes a failed job with the parser's message.
        let check = tokio::task::spawn_blocking(move || validate(&bundle, &limits, time_seconds))
            .await
            .map_err(|e| Status::internal(e.to_string()))?;
        let (state, error) = match check {
            Ok(()) => (JobState::Queued, String::new()),
            Err(e) => (JobState::Failed, e),
        };
        let id = self
            .db
            .insert(
                &name,
                priority,
                &data,
                state,
                &error,
                iterations,
                time_seconds,
                &p.name,
            )
            .map_err(db_err)?;
        if error.is_empty() {
            tracing::info!(
                job = id,
                "submitted: {name}, priority {priority}, by `{}`",
                p.name
            );
        } else {
            tracing::warn!(job = id, "submitted and refused: {error}");
        }
        self.metrics.submitted.inc();
        self.wake.notify_one();
        self.row(id)
    }

    /// Submitters cancel their own jobs; admins anyone's.
    pub(crate) fn cancel(&self, p: &Principal, id: i64) -> Result<JobRow, Status> {
        p.may(Role::Submitter)?;
        let row = self.row(id)?;
        if p.role != Role::Admin && *row.owner != *p.name {
            return Err(Status::permission_denied(format!(
                "job {id} is `{}`'s: a submitter cancels only their own jobs",
                row.owner
            )));
        }
        if row.state.is_terminal() {
            return Err(Status::failed_precondition(format!(
                "job {id} is already {}: nothing to cancel",
                row.state.as_str()
            )));
        }
        let queued_cancelled = self
            .db
            .transition(id, &[JobState::Queued], JobState::Cancelled)
            .map_err(db_err)?;
        if !queued_cancelled {
            lock(&self.cancel).insert(id);
        }
        tracing::info!(job = id, "cancel asked by `{}`", p.name);
        self.row(id)
    }

    pub(crate) fn set_priority(
        &self,
        p: &Principal,
        id: i64,
        priority: i32,
    ) -> Result<JobRow, Status> {
        p.may(Role::Admin)?;
        let row = self.row(id)?;
        if row.state.is_terminal() {
            return Err(Status::failed_precondition(format!(
                "job {id} is already {}",
                row.state.as_str()
            )));
        }
        self.db.set_priority(id, priority).map_err(db_err)?;
        tracing::info!(job = id, "priority {priority}, set by `{}`", p.name);
        self.wake.notify_one();
        self.row(id)
    }
}

/// A submitted bundle's scene parsed, built and checked against this coordinator's limits.
fn validate(b: &SceneBundle, limits: &Limits, time_seconds: f64) -> Result<(), String> {
    let desc =
        photonfarm_core::scene::parse(&b.scene_json, &b.scene_name).map_err(|e| e.to_string())?;
    if !auto::is_auto(&desc) {
        let (scene, settings) = photonfarm_core::integrators::job(&desc, &b.scene_name, b)
            .map_err(|e| e.to_string())?;
        return check_limits(&scene, &settings, limits);
    }
    // auto: every candidate must be one this coordinator would render.
    if time_seconds <= 0.0 {
        return Err(auto::NEEDS_BUDGET.to_string());
    }
    let scene =
        photonfarm_core::scene::build(&desc, &b.scene_name, b).map_err(|e| e.to_string())?;
    let (candidates, _) =
        auto::candidates(&desc, &scene, &b.scene_name).map_err(|e| e.to_string())?;
    candidates
        .iter()
        .try_for_each(|c| check_limits(&scene, &c.settings, limits))
}
