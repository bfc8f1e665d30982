//! `auto`: the integrator chosen for a time budget by a short pilot.
//!
//! The choice is judged by what equal-time comparisons rank by: the RMSE of pixel values
//! clamped to [0, 1] after the whole budget. For each candidate the pilot renders the same
//! patches as pm's budget pilot (4×4 pixels every 16, 1/16 of the image) in two independent
//! halves A and B (seeds no final render uses), each of n *units* of the candidate's own
//! pipeline: an iteration (a fresh light pass and the patches) for the integrators that
//! iterate, a pass of the scene's spp over one light pass shared by both halves for those
//! that do not (pm, pt). From the halves:
//!
//! - **noise**: Var(A) = E[(A − B)²] / 2 per pixel (clamped as budget.rs clamps: in full
//!   where the pixel's value is below 1), times n: the variance of one unit. After N units
//!   it is Var/N.
//! - **cost**: the wall seconds of one unit over the whole image: the light pass as it ran
//!   plus the patches' time scaled by image pixels over patch pixels.
//! - **bias**, for the integrators that are not unbiased (`Registration::unbiased`): on
//!   coarse blocks (one patch each) the candidate's block means P_b = (A_b + B_b)/2 against
//!   the unbiased candidates' (pt, bpt) block means U_b, combined by inverse noise. The
//!   difference's mean square holds the bias² and both pilots' own noise; that noise is
//!   known from the halves (E[(A_b − B_b)²]/4 each, averaged over blocks) and subtracted:
//!   bias² = mean_b (P_b − U_b)² − σ²_P − σ²_U, floored at 0. A block's bias is a pixel
//!   bias averaged over 16 pixels, so sharp bias (a blurred edge) is underestimated.
//!   pm's halves share one light pass, so its map's error does not average away between
//!   them: it shows as bias, which is what it is inside one render. The merging integrators'
//!   bias follows their radius (bias ∝ r², r_i² = r₁² (i + 1)^(α−1)): the pilot reads each
//!   iteration's radius (`IterationData::merge_radius`) and scales the bias by the mean r²
//!   over N iterations against the mean over the pilot's n. pm's bias is kept as measured
//!   (its budget's map is larger than the pilot's: if anything pm is under-rated).
//!
//! The predicted error after the rest of the budget T is √(Var/N + bias²(N)) with N = T / cost
//! (for a candidate with a light pass that runs once and matters, pm's, 0.7 T renders: a
//! budget gives about a tenth to the photons and at most a fifth to the irradiance cache's
//! pre-pass, `budget::photons_for`, `budget::ic_seconds_for`). The smallest wins; the render
//! is then the winner's ordinary `--time` pipeline for what is left, so the image is a pure
//! function of the winner's recorded settings.
//!
//! The pilot takes `pilot_share` of the budget (default 0.2), split evenly between the
//! candidates; each runs units until its share is spent (one at least: pm's light pass
//! alone may take more than its share on a short budget).

