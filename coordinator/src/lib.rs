//! The coordinator: a job service for clients (submit, list, get, watch, cancel,
//! fetch) over a persistent SQLite queue, and a runner that takes one job at a
//! time (highest priority, then oldest): validates its scene, shoots and
//! compresses the photon maps, ships them once to each worker, schedules tiles
//! dynamically with deadlines, retries and straggler duplication, and assembles
//! the image. Tiles are pure, so the image is bit-identical to a single-process
//! render whatever the workers did.

pub mod client;
pub mod db;
pub mod local;

use db::{Db, JobRow, JobState};
use photonfarm_core::film::{tiles, Film, Tile, TileRect};
use photonfarm_core::image_io;
use photonfarm_core::integrators::{prepare, IntegratorSettings, RenderSettings};
use photonfarm_core::scene::Scene;
use photonfarm_proto::convert::{self, BundleLimits, SceneBundle};
use photonfarm_proto::v1::{
    self, coordinator_server::CoordinatorServer, worker_client::WorkerClient,
};
use photonfarm_proto::{CHUNK_BYTES, MAX_MESSAGE_BYTES};
use photonfarm_worker::auth::{RequireToken, SendToken};
use std::collections::{BTreeMap, HashSet, VecDeque};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio_stream::StreamExt;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::Channel;
use tonic::{Request, Response, Status, Streaming};

/// What the operator allows a submitted job to ask for.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    pub max_pixels: u64,
    pub max_spp: u32,
    pub max_photons: u64,
    pub max_gather_rays: u32,
    pub bundle: BundleLimits,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_pixels: 8192 * 8192,
            max_spp: 65_536,
            max_photons: 50_000_000,
            max_gather_rays: 4096,
            bundle: BundleLimits::default(),
        }
    }
}

#[derive(Clone, Debug)]
pub struct CoordinatorConfig {
    pub db: PathBuf,
    pub output_dir: PathBuf,
    /// Worker addresses, `host:port`.
    pub workers: Vec<String>,
    pub token: Option<String>,
    pub limits: Limits,
    /// A tile not answered within this time is given to another worker.
    pub tile_timeout: Duration,
    /// A worker that fails this many tiles is dropped for the job.
    pub max_worker_failures: u32,
    /// How long a job waits for workers to come back before it fails.
    pub no_worker_timeout: Duration,
    /// Serve the job service over TLS with this certificate.
    pub tls: Option<photonfarm_worker::tls::ServerTls>,
    /// Connect to workers over TLS, trusting this CA.
    pub worker_tls: Option<photonfarm_worker::tls::ClientTls>,
}

impl CoordinatorConfig {
    pub fn new(
        db: PathBuf,
        output_dir: PathBuf,
        workers: Vec<String>,
        token: Option<String>,
    ) -> Self {
        CoordinatorConfig {
            db,
            output_dir,
            workers,
            token,
            limits: Limits::default(),
            tile_timeout: Duration::from_secs(120),
            max_worker_failures: 3,
            no_worker_timeout: Duration::from_secs(60),
            tls: None,
            worker_tls: None,
        }
    }
}

type Client = WorkerClient<InterceptedService<Channel, SendToken>>;

