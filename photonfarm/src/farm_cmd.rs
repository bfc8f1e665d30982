//! Farm subcommands: `worker`, `coordinator`, and the clients `submit`, `status`,
//! `watch`, `cancel`, `fetch`.

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use photonfarm_coordinator::client;
use photonfarm_coordinator::{CoordinatorConfig, Limits};
use photonfarm_core::image_io;
use photonfarm_proto::v1::JobInfo;
use photonfarm_worker::WorkerConfig;
use std::path::PathBuf;
use std::time::Duration;

use crate::credentials::{ClusterTokenArgs, ServerTlsArgs, TokenArgs};

#[derive(Args, Debug)]
pub struct WorkerArgs {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:7701")]
    pub listen: String,
    /// Render threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Register with this coordinator (host:port) and keep doing so as the heartbeat; the
    /// coordinator then uses this worker for running and later jobs.
    #[arg(long)]
    pub join: Option<String>,
    /// With --join: the host:port the coordinator reaches this worker at (default: --listen,
    /// which must then not be a wildcard address).
    #[arg(long, requires = "join")]
    pub advertise: Option<String>,
    /// With --join: reach the coordinator over TLS, trusting this CA certificate (PEM).
    #[arg(long, requires = "join")]
    pub join_ca: Option<PathBuf>,
    #[command(flatten)]
    pub token: TokenArgs,
    #[command(flatten)]
    pub cluster: ClusterTokenArgs,
    #[command(flatten)]
    pub tls: ServerTlsArgs,
}

#[derive(Args, Debug)]
pub struct CoordinatorArgs {
    /// Address the job service listens on.
    #[arg(long, default_value = "127.0.0.1:7700")]
    pub listen: String,
    /// Worker addresses, comma-separated host:port (workers may also join by themselves:
    /// `photonfarm worker --join`).
    #[arg(long, value_delimiter = ',', env = "PHOTONFARM_WORKERS")]
    pub workers: Vec<String>,
    /// Seconds a job waits for a worker to be up before it fails.
    #[arg(long, default_value_t = 60)]
    pub no_worker_timeout: u64,
    /// Store a progressive job's running sums at most this often (seconds; 0: after every
    /// iteration).
    #[arg(long, default_value_t = 0.0)]
    pub checkpoint_every: f64,
    /// Largest size of the job database in MiB (no limit by default); a job whose write would
    /// pass it fails with the reason, the others go on.
    #[arg(long)]
    pub max_db_mib: Option<u64>,
    /// SQLite job database (created if missing).
    #[arg(long, default_value = "photonfarm-jobs.sqlite")]
    pub db: PathBuf,
    /// Where finished images go (one folder per job).
    #[arg(long, default_value = "photonfarm-output")]
    pub output_dir: PathBuf,
    /// Largest image a job may ask for, in pixels.
    #[arg(long, default_value_t = 8192 * 8192)]
    pub max_pixels: u64,
    /// Largest samples per pixel a job may ask for.
    #[arg(long, default_value_t = 65_536)]
    pub max_spp: u32,
    /// Largest total photon budget a job may ask for.
    #[arg(long, default_value_t = 50_000_000)]
    pub max_photons: u64,
    /// Largest bundle (scene + assets) accepted, in MiB.
    #[arg(long, default_value_t = 256)]
    pub max_bundle_mib: usize,
    /// Seconds before an unanswered tile goes to another worker.
    #[arg(long, default_value_t = 120)]
    pub tile_timeout: u64,
    /// Serve the web dashboard, the JSON API (docs/http.md) and /metrics here (host:port);
    /// over TLS when --tls-cert is given.
    #[arg(long)]
    pub http: Option<String>,
    /// Users and their roles: one `name role token` per line, role viewer, submitter or
    /// admin (docs/farm.md). Needs --cluster-token-file.
    #[arg(long)]
    pub users: Option<PathBuf>,
    #[command(flatten)]
    pub token: TokenArgs,
    #[command(flatten)]
    pub cluster: ClusterTokenArgs,
    #[command(flatten)]
    pub tls: ServerTlsArgs,
    /// Connect to workers over TLS, trusting this CA certificate (PEM).
    #[arg(long)]
    pub worker_ca: Option<PathBuf>,
    /// Name the workers' certificates carry (default: the host part of each address).
    #[arg(long, requires = "worker_ca")]
    pub worker_tls_domain: Option<String>,
}