use super::registry::{self, ParamError, Registration};
use super::{prepare, render_tile, Overrides, Prepared, RenderSettings};
use crate::film::{tiles, TileRect};
use crate::scene::format::SceneDesc;
use crate::scene::{Scene, SceneError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Parameters of `auto`: `"integrator": {"auto": {"candidates": ["pm", "vcm"]}}`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AutoDesc {
    /// The integrators to choose from, each with its default parameters.
    pub candidates: Vec<String>,
    /// The share of the time budget the pilot may take, in (0, 0.5].
    pub pilot_share: f32,
}

impl Default for AutoDesc {
    fn default() -> Self {
        AutoDesc {
            candidates: ["pm", "vcm", "bpt", "pt", "ppm"].map(String::from).to_vec(),
            pilot_share: 0.2,
        }
    }
}

/// Why `auto` does not resolve as an ordinary integrator.
pub const NEEDS_BUDGET: &str =
    "auto chooses an integrator for a time budget: give one (`render --time 15`, `submit --time 15`)";

pub static REGISTRATION: Registration = Registration {
    name: "auto",
    summary: "the integrator (pm, vcm, bpt, pt, ppm) a short pilot predicts most accurate for the time budget",
    iterates: false,
    light_path_per_sample: false,
    connects_to_camera: false,
    unbiased: false,
    parse: registry::parse_params::<AutoDesc>,
    defaults: registry::default_params::<AutoDesc>,
    resolve: |_, _| Err(ParamError::new("", NEEDS_BUDGET)),
    from_settings: |_| Err(NEEDS_BUDGET.to_string()),
};

/// True when the description asks for `auto`.
pub fn is_auto(desc: &SceneDesc) -> bool {
    desc.render.integrator.name() == REGISTRATION.name
}

/// One candidate resolved against the built scene.
#[derive(Clone, Debug)]
pub struct Candidate {
    pub name: String,
    /// The scene description switched to this integrator (what the render runs if it wins).
    pub desc: SceneDesc,
    pub settings: RenderSettings,
    pub unbiased: bool,
    pub iterates: bool,
}

/// A candidate left out, and why.
#[derive(Clone, Debug, Serialize)]
pub struct LeftOut {
    pub integrator: String,
    pub reason: String,
}

/// The description switched to `name` as `--integrator name` would switch it.
pub fn switched(desc: &SceneDesc, name: &str) -> Result<SceneDesc, String> {
    let mut d = desc.clone();
    Overrides {
        integrator: Some(name.to_string()),
        ..Default::default()
    }
    .apply(&mut d)?;
    Ok(d)
}

/// `auto`'s parameters, checked: known names, none twice, not `auto` itself.
pub fn params(desc: &SceneDesc, file: &str) -> Result<AutoDesc, SceneError> {
    let err = |field: &str, message: String| SceneError {
        file: file.to_string(),
        line: None,
        column: None,
        field: format!("render.integrator.auto{field}"),
        message,
    };
    let p: AutoDesc = desc
        .render
        .integrator
        .params_as()
        .ok_or_else(|| err("", "not auto's parameters".into()))?;
    if p.candidates.is_empty() {
        return Err(err(".candidates", "give at least one integrator".into()));
    }
    for (i, name) in p.candidates.iter().enumerate() {
        if name == REGISTRATION.name || registry::lookup(name).is_none() {
            return Err(err(
                ".candidates",
                format!(
                    "{name:?} is not an integrator to choose from (known: {})",
                    registry::names_list().replace("auto, ", "")
                ),
            ));
        }
        if p.candidates[..i].contains(name) {
            return Err(err(".candidates", format!("{name} is listed twice")));
        }
    }
    if !(p.pilot_share > 0.0 && p.pilot_share <= 0.5) {
        return Err(err(
            ".pilot_share",
            format!("pilot_share must lie in (0, 0.5] (got {})", p.pilot_share),
        ));
    }
    Ok(p)
}

/// The candidates of an `auto` description resolved against `scene`; one that does not
/// resolve (bpt under an orthographic camera) is left out with its reason. An error if
/// none is left.
pub fn candidates(
    desc: &SceneDesc,
    scene: &Scene,
    file: &str,
) -> Result<(Vec<Candidate>, Vec<LeftOut>), SceneError> {
    let p = params(desc, file)?;
    let (mut ok, mut left_out) = (Vec::new(), Vec::new());
    let mut first_error = None;
    for name in &p.candidates {
        let r = registry::lookup(name).expect("checked by params");
        let resolved = switched(desc, name)
            .map_err(|e| SceneError {
                file: file.to_string(),
                line: None,
                column: None,
                field: "render.integrator".into(),
                message: e,
            })
            .and_then(|d| RenderSettings::from_desc(&d.render, scene, file).map(|s| (d, s)));
        match resolved {
            Ok((desc, settings)) => ok.push(Candidate {
                name: name.clone(),
                desc,
                settings,
                unbiased: r.unbiased,
                iterates: r.iterates,
            }),
            Err(e) => {
                left_out.push(LeftOut {
                    integrator: name.clone(),
                    reason: e.message.clone(),
                });
                first_error.get_or_insert(e);
            }
        }
    }
    match (ok.is_empty(), first_error) {
        (true, Some(e)) => Err(e),
        _ => Ok((ok, left_out)),
    }
}

/// How long a pilot runs.
#[derive(Clone, Copy, Debug)]
pub enum Effort {
    /// Units per half until this many wall seconds have passed (at least one).
    Seconds(f64),
    /// Exactly this many units per half.
    Units(u32),
}

/// Units per half at most, however short a unit.
const MAX_PILOT_UNITS: u32 = 64;

/// One candidate's pilot: its two halves on the pilot patches, and what they cost.
#[derive(Clone, Debug)]
pub struct Measurement {
    pub name: String,
    pub unbiased: bool,
    pub iterates: bool,
    /// Units in each half.
    pub units: u32,
    /// Wall seconds of one unit over the whole image.
    pub seconds_per_unit: f64,
    /// The light pass of each half of a candidate that does not iterate.
    pub light_pass_seconds: f64,
    /// Wall seconds the pilot took.
    pub seconds: f64,
    /// Each half's mean over its units, per patch pixel (patches in order).
    halves: [Vec<[f32; 3]>; 2],
    /// The variance of one unit within a half (its camera samples alone, where the half's
    /// units share a light pass), unclamped.
    camera_variance: f64,
    /// β of Var ∝ N^−β for the camera passes (1 for the integrators that iterate).
    camera_rate: f64,
    /// Pixels per patch, in order: the blocks of the bias estimate.
    blocks: Vec<usize>,
    /// Half A's merge radius per iteration (merging integrators).
    radii: Vec<f32>,
}

impl Measurement {
    /// The pilot's estimate per patch pixel (both halves), patches in order.
    pub fn pixels(&self) -> Vec<[f32; 3]> {
        self.halves[0]
            .iter()
            .zip(&self.halves[1])
            .map(|(a, b)| [0, 1, 2].map(|c| 0.5 * (a[c] + b[c])))
            .collect()
    }
}

/// The pilot patches: 4×4 pixels every 16 (budget.rs's grid).
pub fn pilot_patches(width: u32, height: u32) -> Vec<TileRect> {
    tiles(width, height, 16)
        .into_iter()
        .map(|r| TileRect {
            width: r.width.min(4),
            height: r.height.min(4),
            ..r
        })
        .collect()
}

fn pilot_seed(seed: u64, half: usize) -> u64 {
    // Streams no final render uses with this scene's seed (distinct from budget.rs's).
    seed ^ 0xd1b5_4a32_d192_ed03u64.rotate_left(7 * half as u32 + 3)
}

/// The patches' pixel values of one unit: tile means plus the light pass's splats.
fn render_patches(scene: &Scene, prepared: &Prepared, patches: &[TileRect]) -> Vec<[f32; 3]> {
    let width = scene.camera.width as usize;
    let splats = prepared.data.light_image();
    let spp = prepared.settings.spp as f64;
    patches
        .par_iter()
        .with_max_len(1)
        .flat_map_iter(|&r| {
            let tile = render_tile(scene, prepared, r);
            let mut out = Vec::with_capacity(r.pixel_count());
            for (k, (s, w)) in tile.sums.iter().zip(&tile.weights).enumerate() {
                let (x, y) = (r.x0 as usize + k % r.width as usize, r.y0 as usize + k / r.width as usize);
                let splat = splats.map_or(glam::DVec3::ZERO, |l| l[y * width + x] / spp);
                let mean = |c: usize| if *w > 0.0 { s[c] / *w } else { 0.0 };
                out.push([0, 1, 2].map(|c| (mean(c) as f64 + splat[c]) as f32));
            }
            out
        })
        .collect()
}

/// Runs one candidate's pilot on `patches`.
pub fn measure(scene: &Scene, c: &Candidate, patches: &[TileRect], effort: Effort) -> Measurement {
    let t0 = Instant::now();
    let blocks: Vec<usize> = patches.iter().map(|r| r.pixel_count()).collect();
    let n_px: usize = blocks.iter().sum();
    let scale = (scene.camera.width as f64 * scene.camera.height as f64) / n_px.max(1) as f64;
    let settings = [0, 1].map(|h| RenderSettings {
        seed: pilot_seed(c.settings.seed, h),
        ..c.settings.clone()
    });
    let mut sums = [vec![[0.0f64; 3]; n_px], vec![[0.0f64; 3]; n_px]];
    let mut squares = [vec![[0.0f64; 3]; n_px], vec![[0.0f64; 3]; n_px]];
    // Units 0 + 1 minus units 2 + 3, per half: the spread of two-unit means.
    let mut pairs = [vec![[0.0f64; 3]; n_px], vec![[0.0f64; 3]; n_px]];
    // A candidate that does not iterate: one light pass per half, its units camera passes.
    let mut shared: [Option<Prepared>; 2] = [None, None];
    let (mut prep_seconds, mut tile_seconds, mut light_pass_seconds) = (0.0, 0.0, 0.0);
    let mut radii = Vec::new();
    let mut units = 0u32;
    // Two units at least where the camera's own variance is read within a half.
    // (and four, for the spread of two-unit means beside one-unit ones).
    let min_units = if c.iterates { 1 } else { 4 };
    loop {
        let t_unit = Instant::now();
        for h in 0..2 {
            let owned;
            let prepared: &Prepared = if c.iterates {
                let t = Instant::now();
                owned = prepare(scene, &settings[h], units).0;
                prep_seconds += t.elapsed().as_secs_f64();
                if h == 0 {
                    radii.push(owned.data.merge_radius().unwrap_or(0.0));
                }
                &owned
            } else {
                let p = shared[h].get_or_insert_with(|| {
                    let t = Instant::now();
                    let p = prepare(scene, &settings[h], 0).0;
                    light_pass_seconds += 0.5 * t.elapsed().as_secs_f64();
                    p
                });
                p.iteration = units;
                &*p
            };
            let t = Instant::now();
            let values = render_patches(scene, prepared, patches);
            tile_seconds += t.elapsed().as_secs_f64();
            let sign = match units {
                0 | 1 => 1.0,
                2 | 3 => -1.0,
                _ => 0.0,
            };
            for (((acc, sq), pair), v) in sums[h]
                .iter_mut()
                .zip(&mut squares[h])
                .zip(&mut pairs[h])
                .zip(&values)
            {
                for ch in 0..3 {
                    acc[ch] += v[ch] as f64;
                    sq[ch] += (v[ch] as f64).powi(2);
                    pair[ch] += sign * v[ch] as f64;
                }
            }
        }
        units += 1;
        let unit_seconds = t_unit.elapsed().as_secs_f64();
        let done = units >= min_units
            && match effort {
                Effort::Units(n) => units >= n,
                // Stop before a unit that would end past the share.
                Effort::Seconds(s) => {
                    t0.elapsed().as_secs_f64() + unit_seconds > s || units >= MAX_PILOT_UNITS
                }
            };
        if done {
            break;
        }
    }
    let n = units as f64;
    let halves = sums
        .clone()
        .map(|s| s.iter().map(|v| v.map(|x| (x / n) as f32)).collect::<Vec<_>>());
    // Within-half sample variance of one unit, averaged over both halves and channels.
    let camera_variance = (0..2)
        .map(|h| {
            sums[h]
                .iter()
                .zip(&squares[h])
                .map(|(s, q)| {
                    // The final clamp removes the spread of a pixel whose value is above 1.
                    (0..3)
                        .filter(|&ch| s[ch] / n < 1.0)
                        .map(|ch| ((q[ch] - s[ch] * s[ch] / n) / (n - 1.0).max(1.0)).max(0.0))
                        .sum::<f64>()
                        / 3.0
                })
                .sum::<f64>()
        })
        .sum::<f64>()
        / (2.0 * n_px.max(1) as f64);
    // Var of a two-unit mean: ((u0 + u1) − (u2 + u3))² / 8, where the pixel's mean is below 1.
    let pair_variance = (0..2)
        .map(|h| {
            sums[h]
                .iter()
                .zip(&pairs[h])
                .map(|(s, d)| {
                    (0..3)
                        .filter(|&ch| s[ch] / n < 1.0)
                        .map(|ch| d[ch] * d[ch] / 8.0)
                        .sum::<f64>()
                        / 3.0
                })
                .sum::<f64>()
        })
        .sum::<f64>()
        / (2.0 * n_px.max(1) as f64);
    // Camera passes over one light pass draw consecutive stretches of each pixel's Sobol
    // sequence, whose mean converges faster than 1/N: Var ∝ N^−β, β from one- and two-unit means.
    let camera_rate = if c.iterates || units < 4 || pair_variance <= 0.0 {
        1.0
    } else {
        (camera_variance / pair_variance).log2().clamp(1.0, 2.0)
    };
    Measurement {
        name: c.name.clone(),
        unbiased: c.unbiased,
        iterates: c.iterates,
        units,
        seconds_per_unit: (prep_seconds + tile_seconds * scale) / (2.0 * n),
        light_pass_seconds,
        seconds: t0.elapsed().as_secs_f64(),
        halves,
        camera_variance,
        camera_rate,
        blocks,
        radii,
    }
}

/// What a pilot says about one candidate, in clamped pixel values.
#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    pub integrator: String,
    pub pilot_units: u32,
    pub pilot_seconds: f64,
    pub seconds_per_unit: f64,
    pub light_pass_seconds: f64,
    /// Variance of a pixel after one unit (for a candidate that does not iterate, of its
    /// camera samples over one light pass).
    pub variance_per_unit: f64,
    /// The variance of a pixel that a pilot-sized light pass adds however many units use it
    /// (pm's map and cache); it falls as the light pass grows.
    pub light_pass_variance: f64,
    /// β: the variance after N units is `variance_per_unit` · N^−β.
    pub variance_rate: f64,
    /// Mean squared block bias at the pilot's effort (0 for an unbiased integrator).
    pub bias2: f64,
    /// The pilots' own noise subtracted from the block differences' mean square (how far
    /// `bias2` can be trusted: a bias² well below it is not resolved).
    pub bias2_noise: f64,
    /// γ of r_i² ∝ (i + 1)^−γ, from the pilot's radii (0: the bias stays).
    pub bias_decay: f64,
    pub iterates: bool,
    /// Whether `bias2` was measured (an unbiased candidate, or none to measure against: not).
    pub bias_measured: bool,
}

