//! `auto`: the integrator chosen for a time budget by a short pilot.
//!
//! The choice is judged by what equal-time comparisons rank by: the RMSE of pixel values
//! clamped to [0, 1] after the whole budget. For each candidate the pilot renders the same
//! patches as pm's budget pilot (4×4 pixels every 16, 1/16 of the image) in two independent
//! halves A and B (seeds no final render uses), each of n *units* of the candidate's own
//! pipeline: an iteration (a fresh light pass and the patches) for the integrators that
//! iterate, a pass of the scene's spp over the half's own light pass for those that do not
//! (pm, pt). An iteration holds the spp `--integrator NAME` without a budget would give it
//! (1 for bpt and vcm, the scene's for ppm, whose render under a budget then takes 1 spp per
//! iteration: see [`candidates`]). From the halves:
//!
//! - **noise**: Var(A) = E[(A − B)²] / 2 per pixel, times n: the variance of one unit, Var/N
//!   after N. The clamp to [0, 1] is applied as the final image will see it. For the
//!   integrators that iterate, a half's difference d counts up to (N / n)·(1 − the pixel's
//!   value): d comes from unit deviations of about n·d, which move a mean of N units by
//!   n·d / N, and the clamp lets the pixel rise by its headroom at most (a pixel bright in
//!   both halves counts 0). The pixel's value is the median of every candidate's pilot mean
//!   (with three or more; else the smaller half): a firefly also adds its mean to the pixel,
//!   and where that saturates it the final clamp removes the spread, which the half that
//!   missed the firefly cannot tell (vcm and bpt were over-predicted 1.5× on cornell-spheres
//!   by the smaller half, vcm 3.5× on sds-lamp). Clamping a short half at 1 instead would
//!   drop the fireflies a long render keeps (glass-point's point-light caustics: bpt's noise
//!   was under-predicted 1.4–1.8×). For pm and pt, a pixel counts in full where its mean is
//!   below 1, as budget.rs clamps.
//!   Where the units share a light pass (pm) the camera's part is read within each half
//!   (with its Sobol rate β, Var ∝ N^−β, from one- and two-unit means) and the rest is the
//!   light pass's, which falls with the pass's length.
//! - **cost**: the wall seconds of one unit over the whole image: the light pass as it ran
//!   plus the patches' time scaled by image pixels over patch pixels.
//! - **bias**, for the integrators that are not unbiased (`Registration::unbiased`): on
//!   coarse blocks (one patch each) the candidate's block means P_b = (A_b + B_b)/2 against
//!   each unbiased candidate's (pt, bpt) block means U_b, the smallest result kept (a
//!   heavy-tailed pilot's typical run reads as bias in the others); saturated pixels (≥ 1)
//!   are left out and the rest compared unclamped. The
//!   difference's mean square holds the bias² and both pilots' own noise; that noise is
//!   known from the halves (E[(A_b − B_b)²]/4 each, averaged over blocks) and subtracted:
//!   bias² = mean_b (P_b − U_b)² − σ²_P − σ²_U, floored at 0. A block's bias is a pixel
//!   bias averaged over 16 pixels, so sharp bias (a blurred edge) is underestimated.
//! - **missed tail**, for the unbiased candidates: an estimator whose light arrives in rare,
//!   large samples (S-D-S paths for pt and bpt) reads low in a short run with halves that
//!   agree, so its noise reads small. Its block means against the lower median of the
//!   biased candidates' (two or more; they blur such light but keep its energy) show it:
//!   tail² = mean_b max(0, M_b − U_b)² − (σ²_U + σ²_M)/2 (the one-sided square of noise
//!   alone averages half its variance), floored at 0. It counts as an error that stays
//!   for the whole budget (the missed paths arrive later, as fireflies), and it is taken off
//!   the difference with which that candidate serves as the others' bias reference.
//!   The merging integrators'
//!   bias follows their radius (bias ∝ r², r_i² = r₁² (i + 1)^(α−1)): the pilot reads each
//!   iteration's radius (`IterationData::merge_radius`; after one unit, the next from the
//!   settings' schedule) and scales the bias by the mean r²
//!   over N iterations against the mean over the pilot's n. pm's (its density estimates',
//!   first order in their radius near edges, r² ∝ k/N) falls as 1/N photons, with the light
//!   pass's length.
//!
//! The predicted error after the rest of the budget T is √(noise² + bias²) (bias: the missed
//! tail for an unbiased candidate) with N = T / cost
//! (for a candidate with a light pass that runs once and matters, pm's, 0.7 T renders: a
//! budget gives about a tenth to the photons and at most a fifth to the irradiance cache's
//! pre-pass, `budget::photons_for`, `budget::ic_seconds_for`; the variance its maps and cache
//! add falls with the pass's length, but the caustic map's part, read from the caustic term
//! rendered alone over each half's map (`pilot::caustic_variance`), and the bias fall no
//! further than the caustic map grows, which a budget leaves at the scene's count: on
//! glass-point the caustics were 0.2% of that variance and bounding all of it by their growth
//! made pm's prediction 1.2× pessimistic, which chose bpt). The smallest wins; the render
//! is then the winner's ordinary `--time` pipeline for what is left, so the image is a pure
//! function of the winner's recorded settings.
//!
//! The pilot takes `pilot_share` of the budget (default 0.1: at 0.2 the winner's shorter
//! render cost 1.1–1.3× in error on the bundled scenes, docs/PERFORMANCE.md), split evenly between the
//! candidates; each runs units until its share is spent (one at least: pm's light pass
//! alone may take more than its share on a short budget).

