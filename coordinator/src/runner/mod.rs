//! The runner: takes one job at a time and runs it iteration by iteration (a one-shot job is
//! one iteration). Each iteration's light pass runs here while the workers render the previous
//! iteration's tiles (pipelined); its prepared data is shipped to every worker that is up
//! (workers that come up mid-iteration are loaded and join in), tiles go out on request lanes
//! (retries, straggler duplication, lost workers' tiles back to the queue), and the film is
//! assembled in (iteration, tile) order and added to the running sums, which are checkpointed.

mod budget;
mod ship;
mod tally;
mod tiles;

use crate::board::TileBoard;
use crate::*;
use budget::ReadyPass;
use ship::{is_lost, load_worker};
use tally::{LoadedJob, Tally};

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
pub(crate) fn check_limits(
    scene: &Scene,
    settings: &RenderSettings,
    l: &Limits,
) -> Result<(), String> {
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
    r.integrator
        .check_limits(&photonfarm_core::integrators::registry::IntegratorLimits {
            max_photons: l.max_photons,
            max_gather_rays: l.max_gather_rays,
        })?;
    if r.tile_size > 256 {
        return Err(format!(
            "render.tile_size {} exceeds 256 (tile replies must stay below the message limit)",
            r.tile_size
        ));
    }
    Ok(())
}

/// A worker loaded with the current iteration.
struct LoadedWorker {
    addr: String,
    client: Client,
    cores: u32,
    /// The registry's epoch when loaded: a worker that was lost and came back is reloaded.
    epoch: u64,
    failures: AtomicU32,
    lanes: AtomicU32,
}

/// What every iteration of a job shares.
struct JobCommon {
    bundle: Arc<Vec<u8>>,
    bundle_hash: String,
    /// The metrics' shipped-bytes counter.
    shipped: prometheus_client::metrics::counter::Counter,
}

/// One iteration's prepared data, encoded once.
struct IterationPayload {
    prepared: Arc<Vec<u8>>,
    header: v1::PreparedHeader,
}

/// An iteration's light pass, done on the blocking pool.
struct PreparedIteration {
    prepared: Prepared,
    blob: Vec<u8>,
    raw_bytes: u64,
    report: photonfarm_core::integrators::PrepareReport,
    seconds: f64,
}

fn spawn_prepare(
    scene: Arc<Scene>,
    settings: RenderSettings,
    iteration: u32,
    ready: Option<ReadyPass>,
) -> tokio::task::JoinHandle<PreparedIteration> {
    tokio::task::spawn_blocking(move || {
        if let Some((prepared, report, seconds)) = ready {
            let (blob, raw_bytes) = convert::encode_prepared(&prepared);
            return PreparedIteration {
                prepared,
                blob,
                raw_bytes,
                report,
                seconds,
            };
        }
        let t0 = Instant::now();
        let (prepared, report) = prepare(&scene, &settings, iteration);
        let (blob, raw_bytes) = convert::encode_prepared(&prepared);
        PreparedIteration {
            prepared,
            blob,
            raw_bytes,
            report,
            seconds: t0.elapsed().as_secs_f64(),
        }
    })
}

/// An iteration ready to render: its light pass, its payload, and the workers that already
/// hold it (shipped while the previous iteration rendered).
struct NextIteration {
    it: PreparedIteration,
    payload: Arc<IterationPayload>,
    loads: Loads,
}

/// A worker's load outcome: its address, the loaded worker (or why not), seconds taken.
type LoadResult = (String, Result<LoadedWorker, String>, f64);

/// Loads of one iteration's data onto workers, running in the background.
struct Loads {
    tx: tokio::sync::mpsc::UnboundedSender<LoadResult>,
    rx: tokio::sync::mpsc::UnboundedReceiver<LoadResult>,
    /// Addresses with a load under way.
    in_flight: HashSet<String>,
}

impl Loads {
    fn new() -> Loads {
        let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
        Loads {
            tx,
            rx,
            in_flight: HashSet::new(),
        }
    }