#[derive(Args, Debug, Clone)]
pub struct ClientArgs {
    /// Coordinator address.
    #[arg(long, env = "PHOTONFARM_COORDINATOR", default_value = "127.0.0.1:7700")]
    pub coordinator: String,
    #[command(flatten)]
    pub token: TokenArgs,
    /// Connect over TLS, trusting this CA certificate (PEM).
    #[arg(long)]
    pub tls_ca: Option<PathBuf>,
    /// Name the coordinator's certificate carries (default: the host part of --coordinator).
    #[arg(long, requires = "tls_ca")]
    pub tls_domain: Option<String>,
}

#[derive(Args, Debug)]
pub struct SubmitArgs {
    pub scene: PathBuf,
    /// Higher runs first; FIFO within a priority.
    #[arg(long, default_value_t = 0)]
    pub priority: i32,
    /// Iterations of a progressive job (default: the scene's render.iterations).
    #[arg(long, conflicts_with = "time")]
    pub iterations: Option<u32>,
    /// A time budget for the job (`90s`, `10m`, `1h30m`, or seconds), as `render --time`:
    /// for pm and pt the coordinator sizes the photon map, spp and gather rays to it from a
    /// pilot; the progressive integrators run iterations until the one that crosses it.
    #[arg(long, value_parser = parse_duration)]
    pub time: Option<f64>,
    /// Wait for the job and show its progress.
    #[arg(long)]
    pub wait: bool,
    /// With --wait: fetch the image here when done (`.png`: the preview, else the EXR).
    /// Without --wait, fetch it later with `photonfarm fetch JOB -o FILE`.
    #[arg(short, long, requires = "wait")]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub edits: crate::scene_edits::SceneEdits,
    #[command(flatten)]
    pub client: ClientArgs,
}

#[derive(Args, Debug)]
pub struct StatusArgs {
    /// A job id; all jobs when omitted.
    pub job: Option<String>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub client: ClientArgs,
}

/// Seconds from `90s`, `10m`, `1h30m` or a plain number of seconds.
pub fn parse_duration(s: &str) -> Result<f64, String> {
    let secs = match s.trim().parse::<f64>() {
        Ok(v) => v,
        Err(_) => humantime::parse_duration(s.trim())
            .map_err(|e| format!("`{s}` is not a duration (like 90s, 10m, 1h30m): {e}"))?
            .as_secs_f64(),
    };
    if !(secs.is_finite() && secs > 0.0) {
        return Err(format!("`{s}`: a time budget must be positive"));
    }
    Ok(secs)
}

#[derive(Args, Debug)]
pub struct WorkersArgs {
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub client: ClientArgs,
}

#[derive(Args, Debug)]
pub struct JobArgs {
    pub job: String,
    #[command(flatten)]
    pub client: ClientArgs,
}

#[derive(Args, Debug)]
pub struct PriorityArgs {
    pub job: String,
    /// Higher runs first (admin only).
    #[arg(allow_hyphen_values = true)]
    pub priority: i32,
    #[command(flatten)]
    pub client: ClientArgs,
}

#[derive(Args, Debug)]
pub struct FetchArgs {
    pub job: String,
    /// Output file: `.exr` fetches the image, `.png` its preview (other extensions are refused).
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub client: ClientArgs,
}

pub fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")
}

/// Logs to stderr; colour only on a terminal (a log file gets plain text).
fn init_logging() {
    use std::io::IsTerminal;
    let _ = tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_env("PHOTONFARM_LOG")
                .unwrap_or_else(|_| "info".into()),
        )
        .with_target(false)
        .try_init();
}

async fn shutdown_signal() {
    let _ = tokio::signal::ctrl_c().await;
}

pub fn worker(a: WorkerArgs) -> Result<()> {
    init_logging();
    let threads = a
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    // A worker knows only the cluster credential (the shared token when there is no other).
    let token = match a.cluster.token()? {
        Some(t) => Some(t),
        None => a.token.token()?,
    };
    let mut cfg = WorkerConfig::new(threads, token);
    cfg.tls = a.tls.load()?;
    runtime()?.block_on(async {
        let l = tokio::net::TcpListener::bind(&a.listen)
            .await
            .with_context(|| format!("cannot listen on {}", a.listen))?;
        let local = l.local_addr()?;
        if let Some(coordinator) = &a.join {
            let advertise = match &a.advertise {
                Some(ad) => ad.clone(),
                None if local.ip().is_unspecified() => bail!(
                    "--listen {} is a wildcard address: pass --advertise host:port, the address the coordinator reaches this worker at",
                    a.listen
                ),
                None => local.to_string(),
            };
            let tls = match &a.join_ca {
                Some(ca) => Some(
                    photonfarm_proto::tls::ClientTls::load(ca, None).map_err(|e| anyhow!(e))?,
                ),
                None => None,
            };
            photonfarm_proto::net::host_port(coordinator).map_err(|e| anyhow!("--join {e}"))?;
            cfg.join = Some(photonfarm_worker::JoinConfig {
                coordinator: coordinator.clone(),
                advertise,
                tls,
            });
        }
        tracing::info!("worker listening on {local} with {threads} threads");
        photonfarm_worker::serve(l, cfg, shutdown_signal())
            .await
            .map_err(|e| anyhow!(e))
    })
}

