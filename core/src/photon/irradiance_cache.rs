//! Irradiance caching (Ward et al. 1988) with gradients (Ward & Heckbert 1992) and neighbour
//! clamping (Křivánek et al. 2006) for `pm`'s final gathering on Lambertian surfaces.
//!
//! Determinism: records are placed and computed by a pre-pass before any tile renders, in
//! image-space levels from coarse to fine (`max_spacing` … 1 pixel). A level's candidates are
//! the pixel centres of its grid; each asks only the records of the coarser levels whether it
//! is covered, the uncovered ones gather in parallel, and their records join the cache in
//! candidate order. Every decision depends only on earlier levels, so the cache is the same for
//! any thread count; tiles only read it, so the image does not depend on tile order, and on
//! the farm the records ship to workers once, like the precomputed irradiance photons.
//!
//! A record's gather is a stratified M × N cosine-weighted hemisphere: cell (j, k) spans
//! sin²θ ∈ [j/M, (j+1)/M), φ ∈ [2πk/N, 2π(k+1)/N), each of projected solid angle π/(MN), so
//! E = π/(MN) Σ L_jk. The gradients are the derivatives of that estimate:
//! - rotation ρ of the normal changes n·ω by ρ·(n × ω), so ∇_r E = ∫ L (n × ω) dω
//!   = π/(MN) Σ L_jk tan θ_j v(φ_k), with v(φ) the in-plane direction φ + π/2;
//! - translation δ moves the cell walls: the wall between (j−1, k) and (j, k) at θ_j turns by
//!   −δ·e_θ/r, sweeping sin θ cos θ dθ dφ of projected solid angle; the wall between (j, k−1) and
//!   (j, k) at φ_k by −δ·e_φ/(r sin θ). With r the nearer of the two hit distances (the edge
//!   belongs to the nearer surface):
//!
//! ```text
//! ∇_t E = Σ_k u(φ_k) (2π/N) Σ_{j≥1} sin θ_j⁻ cos² θ_j⁻ (L_jk − L_(j−1)k) / min r
//!       + Σ_k v(φ_k⁻) Σ_j (sin θ_j⁺ − sin θ_j⁻) (L_jk − L_j(k−1)) / min r
//! ```
//!
//!
//! Interpolation at (x, n) uses every record with ε = |x − x_i|/R_i + √(1 − n·n_i) < a that is
//! not in front of x, weighted 1/ε − 1/a (Ward's weight, faded to 0 at the validity edge), each
//! extrapolated to first order: E_i + (n_i × n)·∇_r E_i + (x − x_i)·∇_t E_i.

use crate::film::TileStats;
use crate::math::luminance;
use crate::rng::{Domain, Rng};
use crate::scene::Scene;
use crate::shading::Shading;
use crate::Rgb;
use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use rayon::prelude::*;
use rustc_hash::FxHashMap as HashMap;
use std::f32::consts::PI;

/// Resolved irradiance-cache settings (`render.integrator.pm.irradiance_cache` and `ic_*`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IcSettings {
    /// What the scene asked for; `enabled` is what the analysis decided.
    pub requested: crate::scene::format::Toggle,
    pub enabled: bool,
    /// Ward's error bound a: a record is valid where ε < a.
    pub error: f32,
    /// The validity radius a·R of a record is kept within [min, max] pixels at its distance.
    pub min_spacing: f32,
    pub max_spacing: f32,
    /// Gather rays per record (M × N ≈ this, N ≈ π M).
    pub rays: u32,
    /// Ablations for tests: without them the cache leaks (see the tests).
    pub neighbour_clamping: bool,
    pub gradients: bool,
    pub normal_test: bool,
}

impl Default for IcSettings {
    fn default() -> Self {
        IcSettings {
            requested: crate::scene::format::Toggle::Auto,
            enabled: false,
            error: 0.2,
            min_spacing: 1.5,
            max_spacing: 32.0,
            rays: 256,
            neighbour_clamping: true,
            gradients: true,
            normal_test: true,
        }
    }
}