    /// Ships the iteration to one worker in the background, within `limit`.
    fn start(
        &mut self,
        worker: (String, Client, u32, u64),
        common: &Arc<JobCommon>,
        payload: &Arc<IterationPayload>,
        limit: Duration,
    ) {
        let (addr, mut client, cores, epoch) = worker;
        self.in_flight.insert(addr.clone());
        let (tx, common, payload) = (self.tx.clone(), common.clone(), payload.clone());
        tokio::spawn(async move {
            let t = Instant::now();
            let r = tokio::time::timeout(limit, load_worker(&mut client, &addr, &common, &payload))
                .await
                .unwrap_or_else(|_| {
                    Err(format!("{addr}: no answer within {limit:?} while loading"))
                });
            let w = r.map(|()| LoadedWorker::new(addr.clone(), client, cores, epoch));
            let _ = tx.send((addr, w, t.elapsed().as_secs_f64()));
        });
    }
}

impl Inner {
    /// How long shipping `bytes` to a worker may take: the tile deadline plus 10 MB/s.
    fn load_limit(&self, bytes: usize) -> Duration {
        self.cfg.tile_timeout + Duration::from_secs_f64(bytes as f64 / 10e6)
    }
}

/// Runs iteration `iteration`'s light pass, encodes it and starts shipping it to every worker
/// that is up, all in the background: the coordinator's part of an iteration overlaps the
/// workers' tiles of the one before.
fn spawn_next(
    inner: Arc<Inner>,
    id: i64,
    scene: Arc<Scene>,
    settings: RenderSettings,
    iteration: u32,
    common: Arc<JobCommon>,
    ready: Option<ReadyPass>,
) -> tokio::task::JoinHandle<Result<NextIteration, JobError>> {
    tokio::spawn(async move {
        let mut it = spawn_prepare(scene, settings, iteration, ready).await?;
        let blob = std::mem::take(&mut it.blob);
        let hash = convert::sha256_hex(&blob);
        let job_id = format!("{id}-{iteration}-{}", &hash[..12]);
        let payload = Arc::new(IterationPayload {
            header: v1::PreparedHeader {
                job_id,
                scene_hash: common.bundle_hash.clone(),
                iteration,
                raw_bytes: it.raw_bytes,
                compressed_bytes: blob.len() as u64,
                hash,
            },
            prepared: Arc::new(blob),
        });
        let mut loads = Loads::new();
        let limit = inner.load_limit(payload.prepared.len() + common.bundle.len());
        for w in inner.registry.up_workers() {
            loads.start(w, &common, &payload, limit);
        }
        Ok(NextIteration { it, payload, loads })
    })
}

impl LoadedWorker {
    fn new(addr: String, client: Client, cores: u32, epoch: u64) -> Self {
        LoadedWorker {
            addr,
            client,
            cores,
            epoch,
            failures: AtomicU32::new(0),
            lanes: AtomicU32::new(0),
        }
    }
}

/// What one iteration's tile phase measured.
#[derive(Default)]
struct PhaseStats {
    ship_seconds: f64,
    /// Core-seconds the workers spent on tiles that came back.
    busy_core_seconds: f64,
    /// Cores of the workers that rendered.
    cores: u32,
    tile_failures: u32,
}

/// Tiles of one iteration: shared between the supervisor and the lanes.
struct TilePhase {
    id: i64,
    iteration: u32,
    /// The iteration's id on the workers.
    job_id: String,
    /// Finished tiles go to the store as they arrive (one-iteration jobs).
    store_tiles: bool,
    board: Mutex<TileBoard>,
    failures: AtomicU32,
    /// Tile seconds of every reply (duplicates included), in microseconds.
    busy_micros: std::sync::atomic::AtomicU64,
    /// The first store error, which fails the job (shared with the store writer, which must
    /// not hold the phase: the phase holds the writer's sender, whose drop ends it).
    store_error: Arc<Mutex<Option<String>>>,
    /// To the store writer; taken (closing it) when the phase ends.
    store: Mutex<Option<std::sync::mpsc::Sender<StoreWrite>>>,
}

/// What the lanes hand the store writer.
enum StoreWrite {
    /// A tile seen for the first time (wire bytes), when tiles are stored.
    Tile(u32, Vec<u8>),
    /// The finished-tile count.
    Progress(u32),
}

