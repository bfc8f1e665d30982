//! `pm`'s light pass: the scene analysis, shooting the maps, the precomputed irradiance,
//! the irradiance cache's records and the subsurface clouds.

use super::{KChoiceReport, LightBudgetReport, PmData, PmReport, PmSettings};
use crate::effects::{self, Decision};
use crate::photon::bandwidth;
use crate::photon::irradiance_cache::{IcBudgetReport, IcReport, IcSettings, IrradianceCache};
use crate::photon::record::Photon;
use crate::photon::subsurface::{self, Cloud, CloudArray};
use crate::photon::{
    shoot_caustic, shoot_global, shoot_maps_iteration, PhotonMaps, PhotonPass, PhotonSettings,
};
use crate::scene::format::EffectOverrides;
use crate::scene::Scene;
use std::time::Instant;

/// The light pass of iteration `iteration`: analysis, shooting (paths keyed by the iteration), maps.
pub fn prepare(
    scene: &Scene,
    settings: &PmSettings,
    overrides: EffectOverrides,
    max_depth: u32,
    seed: u64,
    iteration: u32,
) -> (PmData, Vec<Decision>, Option<PmReport>) {
    let mut settings = *settings;
    let ps = &mut settings.photons;
    let mut decisions = effects::analyze(scene, ps, max_depth, overrides);
    let mut ps = *ps;
    if ps.global_photons + ps.caustic_photons == 0 {
        let data = PmData {
            settings,
            max_depth,
            maps: None,
            global: Vec::new(),
            caustic: Vec::new(),
            precomputed: Vec::new(),
            records: Vec::new(),
            subsurface: Vec::new(),
        };
        return (data, decisions, None);
    }
    let t = Instant::now();
    let (pass, light_budget) = shoot_pass(scene, &mut ps, seed, iteration, max_depth);
    effects::note_caustic_yield(&mut decisions, &pass.caustic_stats);
    let mut report = pass_report(&pass, &ps, t.elapsed().as_secs_f64());
    report.light_budget = light_budget;
    let mut maps = PhotonMaps::from_parts(
        pass.global.clone(),
        pass.caustic.clone(),
        Some(Vec::new()),
        ps,
        max_depth,
    );
    if ps.choose_caustic_k {
        let t = Instant::now();
        let choice = bandwidth::choose(&maps.caustic, ps.caustic_radius);
        ps.caustic_k = choice.as_ref().map_or(ps.caustic_k, |c| c.k);
        ps.choose_caustic_k = false;
        maps.settings = ps;
        settings.photons = ps;
        report.caustic_k = ps.caustic_k as u32;
        report.k_choice = choice.map(|choice| KChoiceReport {
            choice,
            seconds: t.elapsed().as_secs_f64(),
        });
    }
    let precomputed = maps.precompute();
    report.kdtree_build_seconds = maps.build_seconds;
    report.precompute_seconds = maps.precompute_seconds;
    report.precomputed_photons = precomputed.len() as u64;
    let mut records = Vec::new();
    // Spent here whether or not the cache runs, so recorded settings never carry it.
    let ic_budget = ps.ic_budget_seconds.take();
    settings.photons = ps;
    maps.settings = ps;
    if ps.ic.enabled && !maps.global.is_empty() {
        let build = |ic: IcSettings| {
            super::gather::build_irradiance_cache(
                scene,
                &maps,
                ic,
                seed,
                iteration,
                max_depth.saturating_sub(1),
            )
        };
        let (cache, ic) = match ic_budget {
            Some(seconds) => budgeted_cache(&mut ps, seconds as f64, build),
            None => build(ps.ic),
        };
        settings.photons = ps;
        maps.settings = ps;
        records = cache.records.clone();
        maps.cache = Some(cache);
        report.irradiance_cache = Some(ic);
    }
    let mut clouds = Vec::new();
    if ps.subsurface_points > 0 && !maps.global.is_empty() {
        let t = Instant::now();
        clouds = subsurface::compute(scene, &maps, ps.subsurface_points, seed, iteration);
        maps.subsurface = built_clouds(&clouds);
        report.subsurface_points = clouds.iter().map(|c| c.points.len() as u64).sum();
        report.subsurface_seconds = t.elapsed().as_secs_f64();
    }
    let data = PmData {
        settings,
        max_depth,
        maps: Some(maps),
        global: pass.global,
        caustic: pass.caustic,
        precomputed,
        records,
        subsurface: clouds,
    };
    (data, decisions, Some(report))
}

