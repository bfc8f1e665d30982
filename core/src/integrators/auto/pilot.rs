//! `auto`'s pilot of one candidate: two independent halves on the pilot patches.

use super::Candidate;
use crate::film::TileRect;
use crate::integrators::budget::clamped_spread;
use crate::integrators::{prepare, render_tile, Prepared, RenderSettings};
use crate::scene::Scene;
use rayon::prelude::*;
use std::time::Instant;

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
    pub(super) halves: [Vec<[f32; 3]>; 2],
    /// The variance of one unit within a half (its camera samples alone, where the half's
    /// units share a light pass), unclamped.
    pub(super) camera_variance: f64,
    /// β of Var ∝ N^−β for the camera passes (1 for the integrators that iterate).
    pub(super) camera_rate: f64,
    /// Pixels per patch, in order: the blocks of the bias estimate.
    pub(super) blocks: Vec<usize>,
    /// Half A's merge radius per iteration (merging integrators).
    pub(super) radii: Vec<f32>,
    /// How many times the render's caustic map will outgrow the pilot's: pm's with a caustic
    /// map (set where the pilot's maps are sized, `auto::pilot_light_pass`); None otherwise.
    pub caustic_growth: Option<f64>,
    /// The pilot's light pass stored caustic photons.
    pub(super) caustic_map: bool,
    /// The variance a half's caustic map adds to a pixel, from its term rendered alone
    /// ([`caustic_variance`]); None without a caustic map or for an iterating candidate.
    pub(super) caustic_variance: Option<f64>,
}

impl Measurement {
    /// `self` with the render's caustic map `growth` times the pilot's, where the pilot
    /// stored one.
    pub fn with_caustic_growth(mut self, growth: Option<f64>) -> Measurement {
        self.caustic_growth = growth.filter(|_| self.caustic_map);
        self
    }

    /// The pilot's estimate per patch pixel (both halves), patches in order.
    pub fn pixels(&self) -> Vec<[f32; 3]> {
        self.halves[0]
            .iter()
            .zip(&self.halves[1])
            .map(|(a, b)| [0, 1, 2].map(|c| 0.5 * (a[c] + b[c])))
            .collect()
    }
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
                let (x, y) = (
                    r.x0 as usize + k % r.width as usize,
                    r.y0 as usize + k / r.width as usize,
                );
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
    let mut caustic_map = false;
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
                    caustic_map |= has_caustic_map(&p);
                    p
                });
                p.iteration = units;
                &*p
            };
            let t = Instant::now();
            let values = render_patches(scene, prepared, patches);
            tile_seconds += t.elapsed().as_secs_f64();
            add_unit(
                [&mut sums[h], &mut squares[h], &mut pairs[h]],
                &values,
                units,
            );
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
    let caustic_variance =
        (caustic_map && !c.iterates).then(|| caustic_variance(scene, &mut shared, patches, units));
    // One unit reads one radius; the schedule the settings state gives the next, so the
    // bias still shrinks as the render's iterations will shrink it.
    if radii.len() == 1 {
        radii.extend(scheduled_radius(&c.settings, 1));
    }
    let n = units as f64;
    let halves = sums.clone().map(|s| means(&s, n));
    let (camera_variance, pair_variance) = within_half(&sums, &squares, &pairs, n);
    let camera_rate = camera_rate(c.iterates, units, camera_variance, pair_variance);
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
        caustic_growth: None,
        caustic_map,
        caustic_variance,
    }
}

/// β of the camera passes' Var ∝ N^−β from one- and two-unit means: passes over one light
/// pass draw consecutive stretches of each pixel's Sobol sequence, whose mean converges
/// faster than 1/N. 1 for the candidates that iterate.
fn camera_rate(iterates: bool, units: u32, one: f64, two: f64) -> f64 {
    if iterates || units < 4 || two <= 0.0 {
        1.0
    } else {
        (one / two).log2().clamp(1.0, 2.0)
    }
}