struct Inner {
    db: Db,
    cfg: CoordinatorConfig,
    wake: tokio::sync::Notify,
    cancel: Mutex<HashSet<i64>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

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

/// Why a job did not finish.
enum JobError {
    Cancelled,
    Failed(String),
}

impl<E: std::fmt::Display> From<E> for JobError {
    fn from(e: E) -> Self {
        JobError::Failed(e.to_string())
    }
}

/// Checks a scene against the operator's limits; the message names the setting.
fn check_limits(scene: &Scene, settings: &RenderSettings, l: &Limits) -> Result<(), String> {
    let px = scene.camera.width as u64 * scene.camera.height as u64;
    if px > l.max_pixels {
        return Err(format!(
            "resolution {}x{} exceeds this coordinator's limit of {} pixels",
            scene.camera.width, scene.camera.height, l.max_pixels
        ));
    }
    let r = settings;
    if r.spp > l.max_spp {
        return Err(format!(
            "render.spp {} exceeds the limit of {}",
            r.spp, l.max_spp
        ));
    }
    match &r.integrator {
        IntegratorSettings::Pm(pm) => {
            let ps = &pm.photons;
            let photons = ps.global_photons as u64 + ps.caustic_photons as u64;
            if photons > l.max_photons {
                return Err(format!(
                    "{photons} photons exceed the limit of {}",
                    l.max_photons
                ));
            }
            if ps.gather_rays > l.max_gather_rays {
                return Err(format!(
                    "render.integrator.pm.gather_rays {} exceeds the limit of {}",
                    ps.gather_rays, l.max_gather_rays
                ));
            }
        }
    }
    if r.tile_size > 256 {
        return Err(format!(
            "render.tile_size {} exceeds 256 (tile replies must stay below the message limit)",
            r.tile_size
        ));
    }
    Ok(())
}

pub struct CoordinatorService {
    inner: Arc<Inner>,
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

/// A worker loaded with the current job.
struct LoadedWorker {
    addr: String,
    client: Client,
    cores: u32,
    failures: AtomicU32,
}

async fn connect(
    addr: &str,
    token: Option<&str>,
    tls: Option<&photonfarm_worker::tls::ClientTls>,
) -> Result<(Client, u32), String> {
    let ep = photonfarm_worker::tls::endpoint(addr, tls)?
        .connect_timeout(Duration::from_secs(2))
        .tcp_nodelay(true);
    let ch = ep.connect().await.map_err(|e| format!("{addr}: {e}"))?;
    let mut client = WorkerClient::with_interceptor(ch, SendToken::new(token)?)
        .max_decoding_message_size(MAX_MESSAGE_BYTES)
        .max_encoding_message_size(MAX_MESSAGE_BYTES);
    let cap = tokio::time::timeout(
        Duration::from_secs(5),
        client.capacity(v1::CapacityRequest {}),
    )
    .await
    .map_err(|_| format!("{addr}: no answer"))?
    .map_err(|e| format!("{addr}: {}", e.message()))?;
    Ok((client, cap.into_inner().cores.max(1)))
}

/// Everything a worker needs for one job, encoded once.
struct JobPayload {
    job_id: String,
    bundle: Arc<Vec<u8>>,
    bundle_hash: String,
    prepared: Arc<Vec<u8>>,
    header: v1::PreparedHeader,
}

async fn load_worker(
    addr: &str,
    token: Option<&str>,
    tls: Option<&photonfarm_worker::tls::ClientTls>,
    p: &JobPayload,
) -> Result<LoadedWorker, String> {
    let (mut client, cores) = connect(addr, token, tls).await?;
    let has = client
        .has_scene(v1::SceneRef {
            hash: p.bundle_hash.clone(),
        })
        .await
        .map_err(|e| e.message().to_string())?;
    if !has.into_inner().present {
        let bundle = p.bundle.clone();
        let hash = p.bundle_hash.clone();
        let chunks: Vec<v1::DataChunk> = convert::chunks(&bundle)
            .enumerate()
            .map(|(i, c)| v1::DataChunk {
                hash: if i == 0 { hash.clone() } else { String::new() },
                total_bytes: if i == 0 { bundle.len() as u64 } else { 0 },
                data: c.to_vec().into(),
            })
            .collect();
        client
            .put_scene(tokio_stream::iter(chunks))
            .await
            .map_err(|e| format!("{addr}: scene: {}", e.message()))?;
    }
    let mut chunks: Vec<v1::PreparedChunk> = convert::chunks(&p.prepared)
        .map(|c| v1::PreparedChunk {
            header: None,
            data: c.to_vec().into(),
        })
        .collect();
    if chunks.is_empty() {
        chunks.push(v1::PreparedChunk::default());
    }
    chunks[0].header = Some(p.header.clone());
    client
        .put_prepared(tokio_stream::iter(chunks))
        .await
        .map_err(|e| format!("{addr}: prepared data: {}", e.message()))?;
    Ok(LoadedWorker {
        addr: addr.to_string(),
        client,
        cores,
        failures: AtomicU32::new(0),
    })
}

/// Loads the job onto every configured worker at once; returns those that took it.
async fn load_all(
    cfg: &CoordinatorConfig,
    p: &Arc<JobPayload>,
) -> (Vec<Arc<LoadedWorker>>, Vec<String>) {
    let mut set = tokio::task::JoinSet::new();
    for addr in &cfg.workers {
        let (addr, token, tls, p) = (
            addr.clone(),
            cfg.token.clone(),
            cfg.worker_tls.clone(),
            p.clone(),
        );
        set.spawn(async move { load_worker(&addr, token.as_deref(), tls.as_ref(), &p).await });
    }
    let mut ok = Vec::new();
    let mut errs = Vec::new();
    while let Some(r) = set.join_next().await {
        match r {
            Ok(Ok(w)) => ok.push(Arc::new(w)),
            Ok(Err(e)) => errs.push(e),
            Err(e) => errs.push(e.to_string()),
        }
    }
    // A fixed order keeps scheduling reproducible in logs; the image does not depend on it.
    ok.sort_by(|a, b| a.addr.cmp(&b.addr));
    (ok, errs)
}

/// Shared tile bookkeeping of one job; tiles are known by their index in `rects`.
struct TileBoard {
    rects: Vec<TileRect>,
    queue: VecDeque<usize>,
    in_flight: HashSet<usize>,
    duplicated: HashSet<usize>,
    /// Finished tiles by index: assembly walks them in index order.
    done: BTreeMap<usize, Tile>,
}

impl TileBoard {
    fn new(rects: Vec<TileRect>) -> Self {
        TileBoard {
            queue: (0..rects.len()).collect(),
            rects,
            in_flight: HashSet::new(),
            duplicated: HashSet::new(),
            done: BTreeMap::new(),
        }
    }
    /// The next tile to render: a queued one, or else a straggler still in flight elsewhere.
    fn take(&mut self) -> Option<(usize, TileRect)> {
        if let Some(t) = self.queue.pop_front() {
            self.in_flight.insert(t);
            return Some((t, self.rects[t]));
        }
        let straggler = self
            .in_flight
            .iter()
            .copied()
            .filter(|t| !self.duplicated.contains(t) && !self.done.contains_key(t))
            .min();
        if let Some(t) = straggler {
            self.duplicated.insert(t);
        }
        straggler.map(|t| (t, self.rects[t]))
    }
    fn complete(&mut self, index: usize, tile: Tile) {
        self.in_flight.remove(&index);
        self.done.entry(index).or_insert(tile);
    }
    fn fail(&mut self, t: usize) {
        if !self.done.contains_key(&t) {
            self.in_flight.remove(&t);
            self.duplicated.remove(&t);
            self.queue.push_front(t);
        }
    }
    fn finished(&self) -> bool {
        self.done.len() == self.rects.len()
    }
}

impl Inner {
    fn cancelled(&self, id: i64) -> bool {
        lock(&self.cancel).contains(&id)
    }

