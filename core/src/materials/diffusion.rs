//! Radial profiles Rd(r) of a homogeneous half-space under a smooth dielectric boundary: the
//! exitance at distance r from where unit flux entered (per area unit²), for `subsurface`.
//!
//! Two multiple-scattering models and one single-scattering term, all for light entering at
//! normal incidence (the profile is radial; the entry angle is in the BSSRDF's Ft(wi)):
//! - the classical dipole (Jensen et al. 2001): one source at depth 1/σt′ and its mirror image
//!   about the extrapolated boundary, the exitance read from the flux alone;
//! - photon beam diffusion (Habel et al. 2013, with d'Eon's "better dipole" boundary): a
//!   dipole for every depth t of the first scattering, weighted by σt′ e^(−σt′ t) along the
//!   refracted beam, the exitance read from fluence and flux through the Fresnel boundary;
//! - single scattering, integrated exactly along the refracted beam (its first scattering
//!   event seen through the boundary from the exit point), added to either when a material's
//!   `Single` is `Profile`. The default (`Lights`) leaves it out of the table: `pm` samples
//!   single scattering toward the lights at its camera hits instead
//!   (`integrators/subsurface.rs`), which follows the light's incidence.
//!
//! The profile is tabulated once per material, per channel, on a logarithmic grid of r
//! spanning 10⁻⁴ to 10⁴ mean free paths, with its running integral ∫₀^r Rd 2πr dr, so that
//! `rd`, `rd_disk` and `rd_total` are lookups whichever model made it. The dipole's closed
//! forms are the table's test (`table_matches_the_dipoles_closed_forms`).

use super::fresnel::fresnel_dielectric;
use crate::math::{exp_rgb, INV_PI};
use crate::Rgb;
use serde::{Deserialize, Serialize};

/// The classical dipole of one medium (per RGB channel), in inverse scene units.
#[derive(Clone, Debug, PartialEq)]
pub struct Dipole {
    /// Reduced albedo α' = σs' / σt'.
    pub alpha: Rgb,
    /// Effective transport coefficient σtr = √(3 σa σt').
    pub sigma_tr: Rgb,
    /// Depths of the real and the virtual source.
    pub zr: Rgb,
    pub zv: Rgb,
}

/// Internal diffuse Fresnel reflectance of a boundary of relative index η (inside over
/// outside), Jensen et al. 2001's fit.
pub fn fdr_internal(eta: f32) -> f32 {
    -1.440 / (eta * eta) + 0.710 / eta + 0.668 + 0.0636 * eta
}

impl Dipole {
    /// `sigma_a` and the reduced scattering `sigma_s_prime` = σs (1 − g).
    pub fn new(sigma_a: Rgb, sigma_s_prime: Rgb, eta: f32) -> Dipole {
        let fdr = fdr_internal(eta);
        let a = (1.0 + fdr) / (1.0 - fdr);
        let sigma_t = sigma_a + sigma_s_prime;
        let alpha = sigma_s_prime / sigma_t;
        let sigma_tr = (3.0 * sigma_a * sigma_t).powf(0.5);
        let zr = Rgb::ONE / sigma_t;
        let zv = zr * (1.0 + 4.0 / 3.0 * a);
        Dipole {
            alpha,
            sigma_tr,
            zr,
            zv,
        }
    }

    /// Rd(r).
    pub fn rd(&self, r2: f32) -> Rgb {
        let term = |z: Rgb| {
            let d = (Rgb::splat(r2) + z * z).powf(0.5);
            let s = self.sigma_tr * d;
            z * (Rgb::ONE + s) * exp_rgb(-s) / (d * d * d)
        };
        self.alpha * (0.25 * INV_PI) * (term(self.zr) + term(self.zv))
    }

    /// ∫ Rd(r) 2πr dr = (α'/2) (e^(−σtr zr) + e^(−σtr zv)).
    pub fn rd_total(&self) -> Rgb {
        0.5 * self.alpha * (exp_rgb(-self.sigma_tr * self.zr) + exp_rgb(-self.sigma_tr * self.zv))
    }

