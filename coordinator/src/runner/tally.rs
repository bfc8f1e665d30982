//! What a job's run keeps beside its film: the loaded job, and the figures of its iterations.

use super::*;

/// A job loaded for running.
pub(super) struct LoadedJob {
    pub(super) scene: Arc<Scene>,
    pub(super) settings: RenderSettings,
    /// Iterations to run (`u32::MAX` under a time budget).
    pub(super) target: u32,
    pub(super) time_budget: f64,
    pub(super) common: Arc<JobCommon>,
    /// What a pm or pt time budget was planned into (`phase_seconds.budget`).
    pub(super) plan: Option<serde_json::Value>,
    /// Iteration 0's light pass when the plan already ran it.
    pub(super) first: Mutex<Option<super::ReadyPass>>,
}

/// The figures of a job's iterations so far, for its `phase_seconds`.
#[derive(Default)]
pub(super) struct Tally {
    pub(super) prepare_seconds: f64,
    pub(super) ship_seconds: f64,
    pub(super) render_seconds: f64,
    pub(super) busy: f64,
    pub(super) available: f64,
    pub(super) failures: u32,
    pub(super) resumed_tiles: usize,
    pub(super) by_worker: BTreeMap<String, u32>,
    pub(super) wire_bytes: Vec<u64>,
    pub(super) rejected: u64,
    /// Rays, samples and photon lookups of the kept tiles.
    pub(super) work: photonfarm_core::film::TileStats,
    pub(super) records: (String, usize),
    pub(super) prev_phase_end: Option<Instant>,
}

impl LoadedJob {
    /// Starts iteration `iteration`'s light pass, encoding and loading in the background.
    pub(super) fn spawn_next(
        &self,
        inner: Arc<Inner>,
        id: i64,
        iteration: u32,
    ) -> tokio::task::JoinHandle<Result<NextIteration, JobError>> {
        spawn_next(
            inner,
            id,
            self.scene.clone(),
            self.settings.clone(),
            iteration,
            self.common.clone(),
            lock(&self.first)
                .take()
                .filter(|r| r.0.iteration == iteration),
        )
    }
}

impl Tally {
    /// An iteration's payload size and its prepared data's records.
    pub(super) fn add_iteration(&mut self, payload: &IterationPayload, prepared: &Prepared) {
        self.wire_bytes.push(payload.prepared.len() as u64);
        let (kind, n) = prepared.records();
        self.records = (kind.to_string(), n);
    }

    /// A tile phase that began rendering at `t_render` after the workers `waited` for its
    /// light pass.
    pub(super) fn add_phase(&mut self, stats: &PhaseStats, t_render: Instant, waited: f64) {
        self.render_seconds += t_render.elapsed().as_secs_f64() + waited;
        self.ship_seconds += stats.ship_seconds;
        self.busy += stats.busy_core_seconds;
        // The tile phase runs from the end of the previous one (the first: from when its
        // light pass ended): time the workers spent waiting on the coordinator counts.
        let phase_end = Instant::now();
        let phase_start = self.prev_phase_end.unwrap_or(t_render);
        self.prev_phase_end = Some(phase_end);
        self.available += stats.cores as f64 * phase_end.duration_since(phase_start).as_secs_f64();
        self.failures += stats.tile_failures;
    }

    /// Who rendered the phase's tiles, and the samples they rejected.
    pub(super) fn add_board(&mut self, b: &TileBoard) {
        for (k, v) in &b.by_worker {
            *self.by_worker.entry(k.clone()).or_default() += v;
        }
        for t in b.done.values() {
            self.rejected += t.stats.rejected_samples;
            self.work.add(&t.stats);
        }
    }

    pub(super) fn write(
        &self,
        phases: &mut serde_json::Map<String, serde_json::Value>,
        iteration: u32,
        first: u32,
        t_start: Instant,
    ) -> Result<(), JobError> {
        let utilisation = if self.available > 0.0 {
            self.busy / self.available
        } else {
            0.0
        };
        let figures = [
            ("prepare", self.prepare_seconds.into()),
            ("shoot", self.prepare_seconds.into()),
            ("ship", self.ship_seconds.into()),
            ("render", self.render_seconds.into()),
            ("iterations", iteration.into()),
            ("total", t_start.elapsed().as_secs_f64().into()),
            ("rejected_samples", self.rejected.into()),
            ("tile_failures", self.failures.into()),
            ("tiles_resumed", self.resumed_tiles.into()),
            ("resumed_from_iteration", first.into()),
            ("tiles_by_worker", serde_json::to_value(&self.by_worker)?),
            ("utilisation", utilisation.into()),
            ("busy_core_seconds", self.busy.into()),
            ("available_core_seconds", self.available.into()),
            ("wire_bytes", serde_json::to_value(&self.wire_bytes)?),
            (
                "records",
                serde_json::json!({"kind": self.records.0, "count": self.records.1}),
            ),
            (
                "work",
                serde_json::json!({
                    "camera_rays": self.work.camera_rays,
                    "shadow_rays": self.work.shadow_rays,
                    "bounce_rays": self.work.bounce_rays,
                    "samples": self.work.samples,
                    "photon_lookups": self.work.photon_lookups,
                }),
            ),
        ];
        for (k, v) in figures {
            phases.insert(k.into(), v);
        }
        Ok(())
    }
}

/// One info line per iteration, with the job's clock.
pub(super) fn log_iteration(id: i64, iteration: u32, target: u32, time_budget: f64, seconds: f64) {
    let of = if time_budget > 0.0 {
        format!("a {time_budget:.0} s budget")
    } else {
        target.to_string()
    };
    // `iteration` counts the iterations done.
    tracing::info!(
        job = id,
        "iteration {iteration} of {of} done at {seconds:.1} s"
    );
}

/// A one-iteration job's tiles, logged at every tenth of them (its iterations are one).
pub(super) fn log_tiles(id: i64, done: usize, total: usize) {
    if total > 0 && done * 10 / total != (done - 1) * 10 / total {
        tracing::info!(job = id, "tiles {done}/{total}");
    }
}

impl Inner {
    /// A completed iteration's image: what `fetch` returns while the job runs, and the
    /// dashboard's preview.
    pub(super) fn set_latest(&self, id: i64, iteration: u32, (w, h): (u32, u32), pixels: Vec<Rgb>) {
        let pixels = Arc::new(pixels);
        self.previews.iteration(id, w, h, pixels.clone());
        self.metrics.iterations.inc();
        lock(&self.latest).insert(id, (iteration, w, h, pixels));
    }

    /// A job's run ended: what it kept in memory goes.
    pub(super) fn end_run(&self, id: i64) {
        lock(&self.cancel).remove(&id);
        lock(&self.latest).remove(&id);
        self.previews.remove(id);
        lock(&self.clocks).remove(&id);
    }

    /// A job's phase seconds, into the metrics and as the JSON it stores.
    pub(super) fn observe_phases(
        &self,
        phases: serde_json::Map<String, serde_json::Value>,
    ) -> String {
        let phases = serde_json::Value::Object(phases);
        self.metrics.observe_phases(&phases);
        phases.to_string()
    }
}