pub fn coordinator(a: CoordinatorArgs) -> Result<()> {
    init_logging();
    if a.workers.is_empty() {
        tracing::info!(
            "no --workers: jobs wait for workers that join (photonfarm worker --join {})",
            a.listen
        );
    }
    let mut cfg = CoordinatorConfig::new(
        a.db.clone(),
        a.output_dir.clone(),
        a.workers.clone(),
        a.token.token()?,
    );
    cfg.limits = Limits {
        max_pixels: a.max_pixels,
        max_spp: a.max_spp,
        max_photons: a.max_photons,
        bundle: photonfarm_proto::convert::BundleLimits {
            max_bytes: a.max_bundle_mib << 20,
            ..Default::default()
        },
        ..Limits::default()
    };
    cfg.tile_timeout = Duration::from_secs(a.tile_timeout.max(1));
    cfg.no_worker_timeout = Duration::from_secs(a.no_worker_timeout.max(1));
    if !(a.checkpoint_every.is_finite() && a.checkpoint_every >= 0.0) {
        bail!("--checkpoint-every must be a number of seconds, 0 or more");
    }
    cfg.checkpoint_every = Duration::from_secs_f64(a.checkpoint_every);
    cfg.db_max_bytes = a.max_db_mib.map(|m| m << 20);
    cfg.tls = a.tls.load()?;
    cfg.cluster_token = a.cluster.token()?;
    if let Some(path) = &a.users {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read the users file {}", path.display()))?;
        cfg.users
            .parse_users(&text, &path.display().to_string())
            .map_err(|e| anyhow!(e))?;
    }
    let (creds, shared) = cfg.credentials().map_err(|e| anyhow!(e))?;
    if shared {
        tracing::warn!("one token is every user's and the workers' credential: give --users and --cluster-token-file to separate them (docs/farm.md)");
    } else if creds.is_open() {
        tracing::warn!("no credentials: anyone who reaches this coordinator may do anything");
    }
    if let Some(ca) = &a.worker_ca {
        cfg.worker_tls = Some(
            photonfarm_proto::tls::ClientTls::load(ca, a.worker_tls_domain.clone())
                .map_err(|e| anyhow!(e))?,
        );
    }
    runtime()?.block_on(async {
        let l = tokio::net::TcpListener::bind(&a.listen)
            .await
            .with_context(|| format!("cannot listen on {}", a.listen))?;
        tracing::info!(
            "coordinator listening on {}, workers {:?}, db {}",
            l.local_addr()?,
            a.workers,
            a.db.display()
        );
        let http = match &a.http {
            Some(addr) => {
                let h = tokio::net::TcpListener::bind(addr)
                    .await
                    .with_context(|| format!("--http: cannot listen on {addr}"))?;
                let scheme = if cfg.tls.is_some() { "https" } else { "http" };
                tracing::info!("dashboard at {scheme}://{}/", h.local_addr()?);
                Some(h)
            }
            None => None,
        };
        photonfarm_coordinator::serve_with_http(l, http, cfg, shutdown_signal())
            .await
            .map_err(|e| anyhow!(e))
    })
}

async fn connect(c: &ClientArgs) -> Result<client::Client> {
    client::connect(&c.coordinator, c.token.token()?.as_deref())
        .await
        .map_err(|e| anyhow!(e))
}

fn progress_bar(total: u64) -> ProgressBar {
    let bar = ProgressBar::new(total.max(1));
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} tiles {elapsed}")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar
}

/// Where progress goes as lines when the bar would not be seen: `watch`'s own output
/// (stdout), or beside `submit`'s job id (stderr, keeping stdout the id alone).
#[derive(Clone, Copy, PartialEq)]
enum Lines {
    Stdout,
    Stderr,
}