/// Stores finished tiles and the progress count off the lanes' path, on a blocking thread,
/// one transaction per batch of whatever has arrived: a lane never waits for the disk.
fn spawn_store_writer(
    inner: Arc<Inner>,
    phase: &TilePhase,
    rx: std::sync::mpsc::Receiver<StoreWrite>,
) -> tokio::task::JoinHandle<()> {
    let (id, iteration, error) = (phase.id, phase.iteration, phase.store_error.clone());
    tokio::task::spawn_blocking(move || {
        while let Ok(first) = rx.recv() {
            let (mut tiles, mut done) = (Vec::new(), 0);
            for w in std::iter::once(first).chain(rx.try_iter()) {
                match w {
                    StoreWrite::Tile(i, b) => tiles.push((i, b)),
                    StoreWrite::Progress(n) => done = done.max(n),
                }
            }
            if let Err(e) = inner.db.store_batch(id, iteration, &tiles, done) {
                lock(&error).get_or_insert_with(|| format!("cannot store finished tiles: {e}"));
            }
        }
    })
}

/// An iteration assembled: its tiles in tile order and its splats, added to the running sum of
/// the iterations before it (`iterations` with it).
fn assemble(
    phase: &TilePhase,
    prepared: &Prepared,
    running: Option<Film>,
    iterations: u32,
    (w, h): (u32, u32),
    tally: &mut Tally,
) -> Film {
    let film = {
        let b = lock(&phase.board);
        tally.add_board(&b);
        iteration_film(w, h, prepared, b.done.iter().map(|(&i, t)| (i, t)))
    };
    accumulate(running, film, iterations, prepared.settings.spp)
}

/// Ended (time budget crossed, iterations done) or not.
fn budget_spent(done: u32, target: u32, time_budget: f64, elapsed: f64) -> bool {
    if time_budget > 0.0 {
        elapsed >= time_budget
    } else {
        done >= target
    }
}

/// Writes a file through a temporary one and a rename, so a reader never sees half of it.
fn write_atomically(
    path: &std::path::Path,
    write: impl FnOnce(&std::path::Path) -> Result<(), String>,
) -> Result<(), String> {
    // The writers pick the format by extension: keep it last.
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".partial-{name}"));
    write(&tmp)?;
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

impl Inner {
    fn cancelled(&self, id: i64) -> bool {
        lock(&self.cancel).contains(&id)
    }

    pub(crate) async fn run_job(self: &Arc<Self>, id: i64) {
        if !self
            .db
            .transition(id, &[JobState::Queued], JobState::Preparing)
            .unwrap_or(false)
        {
            return;
        }
        let name = self
            .db
            .get(id)
            .ok()
            .flatten()
            .map(|r| r.name)
            .unwrap_or_default();
        tracing::info!(job = id, "started: {name}");
        let t0 = Instant::now();
        let mut phases = serde_json::Map::new();
        let result = self.execute(id, &mut phases).await;
        let phases = self.observe_phases(phases);
        let outcome = match result {
            Ok(()) => {
                tracing::info!(job = id, "done in {:.1} s", t0.elapsed().as_secs_f64());
                Ok(())
            }
            Err(JobError::Cancelled) => {
                tracing::info!(job = id, "cancelled");
                self.db.end(id, JobState::Cancelled, "", &phases)
            }
            Err(JobError::Failed(msg)) => {
                tracing::warn!(job = id, "failed: {msg}");
                self.db.end(id, JobState::Failed, &msg, &phases)
            }
        };
        if let Err(e) = outcome {
            tracing::error!(job = id, "cannot record job outcome: {e}");
        }
        self.end_run(id);
    }