/// One record, `#[repr(C)]` Pod (112 bytes), shipped to workers as is.
///
/// | bytes | field |
/// |---|---|
/// | 0..12 | position (render space) |
/// | 12..24 | unit normal |
/// | 24..36 | irradiance E, RGB |
/// | 36..40 | radius R (harmonic mean distance, clamped) |
/// | 40..76 | translational gradient, one Vec3 per channel |
/// | 76..112 | rotational gradient, one Vec3 per channel |
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct IrradianceRecord {
    pub p: [f32; 3],
    pub n: [f32; 3],
    pub e: [f32; 3],
    pub r: f32,
    pub grad_t: [[f32; 3]; 3],
    pub grad_r: [[f32; 3]; 3],
}

const _: () = assert!(std::mem::size_of::<IrradianceRecord>() == 112);

impl IrradianceRecord {
    fn pos(&self) -> Vec3 {
        Vec3::from_array(self.p)
    }
    fn normal(&self) -> Vec3 {
        Vec3::from_array(self.n)
    }
    fn extrapolate(&self, p: Vec3, n: Vec3) -> Rgb {
        let d = p - self.pos();
        let rot = self.normal().cross(n);
        let e = |c: usize| {
            self.e[c]
                + Vec3::from_array(self.grad_t[c]).dot(d)
                + Vec3::from_array(self.grad_r[c]).dot(rot)
        };
        Rgb::new(e(0), e(1), e(2))
    }
}

/// Records a tile reads, with a uniform grid over their validity spheres.
pub struct IrradianceCache {
    pub settings: IcSettings,
    pub records: Vec<IrradianceRecord>,
    cell: f32,
    grid: HashMap<[i32; 3], Vec<u32>>,
}

/// A record is not used where it lies this far (in units of R) in front of the point: it sees
/// a different neighbourhood (Ward's in-front test).
const IN_FRONT: f32 = 0.05;

impl IrradianceCache {
    /// A cache over `records` (as computed by [`IrradianceCache::build`], e.g. shipped).
    pub fn from_records(settings: IcSettings, records: Vec<IrradianceRecord>) -> Self {
        let mut c = IrradianceCache {
            settings,
            records,
            cell: 1.0,
            grid: HashMap::default(),
        };
        c.index();
        c
    }

    fn reach(&self, r: &IrradianceRecord) -> f32 {
        self.settings.error * r.r
    }

    fn index(&mut self) {
        self.grid.clear();
        if self.records.is_empty() {
            return;
        }
        let mut reach: Vec<f32> = self.records.iter().map(|r| self.reach(r)).collect();
        reach.sort_by(f32::total_cmp);
        self.cell = (2.0 * reach[reach.len() / 2]).max(1e-12);
        let cell = self.cell;
        for (i, r) in self.records.iter().enumerate() {
            let reach = self.reach(r);
            let lo = ((r.pos() - reach) / cell).floor().as_ivec3();
            let hi = ((r.pos() + reach) / cell).floor().as_ivec3();
            for z in lo.z..=hi.z {
                for y in lo.y..=hi.y {
                    for x in lo.x..=hi.x {
                        self.grid.entry([x, y, z]).or_default().push(i as u32);
                    }
                }
            }
        }
    }

    /// The records valid at (p, n), with their weights, in record order.
    pub fn valid(&self, p: Vec3, n: Vec3, mut f: impl FnMut(u32, f32)) {
        let key = (p / self.cell).floor().as_ivec3().to_array();
        let Some(list) = self.grid.get(&key) else {
            return;
        };
        let a = self.settings.error;
        for &i in list {
            let r = &self.records[i as usize];
            let d = p - r.pos();
            let cos = n.dot(r.normal());
            let normal_term = if self.settings.normal_test {
                if cos <= 0.0 {
                    continue;
                }
                (1.0 - cos).max(0.0).sqrt()
            } else {
                0.0
            };
            let eps = d.length() / r.r + normal_term;
            if eps >= a {
                continue;
            }
            if d.dot(n + r.normal()) * 0.5 < -IN_FRONT * r.r {
                continue;
            }
            f(i, 1.0 / eps.max(1e-6) - 1.0 / a);
        }
    }

