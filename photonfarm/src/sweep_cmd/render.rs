//! One configuration rendered from scratch, locally or on a loopback farm, with its phase times.

use super::*;

/// One configuration rendered from scratch, with its phase times.
pub(super) struct Timed {
    pub(super) px: Vec<Rgb>,
    /// The photon pass: locally the shooting alone; on the farm the coordinator's whole
    /// light pass (shooting and precomputed irradiance).
    pub(super) shoot: f64,
    /// kD-trees and precomputed irradiance (local only; on the farm workers build while
    /// the maps ship).
    pub(super) build: f64,
    /// Shipping the maps to the workers, their kD-trees included (farm only).
    pub(super) ship: f64,
    /// Thread-seconds of final gathering (local only; 0 on the farm).
    pub(super) gather: f64,
    pub(super) render: f64,
    pub(super) total: f64,
    /// What a local render keeps, to render terms alone with the same maps.
    pub(super) local: Option<Local>,
    /// Irradiance-cache records (local only).
    pub(super) ic_records: u64,
    /// `auto`'s pilot (on the farm as the coordinator's plan records it; 0 for the others).
    pub(super) pilot: f64,
    /// What a row with a time budget ran (for auto: what it chose).
    pub(super) ran: Option<Ran>,
}

/// The integrator a row with a time budget ran (auto's choice), and its iterations and spp.
#[derive(Clone, Debug)]
pub(super) struct Ran {
    pub(super) integrator: String,
    pub(super) iterations: u32,
    pub(super) spp: u32,
}

pub(super) struct Local {
    pub(super) scene: photonfarm_core::scene::Scene,
    pub(super) prepared: Prepared,
}

/// Keeps iteration 0's prepared data, to render terms alone with the same maps.
struct KeepFirst(Option<Prepared>, u32);

impl photonfarm_core::integrators::Progress for KeepFirst {
    fn rendered(&mut self, prepared: Prepared) {
        self.0.get_or_insert(prepared);
    }

    fn stop(&mut self, done: u32, _seconds: f64) -> bool {
        done >= self.1
    }
}

pub(super) fn render_config(
    d: &photonfarm_core::scene::format::SceneDesc,
    name: &str,
    dir: &Path,
) -> Result<Timed> {
    let t0 = Instant::now();
    let (scene, settings) =
        photonfarm_core::integrators::job(d, name, &DirAssets(dir.to_path_buf()))?;
    let mut keep = KeepFirst(None, settings.iterations);
    let p = photonfarm_core::integrators::render_progressive_with(&scene, &settings, &mut keep);
    let report = &p.reports[0];
    let pm_report = report.get::<photonfarm_core::integrators::pm::PmReport>();
    let ic_records = pm_report
        .and_then(|p| p.irradiance_cache.as_ref())
        .map_or(0, |c| c.records);
    let (first_shoot, build) = pm_report.map_or((report.seconds, 0.0), |p| {
        (
            p.shoot_seconds,
            p.kdtree_build_seconds + p.precompute_seconds,
        )
    });
    // Further iterations: each a fresh light pass (its time counted as shooting).
    let shoot = first_shoot + p.reports[1..].iter().map(|r| r.seconds).sum::<f64>();
    let out = p.output;
    let prepared = keep.0.expect("iteration 0 was rendered");
    Ok(Timed {
        px: out.film.pixels(),
        shoot,
        build,
        ship: 0.0,
        gather: out.stats.gather_seconds,
        render: out.seconds,
        total: t0.elapsed().as_secs_f64(),
        local: Some(Local { scene, prepared }),
        ic_records,
        pilot: 0.0,
        ran: None,
    })
}

/// A time budget's row, as `render --time S` renders locally; for auto the pilot, the
/// choice, then the winner's own `--time` pipeline for what is left.
pub(super) fn render_timed(
    d: &photonfarm_core::scene::format::SceneDesc,
    scene: &Path,
    seconds: f64,
    pool: &rayon::ThreadPool,
) -> Result<Timed> {
    let args = crate::render_cmd::RenderArgs {
        scene: scene.to_path_buf(),
        // Not written: the sweep writes its runs' images itself.
        output: PathBuf::from("auto.exr"),
        define: Vec::new(),
        png: None,
        exposure: 0.0,
        iterations: None,
        time: Some(seconds),
        threads: None,
        term: None,
        edits: Default::default(),
        workers: None,
        stats_json: None,
        quiet: true,
    };
    let t0 = Instant::now();
    let (px, stats) = crate::render_cmd::render_local(&args, d.clone(), pool, t0)?;
    Ok(Timed {
        px,
        shoot: 0.0,
        build: 0.0,
        ship: 0.0,
        gather: 0.0,
        render: stats.render_seconds,
        total: t0.elapsed().as_secs_f64(),
        local: None,
        ic_records: 0,
        pilot: stats.auto.as_ref().map_or(0.0, |a| a.pilot_seconds),
        ran: Some(Ran {
            integrator: stats.integrator.to_string(),
            iterations: stats.iterations,
            spp: stats.spp,
        }),
    })
}

