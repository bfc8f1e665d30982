//! The worker: a gRPC server that caches scene bundles by content hash, receives a
//! job's prepared data (for `pm`: the photon maps) and rebuilds its search structures,
//! and renders tiles on its rayon pool with core's `render_tile`, whatever the
//! integrator. Stateless between jobs except bounded caches.

use photonfarm_core::film::TileRect;
use photonfarm_core::integrators::{render_tile, Prepared};
use photonfarm_core::scene::Scene;
use photonfarm_proto::convert::{self, BundleLimits};
use photonfarm_proto::v1::{self, worker_server::WorkerServer};
use photonfarm_proto::{auth, tls, MAX_MESSAGE_BYTES};
use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tokio::sync::Semaphore;
use tokio_stream::StreamExt;
use tonic::{Request, Response, Status, Streaming};

/// Scenes kept by hash; jobs (scene + prepared data) kept by id. A new job evicts the oldest.
const SCENE_CACHE: usize = 4;
const JOB_CACHE: usize = 2;

/// At most this much is reserved up front for a prepared-data stream.
const PREALLOCATE_BYTES: usize = 64 << 20;

#[derive(Clone, Debug)]
pub struct WorkerConfig {
    pub threads: usize,
    pub token: Option<String>,
    /// Serve over TLS with this certificate.
    pub tls: Option<tls::ServerTls>,
    /// Tiles rendering or queued at once; default 3 × threads.
    pub max_inflight: usize,
    /// Register with a coordinator (and keep doing so as the heartbeat).
    pub join: Option<JoinConfig>,
    /// What the worker announces; the build's own unless a test pretends to be another.
    pub version: String,
    pub wire_version: u32,
}

/// `worker --join`: the coordinator to register with and the address it reaches us at.
#[derive(Clone, Debug)]
pub struct JoinConfig {
    pub coordinator: String,
    /// host:port the coordinator connects to.
    pub advertise: String,
    /// Trust this CA for the coordinator's TLS.
    pub tls: Option<tls::ClientTls>,
}

impl WorkerConfig {
    pub fn new(threads: usize, token: Option<String>) -> Self {
        let threads = threads.max(1);
        WorkerConfig {
            threads,
            token,
            tls: None,
            max_inflight: 3 * threads,
            join: None,
            version: photonfarm_proto::VERSION.to_string(),
            wire_version: photonfarm_proto::WIRE_VERSION,
        }
    }
}

struct Job {
    scene: Arc<Scene>,
    prepared: Prepared,
}

/// A small insertion-ordered cache with a size bound.
struct Bounded<V> {
    order: VecDeque<String>,
    map: HashMap<String, V>,
    cap: usize,
}

impl<V: Clone> Bounded<V> {
    fn new(cap: usize) -> Self {
        Bounded {
            order: VecDeque::new(),
            map: HashMap::new(),
            cap,
        }
    }
    fn get(&self, k: &str) -> Option<V> {
        self.map.get(k).cloned()
    }
    fn insert(&mut self, k: String, v: V) {
        if self.map.insert(k.clone(), v).is_none() {
            self.order.push_back(k);
        }
        while self.order.len() > self.cap {
            if let Some(old) = self.order.pop_front() {
                self.map.remove(&old);
            }
        }
    }
}

pub struct WorkerService {
    cfg: WorkerConfig,
    pool: Arc<rayon::ThreadPool>,
    scenes: Mutex<Bounded<Arc<Scene>>>,
    jobs: Mutex<Bounded<Arc<Job>>>,
    inflight: Arc<Semaphore>,
}