    /// ∫₀^ρ Rd(r) 2πr dr = (α'/2) Σ_z (e^(−σtr z) − z e^(−σtr d) / d), d = √(ρ² + z²).
    pub fn rd_disk(&self, rho2: f32) -> Rgb {
        let term = |z: Rgb| {
            let d = (Rgb::splat(rho2) + z * z).powf(0.5);
            exp_rgb(-self.sigma_tr * z) - z * exp_rgb(-self.sigma_tr * d) / d
        };
        0.5 * self.alpha * (term(self.zr) + term(self.zv))
    }
}

/// Where single scattering comes from (a material's `single_scattering`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Single {
    /// Sampled toward the lights at each camera hit (`pm`); the profile is multiple
    /// scattering alone.
    #[default]
    Lights,
    /// The profile's normal-incidence term, summed over the point cloud.
    Profile,
    /// Not added.
    None,
}

/// Which multiple-scattering model a profile tabulates (a material's `profile`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Model {
    /// Photon beam diffusion (Habel et al. 2013).
    #[default]
    Beam,
    /// The classical dipole (Jensen et al. 2001).
    Dipole,
}

/// One channel's medium, in inverse scene units (σs unreduced; g the phase function's
/// mean cosine).
#[derive(Clone, Copy, Debug)]
pub struct Medium {
    pub sigma_a: f64,
    pub sigma_s: f64,
    pub g: f64,
    pub eta: f64,
}

/// Grid points per channel: 8 decades at 64 per decade (linear interpolation of ln Rd in
/// ln r then reads within 0.2% where Rd is above 10⁻⁶ of its peak).
const GRID: usize = 513;
const DECADES: f64 = 8.0;
/// The grid starts this many mean free paths from the entry point.
const FIRST_MFP: f64 = 1e-4;

/// A tabulated radial profile (per channel).
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    channels: [Channel; 3],
}

#[derive(Clone, Debug, PartialEq)]
struct Channel {
    /// ln r of the first grid point and 1 / the grid's step in ln r.
    ln_r0: f32,
    inv_step: f32,
    /// ln Rd(r_k) and ln ∫₀^(r_k) Rd 2πr dr.
    ln_rd: Vec<f32>,
    ln_disk: Vec<f32>,
    total: f32,
    /// ∫ Rss 2πr dr, whether or not the table holds single scattering.
    single_total: f32,
}

impl Profile {
    /// The profile of `model` (plus single scattering if `single`) for one medium per channel.
    pub fn new(media: [Medium; 3], model: Model, single: bool) -> Profile {
        Profile {
            channels: media.map(|m| Channel::new(m, model, single)),
        }
    }

    fn each(&self, f: impl Fn(&Channel) -> f32) -> Rgb {
        Rgb::new(
            f(&self.channels[0]),
            f(&self.channels[1]),
            f(&self.channels[2]),
        )
    }

    /// Rd(r), r² = `r2`: at the grid's first point inside it, zero past its last.
    pub fn rd(&self, r2: f32) -> Rgb {
        let ln_r = 0.5 * r2.max(1e-37).ln();
        self.each(|c| c.rd(ln_r))
    }

    /// ∫₀^ρ Rd(r) 2πr dr, ρ² = `rho2`: what a disk of radius ρ around the entry point sends out
    /// per unit flux entering.
    pub fn rd_disk(&self, rho2: f32) -> Rgb {
        let ln_r = 0.5 * rho2.max(1e-37).ln();
        self.each(|c| c.disk(ln_r))
    }

    /// ∫ Rd(r) 2πr dr: the medium's total diffuse reflectance at normal incidence.
    pub fn rd_total(&self) -> Rgb {
        self.each(|c| c.total)
    }

    /// ∫ Rss(r) 2πr dr: single scattering's share at normal incidence, tabulated or not.
    pub fn single_total(&self) -> Rgb {
        self.each(|c| c.single_total)
    }
}

