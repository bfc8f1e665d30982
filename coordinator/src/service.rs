//! The client-facing gRPC service: submit, list, get, watch, cancel and fetch over the job
//! database; the runner does the work.

use crate::jobs::{db_err, too_big, Submission};
use crate::*;
use photonfarm_proto::auth::{caller, principal};

/// A job's row as the wire shows it; `elapsed` is its rendering time so far when running.
fn info_at(r: &JobRow, elapsed: Option<f64>) -> v1::JobInfo {
    v1::JobInfo {
        id: r.id.to_string(),
        name: r.name.clone(),
        priority: r.priority,
        state: r.state.as_str().to_string(),
        error: r.error.clone(),
        tiles_done: r.tiles_done,
        tiles_total: r.tiles_total,
        created_unix: r.created,
        updated_unix: r.updated,
        phase_seconds_json: r.phase_seconds_json.clone(),
        effects_json: r.effects_json.clone(),
        integrator: r.integrator.clone(),
        iterations_done: r.iterations_done,
        iterations_total: r.iterations_total,
        time_budget_seconds: r.time_budget,
        seconds_left: if r.time_budget > 0.0 && !r.state.is_terminal() {
            (r.time_budget - elapsed.unwrap_or(r.elapsed)).max(0.0)
        } else {
            0.0
        },
        radius: r.radius,
        owner: r.owner.clone(),
    }
}

impl Inner {
    /// A job's image file: a running job's estimate after its last completed iteration, or
    /// a finished (or cancelled) job's output.
    pub(crate) async fn image(&self, row: &JobRow, png: bool) -> Result<Vec<u8>, Status> {
        let id = row.id;
        let latest = lock(&self.latest).get(&id).cloned();
        Ok(match (row.state, latest) {
            (JobState::Preparing | JobState::Rendering, Some((_, w, h, pixels))) => {
                tokio::task::spawn_blocking(move || encode_image(w, h, &pixels, png))
                    .await
                    .map_err(|e| Status::internal(e.to_string()))?
                    .map_err(Status::internal)?
            }
            (JobState::Done | JobState::Cancelled, _) if !row.output_exr.is_empty() => {
                let path = if png {
                    &row.output_png
                } else {
                    &row.output_exr
                };
                tokio::fs::read(path)
                    .await
                    .map_err(|e| Status::internal(format!("cannot read {path}: {e}")))?
            }
            (state, _) => {
                return Err(Status::failed_precondition(format!(
                    "job {id} is {} and has no image yet",
                    state.as_str()
                )))
            }
        })
    }

    pub(crate) fn info(&self, r: &JobRow) -> v1::JobInfo {
        let live = lock(&self.clocks)
            .get(&r.id)
            .map(|(t, before)| before + t.elapsed().as_secs_f64());
        info_at(r, live)
    }
}

pub(crate) fn parse_id(s: &str) -> Result<i64, Status> {
    s.trim()
        .parse()
        .map_err(|_| Status::invalid_argument(format!("`{s}` is not a job id")))
}

pub struct CoordinatorService {
    pub(crate) inner: Arc<Inner>,
}

impl CoordinatorService {
    fn row(&self, id: i64) -> Result<JobRow, Status> {
        self.inner.row(id)
    }
}

/// An image file's bytes: PNG encoded in memory, EXR through a temporary file (its writer takes a path).
fn encode_image(
    w: u32,
    h: u32,
    pixels: &[photonfarm_core::Rgb],
    png: bool,
) -> Result<Vec<u8>, String> {
    if png {
        return image_io::encode_png(w, h, pixels, 0.0);
    }
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let path =
        std::env::temp_dir().join(format!("photonfarm-fetch-{}-{n}.exr", std::process::id()));
    let r = image_io::write_exr(&path, w, h, pixels)
        .map_err(|e| e.to_string())
        .and_then(|()| std::fs::read(&path).map_err(|e| e.to_string()));
    let _ = std::fs::remove_file(&path);
    r
}

#[tonic::async_trait]
impl v1::coordinator_server::Coordinator for CoordinatorService {
    async fn register(
        &self,
        req: Request<v1::RegisterRequest>,
    ) -> Result<Response<v1::RegisterReply>, Status> {
        let p = caller(&req)?;
        // Only the cluster credential registers workers (or, with one shared token or none, an admin).
        if !(p.role == Role::Cluster || self.inner.admin_registers && p.role == Role::Admin) {
            return Err(Status::permission_denied(format!(
                "{} `{}` may not register workers: that needs the cluster credential",
                p.role.as_str(),
                p.name
            )));
        }
        self.inner
            .registry
            .register(&self.inner.cfg, req.get_ref())
            .await?;
        Ok(Response::new(v1::RegisterReply {
            heartbeat_seconds: self.inner.cfg.health_interval.as_secs_f64(),
        }))
    }

    async fn workers(
        &self,
        req: Request<v1::WorkersRequest>,
    ) -> Result<Response<v1::WorkersReply>, Status> {
        principal(&req, Role::Viewer)?;
        Ok(Response::new(v1::WorkersReply {
            workers: self.inner.registry.list(),
        }))
    }

