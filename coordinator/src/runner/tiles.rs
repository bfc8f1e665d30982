//! One iteration's tiles on the workers: loading the workers that come up, request lanes
//! (retries, straggler duplication, lost workers' tiles back to the queue), and why no worker
//! renders when none does.

use super::*;

impl Inner {
    /// Renders every tile of one iteration on the workers that are up, loading workers that
    /// come up (or back) while it runs.
    pub(super) async fn render_iteration(
        self: &Arc<Self>,
        common: &Arc<JobCommon>,
        payload: &Arc<IterationPayload>,
        mut loads: Loads,
        phase: &Arc<TilePhase>,
    ) -> Result<PhaseStats, JobError> {
        let mut stats = PhaseStats::default();
        let mut loaded: HashMap<String, Arc<LoadedWorker>> = HashMap::new();
        let mut retry_after: HashMap<String, Instant> = HashMap::new();
        let mut errors: BTreeMap<String, String> = BTreeMap::new();
        let mut lanes = tokio::task::JoinSet::new();
        let mut waiting_since: Option<Instant> = None;
        let limit = self.load_limit(payload.prepared.len() + common.bundle.len());
        loop {
            if lock(&phase.board).finished() {
                break;
            }
            if let Some(e) = lock(&phase.store_error).clone() {
                lanes.abort_all();
                return Err(JobError::Failed(e));
            }
            if self.cancelled(phase.id) {
                lanes.abort_all();
                return Err(JobError::Cancelled);
            }
            // Load every worker that is up and not rendering this iteration.
            for w in self.registry.up_workers() {
                let (addr, epoch) = (&w.0, w.3);
                let busy = loaded
                    .get(addr)
                    .is_some_and(|w| w.epoch == epoch && w.lanes.load(Ordering::Relaxed) > 0);
                if busy
                    || loads.in_flight.contains(addr)
                    || retry_after.get(addr).is_some_and(|t| Instant::now() < *t)
                {
                    continue;
                }
                loads.start(w, common, payload, limit);
            }
            // Start lanes on the workers that took the data (some while the previous
            // iteration rendered).
            while let Ok((addr, r, seconds)) = loads.rx.try_recv() {
                loads.in_flight.remove(&addr);
                match r {
                    Ok(w) => {
                        stats.ship_seconds = stats.ship_seconds.max(seconds);
                        let w = Arc::new(w);
                        let n = (2 * w.cores).clamp(1, 32);
                        w.lanes.store(n, Ordering::Relaxed);
                        for _ in 0..n {
                            let (w, inner, phase) = (w.clone(), self.clone(), phase.clone());
                            lanes.spawn(async move {
                                inner.lane(&w, &phase).await;
                                w.lanes.fetch_sub(1, Ordering::Relaxed);
                            });
                        }
                        loaded.insert(addr.clone(), w);
                        errors.remove(&addr);
                    }
                    Err(e) => {
                        tracing::warn!(job = phase.id, worker = %addr, "cannot load: {e}");
                        self.registry.tile_failed(&addr, true, &e);
                        retry_after.insert(addr.clone(), Instant::now() + self.cfg.health_interval);
                        errors.insert(addr, e);
                    }
                }
            }
            let active = loaded.values().any(|w| w.lanes.load(Ordering::Relaxed) > 0);
            if active || !loads.in_flight.is_empty() {
                waiting_since = None;
            } else {
                let since = *waiting_since.get_or_insert_with(Instant::now);
                if since.elapsed() > self.cfg.no_worker_timeout {
                    lanes.abort_all();
                    let why = self.no_workers_reason(&errors);
                    return Err(JobError::Failed(format!(
                        "no workers available after waiting {:.0} s: {why}",
                        self.cfg.no_worker_timeout.as_secs_f64()
                    )));
                }
            }
            tokio::select! {
                _ = tokio::time::sleep(Duration::from_millis(50)) => {}
                _ = self.registry.up.notified() => {}
                Some(_) = lanes.join_next(), if !lanes.is_empty() => {}
            }
        }
        // Duplicates of the last stragglers are no longer needed.
        lanes.abort_all();
        stats.cores = loaded.values().map(|w| w.cores).sum();
        stats.busy_core_seconds = phase.busy_micros.load(Ordering::Relaxed) as f64 * 1e-6;
        stats.tile_failures = phase.failures.load(Ordering::Relaxed);
        Ok(stats)
    }

