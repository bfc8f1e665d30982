//! The runner: takes one job at a time, prepares it once, ships the prepared data to every
//! worker, hands out tiles on request lanes (retries, straggler duplication), assembles the
//! film in tile order and writes the image.

use crate::board::TileBoard;
use crate::*;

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
        IntegratorSettings::Ppm(p) => {
            if p.photons as u64 > l.max_photons {
                return Err(format!(
                    "{} photons per iteration exceed the limit of {}",
                    p.photons, l.max_photons
                ));
            }
        }
        IntegratorSettings::Pt(_)
        | IntegratorSettings::Lt(_)
        | IntegratorSettings::Bpt(_)
        | IntegratorSettings::Bpm(_)
        | IntegratorSettings::Vcm(_) => {}
    }
    if r.iterations > 1 {
        return Err(format!(
            "render.iterations {}: progressive jobs do not run on the farm yet; render them with `photonfarm render` (one machine)",
            r.iterations
        ));
    }
    if r.tile_size > 256 {
        return Err(format!(
            "render.tile_size {} exceeds 256 (tile replies must stay below the message limit)",
            r.tile_size
        ));
    }
    Ok(())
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
        let (blob, raw_bytes, effects, prepared) = tokio::task::spawn_blocking(move || {
            let (prepared, report) = prepare(&s2, &settings, 0);
            let (blob, raw) = convert::encode_prepared(&prepared);
            (blob, raw, report.effects, prepared)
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
        let (pixels, rejected, by_worker) = {
            let b = lock(&board);
            let mut film = Film::from_tiles(
                scene.camera.width,
                scene.camera.height,
                b.done.iter().map(|(&i, t)| ((0, i), t)),
            );
            // Light tracing's splats, from the light pass that ran here.
            prepared.add_light_image(&mut film);
            let rejected: u64 = b.done.values().map(|t| t.stats.rejected_samples).sum();
            (film.pixels(), rejected, b.by_worker.clone())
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
            "tiles_by_worker": by_worker,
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
                        b.complete(index, t, &w.addr);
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
