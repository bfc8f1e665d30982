//! Counter-based random streams. Every random number in a render derives from a
//! key (seed, domain, index, sample), never from shared state, so results do not
//! depend on thread count or scheduling order.

/// SplitMix64's finaliser: a bijective, well-mixed 64-bit hash.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// What a stream is used for; keeps streams of different passes disjoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Domain {
    Camera = 1,
    GlobalPhotons = 2,
    CausticPhotons = 3,
    IrradianceCache = 4,
    LightPaths = 5,
    Subsurface = 6,
    Test = 99,
}

/// How camera samples draw their numbers: independent hash streams, or a padded,
/// Owen-scrambled Sobol sequence (Burley 2020) per pixel, which stratifies each sampling
/// event's dimensions across the pixel's samples. Both are unbiased; Sobol converges faster
/// on smooth integrands (pixel footprint, soft shadows, gather directions).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SamplerKind {
    Independent,
    #[default]
    Sobol,
}

/// A random stream keyed by (seed, domain, index, sample). Camera streams may also carry a
/// per-pixel Sobol sequence (see [`Rng::camera`]); then `f32` draws come from it.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    qmc: Option<Qmc>,
}

/// Padding: each sampling event takes a fresh 4-D set, the first four Sobol dimensions
/// under a seed of its own (the index shuffle decorrelates sets), so depth is unlimited.
#[derive(Clone, Debug)]
struct Qmc {
    index: u32,
    key: u64,
    set: u32,
    used: u8,
    cache: [f32; 4],
}

impl Rng {
    pub fn new(seed: u64, domain: Domain, index: u64, sample: u64) -> Self {
        Self::keyed(seed, domain, 0, index, sample)
    }

    /// The stream of (seed, domain, iteration, index, sample). Iteration 0 is `new`'s stream,
    /// so one-iteration renders keep the images they had before iterations existed.
    pub fn keyed(seed: u64, domain: Domain, iteration: u32, index: u64, sample: u64) -> Self {
        let mut k = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
        k = mix64(k ^ (domain as u64).wrapping_mul(0xd6e8_feb8_6659_fd93));
        if iteration > 0 {
            k = mix64(k ^ (iteration as u64).wrapping_mul(0xe703_7ed1_a0b4_28db));
        }
        k = mix64(k ^ index);
        k = mix64(k ^ sample.wrapping_mul(0xa076_1d64_78bd_642f));
        Rng {
            state: k,
            qmc: None,
        }
    }

    /// Camera sample `sample` of pixel `pixel`: with Sobol, point `iteration·spp + sample` of
    /// the pixel's sequence (iterations continue it). The sequence's scramble is keyed by
    /// (seed, pixel) alone; points past 2^16 move to a fresh scramble per block of 2^16.
    pub fn camera(
        kind: SamplerKind,
        seed: u64,
        iteration: u32,
        pixel: u64,
        sample: u32,
        spp: u32,
    ) -> Self {
        let mut rng = Self::keyed(seed, Domain::Camera, iteration, pixel, sample as u64);
        if kind == SamplerKind::Sobol {
            let global = iteration as u64 * spp as u64 + sample as u64;
            let mut key = mix64(seed ^ 0x5851_f42d_4c95_7f2d);
            key = mix64(key ^ pixel);
            key = mix64(key ^ (global >> 16));
            rng.qmc = Some(Qmc {
                index: (global & 0xffff) as u32,
                key,
                set: u32::MAX,
                used: 4,
                cache: [0.0; 4],
            });
        }
        rng
    }

    /// Starts a new sampling event: the next draws come from a fresh 4-D set, so an event's
    /// dimensions are stratified together whatever earlier events consumed. (No effect on
    /// independent streams.)
    #[inline]
    pub fn begin_event(&mut self) {
        if let Some(q) = &mut self.qmc {
            q.used = 4;
        }
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.state)
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn f32(&mut self) -> f32 {
        if let Some(q) = &mut self.qmc {
            if q.used == 4 {
                q.set = q.set.wrapping_add(1);
                let seed = mix64(q.key ^ (q.set as u64).wrapping_mul(0xd1b5_4a32_d192_ed03));
                q.cache = sobol_burley::sample_4d(q.index, 0, seed as u32);
                q.used = 0;
            }
            let u = q.cache[q.used as usize];
            q.used += 1;
            return u;
        }
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    #[inline]
    pub fn vec2(&mut self) -> glam::Vec2 {
        let x = self.f32();
        glam::Vec2::new(x, self.f32())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_keyed_and_uniform() {
        let mut r1 = Rng::new(1, Domain::Camera, 5, 0);
        let mut r2 = Rng::new(1, Domain::Camera, 5, 0);
        let mut r3 = Rng::new(1, Domain::Camera, 5, 1);
        let x1: Vec<u64> = (0..4).map(|_| r1.next_u64()).collect();
        let x2: Vec<u64> = (0..4).map(|_| r2.next_u64()).collect();
        let x3: Vec<u64> = (0..4).map(|_| r3.next_u64()).collect();
        assert_eq!(x1, x2);
        assert_ne!(x1, x3);
        // Iterations are distinct streams; iteration 0 is `new`'s.
        let mut r4 = Rng::keyed(1, Domain::Camera, 0, 5, 0);
        let mut r5 = Rng::keyed(1, Domain::Camera, 1, 5, 0);
        assert_eq!(x1, (0..4).map(|_| r4.next_u64()).collect::<Vec<_>>());
        assert_ne!(x1, (0..4).map(|_| r5.next_u64()).collect::<Vec<_>>());
        // Mean and variance of U[0,1): 1/2 and 1/12.
        let mut r = Rng::new(7, Domain::Test, 0, 0);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.f32() as f64).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.003, "mean {mean}");
        assert!((var - 1.0 / 12.0).abs() < 0.002, "var {var}");
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
    }