    async fn submit(
        &self,
        req: Request<Streaming<v1::SubmitChunk>>,
    ) -> Result<Response<v1::JobInfo>, Status> {
        // Checked before the stream is read (Inner::submit checks again, for HTTP's sake).
        let p = principal(&req, Role::Submitter)?;
        let limits = self.inner.cfg.limits;
        let mut s = req.into_inner();
        let mut job = Submission::default();
        let mut first = true;
        while let Some(c) = s.next().await {
            let c = c?;
            if first {
                job.priority = c.priority;
                job.name = c.name.clone();
                job.iterations = c.iterations;
                job.time_seconds = c.time_seconds;
                first = false;
            }
            job.bundle.extend_from_slice(&c.data);
            if job.bundle.len() > limits.bundle.max_bytes {
                return Err(too_big(&limits));
            }
        }
        let row = self.inner.submit(&p, job).await?;
        Ok(Response::new(self.inner.info(&row)))
    }

    async fn list(&self, req: Request<v1::ListRequest>) -> Result<Response<v1::ListReply>, Status> {
        principal(&req, Role::Viewer)?;
        let jobs = self
            .inner
            .db
            .list()
            .map_err(db_err)?
            .iter()
            .map(|r| self.inner.info(r))
            .collect();
        Ok(Response::new(v1::ListReply { jobs }))
    }

    async fn get(&self, req: Request<v1::JobRef>) -> Result<Response<v1::JobInfo>, Status> {
        principal(&req, Role::Viewer)?;
        let id = parse_id(&req.get_ref().id)?;
        let row = self.row(id)?;
        Ok(Response::new(self.inner.info(&row)))
    }

    type WatchStream = tokio_stream::wrappers::ReceiverStream<Result<v1::JobInfo, Status>>;

    async fn watch(&self, req: Request<v1::JobRef>) -> Result<Response<Self::WatchStream>, Status> {
        principal(&req, Role::Viewer)?;
        let id = parse_id(&req.get_ref().id)?;
        self.row(id)?;
        let (tx, rx) = tokio::sync::mpsc::channel(16);
        let inner = self.inner.clone();
        tokio::spawn(async move {
            let mut changes = inner.db.subscribe();
            let mut last: Option<JobRow> = None;
            loop {
                // Marked seen before the read, so a write after it wakes the wait below.
                changes.borrow_and_update();
                let row = match inner.db.get(id) {
                    Ok(Some(r)) => r,
                    _ => break,
                };
                let changed = last.as_ref().is_none_or(|l| {
                    (l.state, l.tiles_done, l.iterations_done)
                        != (row.state, row.tiles_done, row.iterations_done)
                });
                if changed && tx.send(Ok(inner.info(&row))).await.is_err() {
                    break;
                }
                if row.state.is_terminal() {
                    break;
                }
                last = Some(row);
                // Every write to the queue notifies; the timeout is only a safety net.
                let _ = tokio::time::timeout(Duration::from_secs(5), changes.changed()).await;
            }
        });
        Ok(Response::new(tokio_stream::wrappers::ReceiverStream::new(
            rx,
        )))
    }

    async fn cancel(&self, req: Request<v1::JobRef>) -> Result<Response<v1::JobInfo>, Status> {
        let p = caller(&req)?;
        let id = parse_id(&req.get_ref().id)?;
        let row = self.inner.cancel(&p, id)?;
        Ok(Response::new(self.inner.info(&row)))
    }

    async fn set_priority(
        &self,
        req: Request<v1::PriorityRequest>,
    ) -> Result<Response<v1::JobInfo>, Status> {
        let p = caller(&req)?;
        let id = parse_id(&req.get_ref().id)?;
        let row = self.inner.set_priority(&p, id, req.get_ref().priority)?;
        Ok(Response::new(self.inner.info(&row)))
    }

    type FetchStream = tokio_stream::wrappers::ReceiverStream<Result<v1::DataChunk, Status>>;

    async fn fetch(
        &self,
        req: Request<v1::FetchRequest>,
    ) -> Result<Response<Self::FetchStream>, Status> {
        principal(&req, Role::Viewer)?;
        let id = parse_id(&req.get_ref().id)?;
        let row = self.row(id)?;
        let png = req.get_ref().format == "png";
        let data = self.inner.image(&row, png).await?;
        let (tx, rx) = tokio::sync::mpsc::channel(4);
        tokio::spawn(async move {
            let total = data.len() as u64;
            for (i, c) in data.chunks(CHUNK_BYTES).enumerate() {
                let chunk = v1::DataChunk {
                    hash: String::new(),
                    total_bytes: if i == 0 { total } else { 0 },
                    data: c.to_vec().into(),
                };
                if tx.send(Ok(chunk)).await.is_err() {
                    return;
                }
            }
            if total == 0 {
                let _ = tx.send(Ok(v1::DataChunk::default())).await;
            }
        });
        Ok(Response::new(tokio_stream::wrappers::ReceiverStream::new(
            rx,
        )))
    }
}
