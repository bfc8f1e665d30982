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
mod http;
mod jobs;
mod metrics;
mod preview;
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
use photonfarm_proto::auth::{Authenticate, Credentials, Role, SendToken};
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
    /// One shared token (`--token-file`): its holder is the admin user, and, without a
    /// `cluster_token`, the cluster credential too (roles not separated).
    pub token: Option<String>,
    /// Users with roles (`--users`).
    pub users: photonfarm_proto::auth::Credentials,
    /// What workers and the coordinator show each other, and what `--join` needs; no user
    /// credential is accepted for it.
    pub cluster_token: Option<String>,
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
    /// The token sent to workers and required of `--join`.
    pub fn cluster_token(&self) -> Option<&str> {
        self.cluster_token.as_deref().or(self.token.as_deref())
    }
    /// Every credential the job service accepts, and whether the cluster's is a user's too.
    pub fn credentials(&self) -> Result<(Credentials, bool), String> {
        let mut c = self.users.clone();
        let users = !c.is_open() || self.token.is_some();
        if let Some(t) = &self.token {
            c.add(t, "admin", Role::Admin)?;
        }
        match &self.cluster_token {
            Some(t) if users => c.add(t, "cluster", Role::Cluster)?,
            Some(_) => {
                return Err(
                    "a cluster token without user credentials would refuse every user: give --users or --token-file too".into(),
                )
            }
            None if !self.users.is_open() => {
                return Err(
                    "--users needs --cluster-token-file: the workers' credential must not be a user's".into(),
                )
            }
            None => {}
        }
        Ok((c, self.token.is_some() && self.cluster_token.is_none()))
    }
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
            users: photonfarm_proto::auth::Credentials::open(),
            cluster_token: None,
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
    /// Whether an admin may register workers: the one shared token is the cluster's too, or
    /// there are no credentials at all (everyone is an anonymous admin).
    admin_registers: bool,
    metrics: metrics::Metrics,
    previews: preview::Previews,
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
    serve_with_http(listener, None, cfg, shutdown).await
}

/// [`serve`], and the dashboard, JSON API and `/metrics` on `http` (over TLS when the job
/// service is).
pub async fn serve_with_http(
    listener: tokio::net::TcpListener,
    http: Option<tokio::net::TcpListener>,
    cfg: CoordinatorConfig,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), String> {
    std::fs::create_dir_all(&cfg.output_dir)
        .map_err(|e| format!("cannot create {}: {e}", cfg.output_dir.display()))?;
    let db = Db::open_limited(&cfg.db, cfg.db_max_bytes)
        .map_err(|e| format!("cannot open job database {}: {e}", cfg.db.display()))?;
    let (creds, shared_token) = cfg.credentials()?;
    let server_tls = cfg.tls.clone();
    let inner = Arc::new(Inner {
        db,
        wake: tokio::sync::Notify::new(),
        cancel: Mutex::new(HashSet::new()),
        registry: Registry::new(&cfg.workers),
        admin_registers: shared_token || creds.is_open(),
        metrics: metrics::Metrics::new(),
        previews: preview::Previews::default(),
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
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let stopped = move || {
        let mut rx = stop_rx.clone();
        async move {
            let _ = rx.wait_for(|s| *s).await;
        }
    };
    tokio::spawn(async move {
        shutdown.await;
        let _ = stop_tx.send(true);
    });
    let dashboard = http.map(|l| {
        let (inner, creds, stop) = (inner.clone(), Arc::new(creds.clone()), stopped());
        tokio::spawn(async move {
            if let Err(e) = http::serve(inner, creds, l, stop).await {
                tracing::error!("dashboard: {e}");
            }
        })
    });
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
        .add_service(InterceptedService::new(svc, Authenticate(Arc::new(creds))))
        .serve_with_incoming_shutdown(photonfarm_proto::net::incoming(listener), stopped())
        .await
        .map_err(|e| e.to_string());
    runner.abort();
    health_checks.abort();
    if let Some(d) = dashboard {
        d.abort();
    }
    let _ = runner.await;
    result
}