impl Estimate {
    /// Mean r² over the first `units` iterations, relative to r₁².
    fn mean_r2(&self, units: f64) -> f64 {
        if self.bias_decay == 0.0 {
            return 1.0;
        }
        // Σ_{i<N} (i+1)^−γ, summed exactly up to 4096 terms and as an integral beyond.
        let n = units.max(1.0);
        let exact = n.min(4096.0) as u64;
        let mut s: f64 = (1..=exact).map(|k| (k as f64).powf(-self.bias_decay)).sum();
        if n > exact as f64 {
            let g = 1.0 - self.bias_decay;
            let f = |x: f64| {
                if g.abs() < 1e-9 {
                    x.ln()
                } else {
                    x.powf(g) / g
                }
            };
            s += f(n + 0.5) - f(exact as f64 + 0.5);
        }
        s / n
    }

    /// The bias² after `units` units whose light passes are `light_pass_ratio` times the
    /// pilot's in length. A merging integrator's bias follows its mean r² over the
    /// iterations; pm's is its density estimates', at least first order in their radius
    /// near edges, with r² ∝ k / N: so bias² ∝ 1 / N photons, the light pass's length.
    pub fn bias2_at(&self, units: f64, light_pass_ratio: f64) -> f64 {
        let r = self.mean_r2(units) / self.mean_r2(self.pilot_units as f64);
        self.bias2 * r * r / light_pass_ratio.max(1e-9)
    }