    /// One job from its bundle (or its checkpoint) to its images: light passes pipelined with
    /// the previous iteration's tiles, each iteration assembled and added to the running sum,
    /// checkpointed, until the target or the budget is reached.
    async fn execute(
        self: &Arc<Self>,
        id: i64,
        phases: &mut serde_json::Map<String, serde_json::Value>,
    ) -> Result<(), JobError> {
        let t_start = Instant::now();
        let job = self.load_job(id).await?;
        phases.extend(job.plan.clone().map(|p| ("budget".to_string(), p)));
        let (target, time_budget) = (job.target, job.time_budget);
        let (w, h) = (job.scene.camera.width, job.scene.camera.height);
        let rects = tiles(w, h, job.settings.tile_size);

        // Resume from the last checkpoint, if any.
        let (mut running, first, elapsed_before) = self.resume(id)?;
        let elapsed = |t: Instant| elapsed_before + t.elapsed().as_secs_f64();
        lock(&self.clocks).insert(id, (t_start, elapsed_before));
        if running.is_some() && budget_spent(first, target, time_budget, elapsed_before) {
            // Stopped after its last checkpoint, before it was marked done.
            return self
                .finish_job(id, running.take().expect("checked"), first, phases, t_start)
                .await;
        }
        let common = job.common.clone();
        let next = |iteration| job.spawn_next(self.clone(), id, iteration);
        let mut pending = Some(next(first));
        let mut tally = Tally::default();
        let mut rendering = false;
        let mut iteration = first;
        loop {
            let t_wait = Instant::now();
            let NextIteration { it, payload, loads } = pending
                .take()
                .expect("one light pass per iteration")
                .await??;
            // The part of the light pass the workers waited for.
            let waited = t_wait.elapsed().as_secs_f64();
            tally.prepare_seconds += it.seconds;
            if iteration == first {
                self.db
                    .set_effects(id, &serde_json::to_string(&it.report.effects)?)?;
            }
            if self.cancelled(id) {
                return Err(self.cancel_keeping(id, running.as_ref(), iteration).await);
            }
            // Pipelined: the next light pass runs while this iteration's tiles render.
            if time_budget > 0.0 || iteration + 1 < target {
                pending = Some(next(iteration + 1));
            }
            tally.add_iteration(&payload, &it.prepared);
            let phase = self.new_phase(id, iteration, &payload, target == 1, &rects, &mut tally)?;
            self.start_iteration(id, &it.prepared, &phase, rects.len(), &mut rendering)?;
            let t_render = Instant::now();
            let stats = match self
                .render_and_store(&common, &payload, loads, &phase)
                .await
            {
                Err(JobError::Cancelled) => {
                    return Err(self.cancel_keeping(id, running.as_ref(), iteration).await)
                }
                r => r?,
            };
            tally.add_phase(&stats, t_render, waited);

            iteration += 1;
            let total = assemble(
                &phase,
                &it.prepared,
                running.take(),
                iteration,
                (w, h),
                &mut tally,
            );
            self.set_latest(id, iteration, (w, h), total.pixels());
            let spent = budget_spent(iteration, target, time_budget, elapsed(t_start));
            if !spent && !self.cancelled(id) {
                self.checkpoint_if_due(id, iteration, &total, elapsed(t_start))
                    .await?;
            }
            running = Some(total);
            tally.write(phases, iteration, first, t_start)?;
            tally::log_iteration(id, iteration, target, time_budget, elapsed(t_start));
            if spent {
                break;
            }
            if self.cancelled(id) {
                return Err(self.cancel_keeping(id, running.as_ref(), iteration).await);
            }
        }
        if let Some(p) = pending.take() {
            p.abort();
        }
        self.finish_job(
            id,
            running.take().expect("one iteration ran"),
            iteration,
            phases,
            t_start,
        )
        .await
    }

    /// The running film, the iterations it holds and the seconds spent, from the job's last
    /// checkpoint (none: a fresh start).
    fn resume(&self, id: i64) -> Result<(Option<Film>, u32, f64), JobError> {
        Ok(match self.db.load_checkpoint(id)? {
            Some(c) => {
                let film = Film::from_bytes(&c.film)
                    .map_err(|e| JobError::Failed(format!("checkpoint of job {id}: {e}")))?;
                tracing::info!(job = id, "resuming after iteration {}", c.iterations_done);
                (Some(film), c.iterations_done, c.elapsed)
            }
            None => (None, 0, 0.0),
        })
    }

