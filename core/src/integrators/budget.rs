//! A time budget for `pm`: a short pilot measures, for a few gather-ray counts, what a camera
//! sample costs and how much error a pixel keeps, and the plan spends the rest of the budget
//! on the most efficient count.
//!
//! The error that equal-time comparisons rank by is the RMSE of pixel values clamped to
//! [0, 1] (so that a light's edge does not decide for the whole image). It is not linear in
//! per-sample variance: clamping single samples cuts tails that averaging keeps, and
//! unclamped samples count a light's edge at full radiance. So the pilot measures what the
//! render will be judged by: for each candidate g, two independent renders of the pilot tiles
//! at s₀ and s₁ samples (`PILOT_SPP`), Var = mean (a − b)² / (1/s₀ + 1/s₁) scaled to one
//! sample, counted in full where the pixel's value is below 1 (the final clamp will not act on
//! its mean) and clamped where above, and the wall seconds of a pixel-sample: the slope
//! (t₁ − t₀) / (s₁ − s₀) between the two renders, beside what a pixel costs whatever its spp
//! (t₀ less s₀ samples). At one spp level alone (4 spp) that fixed part was read as sample cost
//! and the render was over-predicted 1.43–1.45× (sds-lamp, cornell-spheres, 256², 15 s).
//! The plan picks the g with the smallest variance × cost per sample (the error at a fixed time
//! is proportional to it) and the spp that fills the budget. The maps' own error is the same for
//! every (spp, g) and the pilot shares them.
//!
//! Fitting V = a + b/g through two 1-spp points instead was wrong by 3–7× on cornell-box, and
//! picking every 8th tile in raster order picked one column of an 8-tile-wide image.
//!
//! k is not chosen here: it trades noise for blur, and blur (bias) is not visible in a pilot
//! that shares one map. The caustic map chooses its own k in the light pass when asked
//! (`PhotonSettings::choose_caustic_k`, `photon::bandwidth`); `photonfarm sweep` measures the
//! global k against a reference.
//!
//! The plan is settings only: rendering with them is the ordinary pipeline, deterministic
//! given (spp, gather rays), so a re-run or a farm render with the recorded settings repeats
//! the image exactly.

use super::{pm::PmData, render_tile, Prepared};
use crate::film::{tiles, TileRect};
use crate::scene::Scene;
use rayon::prelude::*;
use std::time::Instant;

/// One pilot measurement.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Candidate {
    pub gather_rays: u32,
    /// Variance of a clamped pixel mean, scaled to one sample.
    pub variance: f64,
    /// Wall seconds a pixel-sample adds on this pool (the slope between the pilot's two spp).
    pub seconds_per_sample: f64,
    /// Wall seconds per pixel whatever its spp (camera set-up, the tile's buffers).
    pub seconds_per_pixel: f64,
}

/// What the pilot measured and the choice made from it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Plan {
    /// The spp planned (a render in rounds to the deadline ran the sum of `rounds`).
    pub spp: u32,
    /// That render's rounds (`rounds::render_until`); empty if it ran in one pass.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub rounds: Vec<super::rounds::Round>,
    pub gather_rays: u32,
    /// Global photons chosen for the budget (by [`photons_for`]), when the caller let it choose.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photons: Option<u32>,
    /// Gather rays per irradiance record chosen for the budget (by [`ic_rays_for`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ic_rays: Option<u32>,
    pub candidates: Vec<Candidate>,
    pub pilot_seconds: f64,
    /// Wall seconds the planned render is predicted to take.
    pub predicted_seconds: f64,
    /// One line on why.
    pub reason: String,
}

/// Global photons per second of budget; see [`photons_for`].
const PHOTONS_PER_SECOND: f64 = 64_000.0;
const MAX_BUDGET_PHOTONS: f64 = 4_000_000.0;

/// Global photons for a render of `seconds`, at most: with the irradiance cache and Sobol
/// sampling the sampling noise of a long render falls below the map's own error (the
/// map-to-map spread of the image and the density estimates' bias), so the map grows with the
/// budget: 64k photons per second, never below the scene's own count and at most 4M. The light
/// pass then gives the map what fits a tenth of the budget (`light_seconds_for`): on the
/// project's 2-core machine 1M photons shoot and precompute in ≈ 1.4–1.6 s, so 64k a second
/// sits at that edge and the probe decides. A scene with 0 photons (no gathering) keeps 0.
pub fn photons_for(seconds: f64, scene_photons: u32) -> u32 {
    if scene_photons == 0 || !seconds.is_finite() {
        return scene_photons;
    }
    let n = (seconds * PHOTONS_PER_SECOND).min(MAX_BUDGET_PHOTONS) as u32;
    n.max(scene_photons)
}