    /// The predicted mean squared error after `units` units whose light passes are
    /// `light_pass_ratio` times the pilot's in length (1 for the iterating candidates).
    pub fn mse_at(&self, units: f64, light_pass_ratio: f64) -> f64 {
        self.variance_per_unit * units.max(1.0).powf(-self.variance_rate)
            + self.light_pass_variance / light_pass_ratio.max(1e-9)
            + self.bias2_at(units, light_pass_ratio)
    }

    /// Whether this candidate's one light pass did work (pm's maps; pt's is nothing).
    fn light_pass_matters(&self) -> bool {
        !self.iterates && self.light_pass_seconds > 0.01
    }

    /// Units that fit in `seconds` of render, and the light pass's length against the
    /// pilot's. A light pass that matters (pm's) grows with the budget: a tenth for the
    /// photons and at most a fifth for the irradiance cache (`budget::photons_for`,
    /// `ic_seconds_for`), so 0.7 of it renders samples.
    pub fn units_for(&self, seconds: f64) -> (f64, f64) {
        let (render, ratio) = if self.light_pass_matters() {
            (
                0.7 * seconds,
                0.3 * seconds / self.light_pass_seconds.max(1e-9),
            )
        } else if self.iterates {
            (seconds, 1.0)
        } else {
            (seconds - self.light_pass_seconds, 1.0)
        };
        ((render / self.seconds_per_unit.max(1e-12)).max(1.0), ratio)
    }
}