    /// Interpolated irradiance at (p, n), or None where no record is valid.
    pub fn interpolate(&self, p: Vec3, n: Vec3) -> Option<Rgb> {
        let (mut sum, mut sum_w) = (Rgb::ZERO, 0.0f32);
        let grad = self.settings.gradients;
        self.valid(p, n, |i, w| {
            let r = &self.records[i as usize];
            let e = if grad {
                r.extrapolate(p, n)
            } else {
                Rgb::from_array(r.e)
            };
            sum += e * w;
            sum_w += w;
        });
        (sum_w > 0.0).then(|| (sum / sum_w).max(Rgb::ZERO))
    }

    /// The pre-pass: places and computes the records for the camera's view (module docs),
    /// each gathered with `gather` (for camera hits seen directly).
    pub fn build(
        scene: &Scene,
        settings: IcSettings,
        seed: u64,
        iteration: u32,
        gather: &Gather,
    ) -> (IrradianceCache, IcReport) {
        let t0 = std::time::Instant::now();
        let mut cache = IrradianceCache::from_records(settings, Vec::new());
        let cam = &scene.camera;
        let (w, h) = (cam.width, cam.height);
        let mut spacing = 1u32;
        while (spacing * 2) as f32 <= settings.max_spacing.max(1.0) {
            spacing *= 2;
        }
        let mut report = IcReport::default();
        let mut level = 0u64;
        loop {
            let candidates: Vec<(u32, u32)> = (0..h.div_ceil(spacing))
                .flat_map(|j| (0..w.div_ceil(spacing)).map(move |i| (i, j)))
                .map(|(i, j)| {
                    let x = (i * spacing + spacing / 2).min(w - 1);
                    let y = (j * spacing + spacing / 2).min(h - 1);
                    (x, y)
                })
                .collect();
            report.candidates += candidates.len() as u64;
            let made: Vec<(Option<IrradianceRecord>, TileStats)> = candidates
                .par_iter()
                .map(|&(x, y)| {
                    let mut stats = TileStats::default();
                    let ray =
                        cam.generate_ray(x, y, glam::Vec2::splat(0.5), glam::Vec2::splat(0.5));
                    let Some(hit) = scene.intersect(&ray) else {
                        return (None, stats);
                    };
                    let wo = -ray.d;
                    let Some(sh) = Shading::new(scene, &hit, wo) else {
                        return (None, stats);
                    };
                    if !sh.material.is_lambertian() {
                        return (None, stats);
                    }
                    let n = sh.frame.z;
                    if cache.interpolate(sh.sp.p, n).is_some() {
                        return (None, stats);
                    }
                    let index = (level << 40) | (y as u64 * w as u64 + x as u64);
                    let mut rng = Rng::keyed(seed, Domain::IrradianceCache, iteration, index, 0);
                    let rec = record(gather, scene, &sh, &settings, &mut rng, &mut stats);
                    (Some(rec), stats)
                })
                .collect();
            let before = cache.records.len();
            for (rec, stats) in made {
                report.gather_rays += stats.bounce_rays;
                if let Some(r) = rec {
                    cache.records.push(r);
                }
            }
            if cache.records.len() > before && settings.neighbour_clamping {
                cache.clamp_neighbours();
            }
            cache.index();
            if spacing == 1 {
                break;
            }
            spacing /= 2;
            level += 1;
        }
        report.records = cache.records.len() as u64;
        report.seconds = t0.elapsed().as_secs_f64();
        (cache, report)
    }