    /// The first two draws of an event for samples 0..n of one pixel.
    fn event_points(iteration_split: u32, n: u32, events_before: u32) -> Vec<(f32, f32)> {
        (0..n)
            .map(|i| {
                let (it, s) = (i / iteration_split, i % iteration_split);
                let mut r = Rng::camera(SamplerKind::Sobol, 3, it, 77, s, iteration_split);
                for _ in 0..events_before {
                    r.begin_event();
                    r.f32();
                }
                r.begin_event();
                (r.f32(), r.f32())
            })
            .collect()
    }

    /// Every elementary interval of area 1/n holds exactly one point: a (0, m, 2)-net.
    fn assert_net(points: &[(f32, f32)]) {
        let n = points.len() as u32;
        let mut a = 1;
        while a <= n {
            let b = n / a;
            let mut cells = vec![0u32; n as usize];
            for &(x, y) in points {
                let cx = ((x * a as f32) as u32).min(a - 1);
                let cy = ((y * b as f32) as u32).min(b - 1);
                cells[(cy * a + cx) as usize] += 1;
            }
            assert!(cells.iter().all(|&c| c == 1), "{a}x{b} cells: {cells:?}");
            a *= 2;
        }
    }

    #[test]
    fn sobol_events_are_stratified_and_iterations_continue_the_sequence() {
        // The pixel position (event 0) and a later event, in one iteration of 64 samples.
        assert_net(&event_points(64, 64, 0));
        assert_net(&event_points(64, 64, 3));
        // Two iterations of 32 samples are the same 64-point net.
        assert_net(&event_points(32, 64, 1));
    }

    #[test]
    fn sobol_draws_are_uniform_across_pixels() {
        // Marginals over many pixels (each its own scramble): mean 1/2, variance 1/12, for
        // each of the first 12 draws, as for independent streams.
        let n = 20_000u64;
        for d in 0..12 {
            let xs: Vec<f64> = (0..n)
                .map(|p| {
                    let mut r = Rng::camera(SamplerKind::Sobol, 1, 0, p, (p % 7) as u32, 8);
                    for k in 0..d {
                        if k % 3 == 0 {
                            r.begin_event();
                        }
                        r.f32();
                    }
                    r.f32() as f64
                })
                .collect();
            let mean = xs.iter().sum::<f64>() / n as f64;
            let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
            // 4σ of the mean of n uniforms is 4·sqrt(1/12/n) = 0.008.
            assert!((mean - 0.5).abs() < 0.008, "draw {d}: mean {mean}");
            assert!((var - 1.0 / 12.0).abs() < 0.004, "draw {d}: var {var}");
        }
    }

    #[test]
    fn sobol_integrates_a_disk_faster_than_independent_samples() {
        // π/4 = area of the quarter disk; 256 points per pixel, 400 pixels. Independent
        // sampling's RMS error is sqrt(p(1-p)/256) = 0.0257 exactly; a scrambled net's
        // variance for an indicator with a smooth edge falls as N^-3/2 (Owen 1997), so at
        // N = 256 its RMS error is a few times smaller.
        let (n, pixels) = (256u32, 400u64);
        let p = std::f64::consts::FRAC_PI_4;
        let rms = |kind: SamplerKind| {
            let mse: f64 = (0..pixels)
                .map(|px| {
                    let hits = (0..n)
                        .filter(|&s| {
                            let mut r = Rng::camera(kind, 9, 0, px, s, n);
                            let (x, y) = (r.f32(), r.f32());
                            x * x + y * y < 1.0
                        })
                        .count();
                    (hits as f64 / n as f64 - p).powi(2)
                })
                .sum::<f64>()
                / pixels as f64;
            mse.sqrt()
        };
        let independent = rms(SamplerKind::Independent);
        let sobol = rms(SamplerKind::Sobol);
        let theory = (p * (1.0 - p) / n as f64).sqrt();
        // The independent figure checks the harness: within 15% of theory (400 pixels).
        assert!(
            (independent / theory - 1.0).abs() < 0.15,
            "{independent} vs {theory}"
        );
        // Measured: 0.26× (deterministic); independent streams give 1.0×.
        assert!(
            sobol < 0.4 * theory,
            "sobol {sobol} vs independent {theory}"
        );
    }
}