impl WorkerService {
    pub fn new(cfg: WorkerConfig) -> Result<Self, String> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(cfg.threads)
            .thread_name(|i| format!("pf-worker-{i}"))
            .build()
            .map_err(|e| e.to_string())?;
        Ok(WorkerService {
            inflight: Arc::new(Semaphore::new(cfg.max_inflight.max(1))),
            cfg,
            pool: Arc::new(pool),
            scenes: Mutex::new(Bounded::new(SCENE_CACHE)),
            jobs: Mutex::new(Bounded::new(JOB_CACHE)),
        })
    }

    /// Runs CPU work on the rayon pool without blocking the async runtime.
    async fn on_pool<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, Status> {
        let (tx, rx) = tokio::sync::oneshot::channel();
        self.pool.spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
            let _ = tx.send(r);
        });
        match rx.await {
            Ok(Ok(v)) => Ok(v),
            Ok(Err(_)) => Err(Status::internal("worker task panicked")),
            Err(_) => Err(Status::internal("worker pool went away")),
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Collects a chunked byte stream, enforcing the announced size.
async fn collect_chunks(
    mut s: Streaming<v1::DataChunk>,
    limit: usize,
) -> Result<(String, Vec<u8>), Status> {
    let mut hash = String::new();
    let mut data = Vec::new();
    let mut total = None;
    while let Some(c) = s.next().await {
        let c = c?;
        if total.is_none() {
            hash = c.hash.clone();
            if c.total_bytes as usize > limit {
                return Err(Status::resource_exhausted(format!(
                    "{} bytes exceed the limit of {limit}",
                    c.total_bytes
                )));
            }
            total = Some(c.total_bytes as usize);
            // The announcement is a claim: reserve what a first chunk plausibly starts, and
            // let the rest grow with what arrives.
            data.reserve((c.total_bytes as usize).min(PREALLOCATE_BYTES));
        }
        data.extend_from_slice(&c.data);
        if data.len() > total.unwrap_or(0) {
            return Err(Status::invalid_argument("more bytes than announced"));
        }
    }
    if Some(data.len()) != total {
        return Err(Status::invalid_argument(
            "stream ended before the announced size",
        ));
    }
    Ok((hash, data))
}

/// Builds a scene from bundle bytes, exactly as the coordinator does.
pub fn scene_from_bundle(bytes: &[u8], limits: &BundleLimits) -> Result<Scene, String> {
    convert::job_from_bundle(bytes, limits).map(|(scene, _)| scene)
}

#[tonic::async_trait]
impl v1::worker_server::Worker for WorkerService {
    async fn capacity(
        &self,
        _: Request<v1::CapacityRequest>,
    ) -> Result<Response<v1::CapacityReply>, Status> {
        Ok(Response::new(v1::CapacityReply {
            cores: self.cfg.threads as u32,
            memory_bytes: memory_bytes(),
            version: self.cfg.version.clone(),
            wire_version: self.cfg.wire_version,
        }))
    }

    async fn has_scene(
        &self,
        req: Request<v1::SceneRef>,
    ) -> Result<Response<v1::HasSceneReply>, Status> {
        let present = lock(&self.scenes).get(&req.get_ref().hash).is_some();
        Ok(Response::new(v1::HasSceneReply { present }))
    }

    async fn put_scene(
        &self,
        req: Request<Streaming<v1::DataChunk>>,
    ) -> Result<Response<v1::PutSceneReply>, Status> {
        let limits = BundleLimits::default();
        let (hash, data) = collect_chunks(req.into_inner(), limits.max_bytes).await?;
        let actual = convert::sha256_hex(&data);
        if actual != hash {
            return Err(Status::invalid_argument(
                "bundle hash does not match its bytes",
            ));
        }
        let scene = self
            .on_pool(move || scene_from_bundle(&data, &limits))
            .await?
            .map_err(Status::invalid_argument)?;
        lock(&self.scenes).insert(hash.clone(), Arc::new(scene));
        Ok(Response::new(v1::PutSceneReply { hash }))
    }

    async fn put_prepared(
        &self,
        req: Request<Streaming<v1::PreparedChunk>>,
    ) -> Result<Response<v1::PreparedAck>, Status> {
        let mut s = req.into_inner();
        let Some(first) = s.next().await else {
            return Err(Status::invalid_argument("empty prepared-data stream"));
        };
        let first = first?;
        let h = first
            .header
            .ok_or_else(|| Status::invalid_argument("first prepared-data chunk has no header"))?;
        if h.compressed_bytes > convert::MAX_PREPARED_BYTES {
            return Err(Status::resource_exhausted("prepared data over 4 GiB"));
        }
        if h.raw_bytes > convert::raw_bound(h.compressed_bytes) {
            return Err(Status::invalid_argument(format!(
                "prepared data announces {} bytes from {} compressed: more than the {}× it can expand by",
                h.raw_bytes,
                h.compressed_bytes,
                convert::MAX_EXPANSION
            )));
        }
        // Grown with what arrives: the header's count is only a claim.
        let mut data = Vec::with_capacity((h.compressed_bytes as usize).min(PREALLOCATE_BYTES));
        data.extend_from_slice(&first.data);
        while let Some(c) = s.next().await {
            data.extend_from_slice(&c?.data);
            if data.len() as u64 > h.compressed_bytes {
                return Err(Status::invalid_argument(
                    "more prepared-data bytes than announced",
                ));
            }
        }
        if data.len() as u64 != h.compressed_bytes || convert::sha256_hex(&data) != h.hash {
            return Err(Status::invalid_argument(
                "prepared data is truncated or does not match its hash",
            ));
        }
        let scene = lock(&self.scenes)
            .get(&h.scene_hash)
            .ok_or_else(|| Status::failed_precondition("scene not loaded on this worker"))?;
        let raw_bytes = h.raw_bytes;
        let t0 = Instant::now();
        let prepared = self
            .on_pool(move || convert::decode_prepared(&data, raw_bytes).map_err(|e| e.to_string()))
            .await?
            .map_err(Status::invalid_argument)?;
        if prepared.iteration != h.iteration {
            return Err(Status::invalid_argument(
                "prepared data is of another iteration than its header says",
            ));
        }
        let s = &prepared.settings;
        if s.spp == 0 || s.spp as u64 * 256 * 256 > 1 << 32 {
            return Err(Status::invalid_argument("sample count out of range"));
        }
        let build_seconds = t0.elapsed().as_secs_f64();
        lock(&self.jobs).insert(h.job_id.clone(), Arc::new(Job { scene, prepared }));
        Ok(Response::new(v1::PreparedAck {
            hash: h.hash,
            build_seconds,
        }))
    }

    async fn render_tile(
        &self,
        req: Request<v1::TileRequest>,
    ) -> Result<Response<v1::TileReply>, Status> {
        let r = req.into_inner();
        let job = lock(&self.jobs).get(&r.job_id).ok_or_else(|| {
            Status::failed_precondition(format!("job {} is not loaded on this worker", r.job_id))
        })?;
        let (w, h) = (job.scene.camera.width, job.scene.camera.height);
        if r.width == 0
            || r.height == 0
            || r.x0 as u64 + r.width as u64 > w as u64
            || r.y0 as u64 + r.height as u64 > h as u64
        {
            return Err(Status::invalid_argument("tile lies outside the image"));
        }
        if r.width > 256 || r.height > 256 {
            return Err(Status::invalid_argument("tiles are at most 256×256"));
        }
        let _permit = self
            .inflight
            .clone()
            .acquire_owned()
            .await
            .map_err(|_| Status::unavailable("shutting down"))?;
        let rect = TileRect {
            x0: r.x0,
            y0: r.y0,
            width: r.width,
            height: r.height,
        };
        let tile = self
            .on_pool(move || render_tile(&job.scene, &job.prepared, rect))
            .await?;
        Ok(Response::new(convert::tile_to_wire(&tile)))
    }
}

fn memory_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .map(str::to_string)
        })
        .and_then(|l| {
            l.split_whitespace()
                .nth(1)
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// Serves a worker on `listener` until `shutdown` resolves.
pub async fn serve(
    listener: tokio::net::TcpListener,
    cfg: WorkerConfig,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), String> {
    let token = cfg.token.clone().map(|t| Arc::<str>::from(t.as_str()));
    let tls = cfg.tls.clone();
    let join = cfg.join.clone().map(|j| {
        let r = v1::RegisterRequest {
            address: j.advertise.clone(),
            cores: cfg.threads as u32,
            version: cfg.version.clone(),
            wire_version: cfg.wire_version,
        };
        tokio::spawn(join_loop(j, r, cfg.token.clone()))
    });
    let svc = WorkerService::new(cfg)?;
    let (reporter, health) = tonic_health::server::health_reporter();
    reporter.set_serving::<WorkerServer<WorkerService>>().await;
    let server = WorkerServer::new(svc)
        .max_decoding_message_size(MAX_MESSAGE_BYTES)
        .max_encoding_message_size(64 << 20);
    let mut builder = tonic::transport::Server::builder();
    if let Some(t) = &tls {
        builder = builder
            .tls_config(t.config())
            .map_err(|e| format!("TLS: {e}"))?;
    }
    let server = builder
        .add_service(health)
        .add_service(tonic::service::interceptor::InterceptedService::new(
            server,
            auth::RequireToken(token),
        ))
        .serve_with_incoming_shutdown(photonfarm_proto::net::incoming(listener), shutdown);
    match join {
        None => server.await.map_err(|e| e.to_string()),
        Some(mut join) => tokio::select! {
            r = server => {
                join.abort();
                r.map_err(|e| e.to_string())
            }
            // Only a refusal ends the loop: this build cannot work for that coordinator.
            r = &mut join => Err(r.unwrap_or_else(|e| Err(e.to_string())).err().unwrap_or_default()),
        },
    }
}

/// Registers with the coordinator, then again every heartbeat; retries while it cannot be
/// reached. Returns only when the coordinator refuses this build or this worker's token.
async fn join_loop(
    j: JoinConfig,
    r: v1::RegisterRequest,
    token: Option<String>,
) -> Result<(), String> {
    use v1::coordinator_client::CoordinatorClient;
    let mut was_registered = false;
    loop {
        let attempt = async {
            let ch = photonfarm_proto::net::connect(
                tls::endpoint(&j.coordinator, j.tls.as_ref())?,
                &j.coordinator,
                "coordinator",
                std::time::Duration::from_secs(3),
            )
            .await?;
            let mut c =
                CoordinatorClient::with_interceptor(ch, auth::SendToken::new(token.as_deref())?);
            loop {
                let reply =
                    tokio::time::timeout(std::time::Duration::from_secs(10), c.register(r.clone()))
                        .await
                        .map_err(|_| {
                            "the coordinator did not answer the registration".to_string()
                        })?;
                match reply {
                    Ok(rep) => {
                        if !was_registered {
                            tracing::info!("registered with {} as {}", j.coordinator, r.address);
                            was_registered = true;
                        }
                        let beat = rep.into_inner().heartbeat_seconds.clamp(0.2, 60.0);
                        tokio::time::sleep(std::time::Duration::from_secs_f64(beat)).await;
                    }
                    Err(s)
                        if matches!(
                            s.code(),
                            tonic::Code::Unauthenticated | tonic::Code::PermissionDenied
                        ) =>
                    {
                        return Ok(Err(format!(
                            "the coordinator at {} refused this worker's token ({}): give the worker the coordinator's --cluster-token-file (or, without one, its --token-file)",
                            j.coordinator,
                            s.message()
                        )));
                    }
                    Err(s) if s.code() == tonic::Code::FailedPrecondition => {
                        return Ok(Err(format!(
                            "the coordinator at {} refused this worker: {}",
                            j.coordinator,
                            s.message()
                        )));
                    }
                    Err(s) => {
                        return Err(format!(
                            "registration with {}: {}",
                            j.coordinator,
                            s.message()
                        ))
                    }
                }
            }
        };
        match attempt.await {
            Ok(refused) => return refused,
            Err(e) => {
                tracing::warn!("{e}; retrying");
                was_registered = false;
                tokio::time::sleep(std::time::Duration::from_secs(2)).await;
            }
        }
    }
}