/// Block means over the pixels `keep` admits (a block with none reads 0 for every pilot).
fn block_means(pixels: &[[f32; 3]], blocks: &[usize], keep: &[bool]) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(blocks.len());
    let mut i = 0;
    for &n in blocks {
        let mut m = [0.0; 3];
        let kept = keep[i..i + n].iter().filter(|&&k| k).count().max(1) as f64;
        for (p, _) in pixels[i..i + n].iter().zip(&keep[i..i + n]).filter(|(_, &k)| k) {
            for ch in 0..3 {
                m[ch] += p[ch] as f64 / kept;
            }
        }
        out.push(m);
        i += n;
    }
    out
}

fn mean_sq_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (0..3).map(|c| (x[c] - y[c]).powi(2)).sum::<f64>() / 3.0)
        .sum::<f64>()
        / a.len().max(1) as f64
}

/// Noise, cost and bias of every measured candidate; the bias against the unbiased ones.
pub fn estimates(ms: &[Measurement]) -> Vec<Estimate> {
    struct Blocks {
        mean: Vec<[f64; 3]>,
        /// Noise variance of a block mean of the pilot (both halves).
        noise: f64,
    }
    let refs: Vec<usize> = (0..ms.len()).filter(|&i| ms[i].unbiased).collect();
    // Pixels the final clamp saturates (the unbiased pilots read 1 or more) are left out;
    // the others are compared unclamped: clamping a noisy pixel lowers its mean, and by
    // more the noisier the pilot, which would read as bias.
    let n_px = ms.first().map_or(0, |m| m.halves[0].len());
    let keep: Vec<bool> = (0..n_px)
        .map(|p| {
            (0..3).all(|ch| {
                let sum: f64 = refs
                    .iter()
                    .map(|&i| 0.5 * (ms[i].halves[0][p][ch] + ms[i].halves[1][p][ch]) as f64)
                    .sum();
                sum < refs.len().max(1) as f64
            })
        })
        .collect();
    let blocks: Vec<Blocks> = ms
        .iter()
        .map(|m| {
            let a = block_means(&m.halves[0], &m.blocks, &keep);
            let b = block_means(&m.halves[1], &m.blocks, &keep);
            let noise = mean_sq_diff(&a, &b) / 4.0;
            let mean = a
                .iter()
                .zip(&b)
                .map(|(x, y)| [0, 1, 2].map(|c| 0.5 * (x[c] + y[c])))
                .collect();
            Blocks { mean, noise }
        })
        .collect();
    ms.iter()
        .zip(&blocks)
        .map(|(m, b)| {
            let spread = |x: f32, y: f32| {
                if 0.5 * (x + y) < 1.0 {
                    ((x - y) as f64).powi(2)
                } else {
                    ((x.clamp(0.0, 1.0) - y.clamp(0.0, 1.0)) as f64).powi(2)
                }
            };
            let n_px = m.halves[0].len().max(1) as f64;
            // Var(A) of a half's mean: every unit's noise, and the light pass's where the
            // units share one.
            let half_variance = m.halves[0]
                .iter()
                .zip(&m.halves[1])
                .map(|(x, y)| (0..3).map(|c| spread(x[c], y[c])).sum::<f64>() / 3.0)
                .sum::<f64>()
                / n_px
                / 2.0;
            let units = m.units as f64;
            let (variance_per_unit, light_pass_variance) = if m.iterates {
                (half_variance * units, 0.0)
            } else {
                let camera = m.camera_variance;
                let after_n = camera * units.powf(-m.camera_rate);
                (camera, (half_variance - after_n).max(0.0))
            };
            // Against each unbiased pilot, the smallest kept: a heavy-tailed pilot's typical
            // run misses its rare large samples in the same blocks in both halves, which
            // reads as bias in the others (bpt's S-D-S paths on cornell-spheres: 3× pm's
            // true block error).
            let against = refs
                .iter()
                .filter(|_| !m.unbiased)
                .map(|&r| {
                    let noise = b.noise + blocks[r].noise;
                    let bias2 = (mean_sq_diff(&b.mean, &blocks[r].mean) - noise).max(0.0);
                    (bias2, noise)
                })
                .min_by(|x, y| x.0.total_cmp(&y.0));
            let (bias2, bias2_noise, bias_measured) = match against {
                Some((bias2, noise)) => (bias2, noise, true),
                None => (0.0, 0.0, false),
            };
            let bias_decay = match m.radii.as_slice() {
                [r0, r1, ..] if *r0 > 0.0 && *r1 > 0.0 && r1 < r0 => {
                    ((r0 * r0) as f64 / (r1 * r1) as f64).log2()
                }
                _ => 0.0,
            };
            Estimate {
                integrator: m.name.clone(),
                pilot_units: m.units,
                pilot_seconds: m.seconds,
                seconds_per_unit: m.seconds_per_unit,
                light_pass_seconds: m.light_pass_seconds,
                variance_per_unit,
                light_pass_variance,
                variance_rate: m.camera_rate,
                bias2,
                bias2_noise,
                bias_decay,
                iterates: m.iterates,
                bias_measured,
            }
        })
        .collect()
}

