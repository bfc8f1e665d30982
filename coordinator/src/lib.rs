//! The coordinator: a job service for clients (submit, list, get, watch, cancel,
//! fetch, and workers' registration) over a persistent SQLite queue, a registry of
//! workers (fixed and joined, health-checked), and a runner that takes one job at a
//! time (highest priority, then oldest) and runs it iteration by iteration: validates
//! its scene, runs each iteration's light pass (pipelined with the previous iteration's
//! tiles), ships it to every worker that is up, schedules tiles dynamically with
//! deadlines, retries and straggler duplication, adds the film to the running sums and
//! checkpoints them. Tiles are pure, so the image is bit-identical to a single-process
//! render whatever the workers did.

mod board;
pub mod client;
pub mod db;
mod registry;
mod runner;
mod service;

pub use service::CoordinatorService;

use db::{Db, JobRow, JobState};
use photonfarm_core::film::{tiles, Film, Tile, TileRect};
use photonfarm_core::image_io;
use photonfarm_core::integrators::{accumulate, iteration_film, prepare, Prepared, RenderSettings};
use photonfarm_core::scene::Scene;
use photonfarm_core::Rgb;
use photonfarm_proto::auth::{RequireToken, SendToken};
use photonfarm_proto::convert::{self, BundleLimits, SceneBundle};
use photonfarm_proto::v1::{
    self, coordinator_server::CoordinatorServer, worker_client::WorkerClient,
};
use photonfarm_proto::{CHUNK_BYTES, MAX_MESSAGE_BYTES};
use registry::Registry;
use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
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
    pub tls: Option<photonfarm_proto::tls::ServerTls>,
    /// Connect to workers over TLS, trusting this CA.
    pub worker_tls: Option<photonfarm_proto::tls::ClientTls>,
    /// How often every worker is asked whether it is up.
    pub health_interval: Duration,
    /// A joined worker lost for this long is dropped from the list.
    pub forget_after: Duration,
    /// A progressive job's running sums are stored after an iteration if this long has
    /// passed since the last time (zero: after every iteration but the last, whose film goes
    /// to the image files).
    pub checkpoint_every: Duration,
    /// Largest size of the job database; writes beyond fail the job that makes them.
    pub db_max_bytes: Option<u64>,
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
            health_interval: Duration::from_secs(2),
            forget_after: Duration::from_secs(600),
            checkpoint_every: Duration::ZERO,
            db_max_bytes: None,
        }
    }
}

type Client = WorkerClient<InterceptedService<Channel, SendToken>>;

/// A running job's image after its last completed iteration: (iterations, width, height, pixels).
type Latest = (u32, u32, u32, Arc<Vec<Rgb>>);

struct Inner {
    db: Db,
    cfg: CoordinatorConfig,
    wake: tokio::sync::Notify,
    cancel: Mutex<HashSet<i64>>,
    registry: Registry,
    latest: Mutex<HashMap<i64, Latest>>,
    last_checkpoint: Mutex<HashMap<i64, Instant>>,
    /// Running jobs' clocks: when this run started, and the rendering seconds before it.
    clocks: Mutex<HashMap<i64, (Instant, f64)>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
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
    let db = Db::open_limited(&cfg.db, cfg.db_max_bytes)
        .map_err(|e| format!("cannot open job database {}: {e}", cfg.db.display()))?;
    let token = cfg.token.clone().map(|t| Arc::<str>::from(t.as_str()));
    let server_tls = cfg.tls.clone();
    let inner = Arc::new(Inner {
        db,
        wake: tokio::sync::Notify::new(),
        cancel: Mutex::new(HashSet::new()),
        registry: Registry::new(&cfg.workers),
        latest: Mutex::new(HashMap::new()),
        last_checkpoint: Mutex::new(HashMap::new()),
        clocks: Mutex::new(HashMap::new()),
        cfg,
    });
    let health_checks = tokio::spawn(registry::health_loop(inner.clone()));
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
        .serve_with_incoming_shutdown(photonfarm_proto::net::incoming(listener), shutdown)
        .await
        .map_err(|e| e.to_string());
    runner.abort();
    health_checks.abort();
    let _ = runner.await;
    result
}
