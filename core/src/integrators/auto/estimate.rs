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
    /// camera samples over one light pass; for one that iterates, as the pilot's own n units
    /// read it through the clamp, times n: the prediction for N units uses `spreads`).
    pub variance_per_unit: f64,
    /// The variance of a pixel that a pilot-sized light pass adds however many units use it
    /// (pm's map and cache); it falls as the light pass grows.
    pub light_pass_variance: f64,
    /// The caustic map's part of `light_pass_variance`, at most all of it (its term rendered
    /// alone; 0 without a caustic map): it falls no further than that map grows (`caustic_growth`), the rest
    /// (global map, irradiance cache) as the whole pass does.
    pub caustic_pass_variance: f64,
    /// β: the variance after N units is `variance_per_unit` · N^−β.
    pub variance_rate: f64,
    /// Mean squared block bias at the pilot's effort. For an unbiased integrator, its
    /// missed tail instead (`tail`): how far its blocks fall below the biased candidates'.
    pub bias2: f64,
    /// The pilots' own noise subtracted from the block differences' mean square (how far
    /// `bias2` can be trusted: a bias² well below it is not resolved).
    pub bias2_noise: f64,
    /// γ of r_i² ∝ (i + 1)^−γ, from the pilot's radii (0: the bias stays).
    pub bias_decay: f64,
    pub iterates: bool,
    /// Whether `bias2` was measured (an unbiased candidate, or none to measure against: not).
    pub bias_measured: bool,
    /// Whether `bias2` is an unbiased candidate's missed tail ([`missed_tail2`]).
    pub tail: bool,
    /// How many times the render's caustic map outgrows the pilot's (pm with one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub caustic_growth: Option<f64>,
    /// An iterating candidate's |A − B| per pixel and channel with the headroom the final
    /// clamp leaves it (1 − the pilots' median, `final_spreads`); empty for the others.
    #[serde(skip)]
    spreads: Vec<Spread>,
}

/// One pixel channel of an iterating candidate's pilot: its halves' difference, and how far
/// the smaller half lies below the clamp at 1.
#[derive(Clone, Copy, Debug)]
struct Spread {
    d: f32,
    headroom: f32,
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
    /// The caustic map's growth bounds pm's bias as it bounds its caustic noise: the bias of
    /// both maps is not told apart, so it is taken to fall as the slower one does.
    pub fn bias2_at(&self, units: f64, light_pass_ratio: f64) -> f64 {
        let r = self.mean_r2(units) / self.mean_r2(self.pilot_units as f64);
        self.bias2 * r * r / self.caustic_ratio(light_pass_ratio).max(1e-9)
    }

    /// How many times the render's caustic map outgrows the pilot's when the whole light
    /// pass grows `light_pass_ratio` times: no further than the scene's count allows.
    fn caustic_ratio(&self, light_pass_ratio: f64) -> f64 {
        light_pass_ratio.min(self.caustic_growth.unwrap_or(f64::INFINITY))
    }

    /// The predicted mean squared error after `units` units whose light passes are
    /// `light_pass_ratio` times the pilot's in length (1 for the iterating candidates).
    pub fn mse_at(&self, units: f64, light_pass_ratio: f64) -> f64 {
        let caustic = self.caustic_pass_variance;
        self.noise2_at(units)
            + (self.light_pass_variance - caustic) / light_pass_ratio.max(1e-9)
            + caustic / self.caustic_ratio(light_pass_ratio).max(1e-9)
            + self.bias2_at(units, light_pass_ratio)
    }

    /// The camera's (or, iterating, the whole unit's) noise variance after `units` units.
    fn noise2_at(&self, units: f64) -> f64 {
        let units = units.max(1.0);
        if self.spreads.is_empty() {
            return self.variance_per_unit * units.powf(-self.variance_rate);
        }
        // A half's difference d comes from unit deviations of about n·d, which move the
        // final mean of N units by n·d / N, and the clamp at 1 lets the pixel rise by its
        // headroom at most: d counts up to (N / n)·headroom. (Clamping the short halves
        // themselves at 1 would drop the fireflies of dark pixels that a long render keeps.)
        let n = self.pilot_units.max(1) as f64;
        let mean = self
            .spreads
            .iter()
            .map(|s| {
                (s.d as f64)
                    .min(units / n * s.headroom.max(0.0) as f64)
                    .powi(2)
            })
            .sum::<f64>()
            / self.spreads.len() as f64;
        mean / 2.0 * n / units
    }