async fn follow(c: &mut client::Client, id: &str, show: bool, sink: Lines) -> Result<JobInfo> {
    let bar = if show {
        progress_bar(1)
    } else {
        ProgressBar::hidden()
    };
    // Redirected to a file, the bar is not there to read: one line per state, iteration and
    // tenth of the tiles instead.
    use std::io::IsTerminal;
    let lines = show
        && match sink {
            Lines::Stdout => !std::io::stdout().is_terminal(),
            Lines::Stderr => !std::io::stderr().is_terminal(),
        };
    let mut last: Option<(String, u32, u32)> = None;
    let end = client::wait(c, id, |ev| {
        bar.set_length(ev.tiles_total.max(1) as u64);
        bar.set_position(ev.tiles_done as u64);
        bar.set_message(progress_message(ev));
        let tenth = (10 * ev.tiles_done)
            .checked_div(ev.tiles_total)
            .unwrap_or(0);
        let now = (ev.state.clone(), ev.iterations_done, tenth);
        if lines && last.as_ref() != Some(&now) {
            let line = format!(
                "job {} {}: tiles {}/{}",
                ev.id,
                progress_message(ev),
                ev.tiles_done,
                ev.tiles_total
            );
            match sink {
                Lines::Stdout => println!("{line}"),
                Lines::Stderr => eprintln!("{line}"),
            }
            last = Some(now);
        }
    })
    .await
    .map_err(|e| anyhow!(e))?;
    bar.finish_and_clear();
    Ok(end)
}

/// State, and for progressive jobs the iteration, budget left and radius.
fn progress_message(j: &JobInfo) -> String {
    let mut m = j.state.clone();
    if j.iterations_total > 1 || j.time_budget_seconds > 0.0 {
        let of = if j.iterations_total > 0 {
            format!("/{}", j.iterations_total)
        } else {
            String::new()
        };
        m += &format!(" it {}{of}", j.iterations_done);
        if j.time_budget_seconds > 0.0 {
            m += &format!(" {:.0}s left", j.seconds_left);
        }
        if j.radius > 0.0 {
            m += &format!(" r {:.3e}", j.radius);
        }
    }
    m
}

fn ended(j: &JobInfo) -> Result<()> {
    match j.state.as_str() {
        "done" => Ok(()),
        "failed" => bail!("job {} failed: {}", j.id, j.error),
        other => bail!("job {} ended {other}", j.id),
    }
}

pub fn submit(a: SubmitArgs) -> Result<()> {
    if let Some(out) = &a.output {
        image_io::ImageFormat::from_path(out)?;
        crate::output_paths::check_writable(out)?;
    }
    // The scene's iterations are edited through the job's budget (below), not the scene.
    let bundle = client::bundle_file(&a.scene, |d| {
        a.edits
            .apply(d, None, a.time.is_some(), &a.scene)
            .map_err(|e| format!("{e:#}"))?;
        if photonfarm_core::integrators::auto::is_auto(d) && a.time.is_none() {
            return Err(photonfarm_core::integrators::auto::NEEDS_BUDGET.to_string());
        }
        Ok(())
    })
    .map_err(|e| anyhow!(e))?;
    runtime()?.block_on(async {
        let mut c = connect(&a.client).await?;
        let budget = client::Budget {
            iterations: a.iterations.unwrap_or(0),
            time_seconds: a.time.unwrap_or(0.0),
        };
        let job = client::submit_with(&mut c, &bundle, a.priority, budget)
            .await
            .map_err(|e| anyhow!(e))?;
        println!("{}", job.id);
        if job.state == "failed" {
            bail!("job {} failed: {}", job.id, job.error);
        }
        if a.wait {
            let end = follow(&mut c, &job.id, true, Lines::Stderr).await?;
            ended(&end)?;
            if let Some(out) = &a.output {
                fetch_to(&mut c, &job.id, out).await?;
            }
        }
        Ok(())
    })
}