    /// The job's scene and settings from its stored bundle, checked against the limits, and
    /// its plan (iterations, or a time budget) recorded.
    async fn load_job(&self, id: i64) -> Result<LoadedJob, JobError> {
        let limits = self.cfg.limits;
        let row = self
            .db
            .get(id)?
            .ok_or_else(|| JobError::Failed("job vanished".into()))?;
        let mut bundle = self.db.bundle(id)?;
        let mut time_budget = row.time_budget;
        let mut iterations_total = row.iterations_total;
        let (mut plan, mut first) = (None, None);
        if time_budget > 0.0 {
            if let Some(p) = self.plan_time_budget(bundle.clone(), time_budget).await? {
                bundle = p.bundle;
                plan = Some(p.figures);
                if let Some(pass) = p.first {
                    first = Some(pass);
                    (time_budget, iterations_total) = (0.0, 1);
                    self.db.replan(id, &bundle)?;
                } else {
                    // auto chose an integrator that iterates: the budget stays.
                    self.db.set_bundle(id, &bundle)?;
                }
            }
        }
        let bundle = Arc::new(bundle);
        let b2 = bundle.clone();
        let (scene, settings) = tokio::task::spawn_blocking(move || {
            photonfarm_proto::convert::job_from_bundle(&b2, &limits.bundle)
        })
        .await?
        .map_err(JobError::Failed)?;
        check_limits(&scene, &settings, &limits).map_err(JobError::Failed)?;
        let target = if time_budget > 0.0 {
            u32::MAX
        } else if iterations_total > 0 {
            iterations_total
        } else {
            settings.iterations.max(1)
        };
        self.db.set_plan(
            id,
            settings.integrator.name(),
            if time_budget > 0.0 { 0 } else { target },
        )?;
        let bundle_hash = convert::sha256_hex(&bundle);
        Ok(LoadedJob {
            scene: Arc::new(scene),
            settings,
            target,
            time_budget,
            common: Arc::new(JobCommon {
                bundle,
                bundle_hash,
                shipped: self.metrics.bytes_shipped.clone(),
            }),
            plan,
            first: Mutex::new(first),
        })
    }

    /// The tile phase of one iteration, with the tiles already stored for it restored (tiles
    /// are stored one by one only for one-iteration jobs; a progressive job loses at most the
    /// iteration it was rendering).
    fn new_phase(
        &self,
        id: i64,
        iteration: u32,
        payload: &IterationPayload,
        store_tiles: bool,
        rects: &[TileRect],
        tally: &mut Tally,
    ) -> Result<Arc<TilePhase>, JobError> {
        let phase = Arc::new(TilePhase {
            id,
            iteration,
            job_id: payload.header.job_id.clone(),
            store_tiles,
            board: Mutex::new(TileBoard::new(rects.to_vec())),
            failures: AtomicU32::new(0),
            busy_micros: Default::default(),
            store_error: Arc::new(Mutex::new(None)),
            store: Mutex::new(None),
        });
        if store_tiles {
            let mut b = lock(&phase.board);
            for (index, bytes) in self.db.tiles(id, iteration)? {
                let rect = b.rect(index as usize).ok_or_else(|| {
                    JobError::Failed(format!("stored tile {index} lies outside the job"))
                })?;
                let reply = <v1::TileReply as prost::Message>::decode(bytes.as_slice())?;
                b.restore(index as usize, convert::tile_from_wire(rect, &reply)?);
                tally.resumed_tiles += 1;
            }
        }
        Ok(phase)
    }

    /// Records that an iteration's tiles start (the job turns to rendering at its first).
    fn start_iteration(
        &self,
        id: i64,
        prepared: &Prepared,
        phase: &TilePhase,
        tiles: usize,
        rendering: &mut bool,
    ) -> Result<(), JobError> {
        let done_now = lock(&phase.board).done.len() as u32;
        self.db.start_iteration(
            id,
            prepared.merge_radius().unwrap_or(0.0) as f64,
            done_now,
            tiles as u32,
        )?;
        if !*rendering {
            self.db
                .transition(id, &[JobState::Preparing], JobState::Rendering)?;
            *rendering = true;
        }
        Ok(())
    }

