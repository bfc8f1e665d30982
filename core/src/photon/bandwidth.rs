//! Choosing k, the bandwidth of a map's k-nearest estimates, from the map itself.
//!
//! k trades noise for blur, and neither shows in a camera pilot that shares one map. Both show
//! in the map: where irradiance E is smooth, a k-nearest estimate's bias is second order in its
//! radius, c·r², and the disk holding k photons has area ∝ k, so bias(k) ≈ b·k; its relative
//! variance is 1/n for the n photons it counts (Poisson photons of equal flux). Nested estimates
//! around one point at k and 2k then differ by
//!
//! Δ = E₂ₖ − Eₖ ≈ bias(2k) − bias(k) = bias(k),
//!
//! plus noise of variance E²·(1/nₖ − 1/n₂ₖ) (the photons of the inner disk are shared; for
//! nested Poisson disks of areas A₁ ⊂ A₂, Var(N₂/A₂ − N₁/A₁) = λ(1/A₁ − 1/A₂)). Over query
//! points, bias²(k) ≈ mean(Δ²) − mean(E²(1/nₖ − 1/n₂ₖ)) and Var(k) ≈ mean(E²/nₖ); the chosen k
//! minimises their sum, the map's own mean squared error. Query points are photons of the map
//! (evenly spread in tree order), so the map is judged where its light lands.
//!
//! Where E has an edge (a caustic's rim, a shadow) bias is first order, ∝ √k, and Δ holds only
//! (√2 − 1) of it: the choice leans to larger k there. The estimate is the one the renderer
//! uses (boundary photon left out, normals compatible), without the cone filter.

use super::compatible;
use super::kdtree::{KdTree, Neighbor};
use crate::math::luminance;
use rayon::prelude::*;
use std::f32::consts::PI;

/// Candidate k values, each compared with its double.
pub const CANDIDATES: [usize; 6] = [10, 20, 40, 80, 160, 320];
/// Query points per map.
const QUERIES: usize = 2048;

/// One candidate's measured error, relative to the mean estimate (so maps compare).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct KError {
    pub k: usize,
    /// Relative bias, √(bias²) / mean E.
    pub bias: f64,
    /// Relative noise, √Var / mean E.
    pub noise: f64,
}

/// The choice for one map and what it was chosen from.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct KChoice {
    pub k: usize,
    pub candidates: Vec<KError>,
}

/// Estimates of E (luminance) and photon counts at `p` for every k of `ks` (increasing), from
/// one query for the largest.
fn nested(
    tree: &KdTree,
    p: glam::Vec3,
    n: glam::Vec3,
    ks: &[usize],
    max_r: f32,
    nb: &mut Vec<Neighbor>,
) -> Vec<(f64, f64)> {
    let kmax = *ks.last().expect("candidates");
    tree.knn(p, kmax, max_r, nb);
    nb.sort_by(|a, b| a.d2.total_cmp(&b.d2));
    ks.iter()
        .map(|&k| {
            // As the renderer's estimate: the k-th photon sets the radius and is left out;
            // with fewer than k within the maximum radius, that radius and all of them.
            let (inside, r2) = if nb.len() >= k {
                (&nb[..k - 1], nb[k - 1].d2)
            } else {
                (&nb[..], max_r * max_r)
            };
            let (mut sum, mut count) = (0.0f64, 0.0f64);
            for x in inside {
                let ph = &tree.photons[x.index as usize];
                if compatible(ph, n) {
                    sum += luminance(ph.flux()) as f64;
                    count += 1.0;
                }
            }
            if r2 <= 0.0 {
                (0.0, 0.0)
            } else {
                (sum / (PI * r2) as f64, count)
            }
        })
        .collect()
}

