//! A time budget for `pm`: a short pilot measures what a camera sample costs and how noisy it
//! is at two gather-ray counts, and the plan spends the rest of the budget on the most
//! efficient count.
//!
//! Model, per pixel and camera sample: variance V(g) = A + B/g (A: what gathering does not
//! average — direct light, caustics, the choice of camera ray; B: the gather rays' own
//! spread) and cost c(g) = c₀ + c₁ g. At a fixed time the error of a pixel is V(g) c(g) / T,
//! minimised at g* = √(B c₀ / (A c₁)) (the classic splitting rule). Variance is of pixel
//! values clamped to [0, 1], the error the equal-time comparisons rank by (RMSE[0,1]), so
//! that a light's edge does not decide for the whole image. Measured from two independent
//! 1-spp renders of a subset of tiles per gather count: Var = mean (a − b)² / 2.
//!
//! k is not chosen here: it trades noise for blur, and blur (bias) is not visible in a pilot
//! without a reference; `photonfarm sweep` measures it against one.
//!
//! The plan is settings only: rendering with them is the ordinary pipeline, deterministic
//! given (spp, gather rays), so a re-run or a farm render with the recorded settings repeats
//! the image exactly.

use super::{render_tile, Prepared, PreparedData};
use crate::film::tiles;
use crate::scene::Scene;
use rayon::prelude::*;
use std::time::Instant;

/// The measured model and the choice made from it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Plan {
    pub spp: u32,
    pub gather_rays: u32,
    /// Per pixel-sample variance model V(g) = a + b / g (clamped pixel values).
    pub variance_a: f64,
    pub variance_b: f64,
    /// Wall seconds per pixel-sample on this pool: c0 + c1 g.
    pub cost_c0: f64,
    pub cost_c1: f64,
    pub pilot_seconds: f64,
    /// Wall seconds the planned render is predicted to take.
    pub predicted_seconds: f64,
    /// One line on why.
    pub reason: String,
}

/// Gather-ray counts the pilot measures; the plan interpolates and extrapolates between them.
const PILOT_GATHER: [u32; 2] = [1, 4];
/// Largest gather-ray count a plan picks.
const MAX_GATHER: u32 = 64;
/// Pilot tiles: every `PILOT_STRIDE`-th tile of the image (at least one).
const PILOT_STRIDE: usize = 8;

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
    let gathers = match &prepared.data {
        PreparedData::Pm(d) => d.maps.as_ref().is_some_and(|m| !m.global.is_empty()),
    };
    let rects = tiles(
        scene.camera.width,
        scene.camera.height,
        prepared.settings.tile_size,
    );
    let pilot: Vec<_> = rects.iter().copied().step_by(PILOT_STRIDE).collect();
    let pixels: u64 = pilot.iter().map(|r| r.pixel_count() as u64).sum();
    let counts: Vec<u32> = match (gathers, fixed_gather) {
        (false, _) => vec![0],
        (true, Some(g)) => vec![g],
        (true, None) => PILOT_GATHER.to_vec(),
    };
    // (gather rays, variance per pixel-sample, seconds per pixel-sample)
    let measured: Vec<(u32, f64, f64)> = counts
        .iter()
        .map(|&g| {
            prepared.set_sampling(1, g);
            let t = Instant::now();
            let runs: Vec<Vec<[f32; 3]>> = (0..2u64)
                .map(|k| {
                    // Pilot streams: seeds no final render uses with this scene's seed.
                    prepared.settings.seed =
                        seed0 ^ 0x9e37_79b9_7f4a_7c15u64.rotate_left(k as u32 + 1);
                    let p = &*prepared;
                    pilot
                        .par_iter()
                        .with_max_len(1)
                        .flat_map_iter(|&r| {
                            let tile = render_tile(scene, p, r);
                            tile.sums
                                .into_iter()
                                .zip(tile.weights)
                                .map(|(s, w)| {
                                    s.map(|c| {
                                        if w > 0.0 {
                                            (c / w).clamp(0.0, 1.0)
                                        } else {
                                            0.0
                                        }
                                    })
                                })
                                .collect::<Vec<_>>()
                        })
                        .collect()
                })
                .collect();
            let secs = t.elapsed().as_secs_f64() / (2 * pixels.max(1)) as f64;
            let var = runs[0]
                .iter()
                .zip(&runs[1])
                .map(|(a, b)| (0..3).map(|c| ((a[c] - b[c]) as f64).powi(2)).sum::<f64>() / 3.0)
                .sum::<f64>()
                / (2 * pixels.max(1)) as f64;
            (g, var, secs)
        })
        .collect();
    prepared.set_sampling(spp0, gather0);
    prepared.settings.seed = seed0;
    let pilot_seconds = t0.elapsed().as_secs_f64();
    let left = (seconds - pilot_seconds).max(0.0);
    let n_px = scene.camera.width as f64 * scene.camera.height as f64;
    let (gather_rays, a, b, c0, c1, reason) = if measured.len() == 2 {
        let ((g1, v1, t1), (g4, v4, t4)) = (measured[0], measured[1]);
        let (g1, g4) = (g1 as f64, g4 as f64);
        // V = a + b/g and c = c0 + c1 g through the two points.
        let b = ((v1 - v4) / (1.0 / g1 - 1.0 / g4)).max(0.0);
        let a = (v1 - b / g1).max(1e-12);
        let c1 = ((t4 - t1) / (g4 - g1)).max(1e-12);
        let c0 = (t1 - c1 * g1).max(1e-12);
        let g_star = (b * c0 / (a * c1)).sqrt();
        let efficiency = |g: u32| (a + b / g as f64) * (c0 + c1 * g as f64);
        let lo = (g_star.floor() as u32).clamp(1, MAX_GATHER);
        let hi = (g_star.ceil() as u32).clamp(1, MAX_GATHER);
        let g = if efficiency(lo) <= efficiency(hi) {
            lo
        } else {
            hi
        };
        let reason = format!(
            "gather noise b = {b:.2e} against the rest a = {a:.2e}, a gather ray costs {:.2}× the rest of a sample: √(b c0 / (a c1)) = {g_star:.2}",
            c1 / c0
        );
        (g, a, b, c0, c1, reason)
    } else {
        let (g, v, t) = measured[0];
        let why = if gathers {
            format!("gather rays fixed at {g}")
        } else {
            "no final gathering in this render".to_string()
        };
        (g, v, 0.0, t, 0.0, why)
    };
    let per_spp = n_px * (c0 + c1 * gather_rays as f64);
    let spp = ((left / per_spp).floor() as u32).max(1);
    Plan {
        spp,
        gather_rays,
        variance_a: a,
        variance_b: b,
        cost_c0: c0,
        cost_c1: c1,
        pilot_seconds,
        predicted_seconds: spp as f64 * per_spp,
        reason,
    }
}