    /// Křivánek et al. 2006: R_i ≤ R_j + |x_i − x_j| for every pair, so that a record next to a
    /// small one (near a corner or an occluder) does not reach past it. Iterated in record
    /// order, which is deterministic.
    fn clamp_neighbours(&mut self) {
        let n = self.records.len();
        if n < 2 {
            return;
        }
        // A grid over positions, cell = the median radius.
        let mut radii: Vec<f32> = self.records.iter().map(|r| r.r).collect();
        radii.sort_by(f32::total_cmp);
        let cell = radii[n / 2].max(1e-12);
        let mut grid: HashMap<[i32; 3], Vec<u32>> = HashMap::default();
        for (i, r) in self.records.iter().enumerate() {
            let k = (r.pos() / cell).floor().as_ivec3().to_array();
            grid.entry(k).or_default().push(i as u32);
        }
        let new_r: Vec<f32> = (0..n)
            .into_par_iter()
            .map(|i| {
                let ri = &self.records[i];
                let mut r = ri.r;
                let reach = (r / cell).ceil() as i32;
                let c = (ri.pos() / cell).floor().as_ivec3();
                // Radii this large span too many cells; such records are clamped by their
                // nearest neighbours, which lie within a few cells.
                let reach = reach.min(3);
                for z in -reach..=reach {
                    for y in -reach..=reach {
                        for x in -reach..=reach {
                            let Some(list) = grid.get(&[c.x + x, c.y + y, c.z + z]) else {
                                continue;
                            };
                            for &j in list {
                                if j as usize == i {
                                    continue;
                                }
                                let rj = &self.records[j as usize];
                                r = r.min(rj.r + ri.pos().distance(rj.pos()));
                            }
                        }
                    }
                }
                r
            })
            .collect();
        for (rec, r) in self.records.iter_mut().zip(new_r) {
            rec.r = r;
        }
    }
}

/// The radiance along one gather ray from a hit in direction `wi`, and the distance to what it
/// hit (∞ if it escaped): the estimate the cache interpolates (pm's final gathering).
pub type Gather<'a> = dyn Fn(&Shading, Vec3, &mut Rng, &mut TileStats) -> (Rgb, f32) + Sync + 'a;

/// Figures of the pre-pass, for summaries and `--stats-json`.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct IcReport {
    pub records: u64,
    pub candidates: u64,
    pub gather_rays: u64,
    pub seconds: f64,
    /// How a time budget sized the records' rays, when one did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget: Option<IcBudgetReport>,
}

/// A budgeted pre-pass: its budget, the probe that measured it, and the prediction for the
/// pre-pass proper (0 when the probe's records were kept).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct IcBudgetReport {
    pub seconds: f64,
    pub probe_rays: u32,
    pub probe_seconds: f64,
    /// The records' rays chosen.
    pub rays: u32,
    pub predicted_seconds: f64,
}