    /// Whether this candidate's one light pass did work (pm's maps; pt's is nothing).
    fn light_pass_matters(&self) -> bool {
        !self.iterates && self.light_pass_seconds > 0.01
    }

    /// Units that fit in `seconds` of render, and the light pass's length against the
    /// pilot's. A light pass that matters (pm's) grows with the budget: a tenth for the
    /// photons and at most a fifth for the irradiance cache (`budget::photons_for`,
    /// `ic_seconds_for`), so 0.7 of it renders samples. Its caustic map, though, keeps the
    /// scene's count, so its growth bounds the caustic part of the pass's variance and the
    /// bias (`caustic_ratio`): on sds-lamp, whose error is the caustics', the pass's time
    /// ratio (≈ 20) for all of it predicted 0.0089 for pm's 0.0134.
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

/// A pilot's block means (both halves) and their noise.
struct Blocks {
    mean: Vec<[f64; 3]>,
    /// Noise variance of a block mean of the pilot (both halves).
    noise: f64,
}

impl Blocks {
    /// `m`'s block means over the pixels `keep` admits.
    fn of(m: &Measurement, keep: &[bool]) -> Blocks {
        let a = block_means(&m.halves[0], &m.blocks, keep);
        let b = block_means(&m.halves[1], &m.blocks, keep);
        let noise = mean_sq_diff(&a, &b) / 4.0;
        let mean = a
            .iter()
            .zip(&b)
            .map(|(x, y)| [0, 1, 2].map(|c| 0.5 * (x[c] + y[c])))
            .collect();
        Blocks { mean, noise }
    }
}

/// Biased candidates below which their lower median is no reference for a missed tail.
const TAIL_REFERENCES: usize = 2;

/// An unbiased pilot's missed tail: the mean square of how far its block means fall below
/// the biased candidates' lower median, less what both pilots' noise gives that one-sided
/// mean square (half of each noise variance: E[max(0, X)²] = σ²/2 for X ~ N(0, σ²)); with
/// that noise. None with fewer than [`TAIL_REFERENCES`] biased candidates.
///
/// Why: an unbiased estimator whose energy arrives in rare, large samples (S-D-S paths for a
/// path tracer or bpt) reads low in a typical short run, and its halves agree, so its noise
/// reads small. The biased candidates, which blur such light but keep its energy, show what
/// it missed. On sds-lamp bpt's blocks fell 0.025 rms below theirs (its own noise 0.0125);
/// its noise alone predicted 0.011–0.012 and the render it won reached 0.055. The deficit is
/// kept at the pilot's size for the whole budget: the missed paths arrive later as fireflies.
fn missed_tail2(u: &Blocks, biased: &[&Blocks]) -> Option<(f64, f64)> {
    if biased.len() < TAIL_REFERENCES {
        return None;
    }
    let mut v = vec![0.0; biased.len()];
    let lower_median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[(v.len() - 1) / 2]
    };
    for (k, b) in biased.iter().enumerate() {
        v[k] = b.noise;
    }
    let noise = 0.5 * (u.noise + lower_median(&mut v));
    let mut sum = 0.0;
    for (k, mu) in u.mean.iter().enumerate() {
        for (c, &u_c) in mu.iter().enumerate() {
            for (j, b) in biased.iter().enumerate() {
                v[j] = b.mean[k][c];
            }
            sum += (lower_median(&mut v) - u_c).max(0.0).powi(2);
        }
    }
    let deficit2 = sum / (3 * u.mean.len()).max(1) as f64;
    Some(((deficit2 - noise).max(0.0), noise))
}