impl Channel {
    fn new(m: Medium, model: Model, single: bool) -> Channel {
        let sigma_tp = m.sigma_a + m.sigma_s * (1.0 - m.g);
        let step = DECADES * std::f64::consts::LN_10 / (GRID - 1) as f64;
        let ln_r0 = (FIRST_MFP / sigma_tp).ln();
        let moments = fresnel_moments(m.eta);
        let dipole = Dipole::new(
            Rgb::splat(m.sigma_a as f32),
            Rgb::splat((m.sigma_s * (1.0 - m.g)) as f32),
            m.eta as f32,
        );
        let radius = |k: usize| (ln_r0 + k as f64 * step).exp();
        let ss: Vec<f64> = (0..GRID)
            .map(|k| single_scattering(&m, radius(k)))
            .collect();
        let rd: Vec<f64> = (0..GRID)
            .map(|k| {
                let r = radius(k);
                let ms = match model {
                    Model::Dipole => dipole.rd((r * r) as f32).x as f64,
                    Model::Beam => beam_multiple(&m, moments, r),
                };
                ms + if single { ss[k] } else { 0.0 }
            })
            .collect();
        // Running integral by the trapezoid rule in ln r (dA = 2πr² d ln r); inside the
        // first point Rd is taken as constant.
        let running = |rd: &[f64]| {
            let g = |k: usize| rd[k] * 2.0 * std::f64::consts::PI * radius(k) * radius(k);
            let mut c = std::f64::consts::PI * radius(0) * radius(0) * rd[0];
            let mut disk = vec![c];
            for k in 1..GRID {
                c += 0.5 * step * (g(k - 1) + g(k));
                disk.push(c);
            }
            disk
        };
        let disk = running(&rd);
        let c = disk[GRID - 1];
        let single_total = running(&ss)[GRID - 1];
        let ln = |v: f64| (v.max(1e-300).ln()) as f32;
        Channel {
            ln_r0: ln_r0 as f32,
            inv_step: (1.0 / step) as f32,
            ln_rd: rd.iter().map(|&v| ln(v)).collect(),
            ln_disk: disk.iter().map(|&v| ln(v)).collect(),
            total: c as f32,
            single_total: single_total as f32,
        }
    }

    /// Linear interpolation in (ln r, ln v): profiles are power laws times exponentials.
    fn lookup(&self, table: &[f32], ln_r: f32) -> Option<f32> {
        let u = (ln_r - self.ln_r0) * self.inv_step;
        // Past the grid, or NaN.
        if u.is_nan() || u >= (GRID - 1) as f32 {
            return None;
        }
        let u = u.max(0.0);
        let k = (u as usize).min(GRID - 2);
        let t = u - k as f32;
        Some((table[k] + t * (table[k + 1] - table[k])).exp())
    }

    fn rd(&self, ln_r: f32) -> f32 {
        self.lookup(&self.ln_rd, ln_r).unwrap_or(0.0)
    }

    fn disk(&self, ln_r: f32) -> f32 {
        let u = (ln_r - self.ln_r0) * self.inv_step;
        if u < 0.0 {
            // Inside the first point, where Rd is taken as constant: the disk's area.
            return self.ln_disk[0].exp() * (2.0 * (ln_r - self.ln_r0)).exp();
        }
        self.lookup(&self.ln_disk, ln_r)
            .unwrap_or(self.total)
            .min(self.total)
    }
}

/// The first two moments of the boundary's reflectance seen from inside (with total internal
/// reflection): C1 = ∫₀¹ Fr μ dμ, C2 = ∫₀¹ Fr μ² dμ. 2 C1 is the internal diffuse reflectance.
pub fn fresnel_moments(eta: f64) -> (f64, f64) {
    let n = 4096;
    (0..n).fold((0.0, 0.0), |(c1, c2), i| {
        let mu = (i as f64 + 0.5) / n as f64;
        let fr = fresnel_dielectric(-(mu as f32), eta as f32) as f64;
        (c1 + fr * mu / n as f64, c2 + fr * mu * mu / n as f64)
    })
}

/// Henyey–Greenstein phase function of the cosine between the directions of travel.
pub fn hg(cos: f64, g: f64) -> f64 {
    let denom = 1.0 + g * g - 2.0 * g * cos;
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * denom * denom.sqrt())
}

/// Quadrature points along the beam.
const BEAM_POINTS: usize = 512;