    /// Renders the phase's tiles with the store writer running beside it; every finished
    /// tile is stored before the iteration's checkpoint replaces them.
    async fn render_and_store(
        self: &Arc<Self>,
        common: &Arc<JobCommon>,
        payload: &Arc<IterationPayload>,
        loads: Loads,
        phase: &Arc<TilePhase>,
    ) -> Result<PhaseStats, JobError> {
        let (store_tx, store_rx) = std::sync::mpsc::channel();
        *lock(&phase.store) = Some(store_tx);
        let writer = spawn_store_writer(self.clone(), phase, store_rx);
        let rendered = self.render_iteration(common, payload, loads, phase).await;
        lock(&phase.store).take();
        writer.await?;
        if let Some(e) = lock(&phase.store_error).clone() {
            return Err(JobError::Failed(e));
        }
        rendered
    }

    /// Stores the running film after `iteration` iterations when the last checkpoint is
    /// older than `checkpoint_every`. The last iteration (and a cancelled job's) goes straight
    /// to the image files instead; a crash before they are recorded re-renders only that
    /// iteration.
    async fn checkpoint_if_due(
        self: &Arc<Self>,
        id: i64,
        iteration: u32,
        total: &Film,
        elapsed: f64,
    ) -> Result<(), JobError> {
        let due = lock(&self.last_checkpoint)
            .get(&id)
            .is_none_or(|t| t.elapsed() >= self.cfg.checkpoint_every);
        if !due {
            return Ok(());
        }
        let bytes = total.to_bytes();
        let inner = self.clone();
        tokio::task::spawn_blocking(move || inner.db.checkpoint(id, iteration, elapsed, &bytes))
            .await?
            .map_err(|e| {
                JobError::Failed(format!(
                    "cannot store the checkpoint after iteration {iteration}: {e}"
                ))
            })?;
        lock(&self.last_checkpoint).insert(id, Instant::now());
        Ok(())
    }

    /// A cancelled job keeps what it has: the image of the iterations it completed.
    async fn cancel_keeping(&self, id: i64, running: Option<&Film>, iterations: u32) -> JobError {
        match running {
            None => JobError::Cancelled,
            Some(film) => match self.write_images(id, film, iterations).await {
                Ok(_) => JobError::Cancelled,
                Err(e) => e,
            },
        }
    }

    /// Writes the job's EXR and PNG (through temporary files) and records where they are.
    async fn write_images(
        &self,
        id: i64,
        film: &Film,
        iterations: u32,
    ) -> Result<(PathBuf, PathBuf), JobError> {
        let dir = self.cfg.output_dir.join(format!("job-{id}"));
        let (w, h) = (film.width, film.height);
        let pixels = film.pixels();
        let (exr, png) = (dir.join("image.exr"), dir.join("image.png"));
        let (e2, p2) = (exr.clone(), png.clone());
        tokio::task::spawn_blocking(move || -> Result<(), String> {
            std::fs::create_dir_all(&dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
            write_atomically(&e2, |p| {
                image_io::write_exr(p, w, h, &pixels).map_err(|e| e.to_string())
            })?;
            write_atomically(&p2, |p| {
                image_io::write_png(p, w, h, &pixels, 0.0).map_err(|e| e.to_string())
            })
        })
        .await?
        .map_err(JobError::Failed)?;
        self.db.set_outputs(
            id,
            &exr.display().to_string(),
            &png.display().to_string(),
            iterations,
        )?;
        Ok((exr, png))
    }

    async fn finish_job(
        &self,
        id: i64,
        film: Film,
        iterations: u32,
        phases: &mut serde_json::Map<String, serde_json::Value>,
        t_start: Instant,
    ) -> Result<(), JobError> {
        let (exr, png) = self.write_images(id, &film, iterations).await?;
        phases.insert("iterations".into(), iterations.into());
        phases.insert("total".into(), t_start.elapsed().as_secs_f64().into());
        self.db.finish(
            id,
            &serde_json::Value::Object(phases.clone()).to_string(),
            &exr.display().to_string(),
            &png.display().to_string(),
        )?;
        lock(&self.last_checkpoint).remove(&id);
        Ok(())
    }
}
