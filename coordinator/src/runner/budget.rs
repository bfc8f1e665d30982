//! A time budget for an integrator that does not iterate (pm, pt), planned as `render --time`
//! plans it, into a one-iteration job.

use super::*;

/// A light pass already run (a time budget's plan ran iteration 0's): the data, its report
/// and its seconds.
pub(super) type ReadyPass = (Prepared, photonfarm_core::integrators::PrepareReport, f64);

/// What a time budget was planned into: the rewritten bundle, the plan's figures, and, for
/// pm/pt, iteration 0's light pass, which the plan ran (the job then has one iteration);
/// without it the job (`auto`'s winner iterates) keeps spending its budget on iterations.
pub(super) struct Planned {
    pub(super) bundle: Vec<u8>,
    pub(super) figures: serde_json::Value,
    pub(super) first: Option<ReadyPass>,
}

impl Inner {
    /// A time budget for an integrator that does not iterate (pm, pt) is spent as `render
    /// --time` spends it: pm's map and irradiance rays grow with the budget, a pilot of the
    /// first light pass picks spp and gather rays for what is left — scaled by the workers'
    /// cores over this machine's threads, where the pilot runs —, and the job becomes a
    /// one-iteration job whose stored scene holds those settings (so a resumed job renders
    /// the same plan). None for the progressive integrators, which spend it on iterations.
    pub(super) async fn plan_time_budget(
        &self,
        bundle: Vec<u8>,
        seconds: f64,
    ) -> Result<Option<Planned>, JobError> {
        let limits = self.cfg.limits;
        let farm_cores: u32 = self.registry.up_workers().iter().map(|w| w.2).sum();
        let t0 = Instant::now();
        let planned = tokio::task::spawn_blocking(move || -> Result<Option<Planned>, String> {
            use photonfarm_core::integrators::{auto, budget, job};
            use photonfarm_core::scene::format::PmDesc;
            let b =
                convert::SceneBundle::decode(&bundle, &limits.bundle).map_err(|e| e.to_string())?;
            let mut desc = photonfarm_core::scene::parse(&b.scene_json, &b.scene_name)
                .map_err(|e| e.to_string())?;
            let speedup = farm_cores.max(1) as f64 / rayon::current_num_threads() as f64;
            let mut auto_figures = None;
            if auto::is_auto(&desc) {
                let (winner, report) = choose_auto(&desc, &b, seconds, t0, speedup)?;
                desc = winner;
                if desc.render.integrator.iterates() {
                    let scene_json = serde_json::to_string(&desc).map_err(|e| e.to_string())?;
                    return Ok(Some(Planned {
                        bundle: convert::SceneBundle { scene_json, ..b }.encode(),
                        figures: serde_json::json!({ "auto": report }),
                        first: None,
                    }));
                }
                auto_figures = Some(report);
            }
            if desc.render.integrator.iterates() {
                return Ok(None);
            }
            // The maps are sized to what auto's pilot left.
            let remaining = (seconds - t0.elapsed().as_secs_f64()).max(0.05 * seconds);
            desc.render.integrator.update::<PmDesc>(|pm| {
                let max = limits.max_photons.min(u32::MAX as u64) as u32;
                pm.photons = budget::photons_for(remaining, pm.photons).min(max.max(pm.photons));
                pm.ic_rays = budget::ic_rays_for(remaining, pm.ic_rays);
            });
            let (scene, mut settings) = job(&desc, &b.scene_name, &b).map_err(|e| e.to_string())?;
            settings.update_integrator::<photonfarm_core::integrators::pm::PmSettings>(|pm| {
                pm.photons.ic_budget_seconds = budget::ic_seconds_for(remaining);
                pm.photons.light_budget_seconds = budget::light_seconds_for(remaining);
            });
            let (mut prepared, report) = prepare(&scene, &settings, 0);
            // The rays the pre-pass's budget gave the records and the photons the light pass's gave
            // the global map, so that a re-run repeats them.
            if let Some(pm) = prepared
                .settings
                .integrator_as::<photonfarm_core::integrators::pm::PmSettings>()
            {
                let (rays, photons) = (pm.photons.ic.rays, pm.photons.global_photons as u32);
                desc.render.integrator.update::<PmDesc>(|d| {
                    d.ic_rays = rays;
                    d.photons = photons;
                });
            }
            // This light pass is the job's first iteration's (the plan changes only sampling),
            // so what is left is the tiles' time; 5% stays for shipping.
            let left = (0.95 * (seconds - t0.elapsed().as_secs_f64())).max(0.05 * seconds);
            let plan = budget::plan(&scene, &mut prepared, left * speedup, None);
            tracing::info!(
                "time budget {seconds:.1} s: {} spp, {} gather rays ({})",
                plan.spp,
                plan.gather_rays,
                plan.reason
            );
            // Within this coordinator's limits (a budget larger than they allow is spent short).
            desc.render.spp = plan.spp.clamp(1, limits.max_spp);
            desc.render.iterations = 1;
            let gather_rays = plan.gather_rays.min(limits.max_gather_rays);
            desc.render
                .integrator
                .update::<PmDesc>(|pm| pm.gather_rays = gather_rays);
            prepared.set_sampling(desc.render.spp, gather_rays);
            let mut figures = serde_json::json!({
                "seconds": seconds,
                "spp": desc.render.spp,
                "gather_rays": gather_rays,
                "photons": desc.render.integrator.pm().map(|pm| pm.photons),
                "pilot_seconds": plan.pilot_seconds,
                "predicted_seconds": plan.predicted_seconds,
                "reason": plan.reason,
            });
            if let Some(a) = auto_figures {
                figures["auto"] = a;
            }
            let scene_json = serde_json::to_string(&desc).map_err(|e| e.to_string())?;
            Ok(Some(Planned {
                bundle: convert::SceneBundle { scene_json, ..b }.encode(),
                figures,
                first: Some((prepared, report, t0.elapsed().as_secs_f64())),
            }))
        })
        .await?
        .map_err(JobError::Failed)?;
        Ok(planned)
    }
}

/// `auto`'s pilot on this machine, predicting for the farm (`speedup`): the winner's scene
/// and the report.
fn choose_auto(
    desc: &photonfarm_core::scene::format::SceneDesc,
    b: &convert::SceneBundle,
    seconds: f64,
    t0: Instant,
    speedup: f64,
) -> Result<(photonfarm_core::scene::format::SceneDesc, serde_json::Value), String> {
    use photonfarm_core::integrators::auto;
    let scene = photonfarm_core::scene::build(desc, &b.scene_name, b).map_err(|e| e.to_string())?;
    let (report, winner) = auto::choose(&scene, desc, &b.scene_name, seconds, t0, speedup)
        .map_err(|e| e.to_string())?;
    tracing::info!(
        "auto chose {} in a {:.2} s pilot: {}",
        report.winner,
        report.pilot_seconds,
        report.reason
    );
    Ok((
        winner,
        serde_json::to_value(&report).map_err(|e| e.to_string())?,
    ))
}