/// One record at a Lambertian hit: a stratified gather, its gradients, its clamped radius.
pub fn record(
    gather: &Gather,
    scene: &Scene,
    sh: &Shading,
    ic: &IcSettings,
    rng: &mut Rng,
    stats: &mut TileStats,
) -> IrradianceRecord {
    let m = ((ic.rays as f32 / PI).sqrt().round() as usize).max(2);
    let n = (ic.rays as usize / m).max(3);
    let frame = &sh.frame;
    let mut l = vec![Rgb::ZERO; m * n];
    let mut r = vec![f32::INFINITY; m * n];
    for j in 0..m {
        for k in 0..n {
            let u1 = (j as f32 + rng.f32()) / m as f32;
            let u2 = (k as f32 + rng.f32()) / n as f32;
            let (sin_t, cos_t) = (u1.sqrt(), (1.0 - u1).max(0.0).sqrt());
            let phi = 2.0 * PI * u2;
            let local = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
            let (lj, rj) = gather(sh, frame.to_world(local), rng, stats);
            l[j * n + k] = lj;
            r[j * n + k] = rj;
        }
    }
    let e = l.iter().copied().sum::<Rgb>() * (PI / (m * n) as f32);
    let inv_sum: f32 = r.iter().map(|&x| if x > 0.0 { 1.0 / x } else { 0.0 }).sum();
    let harmonic = if inv_sum > 0.0 {
        (m * n) as f32 / inv_sum
    } else {
        f32::INFINITY
    };
    let (grad_t, grad_r) = gradients(&l, &r, m, n);
    let to_world = |g: [Vec3; 3]| g.map(|v| frame.to_world(v).to_array());
    let grad_t_w = to_world(grad_t);
    let grad_r_w = to_world(grad_r);
    // Radius: the harmonic mean distance, no larger than E/|∇_t E| (the gradient says how
    // far E stays within its own size), and a·R within [min, max] pixels here.
    let mut radius = harmonic;
    let g = luminance(Rgb::new(
        grad_t[0].length(),
        grad_t[1].length(),
        grad_t[2].length(),
    ));
    if ic.gradients && g > 0.0 {
        radius = radius.min(luminance(e) / g);
    }
    let px = scene.camera.pixel_footprint(sh.sp.p);
    let a = ic.error.max(1e-6);
    radius = radius.clamp(ic.min_spacing * px / a, ic.max_spacing * px / a);
    // The pixel minimum never reaches past the nearest surface the gather saw: within that
    // distance the record sees what the point sees, beyond it a thin occluder may separate them
    // (thin-wall's partition, contact shadows).
    let nearest = r.iter().copied().fold(f32::INFINITY, f32::min);
    radius = radius.min(nearest / a);
    IrradianceRecord {
        p: sh.sp.p.to_array(),
        n: frame.z.to_array(),
        e: e.to_array(),
        r: radius,
        grad_t: if ic.gradients {
            grad_t_w
        } else {
            [[0.0; 3]; 3]
        },
        grad_r: if ic.gradients {
            grad_r_w
        } else {
            [[0.0; 3]; 3]
        },
    }
}

/// The gradients of a record's E (module docs) in the local frame, one Vec3 per channel:
/// translation, rotation; `l` and `r` are the M × N cells' radiance and hit distance.
fn gradients(l: &[Rgb], r: &[f32], m: usize, n: usize) -> ([Vec3; 3], [Vec3; 3]) {
    let cell = |j: usize, k: usize| j * n + k;
    let mut grad_t = [Vec3::ZERO; 3];
    let mut grad_r = [Vec3::ZERO; 3];
    let sin_lo = |j: usize| (j as f32 / m as f32).sqrt();
    for k in 0..n {
        let phi_c = 2.0 * PI * (k as f32 + 0.5) / n as f32;
        let phi_lo = 2.0 * PI * k as f32 / n as f32;
        let u_c = Vec3::new(phi_c.cos(), phi_c.sin(), 0.0);
        let v_c = Vec3::new(-phi_c.sin(), phi_c.cos(), 0.0);
        let v_lo = Vec3::new(-phi_lo.sin(), phi_lo.cos(), 0.0);
        let km = (k + n - 1) % n;
        for j in 0..m {
            let lv = l[cell(j, k)];
            // Rotation: tan θ at the cell's centre.
            let s2 = (j as f32 + 0.5) / m as f32;
            let tan_c = (s2 / (1.0 - s2)).sqrt();
            for c in 0..3 {
                grad_r[c] += v_c * (lv[c] * tan_c * PI / (m * n) as f32);
            }
            // Translation, θ wall (between j−1 and j).
            if j > 0 {
                let s = sin_lo(j);
                let cos2 = 1.0 - s * s;
                let rmin = r[cell(j, k)].min(r[cell(j - 1, k)]);
                let dl = lv - l[cell(j - 1, k)];
                let f = (2.0 * PI / n as f32) * s * cos2 / rmin;
                for c in 0..3 {
                    grad_t[c] += u_c * (f * dl[c]);
                }
            }
            // Translation, φ wall (between k−1 and k).
            let rmin = r[cell(j, k)].min(r[cell(j, km)]);
            let dl = lv - l[cell(j, km)];
            let f = (sin_lo(j + 1) - sin_lo(j)) / rmin;
            for c in 0..3 {
                grad_t[c] += v_lo * (f * dl[c]);
            }
        }
    }
    (grad_t, grad_r)
}