/// Both maps, within the light pass's budget when it has one.
fn shoot_pass(
    scene: &Scene,
    ps: &mut PhotonSettings,
    seed: u64,
    iteration: u32,
    max_depth: u32,
) -> (PhotonPass, Option<LightBudgetReport>) {
    match ps.light_budget_seconds.take() {
        Some(seconds) => {
            let (pass, b) = budgeted_pass(scene, ps, seconds as f64, seed, iteration, max_depth);
            (pass, Some(b))
        }
        None => (
            shoot_maps_iteration(scene, ps, seed, iteration, max_depth),
            None,
        ),
    }
}

/// A budgeted light pass's probe map holds this share of the global photons asked for…
const LIGHT_PROBE_SHARE: usize = 16;
/// …and at least this many (fewer time too coarsely), but never more than asked.
const LIGHT_PROBE_MIN: usize = 20_000;

/// The photon pass within `seconds`: the caustic map is shot in full (the scene sets its
/// count), then a probe global map of a sixteenth of `ps.global_photons` is shot, its trees
/// built and its irradiance precomputed, and the global map gets the photons whose shooting,
/// trees and precomputed irradiance fit what is left, at most `ps.global_photons` (recorded
/// there). Shooting is linear in the photons; a tree's build and its k-nearest queries add a
/// log factor, so that part scales by (n ln n) / (n₀ ln n₀). The probe's photons are the start
/// of the global map (paths are keyed by index): when no more than 10% above them fit (or
/// fewer: the probe is the floor), the probe is the map. Deterministic given the recorded count.
fn budgeted_pass(
    scene: &Scene,
    ps: &mut PhotonSettings,
    seconds: f64,
    seed: u64,
    iteration: u32,
    max_depth: u32,
) -> (PhotonPass, LightBudgetReport) {
    let t0 = Instant::now();
    let (caustic, caustic_stats) = shoot_caustic(scene, ps, seed, iteration, max_depth);
    let caustic_seconds = t0.elapsed().as_secs_f64();
    let most = ps.global_photons;
    let n0 = (most / LIGHT_PROBE_SHARE).max(LIGHT_PROBE_MIN).min(most);
    let t1 = Instant::now();
    let (probe, probe_stats) = shoot_global(scene, n0, seed, iteration, max_depth);
    let shoot0 = t1.elapsed().as_secs_f64();
    let mut maps =
        PhotonMaps::from_parts(probe.clone(), Vec::new(), Some(Vec::new()), *ps, max_depth);
    maps.precompute();
    let built0 = maps.build_seconds + maps.precompute_seconds;
    let probe_seconds = t1.elapsed().as_secs_f64();
    let stored0 = probe.len().max(1) as f64;
    let cost = |n: f64| {
        let r = n / stored0;
        shoot0 * r + built0 * r * n.max(2.0).ln() / stored0.max(2.0).ln()
    };
    let left = seconds - t0.elapsed().as_secs_f64();
    let fits = if cost(most as f64) <= left {
        most
    } else {
        // cost grows with n: bisect for the most photons that fit.
        let (mut lo, mut hi) = (0usize, most);
        while hi - lo > most / 1000 + 1 {
            let mid = lo + (hi - lo) / 2;
            if cost(mid as f64) <= left {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    let (global, global_stats, photons, predicted_seconds) = if fits as f64 <= n0 as f64 * 1.1 {
        (probe, probe_stats, n0, 0.0)
    } else {
        let (g, s) = shoot_global(scene, fits, seed, iteration, max_depth);
        (g, s, fits, cost(fits as f64))
    };
    ps.global_photons = photons;
    let report = LightBudgetReport {
        seconds,
        probe_photons: n0 as u64,
        probe_seconds,
        caustic_seconds,
        most_photons: most as u64,
        photons: photons as u64,
        predicted_seconds,
    };
    let pass = PhotonPass {
        global,
        caustic,
        global_stats,
        caustic_stats,
    };
    (pass, report)
}

/// Gather rays of the probe pre-pass that sizes a budgeted cache.
const IC_PROBE_RAYS: u32 = 32;

/// The irradiance cache within `seconds`: a probe pre-pass at [`IC_PROBE_RAYS`] rays per
/// record measures what a ray costs here (the records' gathers are nearly all of the
/// pre-pass, and their count hardly depends on the rays), and the records get the rays that
/// fit, at most the `ps.ic.rays` asked for (recorded in `ps.ic.rays`). When no more than the
/// probe's rays fit, the probe is the cache. Deterministic given the recorded count.
fn budgeted_cache(
    ps: &mut PhotonSettings,
    seconds: f64,
    build: impl Fn(IcSettings) -> (IrradianceCache, IcReport),
) -> (IrradianceCache, IcReport) {
    let most = ps.ic.rays;
    let probe_rays = IC_PROBE_RAYS.min(most);
    let probe = build(IcSettings {
        rays: probe_rays,
        ..ps.ic
    });
    let probe_seconds = probe.1.seconds;
    let per_ray = probe_seconds / probe_rays as f64;
    let left = seconds - probe_seconds;
    let rays = ((left / per_ray.max(1e-12)).floor().min(most as f64) as u32).max(probe_rays);
    // Within 10% of the probe's rays the probe serves.
    let (cache, mut report, predicted_seconds) = if rays as f64 <= probe_rays as f64 * 1.1 {
        ps.ic.rays = probe_rays;
        (probe.0, probe.1, 0.0)
    } else {
        ps.ic.rays = rays;
        let (cache, report) = build(ps.ic);
        (cache, report, per_ray * rays as f64)
    };
    report.budget = Some(IcBudgetReport {
        seconds,
        probe_rays,
        probe_seconds,
        rays: ps.ic.rays,
        predicted_seconds,
    });
    (cache, report)
}

/// The hierarchies over shipped clouds: built from the arrays as shipped, here and on every
/// worker alike.
pub(super) fn built_clouds(arrays: &[CloudArray]) -> Vec<Cloud> {
    arrays
        .iter()
        .map(|c| Cloud::build(c.object, c.points.clone(), c.point_area))
        .collect()
}

impl PhotonSettings {
    /// From the scene's `pm` section; radii default to fractions of the scene's size.
    pub fn from_desc(r: &super::PmDesc, scene: &Scene) -> Self {
        let (_, radius) = scene.bounding_sphere();
        PhotonSettings {
            global_photons: r.photons as usize,
            caustic_photons: r.caustic_photons as usize,
            global_k: r.global_k as usize,
            caustic_k: r.caustic_k as usize,
            global_radius: r.global_radius.unwrap_or(0.1 * radius),
            caustic_radius: r.caustic_radius.unwrap_or(0.03 * radius),
            gather_rays: r.gather_rays,
            precomputed_radiance: r.precomputed_radiance,
            gather_specular_bounces: 2,
            caustic_projection: r.caustic_projection,
            ic: IcSettings {
                requested: r.irradiance_cache,
                // The scene analysis decides (effects::analyze).
                enabled: false,
                error: r.ic_error,
                min_spacing: r.ic_min_spacing,
                max_spacing: r.ic_max_spacing,
                rays: r.ic_rays,
                ..Default::default()
            },
            choose_caustic_k: false,
            ic_budget_seconds: None,
            light_budget_seconds: None,
            // The scene analysis turns the pass on where a translucent material is seen.
            subsurface_points: r.subsurface_points as usize,
            subsurface_error: r.subsurface_error,
        }
    }
}

/// The report of a shooting pass, before the maps are built.
fn pass_report(pass: &PhotonPass, ps: &PhotonSettings, shoot_seconds: f64) -> PmReport {
    let size = std::mem::size_of::<Photon>() as u64;
    PmReport {
        global_emitted: pass.global_stats.emitted,
        global_stored: pass.global.len() as u64,
        caustic_emitted: pass.caustic_stats.emitted,
        caustic_stored: pass.caustic.len() as u64,
        caustic_yield: pass.caustic_stats.yield_fraction(),
        caustic_projection: pass.caustic_stats.projected,
        global_bytes: pass.global.len() as u64 * size,
        caustic_bytes: pass.caustic.len() as u64 * size,
        shoot_seconds,
        gather_rays: ps.gather_rays,
        global_k: ps.global_k as u32,
        caustic_k: ps.caustic_k as u32,
        precomputed_radiance: ps.precomputed_radiance,
        warnings: [&pass.global_stats.warning, &pass.caustic_stats.warning]
            .into_iter()
            .flatten()
            .cloned()
            .collect(),
        ..Default::default()
    }
}