/// One candidate's prediction for the rest of the budget.
#[derive(Clone, Debug, Serialize)]
pub struct Prediction {
    #[serde(flatten)]
    pub estimate: Estimate,
    /// Units (iterations, or passes of the scene's spp) the rest of the budget holds.
    pub units: f64,
    /// √(noise² + bias²) after them, in clamped pixel values.
    pub rmse: f64,
    pub noise_rmse: f64,
    pub bias_rmse: f64,
}

/// What `auto` measured and chose.
#[derive(Clone, Debug, Serialize)]
pub struct AutoReport {
    pub winner: String,
    pub budget_seconds: f64,
    pub pilot_share: f32,
    pub pilot_seconds: f64,
    /// Seconds the predictions were made for (the budget after the pilot).
    pub seconds_left: f64,
    pub candidates: Vec<Prediction>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub left_out: Vec<LeftOut>,
    /// One line on why.
    pub reason: String,
}

/// Predictions for `seconds` of render, best first.
pub fn predict(estimates: Vec<Estimate>, seconds: f64) -> Vec<Prediction> {
    let mut p: Vec<Prediction> = estimates
        .into_iter()
        .map(|e| {
            let (units, ratio) = e.units_for(seconds);
            let bias2 = e.bias2_at(units, ratio);
            let noise2 = e.mse_at(units, ratio) - bias2;
            Prediction {
                rmse: (noise2 + bias2).sqrt(),
                noise_rmse: noise2.sqrt(),
                bias_rmse: bias2.sqrt(),
                units,
                estimate: e,
            }
        })
        .collect();
    // Stable: a tie keeps the candidates' order.
    p.sort_by(|a, b| a.rmse.total_cmp(&b.rmse));
    p
}