/// Noise, cost and bias of every measured candidate; the bias against the unbiased ones,
/// and the unbiased ones' missed tail against the biased ones.
pub fn estimates(ms: &[Measurement]) -> Vec<Estimate> {
    let refs: Vec<usize> = (0..ms.len()).filter(|&i| ms[i].unbiased).collect();
    let keep = unsaturated(ms, &refs);
    let consensus = consensus(ms);
    let blocks: Vec<Blocks> = ms.iter().map(|m| Blocks::of(m, &keep)).collect();
    let biased: Vec<&Blocks> = ms
        .iter()
        .zip(&blocks)
        .filter(|(m, _)| !m.unbiased)
        .map(|(_, b)| b)
        .collect();
    let tails: Vec<Option<(f64, f64)>> = ms
        .iter()
        .zip(&blocks)
        .map(|(m, b)| m.unbiased.then(|| missed_tail2(b, &biased)).flatten())
        .collect();
    ms.iter()
        .zip(&blocks)
        .enumerate()
        .map(|(i, (m, b))| {
            // Var(A) of a half's mean: every unit's noise, and the light pass's where the
            // units share one.
            let units = m.units as f64;
            let spreads = if m.iterates {
                final_spreads(&m.halves[0], &m.halves[1], consensus.as_deref())
            } else {
                Vec::new()
            };
            let (variance_per_unit, light_pass_variance) = if m.iterates {
                // Set below: the noise the pilot's own n units have, clamped.
                (0.0, 0.0)
            } else {
                let half_variance = clamped_spread(&m.halves[0], &m.halves[1]) / 2.0;
                let camera = m.camera_variance;
                let after_n = camera * units.powf(-m.camera_rate);
                (camera, (half_variance - after_n).max(0.0))
            };
            // Against each unbiased pilot, the smallest kept: a heavy-tailed pilot's typical
            // run misses its rare large samples in the same blocks in both halves, which
            // reads as bias in the others (bpt's S-D-S paths on cornell-spheres: 3× pm's
            // true block error).
            // A reference's own missed tail is in the difference too (one-sided, as far as
            // the biased candidates agree): it is taken off with the noise.
            let against = refs
                .iter()
                .filter(|_| !m.unbiased)
                .map(|&r| {
                    let noise = b.noise + blocks[r].noise + tails[r].map_or(0.0, |t| t.0);
                    let bias2 = (mean_sq_diff(&b.mean, &blocks[r].mean) - noise).max(0.0);
                    (bias2, noise)
                })
                .min_by(|x, y| x.0.total_cmp(&y.0));
            let (bias2, bias2_noise, bias_measured) = match against {
                Some((bias2, noise)) => (bias2, noise, true),
                None => (0.0, 0.0, false),
            };
            let tail = tails[i];
            let (bias2, bias2_noise) = tail.unwrap_or((bias2, bias2_noise));
            let bias_decay = match m.radii.as_slice() {
                [r0, r1, ..] if *r0 > 0.0 && *r1 > 0.0 && r1 < r0 => {
                    ((r0 * r0) as f64 / (r1 * r1) as f64).log2()
                }
                _ => 0.0,
            };
            let mut e = Estimate {
                integrator: m.name.clone(),
                pilot_units: m.units,
                pilot_seconds: m.seconds,
                seconds_per_unit: m.seconds_per_unit,
                light_pass_seconds: m.light_pass_seconds,
                variance_per_unit,
                light_pass_variance,
                caustic_pass_variance: m
                    .caustic_variance
                    .map_or(0.0, |v| v.min(light_pass_variance)),
                variance_rate: m.camera_rate,
                bias2,
                bias2_noise,
                bias_decay,
                iterates: m.iterates,
                bias_measured,
                tail: tail.is_some_and(|(t, _)| t > 0.0),
                caustic_growth: m.caustic_growth,
                spreads,
            };
            if m.iterates {
                e.variance_per_unit = e.noise2_at(units) * units;
            }
            e
        })
        .collect()
}

/// Each pixel channel's |A − B| and headroom below the clamp: 1 − the pixel's value, read
/// from `consensus` where there is one, else from the smaller half.
fn final_spreads(a: &[[f32; 3]], b: &[[f32; 3]], consensus: Option<&[[f32; 3]]>) -> Vec<Spread> {
    a.iter()
        .zip(b)
        .enumerate()
        .flat_map(|(p, (a, b))| {
            (0..3).map(move |c| Spread {
                d: (a[c] - b[c]).abs(),
                headroom: 1.0 - consensus.map_or(a[c].min(b[c]), |m| m[p][c]),
            })
        })
        .collect()
}