/// Photon beam diffusion's multiple scattering at distance r:
///   Rd(r) = ∫₀^∞ σt′ e^(−σt′ t) α′² κ(t) [cφ φ(r; t) + cE E(r; t)] dt,
/// φ and E the fluence and the outward flux at the surface of a point source at depth t and
/// its image at height t + 2 ze (ze = 2D (1 + 3 C2) / (1 − 2 C1)), D = (2σa + σs′) / (3 σt′²),
/// cφ = (1 − 2 C1) / 4, cE = (1 − 3 C2) / 2, and κ = 1 − e^(−2 σt′ (dr + t)) removing the
/// part of the first scattering that single scattering accounts for (Habel et al. 2013; their
/// α′² keeps the first scattering's albedo apart from the diffusion's own).
fn beam_multiple(m: &Medium, (c1, c2): (f64, f64), r: f64) -> f64 {
    use std::f64::consts::PI;
    let sigma_sp = m.sigma_s * (1.0 - m.g);
    let sigma_tp = m.sigma_a + sigma_sp;
    let alpha_p = sigma_sp / sigma_tp;
    let d_coef = (2.0 * m.sigma_a + sigma_sp) / (3.0 * sigma_tp * sigma_tp);
    let sigma_tr = (m.sigma_a / d_coef).sqrt();
    let ze = 2.0 * d_coef * (1.0 + 3.0 * c2) / (1.0 - 2.0 * c1);
    let (c_phi, c_e) = (0.25 * (1.0 - 2.0 * c1), 0.5 * (1.0 - 3.0 * c2));
    // Midpoints in ln t from well inside both r and a mean free path to 60 of them.
    let lo = (1e-3 * r.min(1.0 / sigma_tp)).ln();
    let hi = (60.0 / sigma_tp).ln();
    let h = (hi - lo) / BEAM_POINTS as f64;
    (0..BEAM_POINTS)
        .map(|i| {
            let t = (lo + (i as f64 + 0.5) * h).exp();
            let zv = t + 2.0 * ze;
            let dr = (r * r + t * t).sqrt();
            let dv = (r * r + zv * zv).sqrt();
            let (er, ev) = ((-sigma_tr * dr).exp(), (-sigma_tr * dv).exp());
            let phi = (er / dr - ev / dv) / (4.0 * PI * d_coef);
            let flux = (t * (1.0 + sigma_tr * dr) * er / (dr * dr * dr)
                + zv * (1.0 + sigma_tr * dv) * ev / (dv * dv * dv))
                / (4.0 * PI);
            let kappa = 1.0 - (-2.0 * sigma_tp * (dr + t)).exp();
            let density = sigma_tp * (-sigma_tp * t).exp();
            density * alpha_p * alpha_p * kappa * (c_phi * phi + c_e * flux) * t * h
        })
        .sum()
}