/// `--workers N`: a loopback farm started once for the whole sweep.
pub(super) struct Farm {
    pub(super) rt: tokio::runtime::Runtime,
    pub(super) farm: Option<photonfarm_local::LocalFarm>,
    pub(super) client: photonfarm_coordinator::client::Client,
    pub(super) dir: PathBuf,
}

impl Farm {
    pub(super) fn start(workers: usize, threads: usize) -> Result<Farm> {
        if workers == 0 {
            bail!("--workers must be at least 1");
        }
        let rt = crate::farm_cmd::runtime()?;
        let dir = std::env::temp_dir().join(format!("photonfarm-sweep-{}", std::process::id()));
        let threads_each = crate::farm_cmd::threads_per_worker(threads, workers);
        let (farm, client) = rt.block_on(async {
            let farm = photonfarm_local::LocalFarm::start(workers, threads_each, None, &dir)
                .await
                .map_err(|e| anyhow::anyhow!(e))?;
            let client =
                photonfarm_coordinator::client::connect(&farm.coordinator.addr.to_string(), None)
                    .await
                    .map_err(|e| anyhow::anyhow!(e))?;
            anyhow::Ok((farm, client))
        })?;
        eprintln!("sweep: on a loopback farm of {workers} workers × {threads_each} threads");
        Ok(Farm {
            rt,
            farm: Some(farm),
            client,
            dir,
        })
    }

    pub(super) fn render(
        &mut self,
        scene: &Path,
        d: &photonfarm_core::scene::format::SceneDesc,
        out_dir: &Path,
        time_budget: f64,
    ) -> Result<Timed> {
        use photonfarm_coordinator::client;
        let dir = scene.parent().map(Path::to_path_buf).unwrap_or_default();
        let bundle = client::bundle(d, &scene.display().to_string(), &dir)
            .map_err(|e| anyhow::anyhow!(e))?;
        let c = &mut self.client;
        let (job, bytes) = self.rt.block_on(async {
            let budget = client::Budget {
                time_seconds: time_budget,
                ..Default::default()
            };
            let job = client::submit_with(c, &bundle, 0, budget)
                .await
                .map_err(|e| anyhow::anyhow!(e))?;
            let end = client::wait(c, &job.id, |_| {})
                .await
                .map_err(|e| anyhow::anyhow!(e))?;
            if end.state != "done" {
                bail!("job {} ended {}: {}", end.id, end.state, end.error);
            }
            let bytes = client::fetch(c, &job.id, "exr")
                .await
                .map_err(|e| anyhow::anyhow!(e))?;
            anyhow::Ok((end, bytes))
        })?;
        let tmp = out_dir.join(".farm-image.exr");
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        let (_, _, px) = image_io::read_exr(&tmp)?;
        let _ = std::fs::remove_file(&tmp);
        let phases: serde_json::Value = serde_json::from_str(&job.phase_seconds_json)
            .with_context(|| format!("job {} has no phase times", job.id))?;
        let phase = |k: &str| phases[k].as_f64().unwrap_or(0.0);
        let ran = (time_budget > 0.0).then(|| Ran {
            integrator: job.integrator.clone(),
            iterations: job.iterations_done,
            spp: phases["budget"]["spp"]
                .as_u64()
                .map_or(d.render.spp, |s| s as u32),
        });
        Ok(Timed {
            px,
            shoot: phase("prepare"),
            build: 0.0,
            ship: phase("ship"),
            gather: 0.0,
            render: phase("render"),
            total: phase("total"),
            local: None,
            ic_records: 0,
            pilot: phases["budget"]["auto"]["pilot_seconds"]
                .as_f64()
                .unwrap_or(0.0),
            ran,
        })
    }
}

impl Drop for Farm {
    fn drop(&mut self) {
        if let Some(f) = self.farm.take() {
            self.rt.block_on(f.stop());
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}
