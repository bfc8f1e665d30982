//! What `auto`'s pilots say: each candidate's noise, cost and bias (module header of `auto`).

use super::Measurement;
use crate::integrators::budget::clamped_spread;
use serde::Serialize;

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
        for (p, _) in pixels[i..i + n]
            .iter()
            .zip(&keep[i..i + n])
            .filter(|(_, &k)| k)
        {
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
    let keep = unsaturated(ms, &refs);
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
            // Var(A) of a half's mean: every unit's noise, and the light pass's where the
            // units share one.
            let half_variance = clamped_spread(&m.halves[0], &m.halves[1]) / 2.0;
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

/// The pixels compared for bias.
fn unsaturated(ms: &[Measurement], refs: &[usize]) -> Vec<bool> {
    // Pixels the final clamp saturates (the unbiased pilots read 1 or more) are left out;
    // the others are compared unclamped: clamping a noisy pixel lowers its mean, and by
    // more the noisier the pilot, which would read as bias.
    let n_px = ms.first().map_or(0, |m| m.halves[0].len());
    (0..n_px)
        .map(|p| {
            (0..3).all(|ch| {
                let sum: f64 = refs
                    .iter()
                    .map(|&i| 0.5 * (ms[i].halves[0][p][ch] + ms[i].halves[1][p][ch]) as f64)
                    .sum();
                sum < refs.len().max(1) as f64
            })
        })
        .collect()
}