/// The share of a budget the light pass (shooting, trees, precomputed irradiance) may take.
const LIGHT_SHARE: f64 = 0.1;

/// Wall seconds the light pass may take in a render of `seconds`
/// (`PhotonSettings::light_budget_seconds`): the pass times a probe map and shoots what fits.
pub fn light_seconds_for(seconds: f64) -> Option<f32> {
    seconds
        .is_finite()
        .then_some((LIGHT_SHARE * seconds.max(0.0)) as f32)
}

/// Gather rays per irradiance record for a render of `seconds`: record noise shows as smooth
/// blotches that camera samples do not average away, so records gather more the longer the
/// render: 64 rays per second of budget, never below the scene's count, at most 4096. On the
/// Cornell box at 256² and 15 s, RMSE[0,1] against the reference was 0.00204 with 256 rays,
/// 0.00182 with 512 and 0.00170 with 1024 (the pre-pass then takes ≈ 3 s of the 15).
pub fn ic_rays_for(seconds: f64, scene_rays: u32) -> u32 {
    if !seconds.is_finite() {
        return scene_rays;
    }
    ((seconds * 64.0).min(4096.0) as u32).max(scene_rays)
}

/// The share of a budget the irradiance cache's pre-pass may take. Its rays are sized to fit
/// (`PhotonSettings::ic_budget_seconds`): unbounded, a scene whose gather rays are dear (a
/// large mirror ball under an area light, 0.7 M gather rays/s) spent 11.2 s of a 15 s budget
/// there and left the camera samples 1.7 s.
const IC_SHARE: f64 = 0.2;

/// Wall seconds the irradiance cache's pre-pass may take in a render of `seconds`.
pub fn ic_seconds_for(seconds: f64) -> Option<f32> {
    seconds
        .is_finite()
        .then_some((IC_SHARE * seconds.max(0.0)) as f32)
}

/// Gather-ray counts the pilot measures.
const PILOT_GATHER: [u32; 4] = [1, 2, 4, 8];
/// Samples per pixel of the two pilot renders: enough that clamping acts on means as in the
/// render, and far enough apart that the slope of their times is the cost of a sample.
const PILOT_SPP: [u32; 2] = [4, 16];
/// Pilot patches of PILOT_PATCH² pixels every PILOT_GRID pixels: 1/16 of the image.
const PILOT_PATCH: u32 = 4;
const PILOT_GRID: u32 = 16;

/// The pilot patches: PILOT_PATCH² pixels every PILOT_GRID, on a regular grid over the whole
/// image (a few whole tiles can miss the light: every 8th tile in raster order was one column
/// of an 8-tile-wide image). `auto`'s pilot uses them too.
pub fn pilot_patches(width: u32, height: u32) -> Vec<TileRect> {
    tiles(width, height, PILOT_GRID)
        .into_iter()
        .map(|r| TileRect {
            width: r.width.min(PILOT_PATCH),
            height: r.height.min(PILOT_PATCH),
            ..r
        })
        .collect()
}

/// The mean over pixels and channels of (a − b)², as the final clamp to [0, 1] will see it:
/// where the pixel's value is below 1 the clamp will not act on its mean, so the spread
/// counts in full; where it is above, the clamp removes it.
pub(crate) fn clamped_spread(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let spread = |a: f32, b: f32| {
        if 0.5 * (a + b) < 1.0 {
            ((a - b) as f64).powi(2)
        } else {
            ((a.clamp(0.0, 1.0) - b.clamp(0.0, 1.0)) as f64).powi(2)
        }
    };
    a.iter()
        .zip(b)
        .map(|(a, b)| (0..3).map(|c| spread(a[c], b[c])).sum::<f64>() / 3.0)
        .sum::<f64>()
        / a.len().max(1) as f64
}