/// The pilot for a budget of `seconds` (counted from `t0`, the command's start) and the
/// choice, with the winner's description. `speedup`: how much faster than this machine's
/// pool the render will run (a farm's cores over the pilot's threads; 1 locally).
pub fn choose(
    scene: &Scene,
    desc: &SceneDesc,
    file: &str,
    seconds: f64,
    t0: Instant,
    speedup: f64,
) -> Result<(AutoReport, SceneDesc), SceneError> {
    let p = params(desc, file)?;
    let (candidates, left_out) = candidates(desc, scene, file)?;
    let share = seconds * p.pilot_share as f64 / candidates.len() as f64;
    let patches = pilot_patches(scene.camera.width, scene.camera.height);
    let t_pilot = Instant::now();
    let measurements: Vec<Measurement> = candidates
        .iter()
        .map(|c| {
            let mut c = c.clone();
            pilot_light_pass(&mut c.settings, share);
            measure(scene, &c, &patches, Effort::Seconds(share))
        })
        .collect();
    let pilot_seconds = t_pilot.elapsed().as_secs_f64();
    let seconds_left = (seconds - t0.elapsed().as_secs_f64()).max(0.0);
    let predictions = predict(
        estimates(&measurements),
        (seconds_left * speedup.max(1e-3)).max(1e-3),
    );
    let winner = predictions[0].estimate.integrator.clone();
    let reason = reason(&predictions, measurements.iter().any(|m| m.unbiased));
    let desc = candidates
        .into_iter()
        .find(|c| c.name == winner)
        .expect("the winner is a candidate")
        .desc;
    Ok((
        AutoReport {
            winner,
            budget_seconds: seconds,
            pilot_share: p.pilot_share,
            pilot_seconds,
            seconds_left,
            candidates: predictions,
            left_out,
            reason,
        },
        desc,
    ))
}