async fn fetch_to(c: &mut client::Client, id: &str, out: &std::path::Path) -> Result<()> {
    let format = match image_io::ImageFormat::from_path(out)? {
        image_io::ImageFormat::Png => "png",
        image_io::ImageFormat::Exr => "exr",
    };
    let bytes = client::fetch(c, id, format).await.map_err(|e| anyhow!(e))?;
    if let Some(d) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    std::fs::write(out, bytes).with_context(|| format!("cannot write {}", out.display()))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn job_json(j: &JobInfo) -> serde_json::Value {
    serde_json::json!({
        "id": j.id, "name": j.name, "priority": j.priority, "state": j.state, "error": j.error,
        "owner": j.owner, "tiles_done": j.tiles_done, "tiles_total": j.tiles_total,
        "created_unix": j.created_unix, "updated_unix": j.updated_unix,
        "integrator": j.integrator, "iterations_done": j.iterations_done,
        "iterations_total": j.iterations_total, "time_budget_seconds": j.time_budget_seconds,
        "seconds_left": j.seconds_left, "radius": j.radius,
        "phase_seconds": serde_json::from_str::<serde_json::Value>(&j.phase_seconds_json).unwrap_or_default(),
        "effects": serde_json::from_str::<serde_json::Value>(&j.effects_json).unwrap_or_default(),
    })
}

pub fn status(a: StatusArgs) -> Result<()> {
    runtime()?.block_on(async {
        let mut c = connect(&a.client).await?;
        let jobs = match &a.job {
            Some(id) => vec![c
                .get(photonfarm_proto::v1::JobRef { id: id.clone() })
                .await
                .map_err(|e| anyhow!("{}", e.message()))?
                .into_inner()],
            None => {
                c.list(photonfarm_proto::v1::ListRequest {})
                    .await
                    .map_err(|e| anyhow!("{}", e.message()))?
                    .into_inner()
                    .jobs
            }
        };
        if a.json {
            let v: Vec<_> = jobs.iter().map(job_json).collect();
            let out = if a.job.is_some() {
                v.into_iter().next().unwrap_or_default()
            } else {
                serde_json::Value::Array(v)
            };
            println!("{}", serde_json::to_string_pretty(&out)?);
        } else {
            println!(
                "{:>5}  {:>4}  {:<10}  {:<4}  {:>11}  {:>9}  {:>8}  {:>9}  name / error",
                "id", "prio", "state", "int", "tiles", "iter", "left", "radius"
            );
            for j in &jobs {
                let detail = if j.error.is_empty() {
                    j.name.clone()
                } else {
                    // Scene errors already begin with the file's name.
                    if j.error.starts_with(&j.name) {
                        j.error.clone()
                    } else {
                        format!("{}: {}", j.name, j.error)
                    }
                };
                let iter = match (j.iterations_total, j.time_budget_seconds > 0.0) {
                    (_, true) | (0, _) => format!("{}", j.iterations_done),
                    (n, false) => format!("{}/{n}", j.iterations_done),
                };
                let left = if j.time_budget_seconds > 0.0 && j.seconds_left > 0.0 {
                    format!("{:.0}s", j.seconds_left)
                } else {
                    "-".into()
                };
                let radius = if j.radius > 0.0 {
                    format!("{:.3e}", j.radius)
                } else {
                    "-".into()
                };
                // Tiles are known once the job is planned; before, there is nothing to count.
                let tiles = if j.tiles_total > 0 {
                    format!("{:>5}/{:<5}", j.tiles_done, j.tiles_total)
                } else {
                    "-".into()
                };
                println!(
                    "{:>5}  {:>4}  {:<10}  {:<4}  {tiles:>11}  {iter:>9}  {left:>8}  {radius:>9}  {detail}",
                    j.id, j.priority, j.state, j.integrator
                );
            }
        }
        Ok(())
    })
}

pub fn workers(a: WorkersArgs) -> Result<()> {
    runtime()?.block_on(async {
        let mut c = connect(&a.client).await?;
        let ws = client::workers(&mut c).await.map_err(|e| anyhow!(e))?;
        if a.json {
            let v: Vec<_> = ws
                .iter()
                .map(|w| {
                    serde_json::json!({
                        "address": w.address, "state": w.state, "cores": w.cores,
                        "tiles_done": w.tiles_done, "failures": w.failures,
                        "last_seen_unix": w.last_seen_unix, "version": w.version,
                        "joined": w.joined, "error": w.error,
                    })
                })
                .collect();
            println!("{}", serde_json::to_string_pretty(&v)?);
            return Ok(());
        }
        let now = photonfarm_coordinator::db::now();
        println!(
            "{:<22}  {:<7}  {:>5}  {:>10}  {:>8}  {:>9}  {:<6}  note",
            "address", "state", "cores", "tiles done", "failures", "last seen", "how"
        );
        for w in &ws {
            let seen = if w.last_seen_unix > 0.0 {
                format!("{:.0}s ago", (now - w.last_seen_unix).max(0.0))
            } else {
                "never".into()
            };
            println!(
                "{:<22}  {:<7}  {:>5}  {:>10}  {:>8}  {:>9}  {:<6}  {}",
                w.address,
                w.state,
                w.cores,
                w.tiles_done,
                w.failures,
                seen,
                if w.joined { "joined" } else { "fixed" },
                w.error
            );
        }
        Ok(())
    })
}

pub fn watch(a: JobArgs) -> Result<()> {
    runtime()?.block_on(async {
        let mut c = connect(&a.client).await?;
        let end = follow(&mut c, &a.job, true, Lines::Stdout).await?;
        println!("job {} {}", end.id, end.state);
        ended(&end)
    })
}

pub fn priority(a: PriorityArgs) -> Result<()> {
    runtime()?.block_on(async {
        let mut c = connect(&a.client).await?;
        let j = c
            .set_priority(photonfarm_proto::v1::PriorityRequest {
                id: a.job.clone(),
                priority: a.priority,
            })
            .await
            .map_err(|e| anyhow!("{}", e.message()))?
            .into_inner();
        println!("job {} priority {} ({})", j.id, j.priority, j.state);
        Ok(())
    })
}

pub fn cancel(a: JobArgs) -> Result<()> {
    runtime()?.block_on(async {
        let mut c = connect(&a.client).await?;
        let j = c
            .cancel(photonfarm_proto::v1::JobRef { id: a.job.clone() })
            .await
            .map_err(|e| anyhow!("{}", e.message()))?
            .into_inner();
        // A running job stops at its next tile or iteration boundary: report the state it
        // ends in, not the one it had when asked.
        let end = match tokio::time::timeout(
            std::time::Duration::from_secs(60),
            client::wait(&mut c, &j.id, |_| {}),
        )
        .await
        {
            Ok(end) => end.map_err(|e| anyhow!(e))?,
            Err(_) => {
                println!(
                    "job {} cancel requested; still {} after 60 s",
                    j.id, j.state
                );
                return Ok(());
            }
        };
        println!("job {} {}", end.id, end.state);
        Ok(())
    })
}

pub fn fetch(a: FetchArgs) -> Result<()> {
    image_io::ImageFormat::from_path(&a.output)?;
    crate::output_paths::check_writable(&a.output)?;
    runtime()?.block_on(async {
        let mut c = connect(&a.client).await?;
        fetch_to(&mut c, &a.job, &a.output).await
    })
}

/// `render --workers N`: a loopback farm in this process renders the scene.
/// Each in-process worker's share of `threads` (at least 1).
pub fn threads_per_worker(threads: usize, workers: usize) -> usize {
    (threads / workers.max(1)).max(1)
}

#[allow(clippy::too_many_arguments)] // the render command's options, passed through
pub fn render_on_local_farm(
    scene: &std::path::Path,
    desc: &photonfarm_core::scene::format::SceneDesc,
    budget: client::Budget,
    workers: usize,
    threads: usize,
    output: &std::path::Path,
    png: Option<&std::path::Path>,
    quiet: bool,
) -> Result<JobInfo> {
    // The description as loaded and edited (XML parameters applied), its files read from
    // the scene's folder.
    let assets = scene
        .parent()
        .map(std::path::Path::to_path_buf)
        .unwrap_or_default();
    let bundle =
        client::bundle(desc, &scene.display().to_string(), &assets).map_err(|e| anyhow!(e))?;
    let dir = std::env::temp_dir().join(format!("photonfarm-local-{}", std::process::id()));
    let threads_each = threads_per_worker(threads, workers);
    let result = runtime()?.block_on(async {
        let farm = photonfarm_local::LocalFarm::start(workers, threads_each, None, &dir)
            .await
            .map_err(|e| anyhow!(e))?;
        let run = async {
            let mut c = client::connect(&farm.coordinator.addr.to_string(), None)
                .await
                .map_err(|e| anyhow!(e))?;
            let job = client::submit_with(&mut c, &bundle, 0, budget)
                .await
                .map_err(|e| anyhow!(e))?;
            if job.state == "failed" {
                bail!("{}", job.error);
            }
            let end = follow(&mut c, &job.id, !quiet, Lines::Stderr).await?;
            ended(&end)?;
            fetch_to(&mut c, &job.id, output).await?;
            if let Some(p) = png {
                fetch_to(&mut c, &job.id, p).await?;
            }
            println!(
                "farm       {workers} workers × {threads_each} threads on loopback; phases {}",
                end.phase_seconds_json
            );
            Ok(end)
        };
        let r = run.await;
        farm.stop().await;
        r
    });
    let _ = std::fs::remove_dir_all(&dir);
    result
}