use super::registry::{self, ParamError, Registration};
use super::{Overrides, RenderSettings};
use crate::scene::format::SceneDesc;
use crate::scene::{Scene, SceneError};
use serde::{Deserialize, Serialize};
use std::time::Instant;

mod estimate;
mod pilot;

pub use super::budget::pilot_patches;
pub use estimate::{estimates, Estimate};
pub use pilot::{measure, Effort, Measurement};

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
            pilot_share: 0.1,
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
    subsurface_profile: false,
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

/// The description switched to `name` as `--integrator name --time …` would switch it:
/// what the render runs if `name` wins.
pub fn switched(desc: &SceneDesc, name: &str) -> Result<SceneDesc, String> {
    switch(desc, name, true)
}

fn switch(desc: &SceneDesc, name: &str, time_budget: bool) -> Result<SceneDesc, String> {
    let mut d = desc.clone();
    Overrides {
        integrator: Some(name.to_string()),
        time_budget,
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
        // The pilot runs the spp per iteration `--integrator name` alone would (the
        // scene's, for ppm): with ppm's 1 spp under a budget its share holds two iterations
        // per half on cornell-spheres, too few to read its noise (it was then predicted
        // level with pm and measured 1.5× worse). The prediction is thus for that spp, and
        // ppm's render at 1 spp per iteration does better than predicted.
        let err = |e: String| SceneError {
            file: file.to_string(),
            line: None,
            column: None,
            field: "render.integrator".into(),
            message: e,
        };
        let resolved = switched(desc, name).map_err(err).and_then(|d| {
            let pilot = switch(desc, name, false).map_err(err)?;
            RenderSettings::from_desc(&pilot.render, scene, file).map(|s| (d, s))
        });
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
        _ => {
            let (ok, mut other) = by_subsurface_profile(ok, scene);
            left_out.append(&mut other);
            Ok((ok, left_out))
        }
    }
}

/// Why a candidate without the diffusion profile is left out of a translucent scene.
pub const NO_SUBSURFACE_PROFILE: &str = "renders the translucent surfaces as the diffusion \
    profile's local limit, another image than a candidate with the profile renders (pm)";

