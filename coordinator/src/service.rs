//! The client-facing gRPC service: submit, list, get, watch, cancel and fetch over the job
//! database; the runner does the work.

use crate::runner::check_limits;
use crate::*;

fn db_err(e: rusqlite::Error) -> Status {
    Status::internal(format!("job database: {e}"))
}

fn info(r: &JobRow) -> v1::JobInfo {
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
    }
}

fn parse_id(s: &str) -> Result<i64, Status> {
    s.trim()
        .parse()
        .map_err(|_| Status::invalid_argument(format!("`{s}` is not a job id")))
}

pub struct CoordinatorService {
    pub(crate) inner: Arc<Inner>,
}

impl CoordinatorService {
    fn row(&self, id: i64) -> Result<JobRow, Status> {
        self.inner
            .db
            .get(id)
            .map_err(db_err)?
            .ok_or_else(|| Status::not_found(format!("no job {id}")))
    }
}

#[tonic::async_trait]
impl v1::coordinator_server::Coordinator for CoordinatorService {
    async fn submit(
        &self,
        req: Request<Streaming<v1::SubmitChunk>>,
    ) -> Result<Response<v1::JobInfo>, Status> {
        let limits = self.inner.cfg.limits;
        let mut s = req.into_inner();
        let (mut priority, mut name, mut data) = (0, String::new(), Vec::new());
        let mut first = true;
        while let Some(c) = s.next().await {
            let c = c?;
            if first {
                priority = c.priority;
                name = c.name.clone();
                first = false;
            }
            data.extend_from_slice(&c.data);
            if data.len() > limits.bundle.max_bytes {
                return Err(Status::resource_exhausted(format!(
                    "bundle exceeds this coordinator's limit of {} bytes",
                    limits.bundle.max_bytes
                )));
            }
        }
        let bundle = SceneBundle::decode(&data, &limits.bundle)
            .map_err(|e| Status::invalid_argument(e.to_string()))?;
        if name.is_empty() {
            name = bundle.scene_name.clone();
        }
        // Validate before any work; an invalid scene becomes a failed job with the parser's message.
        let bytes = data.clone();
        let check = tokio::task::spawn_blocking(move || {
            photonfarm_worker::job_from_bundle(&bytes, &limits.bundle)
                .and_then(|(scene, settings)| check_limits(&scene, &settings, &limits))
        })
        .await
        .map_err(|e| Status::internal(e.to_string()))?;
        let (state, error) = match check {
            Ok(()) => (JobState::Queued, String::new()),
            Err(e) => (JobState::Failed, e),
        };
        let id = self
            .inner
            .db
            .insert(&name, priority, &data, state, &error)
            .map_err(db_err)?;
        self.inner.wake.notify_one();
        let row = self
            .inner
            .db
            .get(id)
            .map_err(db_err)?
            .ok_or_else(|| Status::internal("job vanished"))?;
        Ok(Response::new(info(&row)))
    }

    async fn list(&self, _: Request<v1::ListRequest>) -> Result<Response<v1::ListReply>, Status> {
        let jobs = self
            .inner
            .db
            .list()
            .map_err(db_err)?
            .iter()
            .map(info)
            .collect();
        Ok(Response::new(v1::ListReply { jobs }))
    }

    async fn get(&self, req: Request<v1::JobRef>) -> Result<Response<v1::JobInfo>, Status> {
        let id = parse_id(&req.get_ref().id)?;
        let row = self.row(id)?;
        Ok(Response::new(info(&row)))
    }

    type WatchStream = tokio_stream::wrappers::ReceiverStream<Result<v1::JobInfo, Status>>;

    async fn watch(&self, req: Request<v1::JobRef>) -> Result<Response<Self::WatchStream>, Status> {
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
                let changed = last
                    .as_ref()
                    .is_none_or(|l| (l.state, l.tiles_done) != (row.state, row.tiles_done));
                if changed && tx.send(Ok(info(&row))).await.is_err() {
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
        let id = parse_id(&req.get_ref().id)?;
        let db = &self.inner.db;
        let row = self.row(id)?;
        let queued_cancelled = !row.state.is_terminal()
            && db
                .transition(id, &[JobState::Queued], JobState::Cancelled)
                .map_err(db_err)?;
        if !row.state.is_terminal() && !queued_cancelled {
            lock(&self.inner.cancel).insert(id);
        }
        let row = self.row(id)?;
        Ok(Response::new(info(&row)))
    }

    type FetchStream = tokio_stream::wrappers::ReceiverStream<Result<v1::DataChunk, Status>>;

    async fn fetch(
        &self,
        req: Request<v1::FetchRequest>,
    ) -> Result<Response<Self::FetchStream>, Status> {
        let id = parse_id(&req.get_ref().id)?;
        let row = self.row(id)?;
        if row.state != JobState::Done {
            return Err(Status::failed_precondition(format!(
                "job {id} is {}, not done",
                row.state.as_str()
            )));
        }
        let path = if req.get_ref().format == "png" {
            row.output_png
        } else {
            row.output_exr
        };
        let data = tokio::fs::read(&path)
            .await
            .map_err(|e| Status::internal(format!("cannot read {path}: {e}")))?;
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