/// Single scattering at distance r, exactly for a beam entering at normal incidence: the
/// first scattering at depth t (density σs e^(−σt t)) sends toward the exit point at distance
/// d = √(r² + t²), which it reaches attenuated by e^(−σt d), under cos θ = t/d, and leaves
/// through the boundary by 1 − Fr(θ); below t = r √(η² − 1) it is totally reflected:
///   Rss(r) = ∫_(r√(η²−1))^∞ σs e^(−σt (t + d)) p(−t/d) (t/d) (1 − Fr(t/d)) / d² dt.
fn single_scattering(m: &Medium, r: f64) -> f64 {
    let sigma_t = m.sigma_a + m.sigma_s;
    let t_crit = r * (m.eta * m.eta - 1.0).max(0.0).sqrt();
    // Midpoints in ln t over the 40 mean free paths past the critical depth.
    let lo = t_crit.max(1e-6 * r).ln();
    let hi = (t_crit + 40.0 / sigma_t).ln();
    let h = (hi - lo) / BEAM_POINTS as f64;
    (0..BEAM_POINTS)
        .map(|i| {
            let t = (lo + (i as f64 + 0.5) * h).exp();
            let d = (r * r + t * t).sqrt();
            let cos = t / d;
            let ft = 1.0 - fresnel_dielectric(-(cos as f32), m.eta as f32) as f64;
            m.sigma_s * (-sigma_t * (t + d)).exp() * hg(-cos, m.g) * cos * ft / (d * d) * t * h
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn medium(sigma_a: f64, sigma_s: f64, g: f64) -> [Medium; 3] {
        [Medium {
            sigma_a,
            sigma_s,
            g,
            eta: 1.3,
        }; 3]
    }

    /// The profile's numeric integral ∫ Rd 2πr dr equals the closed form, for media from
    /// nearly transparent to nearly black.
    #[test]
    fn rd_integrates_to_its_total() {
        for (sa, ss) in [(0.0021, 2.19), (0.5, 0.5), (1e-4, 7.0), (1.45, 0.03)] {
            let d = Dipole::new(Rgb::splat(sa), Rgb::splat(ss), 1.3);
            // r = e^t, dr = r dt: the profile spans decades.
            // Out to where e^(−σtr r) has fallen by e^(−40), well past both sources' depths.
            let far = 40.0 / d.sigma_tr.x as f64 + 10.0 * d.zv.x as f64;
            let (t0, t1, n) = (-14.0f64, far.ln(), 200_000);
            let h = (t1 - t0) / n as f64;
            let sum: f64 = (0..n)
                .map(|i| {
                    let r = (t0 + (i as f64 + 0.5) * h).exp();
                    d.rd((r * r) as f32).x as f64 * 2.0 * std::f64::consts::PI * r * r * h
                })
                .sum();
            let want = d.rd_total().x as f64;
            // The disk integral at a radius inside the profile's width, numerically.
            let rho = 2.0 * d.zv.x as f64;
            let inner: f64 = (0..n)
                .map(|i| {
                    let r = (t0 + (i as f64 + 0.5) * h).exp();
                    if r > rho {
                        return 0.0;
                    }
                    d.rd((r * r) as f32).x as f64 * 2.0 * std::f64::consts::PI * r * r * h
                })
                .sum();
            let disk = d.rd_disk((rho * rho) as f32).x as f64;
            assert!(
                (inner - disk).abs() < 2e-3 * disk,
                "σa {sa} σs' {ss}: ∫ to ρ = {inner}, closed form {disk}"
            );
            assert!(
                (sum - want).abs() < 2e-3 * want,
                "σa {sa} σs' {ss}: ∫ = {sum}, closed form {want}"
            );
        }
    }

    /// The dipole tabulated reads its own closed forms: Rd within 0.2% wherever it is above
    /// 10⁻⁶ of its peak, the disk integral and the total within 0.2%.
    #[test]
    fn table_matches_the_dipoles_closed_forms() {
        for (sa, ss) in [
            (0.0021, 2.19),
            (0.5, 0.5),
            (1e-4, 7.0),
            (1.45, 0.03),
            (0.0, 20.0),
        ] {
            let p = Profile::new(medium(sa, ss, 0.0), Model::Dipole, false);
            let d = Dipole::new(Rgb::splat(sa as f32), Rgb::splat(ss as f32), 1.3);
            let peak = d.rd(0.0).x;
            let mfp = 1.0 / (sa + ss) as f32;
            for k in 0..400 {
                let r = mfp * 10f32.powf(-3.5 + 7.0 * k as f32 / 399.0);
                let (want, got) = (d.rd(r * r).x, p.rd(r * r).x);
                if want > 1e-6 * peak {
                    assert!(
                        (got / want - 1.0).abs() < 2e-3,
                        "σa {sa} σs {ss}: Rd({r}) = {got}, closed form {want}"
                    );
                }
                // The closed form in f64: in f32 it cancels near the centre (d ≈ z).
                let disk = |z: f32| {
                    let (z, s, rr) = (z as f64, d.sigma_tr.x as f64, r as f64);
                    let dd = (rr * rr + z * z).sqrt();
                    (-s * z).exp() - z * (-s * dd).exp() / dd
                };
                let want = (0.5 * d.alpha.x as f64 * (disk(d.zr.x) + disk(d.zv.x))) as f32;
                let got = p.rd_disk(r * r).x;
                if want > 1e-9 {
                    assert!(
                        (got / want - 1.0).abs() < 2e-3,
                        "σa {sa} σs {ss}: disk({r}) = {got}, closed form {want}"
                    );
                }
            }
            let (want, got) = (d.rd_total().x, p.rd_total().x);
            assert!(
                (got / want - 1.0).abs() < 2e-3,
                "σa {sa} σs {ss}: total {got}, closed form {want}"
            );
        }
    }

    /// 2 C1 is the internal diffuse reflectance that Jensen et al. fit (within their fit's
    /// stated accuracy).
    #[test]
    fn first_fresnel_moment_is_the_internal_diffuse_reflectance() {
        for eta in [1.2f32, 1.3, 1.5] {
            let (c1, _) = fresnel_moments(eta as f64);
            let fit = fdr_internal(eta) as f64;
            assert!(
                (2.0 * c1 - fit).abs() < 0.01,
                "η {eta}: 2 C1 = {}, fit {fit}",
                2.0 * c1
            );
        }
    }

    /// Single scattering against a Monte Carlo estimate of the same integral in the
    /// half-space: photons enter at normal incidence, scatter once at an exponential depth
    /// into a direction from the phase function, and leave through the boundary's
    /// transmittance; the exitance per annulus is their count / area.
    #[test]
    fn single_scattering_matches_a_monte_carlo_half_space() {
        use crate::rng::{Domain, Rng};
        for g in [0.0, 0.6] {
            let m = Medium {
                sigma_a: 0.2,
                sigma_s: 0.8,
                g,
                eta: 1.3,
            };
            let n = 2_000_000u64;
            let edges = [0.0f64, 0.3, 0.6, 1.0, 1.5, 2.5];
            let (mut counts, mut squares) = ([0.0f64; 5], [0.0f64; 5]);
            for i in 0..n {
                let mut rng = Rng::keyed(7, Domain::Subsurface, 0, 99, i);
                // First interaction at depth t, a scattering with probability σs/σt.
                let t = -(1.0 - rng.f32() as f64).ln() / (m.sigma_a + m.sigma_s);
                let w = m.sigma_s / (m.sigma_a + m.sigma_s);
                // Direction after scattering: cos to the travel direction (0, 0, −1) by HG.
                let u1 = rng.f32() as f64;
                let cos = if g == 0.0 {
                    1.0 - 2.0 * u1
                } else {
                    let s = (1.0 - g * g) / (1.0 - g + 2.0 * g * u1);
                    (1.0 + g * g - s * s) / (2.0 * g)
                };
                // Travel direction z component (up is +z): −cos.
                let up = -cos;
                if up <= 0.0 {
                    continue;
                }
                let sin = (1.0 - up * up).max(0.0).sqrt();
                let path = t / up;
                let survive = (-(m.sigma_a + m.sigma_s) * path).exp();
                let ft = 1.0 - fresnel_dielectric(-(up as f32), 1.3) as f64;
                let r = path * sin;
                if let Some(b) = (0..5).find(|&b| edges[b] <= r && r < edges[b + 1]) {
                    counts[b] += w * survive * ft;
                    squares[b] += (w * survive * ft).powi(2);
                }
            }
            for b in 0..5 {
                let area = std::f64::consts::PI * (edges[b + 1].powi(2) - edges[b].powi(2));
                let mc = counts[b] / n as f64 / area;
                // The profile's mean over the annulus, by the midpoint rule in r.
                let k = 400;
                let mut s = 0.0;
                for j in 0..k {
                    let r = edges[b] + (j as f64 + 0.5) / k as f64 * (edges[b + 1] - edges[b]);
                    s += single_scattering(&m, r) * 2.0 * std::f64::consts::PI * r;
                }
                let want = s * (edges[b + 1] - edges[b]) / k as f64 / area;
                let sigma = squares[b].sqrt() / n as f64 / area;
                assert!(
                    (mc - want).abs() < 4.0 * sigma,
                    "g {g} r ∈ [{}, {}): Monte Carlo {mc} ± {sigma}, profile {want}",
                    edges[b],
                    edges[b + 1]
                );
            }
        }
    }
}
