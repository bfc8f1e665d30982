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
    Test = 99,
}

/// A random stream keyed by (seed, domain, index, sample).
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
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
        Rng { state: k }
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.state)
    }

    /// Uniform in [0, 1).
    #[inline]
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }

    #[inline]
    pub fn vec2(&mut self) -> glam::Vec2 {
        glam::Vec2::new(self.f32(), self.f32())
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
}