    async fn run_job(self: &Arc<Self>, id: i64) {
        if !self
            .db
            .transition(id, &[JobState::Queued], JobState::Preparing)
            .unwrap_or(false)
        {
            return;
        }
        let result = self.execute(id).await;
        let outcome = match result {
            Ok(()) => Ok(()),
            Err(JobError::Cancelled) => self.db.set_state(id, JobState::Cancelled, ""),
            Err(JobError::Failed(msg)) => {
                tracing::warn!(job = id, "failed: {msg}");
                self.db.set_state(id, JobState::Failed, &msg)
            }
        };
        if let Err(e) = outcome {
            tracing::error!(job = id, "cannot record job outcome: {e}");
        }
        lock(&self.cancel).remove(&id);
    }

    async fn execute(self: &Arc<Self>, id: i64) -> Result<(), JobError> {
        let t_start = Instant::now();
        let limits = self.cfg.limits;
        let bundle = Arc::new(self.db.bundle(id)?);
        let b2 = bundle.clone();
        let (scene, settings) = tokio::task::spawn_blocking(move || {
            photonfarm_worker::job_from_bundle(&b2, &limits.bundle)
        })
        .await?
        .map_err(JobError::Failed)?;
        check_limits(&scene, &settings, &limits).map_err(JobError::Failed)?;
        let scene = Arc::new(scene);
        let tile_size = settings.tile_size;

        // The light pass (for pm: photon maps and precomputed irradiance, once, here) and
        // its compression.
        let t_prepare = Instant::now();
        let s2 = scene.clone();
        let (blob, raw_bytes, effects) = tokio::task::spawn_blocking(move || {
            let (prepared, report) = prepare(&s2, &settings, 0);
            let (blob, raw) = convert::encode_prepared(&prepared);
            (blob, raw, report.effects)
        })
        .await?;
        self.db.set_effects(id, &serde_json::to_string(&effects)?)?;
        let prepare_seconds = t_prepare.elapsed().as_secs_f64();
        if self.cancelled(id) {
            return Err(JobError::Cancelled);
        }
        let hash = convert::sha256_hex(&blob);
        let job_id = format!("{id}-{}", &hash[..12]);
        let bundle_hash = convert::sha256_hex(&bundle);
        let payload = Arc::new(JobPayload {
            header: v1::PreparedHeader {
                job_id: job_id.clone(),
                scene_hash: bundle_hash.clone(),
                iteration: 0,
                raw_bytes,
                compressed_bytes: blob.len() as u64,
                hash,
            },
            job_id,
            bundle_hash,
            bundle,
            prepared: Arc::new(blob),
        });

        // Ship and render; workers that drop out are replaced by any that come back.
        let t_ship = Instant::now();
        let rects = tiles(scene.camera.width, scene.camera.height, tile_size);
        self.db.start_progress(id, rects.len() as u32)?;
        let board = Arc::new(Mutex::new(TileBoard::new(rects)));
        let board_failures = Arc::new(AtomicU32::new(0));
        let mut transitioned = false;
        let mut ship_seconds = 0.0;
        let t_render = Instant::now();
        let mut waiting_since: Option<Instant> = None;
        while !lock(&board).finished() {
            if self.cancelled(id) {
                return Err(JobError::Cancelled);
            }
            let (workers, errors) = load_all(&self.cfg, &payload).await;
            if ship_seconds == 0.0 {
                ship_seconds = t_ship.elapsed().as_secs_f64();
            }
            if workers.is_empty() {
                let since = *waiting_since.get_or_insert_with(Instant::now);
                if since.elapsed() > self.cfg.no_worker_timeout {
                    return Err(JobError::Failed(format!(
                        "no workers available after waiting {:.0} s: {}",
                        self.cfg.no_worker_timeout.as_secs_f64(),
                        if errors.is_empty() {
                            "none configured".to_string()
                        } else {
                            errors.join("; ")
                        }
                    )));
                }
                tokio::time::sleep(Duration::from_millis(500)).await;
                continue;
            }
            waiting_since = None;
            if !transitioned {
                self.db
                    .transition(id, &[JobState::Preparing], JobState::Rendering)?;
                transitioned = true;
            }
            let mut set = tokio::task::JoinSet::new();
            for w in workers {
                let lanes = (2 * w.cores).clamp(1, 32);
                for _ in 0..lanes {
                    let (w, board, inner) = (w.clone(), board.clone(), self.clone());
                    let job_id = payload.job_id.clone();
                    let failures = board_failures.clone();
                    set.spawn(async move { inner.lane(id, &job_id, &w, &board, &failures).await });
                }
            }
            while set.join_next().await.is_some() {}
        }
        let render_seconds = t_render.elapsed().as_secs_f64();

        // Assemble and write.
        let (pixels, rejected) = {
            let b = lock(&board);
            let film = Film::from_tiles(
                scene.camera.width,
                scene.camera.height,
                b.done.iter().map(|(&i, t)| ((0, i), t)),
            );
            let rejected: u64 = b.done.values().map(|t| t.stats.rejected_samples).sum();
            (film.pixels(), rejected)
        };
        let dir = self.cfg.output_dir.join(format!("job-{id}"));
        let (w, h) = (scene.camera.width, scene.camera.height);
        let d2 = dir.clone();
        tokio::task::spawn_blocking(move || -> Result<(), String> {
            std::fs::create_dir_all(&d2)
                .map_err(|e| format!("cannot create {}: {e}", d2.display()))?;
            image_io::write_exr(&d2.join("image.exr"), w, h, &pixels).map_err(|e| e.to_string())?;
            image_io::write_png(&d2.join("image.png"), w, h, &pixels, 0.0)
                .map_err(|e| e.to_string())
        })
        .await?
        .map_err(JobError::Failed)?;
        let phases = serde_json::json!({
            "prepare": prepare_seconds,
            // The same figure under its name before integrators other than pm existed.
            "shoot": prepare_seconds,
            "ship": ship_seconds,
            "render": render_seconds,
            "total": t_start.elapsed().as_secs_f64(),
            "rejected_samples": rejected,
            "tile_failures": board_failures.load(Ordering::Relaxed),
        });
        self.db.finish(
            id,
            &phases.to_string(),
            &dir.join("image.exr").display().to_string(),
            &dir.join("image.png").display().to_string(),
        )?;
        Ok(())
    }