/// One gather-ray count's pilot: two renders of the pilot patches with independent seeds
/// give the variance per sample (after the final clamp) and the time per sample.
fn pilot_candidate(
    scene: &Scene,
    prepared: &mut Prepared,
    pilot: &[TileRect],
    pixels: f64,
    g: u32,
    seed0: u64,
) -> Candidate {
    prepared.set_sampling(PILOT_SPP[0], g);
    // Warm-up (thread pool, caches) outside the timing.
    pilot.par_iter().take(2).for_each(|&r| {
        render_tile(scene, prepared, r);
    });
    let mut seconds = [0.0; 2];
    let runs: Vec<Vec<[f32; 3]>> = (0..2usize)
        .map(|k| {
            prepared.set_sampling(PILOT_SPP[k], g);
            // Pilot streams: seeds no final render uses with this scene's seed.
            prepared.settings.seed = seed0 ^ 0x9e37_79b9_7f4a_7c15u64.rotate_left(k as u32 + 1);
            let p = &*prepared;
            let t = Instant::now();
            let run = pilot
                .par_iter()
                .with_max_len(1)
                .flat_map_iter(|&r| {
                    let tile = render_tile(scene, p, r);
                    tile.sums
                        .into_iter()
                        .zip(tile.weights)
                        .map(|(s, w)| s.map(|c| if w > 0.0 { c / w } else { 0.0 }))
                        .collect::<Vec<_>>()
                })
                .collect();
            seconds[k] = t.elapsed().as_secs_f64();
            run
        })
        .collect();
    let [s0, s1] = PILOT_SPP.map(f64::from);
    let variance = clamped_spread(&runs[0], &runs[1]) / (1.0 / s0 + 1.0 / s1);
    let slope = (seconds[1] - seconds[0]) / (pixels * (s1 - s0));
    // Timing noise can undo the slope; the mean cost at s₁ then stands for it.
    let (seconds_per_sample, seconds_per_pixel) = if slope > 0.0 {
        (slope, (seconds[0] / pixels - s0 * slope).max(0.0))
    } else {
        (seconds[1] / (pixels * s1), 0.0)
    };
    Candidate {
        gather_rays: g,
        variance,
        seconds_per_sample,
        seconds_per_pixel,
    }
}

/// Plans a render of `prepared` that takes about `seconds` on the current rayon pool.
/// `fixed_gather`: keep this gather-ray count and choose only spp.
/// The pilot renders with `prepared` itself (its sampling and seed changed, then restored).
pub fn plan(
    scene: &Scene,
    prepared: &mut Prepared,
    seconds: f64,
    fixed_gather: Option<u32>,
) -> Plan {
    let t0 = Instant::now();
    let (spp0, seed0) = (prepared.settings.spp, prepared.settings.seed);
    let gather0 = prepared.gather_rays();
    let gathers = prepared
        .data_as::<PmData>()
        .is_some_and(|d| d.maps.as_ref().is_some_and(|m| !m.global.is_empty()));
    let pilot = pilot_patches(scene.camera.width, scene.camera.height);
    let pixels = pilot
        .iter()
        .map(|r| r.pixel_count() as f64)
        .sum::<f64>()
        .max(1.0);
    let counts: Vec<u32> = match (gathers, fixed_gather) {
        (false, _) => vec![gather0],
        (true, Some(g)) => vec![g],
        (true, None) => PILOT_GATHER.to_vec(),
    };
    let candidates: Vec<Candidate> = counts
        .iter()
        .map(|&g| pilot_candidate(scene, prepared, &pilot, pixels, g, seed0))
        .collect();
    prepared.set_sampling(spp0, gather0);
    prepared.settings.seed = seed0;
    let pilot_seconds = t0.elapsed().as_secs_f64();
    let best = candidates
        .iter()
        .min_by(|a, b| {
            (a.variance * a.seconds_per_sample).total_cmp(&(b.variance * b.seconds_per_sample))
        })
        .expect("at least one candidate")
        .clone();
    let reason = choice_reason(&candidates, &best, gathers);
    let n_px = scene.camera.width as f64 * scene.camera.height as f64;
    let left = (seconds - pilot_seconds).max(0.0);
    let per_spp = n_px * best.seconds_per_sample;
    let fixed = n_px * best.seconds_per_pixel;
    let spp = (((left - fixed) / per_spp).floor() as u32).max(1);
    let reason = if left < fixed + per_spp {
        format!("{reason}; the light pass and pilot left no time for more than 1 spp")
    } else {
        reason
    };
    Plan {
        spp,
        rounds: Vec::new(),
        gather_rays: best.gather_rays,
        photons: None,
        ic_rays: None,
        candidates,
        pilot_seconds,
        predicted_seconds: fixed + spp as f64 * per_spp,
        reason,
    }
}

/// Why the plan chose its gather rays, for the summary.
fn choice_reason(candidates: &[Candidate], best: &Candidate, gathers: bool) -> String {
    if candidates.len() > 1 {
        let list: Vec<String> = candidates
            .iter()
            .map(|c| {
                format!(
                    "{}: {:.2e}",
                    c.gather_rays,
                    c.variance * c.seconds_per_sample * 1e6
                )
            })
            .collect();
        format!(
            "variance × µs per sample by gather rays: {} (smallest wins)",
            list.join(", ")
        )
    } else if gathers {
        format!("gather rays fixed at {}", best.gather_rays)
    } else {
        "no final gathering in this render".to_string()
    }
}