/// The variance a half's caustic map adds to a pixel: the caustic term alone, two camera
/// units per half over the half's own maps; the halves' spread (map and camera) less the
/// camera's part, which the two units of one half read. Clamped as the whole estimate is
/// (`clamped_spread`), on the term's own values: it can only read high.
fn caustic_variance(
    scene: &Scene,
    shared: &mut [Option<Prepared>; 2],
    patches: &[TileRect],
    first_unit: u32,
) -> f64 {
    let mut renders = Vec::with_capacity(2);
    for p in shared.iter_mut().flatten() {
        p.set_terms(crate::integrators::pm::Terms::CAUSTIC);
        renders.push([0, 1].map(|k| {
            p.iteration = first_unit + k;
            render_patches(scene, p, patches)
        }));
    }
    let [a, b] = renders.as_slice() else {
        return 0.0;
    };
    let mean = |r: &[Vec<[f32; 3]>; 2]| -> Vec<[f32; 3]> {
        r[0].iter()
            .zip(&r[1])
            .map(|(x, y)| [0, 1, 2].map(|c| 0.5 * (x[c] + y[c])))
            .collect()
    };
    // Var of a half's two-unit mean (map + camera / 2), and of one unit's camera samples.
    let half = clamped_spread(&mean(a), &mean(b)) / 2.0;
    let camera = (clamped_spread(&a[0], &a[1]) + clamped_spread(&b[0], &b[1])) / 4.0;
    (half - camera / 2.0).max(0.0)
}

/// A half's sums over `n` units as per-pixel means.
fn means(sums: &[[f64; 3]], n: f64) -> Vec<[f32; 3]> {
    sums.iter().map(|v| v.map(|x| (x / n) as f32)).collect()
}

/// Whether a light pass stored caustic photons (pm's).
fn has_caustic_map(p: &Prepared) -> bool {
    p.data_as::<crate::integrators::pm::PmData>()
        .is_some_and(|d| !d.caustic.is_empty())
}

/// The merge radius of iteration `iteration` by the candidate's schedule (ppm, or a merging
/// vcm or bpm); None for the others.
fn scheduled_radius(s: &RenderSettings, iteration: u32) -> Option<f32> {
    use crate::integrators::{ppm::PpmSettings, vcm::VcmSettings};
    s.integrator_as::<PpmSettings>()
        .map(|p| p.radius_at(iteration))
        .or_else(|| {
            s.integrator_as::<VcmSettings>()
                .filter(|v| v.mode.merges())
                .map(|v| v.radius_at(iteration))
        })
}

type Halves = [Vec<[f64; 3]>; 2];
/// A pixel's term from its sum, another per-pixel figure and the channel.
type PixelTerm<'a> = dyn Fn(&[f64; 3], &[f64; 3], usize) -> f64 + 'a;

/// The variance of one unit within a half, and of a two-unit mean (units 0 + 1 against
/// 2 + 3), averaged over both halves, pixels and channels; a channel whose mean is 1 or more
/// counts 0 (the final clamp removes its spread).
fn within_half(sums: &Halves, squares: &Halves, pairs: &Halves, n: f64) -> (f64, f64) {
    let n_px = sums[0].len();
    // The mean over halves, pixels and channels below 1 of `f(sum, other, channel)`.
    let mean = |other: &Halves, f: &PixelTerm<'_>| {
        (0..2)
            .map(|h| {
                sums[h]
                    .iter()
                    .zip(&other[h])
                    .map(|(s, o)| {
                        (0..3)
                            .filter(|&ch| s[ch] / n < 1.0)
                            .map(|ch| f(s, o, ch))
                            .sum::<f64>()
                            / 3.0
                    })
                    .sum::<f64>()
            })
            .sum::<f64>()
            / (2.0 * n_px.max(1) as f64)
    };
    // The sample variance of one unit, and Var of a two-unit mean: ((u0 + u1) − (u2 + u3))² / 8.
    let camera_variance = mean(squares, &|s, q, ch| {
        ((q[ch] - s[ch] * s[ch] / n) / (n - 1.0).max(1.0)).max(0.0)
    });
    let pair_variance = mean(pairs, &|_, d, ch| d[ch] * d[ch] / 8.0);
    (camera_variance, pair_variance)
}

/// Adds one unit's pixel values to a half's sums, squares and two-unit difference.
fn add_unit(acc: [&mut Vec<[f64; 3]>; 3], values: &[[f32; 3]], units: u32) {
    let sign = match units {
        0 | 1 => 1.0,
        2 | 3 => -1.0,
        _ => 0.0,
    };
    let [sums, squares, pairs] = acc;
    for (((s, q), d), v) in sums
        .iter_mut()
        .zip(squares.iter_mut())
        .zip(pairs.iter_mut())
        .zip(values)
    {
        for ch in 0..3 {
            let x = v[ch] as f64;
            s[ch] += x;
            q[ch] += x * x;
            d[ch] += sign * x;
        }
    }
}