/// pm's pilot maps: photons as a budget of the pilot's share would have them (64k per
/// second, the caustic map scaled alike), the irradiance records gathering
/// `PILOT_IC_RAYS` rays each (a budgeted pre-pass's probe alone would outlast the share).
pub fn pilot_light_pass(settings: &mut RenderSettings, share: f64) {
    settings.update_integrator::<super::pm::PmSettings>(|pm| {
        let p = &mut pm.photons;
        let n = (PILOT_PHOTONS_PER_SECOND * share).max(MIN_PILOT_PHOTONS);
        let f = (n / p.global_photons.max(1) as f64).min(1.0);
        p.global_photons = (p.global_photons as f64 * f) as usize;
        p.caustic_photons = (p.caustic_photons as f64 * f) as usize;
        p.ic.rays = p.ic.rays.min(PILOT_IC_RAYS);
        p.ic_budget_seconds = None;
    });
}

const PILOT_PHOTONS_PER_SECOND: f64 = 64_000.0;
const MIN_PILOT_PHOTONS: f64 = 20_000.0;
const PILOT_IC_RAYS: u32 = 16;

fn reason(p: &[Prediction], against_unbiased: bool) -> String {
    let w = &p[0];
    let what = |x: &Prediction| {
        let unit = if x.estimate.iterates {
            "iterations"
        } else {
            "passes"
        };
        format!(
            "{} {:.4} ({:.4} noise, {:.4} bias, {:.0} {unit})",
            x.estimate.integrator, x.rmse, x.noise_rmse, x.bias_rmse, x.units
        )
    };
    let mut s = format!("predicted RMSE[0,1]: {}", what(w));
    if let Some(next) = p.get(1) {
        s += &format!(
            "; next {} ({:.2}× the winner's)",
            what(next),
            next.rmse / w.rmse.max(1e-12)
        );
    }
    if !against_unbiased {
        s += "; no unbiased candidate, so no bias was measured";
    }
    s
}