/// Candidates below which the pilots' median is no consensus.
const CONSENSUS_MIN: usize = 3;

/// Per pixel and channel, the median over the candidates of their pilot means: what the
/// pixel converges to, as robust to one pilot's firefly as to another's missing it. A
/// firefly adds its mean to the pixel (a half of n units reading X/n moves the pixel by about
/// X/2n over a long render), which can saturate it; the smaller half, which missed it, reads
/// the pixel without that and counted its spread in full where the clamp will remove it.
fn consensus(ms: &[Measurement]) -> Option<Vec<[f32; 3]>> {
    if ms.len() < CONSENSUS_MIN {
        return None;
    }
    let pixels: Vec<Vec<[f32; 3]>> = ms.iter().map(|m| m.pixels()).collect();
    let n_px = pixels[0].len();
    if pixels.iter().any(|p| p.len() != n_px) {
        return None;
    }
    let mut v = vec![0.0f32; ms.len()];
    Some(
        (0..n_px)
            .map(|p| {
                [0, 1, 2].map(|c| {
                    for (k, px) in pixels.iter().enumerate() {
                        v[k] = px[p][c];
                    }
                    v.sort_by(f32::total_cmp);
                    let m = v.len() / 2;
                    if v.len() % 2 == 1 {
                        v[m]
                    } else {
                        0.5 * (v[m - 1] + v[m])
                    }
                })
            })
            .collect(),
    )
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

#[cfg(test)]
mod tests {
    use super::*;

    /// An unbiased iterating candidate's pilot: halves of `n` units, one block.
    fn pilot(halves: [Vec<[f32; 3]>; 2], n: u32) -> Measurement {
        Measurement {
            name: "bpt".into(),
            unbiased: true,
            iterates: true,
            units: n,
            seconds_per_unit: 1.0,
            light_pass_seconds: 0.0,
            seconds: 1.0,
            blocks: vec![halves[0].len()],
            halves,
            camera_variance: 0.0,
            camera_rate: 1.0,
            radii: Vec::new(),
            caustic_growth: None,
            caustic_map: false,
            caustic_variance: None,
        }
    }

    /// Its estimate.
    fn iterating(halves: [Vec<[f32; 3]>; 2], n: u32) -> Estimate {
        estimates(&[pilot(halves, n)]).remove(0)
    }

    /// pm's light pass grows with the budget, its caustic map no further than the scene's
    /// count: the caustic map's growth bounds how far the caustic part of the pass's variance
    /// (and the bias) falls, the rest falls with the whole pass.
    #[test]
    fn the_caustic_map_bounds_how_far_its_part_of_the_light_pass_falls() {
        let mut e = iterating([vec![[0.1; 3]; 4], vec![[0.1; 3]; 4]], 4);
        e.iterates = false;
        e.light_pass_seconds = 1.0;
        e.seconds_per_unit = 0.5;
        // 0.3 of 100 s over a 1 s pilot pass; 0.7 of them render 140 units.
        assert_eq!(e.units_for(100.0), (140.0, 30.0));
        e.light_pass_variance = 3.0;
        e.bias2 = 1.0;
        let close = |x: f64, want: f64| (x - want).abs() < 1e-12;
        // No caustic map: all of it falls 30×.
        assert!(close(e.mse_at(140.0, 30.0), 3.0 / 30.0 + 1.0 / 30.0));
        // A caustic map that grows 10× holding a third of the variance.
        e.caustic_growth = Some(10.0);
        e.caustic_pass_variance = 1.0;
        assert!(close(
            e.mse_at(140.0, 30.0),
            2.0 / 30.0 + 1.0 / 10.0 + 1.0 / 10.0
        ));
        // One that could grow 50× grows as the pass does.
        e.caustic_growth = Some(50.0);
        assert!(close(e.mse_at(140.0, 30.0), 3.0 / 30.0 + 1.0 / 30.0));
    }

    /// An unbiased pilot whose blocks all read 0.1 below three biased ones that agree has a
    /// missed tail of 0.1² (its halves agree: no noise to take off), and that deficit is
    /// not read as the biased ones' bias. Reading above them is no tail (one-sided), and
    /// with one biased candidate there is no reference for a tail: its bias is the 0.1².
    #[test]
    fn an_unbiased_pilot_that_reads_low_has_a_missed_tail_not_read_as_the_others_bias() {
        let at = |v: f32, name: &str, unbiased: bool| Measurement {
            name: name.into(),
            unbiased,
            blocks: vec![16; 10],
            ..pilot([vec![[v; 3]; 160], vec![[v; 3]; 160]], 4)
        };
        let biased = |v: f32| [at(v, "ppm", false), at(v, "vcm", false), at(v, "pm", false)];
        let close = |x: f64, want: f64| (x - want).abs() < 1e-6 * want.max(1e-6);
        let mut ms = vec![at(0.4, "bpt", true)];
        ms.extend(biased(0.5));
        let es = estimates(&ms);
        assert!(es[0].tail && close(es[0].bias2, 0.01), "{:?}", es[0]);
        assert!(es[1..].iter().all(|e| e.bias2 < 1e-12 && !e.tail), "{es:?}");
        let mut ms = vec![at(0.6, "bpt", true)];
        ms.extend(biased(0.5));
        let es = estimates(&ms);
        assert!(!es[0].tail && es[0].bias2 == 0.0, "{:?}", es[0]);
        assert!(es[1..].iter().all(|e| close(e.bias2, 0.01)), "{es:?}");
        let es = estimates(&[at(0.4, "bpt", true), at(0.5, "ppm", false)]);
        assert!(!es[0].tail && close(es[1].bias2, 0.01), "{es:?}");
    }

    /// With three pilots or more the headroom is read from their median: a firefly in a
    /// pixel the others read as saturated counts nothing (the final clamp removes it), one in
    /// a pixel the others read as dark counts as if the smaller half had said so.
    #[test]
    fn the_pilots_median_says_where_the_clamp_will_act() {
        let n = 4u32;
        let with = |others: f32| {
            let mut a = vec![[0.1f32; 3]; 100];
            a[0] = [5.0; 3];
            let firefly = pilot([a, vec![[0.1f32; 3]; 100]], n);
            let mut calm = vec![[0.1f32; 3]; 100];
            calm[0] = [others; 3];
            let other = |name: &str| Measurement {
                name: name.into(),
                halves: [calm.clone(), calm.clone()],
                ..firefly.clone()
            };
            let ms = [firefly.clone(), other("pt"), other("vcm")];
            estimates(&ms).remove(0).mse_at(1000.0, 1.0)
        };
        assert_eq!(with(1.5), 0.0, "a saturated pixel keeps no spread");
        let full = (4.9f64).powi(2) / 100.0 / 2.0 * n as f64 / 1000.0;
        let got = with(0.1);
        assert!((got - full).abs() < 1e-6 * full, "{got} against {full}");
    }

    /// A dark pixel whose half A caught a firefly: a long render's mean keeps it (up to the
    /// clamp of N units), so it counts beyond 1 for large N, and by the cap for small N.
    #[test]
    fn a_firefly_counts_as_the_final_clamp_sees_it() {
        let (n, dark, spike) = (4u32, 0.1f32, 5.0f32);
        let mut a = vec![[dark; 3]; 100];
        let b = a.clone();
        a[0] = [spike; 3];
        let e = iterating([a, b], n);
        let d2 = ((spike - dark) as f64).powi(2);
        // Per pixel and channel, the mean of d² over the 100 pixels, /2 · n per unit.
        let full = d2 / 100.0 / 2.0 * n as f64;
        for units in [100.0, 1000.0] {
            let got = e.mse_at(units, 1.0);
            assert!((got - full / units).abs() < 1e-9 * full, "{got} at {units}");
        }
        // N = 8: d counts up to (N / n)·headroom = 2 · 0.9.
        let capped = 1.8f64.powi(2) / 100.0 / 2.0 * n as f64 / 8.0;
        let got = e.mse_at(8.0, 1.0);
        assert!(
            (got - capped).abs() < 1e-6 * capped,
            "{got} against {capped}"
        );
        // A pixel bright in both halves is clamped: no spread.
        let e = iterating([vec![[3.0; 3]; 10], vec![[2.0; 3]; 10]], n);
        assert_eq!(e.mse_at(100.0, 1.0), 0.0);
    }
}