    /// Why no worker is rendering: every known worker's state and error, and the load errors.
    pub(super) fn no_workers_reason(&self, errors: &BTreeMap<String, String>) -> String {
        let known = self.registry.list();
        if known.is_empty() {
            return "none configured or registered".to_string();
        }
        known
            .iter()
            .map(|w| {
                let error = if w.error.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", w.error)
                };
                format!("{} {}{error}", w.address, w.state)
            })
            .chain(errors.values().cloned())
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// One request lane to one worker: takes tiles until none are left, the worker has
    /// failed too often or is lost, or the job is cancelled.
    pub(super) async fn lane(&self, w: &LoadedWorker, phase: &TilePhase) {
        loop {
            if self.cancelled(phase.id)
                || w.failures.load(Ordering::Relaxed) >= self.cfg.max_worker_failures
                || !self.registry.is_up(&w.addr, w.epoch)
            {
                return;
            }
            let Some((index, rect)) = lock(&phase.board).take() else {
                return;
            };
            let req = v1::TileRequest {
                job_id: phase.job_id.clone(),
                x0: rect.x0,
                y0: rect.y0,
                width: rect.width,
                height: rect.height,
            };
            let mut client = w.client.clone();
            let reply = tokio::time::timeout(self.cfg.tile_timeout, client.render_tile(req)).await;
            let tile = match reply {
                Ok(Ok(r)) => {
                    let r = r.into_inner();
                    convert::tile_from_wire(rect, &r)
                        .map(|t| (t, r))
                        .map_err(|e| (e.to_string(), false))
                }
                Ok(Err(e)) => Err((e.message().to_string(), is_lost(Some(&e)))),
                Err(_) => Err((
                    format!("no answer within {:?}", self.cfg.tile_timeout),
                    is_lost(None),
                )),
            };
            match tile {
                Ok((t, reply)) => {
                    phase
                        .busy_micros
                        .fetch_add((t.stats.seconds * 1e6) as u64, Ordering::Relaxed);
                    let (done, fresh, total) = {
                        let mut b = lock(&phase.board);
                        let fresh = !b.done.contains_key(&index);
                        if fresh {
                            self.previews
                                .tile(phase.id, phase.iteration, b.extent(), &t);
                        }
                        b.complete(index, t, &w.addr);
                        (b.done.len(), fresh, b.tile_count())
                    };
                    if fresh && phase.store_tiles {
                        tally::log_tiles(phase.id, done, total);
                    }
                    self.registry.tile_done(&w.addr);
                    self.count_tile(&w.addr, fresh);
                    if let Some(store) = lock(&phase.store).as_ref() {
                        if fresh && phase.store_tiles {
                            let bytes = prost::Message::encode_to_vec(&reply);
                            let _ = store.send(StoreWrite::Tile(index as u32, bytes));
                        }
                        let _ = store.send(StoreWrite::Progress(done as u32));
                    }
                }
                Err((e, lost)) => {
                    let n = w.failures.fetch_add(1, Ordering::Relaxed) + 1;
                    phase.failures.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!(job = phase.id, worker = %w.addr, failures = n, "tile {rect:?} failed: {e}");
                    self.registry.tile_failed(&w.addr, lost, &e);
                    self.metrics
                        .worker_failures
                        .get_or_create(&crate::metrics::WorkerLabel {
                            worker: w.addr.clone(),
                        })
                        .inc();
                    lock(&phase.board).fail(index);
                    if lost {
                        return;
                    }
                }
            }
        }
    }
}