/// The k of [`CANDIDATES`] with the smallest estimated mean squared error of `tree`'s
/// estimates within `max_r`; None for an empty map. Deterministic (fixed query points,
/// sums in point order).
pub fn choose(tree: &KdTree, max_r: f32) -> Option<KChoice> {
    if tree.is_empty() {
        return None;
    }
    let mut ks: Vec<usize> = CANDIDATES.to_vec();
    ks.push(2 * CANDIDATES[CANDIDATES.len() - 1]);
    let step = (tree.len() / QUERIES).max(1);
    let per_point: Vec<Vec<(f64, f64)>> = (0..tree.len())
        .step_by(step)
        .collect::<Vec<_>>()
        .par_iter()
        .map_init(Vec::new, |nb, &i| {
            let ph = &tree.photons[i];
            nested(tree, ph.position(), ph.normal(), &ks, max_r, nb)
        })
        .collect();
    let m = per_point.len() as f64;
    let mean_e = per_point.iter().map(|e| e[0].0).sum::<f64>() / m;
    if mean_e <= 0.0 {
        return None;
    }
    let candidates: Vec<KError> = CANDIDATES
        .iter()
        .enumerate()
        .map(|(j, &k)| {
            let (mut d2, mut d_noise, mut var) = (0.0, 0.0, 0.0);
            for e in &per_point {
                let ((ek, nk), (e2k, n2k)) = (e[j], e[j + 1]);
                if nk <= 0.0 {
                    continue;
                }
                d2 += (e2k - ek).powi(2);
                d_noise += ek * ek * (1.0 / nk - 1.0 / n2k.max(nk));
                var += ek * ek / nk;
            }
            let bias2 = ((d2 - d_noise) / m).max(0.0);
            KError {
                k,
                bias: bias2.sqrt() / mean_e,
                noise: (var / m).sqrt() / mean_e,
            }
        })
        .collect();
    let k = candidates
        .iter()
        .min_by(|a, b| {
            (a.bias.powi(2) + a.noise.powi(2)).total_cmp(&(b.bias.powi(2) + b.noise.powi(2)))
        })
        .map(|c| c.k)?;
    Some(KChoice { k, candidates })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::photon::record::Photon;
    use crate::rng::{Domain, Rng};
    use glam::Vec3;

    /// `n` photons on the plane z = 0 drawn from a normal distribution of deviation `sigma`
    /// around the origin, total flux 1: E(x) = N(x; σ) exactly.
    fn gaussian_map(n: usize, sigma: f32) -> KdTree {
        let photons = (0..n)
            .map(|i| {
                let mut rng = Rng::new(7, Domain::GlobalPhotons, i as u64, 0);
                let (u1, u2) = (rng.f32().max(1e-12), rng.f32());
                let r = sigma * (-2.0 * u1.ln()).sqrt();
                let phi = 2.0 * PI * u2;
                let p = Vec3::new(r * phi.cos(), r * phi.sin(), 0.0);
                Photon::new(p, Vec3::Z, Vec3::splat(1.0 / n as f32), Vec3::Z).unwrap()
            })
            .collect();
        KdTree::build(photons)
    }

    /// True mean squared error (relative to mean E) of each candidate at the same query
    /// points `choose` uses, against the exact irradiance.
    fn true_errors(tree: &KdTree, sigma: f32) -> Vec<(usize, f64)> {
        let exact = |p: Vec3| {
            let s2 = (sigma * sigma) as f64;
            (-(p.length_squared() as f64) / (2.0 * s2)).exp() / (2.0 * std::f64::consts::PI * s2)
        };
        let step = (tree.len() / QUERIES).max(1);
        let mut nb = Vec::new();
        let pts: Vec<Vec3> = (0..tree.len())
            .step_by(step)
            .map(|i| tree.photons[i].position())
            .collect();
        let mean_e = pts.iter().map(|&p| exact(p)).sum::<f64>() / pts.len() as f64;
        CANDIDATES
            .iter()
            .map(|&k| {
                let mse = pts
                    .iter()
                    .map(|&p| {
                        let e = nested(tree, p, Vec3::Z, &[k], 10.0, &mut nb)[0].0;
                        (e - exact(p)).powi(2)
                    })
                    .sum::<f64>()
                    / pts.len() as f64;
                (k, mse / (mean_e * mean_e))
            })
            .collect()
    }

    /// Against the exact irradiance of Gaussian photon clouds (a narrow one, where blur
    /// dominates, and wide ones, where noise does), the chosen k's true error is within 1.5×
    /// of the best candidate's, and the choice moves with the map as it should.
    #[test]
    fn chosen_k_is_near_the_true_optimum() {
        let mut chosen = Vec::new();
        for (n, sigma) in [(1_000, 1.0), (4_000, 1.0), (200_000, 1.0)] {
            let tree = gaussian_map(n, sigma);
            let c = choose(&tree, 10.0).unwrap();
            let truth = true_errors(&tree, sigma);
            let best = truth.iter().map(|t| t.1).fold(f64::INFINITY, f64::min);
            let got = truth.iter().find(|t| t.0 == c.k).unwrap().1;
            eprintln!(
                "n {n} sigma {sigma}: chose k {} ({:?}); truth {truth:?}",
                c.k, c.candidates
            );
            assert!(
                got <= 1.5 * best,
                "k {} has error {got:.3e}, best {best:.3e}",
                c.k
            );
            chosen.push(c.k);
        }
        // More photons in the same cloud afford a larger k; a wider cloud blurs less.
        assert!(
            chosen[0] <= chosen[1] && chosen[1] <= chosen[2],
            "{chosen:?}"
        );
        assert!(chosen[0] < chosen[2], "{chosen:?}");
    }

    #[test]
    fn an_empty_map_has_no_choice() {
        assert!(choose(&KdTree::build(Vec::new()), 1.0).is_none());
    }
}