/// With translucent objects and a candidate that renders their diffusion profile, the
/// candidates that do not: they converge to another image (the profile's local limit), so
/// their pilots could neither win fairly nor serve as the others' bias reference (on
/// subsurface pt, bpt and vcm all ended 0.024 from pm's converged image, whatever their time).
fn by_subsurface_profile(ok: Vec<Candidate>, scene: &Scene) -> (Vec<Candidate>, Vec<LeftOut>) {
    let profile = |c: &Candidate| registry::lookup(&c.name).is_some_and(|r| r.subsurface_profile);
    if crate::photon::subsurface::translucent_objects(scene).is_empty() || !ok.iter().any(profile) {
        return (ok, Vec::new());
    }
    let (keep, out): (Vec<_>, Vec<_>) = ok.into_iter().partition(profile);
    let out = out
        .into_iter()
        .map(|c| LeftOut {
            integrator: c.name,
            reason: NO_SUBSURFACE_PROFILE.to_string(),
        })
        .collect();
    (keep, out)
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
    /// The pilot's spp per iteration (or per pass).
    pub pilot_spp: u32,
    /// The render's spp per iteration where it is not the pilot's (ppm: 1 under a budget);
    /// the prediction is for the pilot's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub render_spp: Option<u32>,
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

/// Predictions for `seconds` of render, best first; `candidates` give each its spp (the
/// pilot's, and the render's where it differs).
pub fn predict(
    estimates: Vec<Estimate>,
    seconds: f64,
    candidates: &[Candidate],
) -> Vec<Prediction> {
    let mut p: Vec<Prediction> = estimates
        .into_iter()
        .map(|e| {
            let (units, ratio) = e.units_for(seconds);
            let bias2 = e.bias2_at(units, ratio);
            let noise2 = e.mse_at(units, ratio) - bias2;
            let c = candidates.iter().find(|c| c.name == e.integrator);
            let pilot_spp = c.map_or(0, |c| c.settings.spp);
            let render_spp = c.map(|c| c.desc.render.spp).filter(|&n| n != pilot_spp);
            Prediction {
                rmse: (noise2 + bias2).sqrt(),
                noise_rmse: noise2.sqrt(),
                bias_rmse: bias2.sqrt(),
                units,
                estimate: e,
                pilot_spp,
                render_spp,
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
    if let [only] = candidates.as_slice() {
        return Ok(without_pilot(
            only.clone(),
            left_out,
            seconds,
            p.pilot_share,
            t0,
        ));
    }
    let share = seconds * p.pilot_share as f64 / candidates.len() as f64;
    let patches = pilot_patches(scene.camera.width, scene.camera.height);
    let t_pilot = Instant::now();
    let measurements: Vec<Measurement> = candidates
        .iter()
        .map(|c| {
            let mut c = c.clone();
            let growth = pilot_light_pass(&mut c.settings, share);
            measure(scene, &c, &patches, Effort::Seconds(share)).with_caustic_growth(growth)
        })
        .collect();
    let pilot_seconds = t_pilot.elapsed().as_secs_f64();
    let seconds_left = (seconds - t0.elapsed().as_secs_f64()).max(0.0);
    let predictions = predict(
        estimates(&measurements),
        (seconds_left * speedup.max(1e-3)).max(1e-3),
        &candidates,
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

/// The choice where one candidate is left: no pilot, the whole budget is its.
fn without_pilot(
    only: Candidate,
    left_out: Vec<LeftOut>,
    seconds: f64,
    pilot_share: f32,
    t0: Instant,
) -> (AutoReport, SceneDesc) {
    let report = AutoReport {
        winner: only.name.clone(),
        budget_seconds: seconds,
        pilot_share,
        pilot_seconds: 0.0,
        seconds_left: (seconds - t0.elapsed().as_secs_f64()).max(0.0),
        candidates: Vec::new(),
        reason: format!(
            "the only candidate left ({} left out), so no pilot ran",
            left_out.len()
        ),
        left_out,
    };
    (report, only.desc)
}

/// pm's pilot maps: photons as a budget of the pilot's share would have them (64k per
/// second, the caustic map scaled alike), the irradiance records gathering
/// `PILOT_IC_RAYS` rays each (a budgeted pre-pass's probe alone would outlast the share).
/// Returns how many times larger the render's caustic map will be (a budget grows the
/// global map only), for settings that have one.
pub fn pilot_light_pass(settings: &mut RenderSettings, share: f64) -> Option<f64> {
    let mut growth = None;
    settings.update_integrator::<super::pm::PmSettings>(|pm| {
        let p = &mut pm.photons;
        let n = (PILOT_PHOTONS_PER_SECOND * share).max(MIN_PILOT_PHOTONS);
        let f = (n / p.global_photons.max(1) as f64).min(1.0);
        p.global_photons = (p.global_photons as f64 * f) as usize;
        let caustic = (p.caustic_photons as f64 * f) as usize;
        growth = (caustic > 0).then(|| p.caustic_photons as f64 / caustic as f64);
        p.caustic_photons = caustic;
        p.ic.rays = p.ic.rays.min(PILOT_IC_RAYS);
        p.ic_budget_seconds = None;
        p.light_budget_seconds = None;
    });
    growth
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