    /// One request lane to one worker: takes tiles until none are left, the worker has
    /// failed too often, or the job is cancelled.
    async fn lane(
        &self,
        id: i64,
        job_id: &str,
        w: &LoadedWorker,
        board: &Mutex<TileBoard>,
        job_failures: &AtomicU32,
    ) {
        loop {
            if self.cancelled(id)
                || w.failures.load(Ordering::Relaxed) >= self.cfg.max_worker_failures
            {
                return;
            }
            let Some((index, rect)) = lock(board).take() else {
                return;
            };
            let req = v1::TileRequest {
                job_id: job_id.to_string(),
                x0: rect.x0,
                y0: rect.y0,
                width: rect.width,
                height: rect.height,
            };
            let mut client = w.client.clone();
            let reply = tokio::time::timeout(self.cfg.tile_timeout, client.render_tile(req)).await;
            let tile = match reply {
                Ok(Ok(r)) => convert::tile_from_wire(rect, r.get_ref()).map_err(|e| e.to_string()),
                Ok(Err(e)) => Err(e.message().to_string()),
                Err(_) => Err(format!("no answer within {:?}", self.cfg.tile_timeout)),
            };
            match tile {
                Ok(t) => {
                    let done = {
                        let mut b = lock(board);
                        b.complete(index, t);
                        b.done.len()
                    };
                    let _ = self.db.raise_progress(id, done as u32);
                }
                Err(e) => {
                    let n = w.failures.fetch_add(1, Ordering::Relaxed) + 1;
                    job_failures.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!(job = id, worker = %w.addr, failures = n, "tile {rect:?} failed: {e}");
                    lock(board).fail(index);
                }
            }
        }
    }
}

/// Serves the coordinator on `listener` and runs jobs until `shutdown` resolves.
/// On shutdown the running job stops where it is; the next start re-runs it.
pub async fn serve(
    listener: tokio::net::TcpListener,
    cfg: CoordinatorConfig,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), String> {
    std::fs::create_dir_all(&cfg.output_dir)
        .map_err(|e| format!("cannot create {}: {e}", cfg.output_dir.display()))?;
    let db = Db::open(&cfg.db)
        .map_err(|e| format!("cannot open job database {}: {e}", cfg.db.display()))?;
    let token = cfg.token.clone().map(|t| Arc::<str>::from(t.as_str()));
    let server_tls = cfg.tls.clone();
    let inner = Arc::new(Inner {
        db,
        cfg,
        wake: tokio::sync::Notify::new(),
        cancel: Mutex::new(HashSet::new()),
    });
    let runner_inner = inner.clone();
    let runner = tokio::spawn(async move {
        loop {
            match runner_inner.db.next_queued() {
                Ok(Some(id)) => runner_inner.run_job(id).await,
                Ok(None) => {
                    let _ =
                        tokio::time::timeout(Duration::from_secs(1), runner_inner.wake.notified())
                            .await;
                }
                Err(e) => {
                    tracing::error!("job database: {e}");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
            }
        }
    });
    let (reporter, health) = tonic_health::server::health_reporter();
    reporter
        .set_serving::<CoordinatorServer<CoordinatorService>>()
        .await;
    let svc = CoordinatorServer::new(CoordinatorService { inner })
        .max_decoding_message_size(MAX_MESSAGE_BYTES)
        .max_encoding_message_size(MAX_MESSAGE_BYTES);
    let mut builder = tonic::transport::Server::builder();
    if let Some(t) = &server_tls {
        builder = builder
            .tls_config(t.config())
            .map_err(|e| format!("TLS: {e}"))?;
    }
    let result = builder
        .add_service(health)
        .add_service(InterceptedService::new(svc, RequireToken(token)))
        .serve_with_incoming_shutdown(
            tokio_stream::wrappers::TcpListenerStream::new(listener),
            shutdown,
        )
        .await
        .map_err(|e| e.to_string());
    runner.abort();
    let _ = runner.await;
    result
}
