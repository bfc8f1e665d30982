//! Every material against computations independent of its own `sample`: quadrature of
//! `pdf` and `eval`, a χ² test of the sampled directions against `pdf`, and closed-form
//! Fresnel optics for the delta lobes.

use super::*;
use crate::math::{sample_cosine_hemisphere, sample_uniform_sphere};
use crate::rng::{Domain, Rng};
use std::f64::consts::PI;

fn glossy() -> Vec<Material> {
    vec![
        Material::Diffuse(Diffuse {
            albedo: Rgb::new(0.8, 0.5, 0.2),
        }),
        Material::Conductor(Conductor {
            f0: Rgb::new(0.9, 0.6, 0.3),
            alpha: 0.3,
            alpha_v: 0.1,
            distribution: Default::default(),
            eta_k: None,
        }),
        Material::Conductor(Conductor {
            f0: Rgb::ONE,
            alpha: 0.2,
            alpha_v: 0.2,
            distribution: Default::default(),
            eta_k: Some((Rgb::new(0.143, 0.375, 1.442), Rgb::new(3.983, 2.386, 1.603))),
        }),
        Material::Conductor(Conductor {
            f0: Rgb::splat(0.9),
            alpha: 0.05,
            alpha_v: 0.05,
            distribution: Default::default(),
            eta_k: None,
        }),
        Material::Plastic(Plastic {
            diffuse: Rgb::splat(0.5),
            specular: Rgb::ONE,
            ior: 1.5,
            alpha: 0.2,
        }),
        Material::Pbr(Pbr {
            base: Rgb::new(0.7, 0.4, 0.2),
            metallic: 0.3,
            alpha: 0.25,
            f0: Rgb::splat(0.04),
            specular: 1.0,
            clearcoat: 0.0,
            clearcoat_alpha: 0.1,
        }),
        Material::Pbr(Pbr {
            base: Rgb::new(0.9, 0.8, 0.5),
            metallic: 0.9,
            alpha: 0.5,
            f0: Rgb::new(0.06, 0.05, 0.04),
            specular: 0.7,
            clearcoat: 0.8,
            clearcoat_alpha: 0.05,
        }),
        Material::RoughPlastic(RoughPlastic {
            diffuse: Rgb::new(0.6, 0.3, 0.2),
            specular: Rgb::new(1.0, 0.8, 0.5),
            eta: 1.5,
            alpha: 0.25,
            distribution: Default::default(),
            nonlinear: true,
            coat: std::sync::Arc::new(CoatTables::new(1.5, 0.25, Default::default())),
        }),
        Material::Phong(Phong {
            kd: Rgb::splat(0.3),
            ks: Rgb::splat(0.6),
            exponent: 20.0,
        }),
        Material::RoughDielectric(RoughDielectric {
            ior: 1.5,
            alpha: 0.3,
            alpha_v: 0.12,
            distribution: Default::default(),
            reflect_tint: Rgb::ONE,
            transmit_tint: Rgb::new(0.9, 0.8, 0.7),
        }),
        Material::RoughDielectric(RoughDielectric {
            ior: 1.33,
            alpha: 0.08,
            alpha_v: 0.08,
            distribution: Default::default(),
            reflect_tint: Rgb::splat(0.8),
            transmit_tint: Rgb::ONE,
        }),
        Material::Subsurface(Box::new(Subsurface::new(
            1.3,
            0.2,
            Rgb::new(0.01, 0.1, 1.0),
            Rgb::splat(2.0),
            0.0,
            diffusion::Model::Beam,
            diffusion::Single::Lights,
        ))),
    ]
    .into_iter()
    .chain(blends())
    .chain(beckmann())
    .collect()
}

/// Blends of reflecting and of transmissive materials, and Mitsuba's principled BSDF.
fn blends() -> Vec<Material> {
    let principled = Principled {
        base: Rgb::new(0.8, 0.3, 0.2),
        roughness: 0.4,
        metallic: 0.3,
        spec_trans: 0.0,
        eta: 1.6,
        spec_tint: 0.4,
        sheen: 0.5,
        sheen_tint: 0.3,
        flatness: 0.2,
        clearcoat: 0.6,
        clearcoat_gloss: 0.3,
        anisotropic: 0.0,
    };
    vec![
        Material::Principled(principled.clone()),
        Material::Principled(Principled {
            spec_trans: 0.6,
            roughness: 0.5,
            anisotropic: 0.7,
            ..principled
        }),
        Material::PrincipledThin(PrincipledThin {
            base: Rgb::new(0.8, 0.3, 0.2),
            roughness: 0.4,
            spec_trans: 0.5,
            diff_trans: 0.3,
            eta: 1.4,
            spec_tint: 0.4,
            sheen: 0.5,
            sheen_tint: 0.3,
            flatness: 0.2,
            anisotropic: 0.5,
        }),
        Material::Blend(Box::new(Blend {
            weight: 0.3,
            materials: [
                Material::Diffuse(Diffuse {
                    albedo: Rgb::new(0.2, 0.6, 0.3),
                }),
                Material::Conductor(Conductor {
                    f0: Rgb::new(0.9, 0.7, 0.4),
                    alpha: 0.15,
                    alpha_v: 0.15,
                    distribution: Default::default(),
                    eta_k: None,
                }),
            ],
        })),
        Material::Blend(Box::new(Blend {
            weight: 0.6,
            materials: [
                Material::RoughDielectric(RoughDielectric {
                    ior: 1.4,
                    alpha: 0.25,
                    alpha_v: 0.25,
                    distribution: Default::default(),
                    reflect_tint: Rgb::ONE,
                    transmit_tint: Rgb::new(0.8, 0.9, 1.0),
                }),
                Material::Conductor(Conductor {
                    f0: Rgb::splat(0.8),
                    alpha: 0.4,
                    alpha_v: 0.4,
                    distribution: Default::default(),
                    eta_k: None,
                }),
            ],
        })),
    ]
}

/// Beckmann lobes (Mitsuba's default distribution), sampled from D cos θm.
fn beckmann() -> Vec<Material> {
    vec![
        Material::RoughPlastic(RoughPlastic {
            diffuse: Rgb::new(0.3, 0.5, 0.2),
            specular: Rgb::ONE,
            eta: 1.6,
            alpha: 0.2,
            distribution: Distribution::Beckmann,
            nonlinear: false,
            coat: std::sync::Arc::new(CoatTables::new(1.6, 0.2, Distribution::Beckmann)),
        }),
        Material::Conductor(Conductor {
            f0: Rgb::new(0.9, 0.6, 0.3),
            alpha: 0.35,
            alpha_v: 0.12,
            eta_k: None,
            distribution: Distribution::Beckmann,
        }),
        Material::RoughDielectric(RoughDielectric {
            ior: 1.5,
            alpha: 0.25,
            alpha_v: 0.1,
            distribution: Distribution::Beckmann,
            reflect_tint: Rgb::ONE,
            transmit_tint: Rgb::new(0.9, 0.8, 0.7),
        }),
    ]
}

const WOS: [Vec3; 2] = [Vec3::new(0.3, 0.1, 0.9), Vec3::new(0.8, 0.0, 0.2)];

/// The outgoing directions a material is tested from: above the surface, and for a
/// transmissive one from inside too (where total internal reflection sets in).
fn wos(m: &Material) -> Vec<Vec3> {
    let mut v: Vec<Vec3> = WOS.map(Vec3::normalize).to_vec();
    if m.is_transmissive() {
        v.extend(WOS.map(|w| (w * Vec3::new(1.0, 1.0, -1.0)).normalize()));
        v.push(Vec3::new(0.75, 0.0, -0.66).normalize());
    }
    v
}

/// |cos θi| where the material can send light (both sides for a transmissive one).
fn cos_out(m: &Material, wi: Vec3) -> f32 {
    if m.is_transmissive() {
        wi.z.abs()
    } else {
        wi.z.max(0.0)
    }
}
const R: TransportMode = TransportMode::Radiance;

/// Jittered-stratified quadrature over the sphere of `g(wi)`, in `reps` independent
/// replicates of k² points: (mean, standard error of the mean from the replicates' spread).
fn quadrature(k: u32, reps: u32, seed: u64, g: impl Fn(Vec3) -> f64) -> (f64, f64) {
    let mut rng = Rng::new(seed, Domain::Test, 0, 0);
    let vals: Vec<f64> = (0..reps)
        .map(|_| {
            let mut s = 0.0;
            for i in 0..k {
                for j in 0..k {
                    let u = Vec2::new(
                        (i as f32 + rng.f32()) / k as f32,
                        (j as f32 + rng.f32()) / k as f32,
                    );
                    s += g(sample_uniform_sphere(u));
                }
            }
            s * 4.0 * PI / (k * k) as f64
        })
        .collect();
    let n = reps as f64;
    let mean = vals.iter().sum::<f64>() / n;
    let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// `sample` succeeds exactly when the direction it draws from its lobes lies above the
/// surface, so the fraction of successes estimates ∫ pdf dω (a binomial proportion), and
/// the mean sample weight estimates the directional albedo ∫ f cos dω. Both are compared
/// with the quadrature of `pdf` and `eval`, at 4σ of the combined errors.
#[test]
fn pdf_and_eval_integrals_match_sampling() {
    for m in glossy() {
        for wo in wos(&m) {
            let (pdf_int, pdf_se) = quadrature(600, 4, 3, |wi| m.pdf(wo, wi, R) as f64);
            let (alb, alb_se) = quadrature(600, 4, 4, |wi| {
                (m.eval(wo, wi, R).x * cos_out(&m, wi)) as f64
            });
            let n = 400_000;
            let mut rng = Rng::new(5, Domain::Test, 1, 0);
            let (mut ok, mut sum, mut sum2) = (0u32, 0.0f64, 0.0f64);
            for _ in 0..n {
                if let Some(s) = m.sample(wo, rng.f32(), rng.vec2(), R) {
                    assert!((s.wi.length() - 1.0).abs() < 1e-4 && s.pdf > 0.0);
                    // The reported density is `pdf` at the same wi (see properties.rs).
                    let pdf = m.pdf(wo, s.wi, R);
                    assert!(
                        (pdf - s.pdf).abs() <= 1e-5 * pdf,
                        "{m:?}: {pdf} vs {}",
                        s.pdf
                    );
                    ok += 1;
                    let w = s.weight().x as f64;
                    sum += w;
                    sum2 += w * w;
                }
            }
            let p = ok as f64 / n as f64;
            let p_se = (p * (1.0 - p) / n as f64).sqrt();
            let tol = 4.0 * (p_se * p_se + pdf_se * pdf_se).sqrt() + 1e-4;
            assert!(
                (pdf_int - p).abs() <= tol,
                "{m:?} wo {wo}: ∫pdf {pdf_int} vs success {p} (tol {tol})"
            );
            let mean = sum / n as f64;
            let w_se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
            let tol = 4.0 * (w_se * w_se + alb_se * alb_se).sqrt() + 1e-4;
            assert!(
                (alb - mean).abs() <= tol,
                "{m:?} wo {wo}: ∫f cos {alb} vs sampled {mean} (tol {tol})"
            );
            // Flux is conserved; radiance refracted out of a denser medium is not.
            let (alb, alb_se) = match m.is_transmissive() {
                true => quadrature(600, 4, 4, |wi| {
                    (m.eval(wo, wi, TransportMode::Importance).x * wi.z.abs()) as f64
                }),
                false => (alb, alb_se),
            };
            assert!(alb <= 1.0 + 4.0 * alb_se, "{m:?} gains energy: {alb}");
        }
    }
}

/// The reverse densities the bidirectional MIS uses: `pdf_rev(wo, wi, mode)`, as a density
/// over `wo` for a fixed `wi`, is the density of sampling `wo` from `wi` on the path traced
/// from the other end. Its quadrature over `wo` must match the success fraction of `sample`
/// from `wi` in the flipped mode, and each sample's reported density must equal `pdf_rev` at
/// it, in both transport modes.
#[test]
fn reverse_pdfs_match_sampling_from_the_other_end() {
    for m in glossy() {
        for mode in [TransportMode::Radiance, TransportMode::Importance] {
            for wi in wos(&m) {
                let (int, se) = quadrature(600, 4, 7, |wo| m.pdf_rev(wo, wi, mode) as f64);
                let n = 200_000;
                let mut rng = Rng::new(9, Domain::Test, 2, 0);
                let mut ok = 0u32;
                for _ in 0..n {
                    if let Some(s) = m.sample(wi, rng.f32(), rng.vec2(), mode.flip()) {
                        let rev = m.pdf_rev(s.wi, wi, mode);
                        assert!(
                            (rev - s.pdf).abs() <= 1e-5 * rev,
                            "{m:?} {mode:?}: pdf_rev {rev} vs sampled {}",
                            s.pdf
                        );
                        ok += 1;
                    }
                }
                let p = ok as f64 / n as f64;
                let tol = 4.0 * ((p * (1.0 - p) / n as f64) + se * se).sqrt() + 1e-4;
                assert!(
                    (int - p).abs() <= tol,
                    "{m:?} {mode:?} wi {wi}: ∫pdf_rev {int} vs success {p} (tol {tol})"
                );
            }
        }
    }
}

/// Wilson–Hilferty: the normal deviate of a χ² statistic with `dof` degrees of freedom.
fn chi2_z(chi2: f64, dof: f64) -> f64 {
    let a = 2.0 / (9.0 * dof);
    ((chi2 / dof).powf(1.0 / 3.0) - (1.0 - a)) / a.sqrt()
}

/// The directions `sample` draws are distributed as `pdf` says: a χ² test on a grid of
/// equal-solid-angle bins (cos θ, φ), expected counts by quadrature of `pdf` in each bin,
/// bins with fewer than 5 expected merged (as pbrt's tests do). This checks plastic's and
/// Phong's lobe mixtures, whose reported density comes from `pdf` itself.
#[test]
fn sampled_directions_follow_pdf() {
    let (np, sub) = (48usize, 12usize);
    for m in glossy() {
        // Bins over cos θ ∈ [z0, 1]: the whole sphere for a transmissive material.
        let (z0, nt) = if m.is_transmissive() {
            (-1.0, 48usize)
        } else {
            (0.0, 24usize)
        };
        for wo in wos(&m) {
            let n = 500_000usize;
            let mut expected = vec![0.0f64; nt * np];
            for (b, e) in expected.iter_mut().enumerate() {
                let (it, ip) = (b / np, b % np);
                let mut s = 0.0;
                for a in 0..sub {
                    for c in 0..sub {
                        let z = z0
                            + (1.0 - z0) * (it as f64 + (a as f64 + 0.5) / sub as f64) / nt as f64;
                        let phi =
                            2.0 * PI * (ip as f64 + (c as f64 + 0.5) / sub as f64) / np as f64;
                        let r = (1.0 - z * z).max(0.0).sqrt();
                        let wi =
                            Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                        s += m.pdf(wo, wi, R) as f64;
                    }
                }
                *e = s / (sub * sub) as f64 * ((1.0 - z0) * 2.0 * PI / (nt * np) as f64) * n as f64;
            }
            let mut observed = vec![0u32; nt * np];
            let mut rng = Rng::new(7, Domain::Test, 2, 0);
            for _ in 0..n {
                if let Some(s) = m.sample(wo, rng.f32(), rng.vec2(), R) {
                    let t = (s.wi.z - z0 as f32) / (1.0 - z0 as f32);
                    let it = ((t.clamp(0.0, 1.0) * nt as f32) as usize).min(nt - 1);
                    let phi = s.wi.y.atan2(s.wi.x).rem_euclid(2.0 * std::f32::consts::PI);
                    let ip =
                        ((phi / (2.0 * std::f32::consts::PI) * np as f32) as usize).min(np - 1);
                    observed[it * np + ip] += 1;
                }
            }
            let mut order: Vec<usize> = (0..expected.len()).collect();
            order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
            let (mut chi2, mut dof, mut pool_e, mut pool_o) = (0.0, 0usize, 0.0, 0.0);
            for b in order {
                pool_e += expected[b];
                pool_o += observed[b] as f64;
                if pool_e >= 5.0 {
                    chi2 += (pool_o - pool_e).powi(2) / pool_e;
                    dof += 1;
                    (pool_e, pool_o) = (0.0, 0.0);
                }
            }
            let z = chi2_z(chi2, (dof - 1) as f64);
            // z > 5 happens by chance with probability 3e-7 per test.
            assert!(
                z < 5.0,
                "{m:?} wo {wo}: χ² {chi2:.0} on {dof} bins (z {z:.1})"
            );
        }
    }
}

#[test]
fn eval_is_reciprocal_in_both_modes() {
    let mut rng = Rng::new(9, Domain::Test, 1, 0);
    for m in glossy() {
        for mode in [TransportMode::Radiance, TransportMode::Importance] {
            for _ in 0..1000 {
                let a = sample_cosine_hemisphere(rng.vec2());
                let mut b = sample_cosine_hemisphere(rng.vec2());
                if m.is_transmissive() && rng.f32() < 0.5 {
                    b.z = -b.z;
                }
                let (fab, fba) = (m.eval(a, b, mode), m.eval(b, a, mode.flip()));
                assert!(
                    (fab - fba).abs().max_element() <= 1e-3 * fab.max_element().max(1.0),
                    "{m:?}"
                );
            }
        }
    }
}

/// Fresnel reflectance from the angle form (Hecht, Optics §4.6), in f64: independent of the
/// cosine form `fresnel_dielectric` uses.
fn fresnel_hecht(cos_i: f64, eta: f64) -> f64 {
    let ti = cos_i.acos();
    let st = ti.sin() / eta;
    if st >= 1.0 {
        return 1.0;
    }
    if ti == 0.0 {
        return ((eta - 1.0) / (eta + 1.0)).powi(2);
    }
    let tt = st.asin();
    let rs = (ti - tt).sin() / (ti + tt).sin();
    let rp = (ti - tt).tan() / (ti + tt).tan();
    0.5 * (rs * rs + rp * rp)
}

/// Glass in both transport modes against closed-form optics: the reflected fraction is R,
/// refracted directions obey Snell's law, importance weights are 1 (flux is conserved) and
/// radiance weights are 1/η² on refraction (radiance is compressed into a smaller solid
/// angle), so the mean radiance weight is R + (1 − R)/η².
#[test]
fn dielectric_follows_fresnel_snell_and_the_radiance_scaling() {
    let ior = 1.5f32;
    let glass = Dielectric {
        ior,
        tint: Rgb::ONE,
        reflect_tint: Rgb::ONE,
    };
    let mut rng = Rng::new(1, Domain::Test, 2, 0);
    for wo in [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.6, 0.0, 0.8),
        Vec3::new(0.3, 0.0, -0.95).normalize(),
    ] {
        // η crossed: into the glass from outside (wo.z > 0), out of it from inside.
        let eta = if wo.z > 0.0 {
            ior as f64
        } else {
            1.0 / ior as f64
        };
        let r = fresnel_hecht(wo.z.abs() as f64, eta);
        let n = 200_000;
        let (mut reflected, mut radiance) = (0u32, 0.0f64);
        for _ in 0..n {
            let (u, u2) = (rng.f32(), rng.vec2());
            let s = glass.sample(wo, u, u2, TransportMode::Importance).unwrap();
            let sr = glass.sample(wo, u, u2, TransportMode::Radiance).unwrap();
            assert!(
                s.delta && glass.eval(wo, s.wi, R) == Rgb::ZERO && glass.pdf(wo, s.wi, R) == 0.0
            );
            assert!(
                (s.weight().x - 1.0).abs() < 1e-5,
                "importance weight {}",
                s.weight()
            );
            radiance += sr.weight().x as f64;
            if s.wi.z * wo.z > 0.0 {
                reflected += 1;
                assert!((s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
            } else {
                // Snell: sin θt = sin θi / η, in the plane of incidence, on the other side.
                let (si, st) = (
                    wo.truncate().length() as f64,
                    s.wi.truncate().length() as f64,
                );
                assert!((st - si / eta).abs() < 1e-5, "sin θt {st} vs {}", si / eta);
                assert!(s.wi.truncate().dot(wo.truncate()) <= 0.0);
                assert!((sr.weight().x as f64 - 1.0 / (eta * eta)).abs() < 1e-5);
            }
        }
        let p = reflected as f64 / n as f64;
        let se = (r * (1.0 - r) / n as f64).sqrt();
        assert!(
            (p - r).abs() <= 4.0 * se + 1e-6,
            "wo {wo}: reflected {p}, R {r}"
        );
        let expect = r + (1.0 - r) / (eta * eta);
        let se = ((1.0 - 1.0 / (eta * eta)).abs() * se).max(1e-9);
        let mean = radiance / n as f64;
        assert!(
            (mean - expect).abs() <= 4.0 * se + 1e-6,
            "wo {wo}: radiance weight {mean} vs {expect}"
        );
    }
    // Beyond the critical angle inside the glass everything reflects, with weight 1.
    let wo = Vec3::new(0.9, 0.0, -0.43589).normalize();
    assert_eq!(fresnel_hecht(wo.z.abs() as f64, 1.0 / 1.5), 1.0);
    for _ in 0..1000 {
        let s = glass.sample(wo, rng.f32(), rng.vec2(), R).unwrap();
        assert!(s.wi.z < 0.0 && (s.weight().x - 1.0).abs() < 1e-6);
    }
    // IOR 1 is invisible: no reflection.
    assert!(fresnel_dielectric(0.5, 1.0) < 1e-7);
}

/// The delta conventions of the module header: no density for delta lobes, lobe
/// probabilities that sum to one, and the same lobe probability for the reverse choice.
#[test]
fn delta_lobes_agree_about_their_pdf() {
    let mirror = Mirror {
        reflectance: Rgb::new(0.9, 0.5, 0.1),
        eta_k: None,
    };
    let glass = Dielectric {
        ior: 1.33,
        tint: Rgb::ONE,
        reflect_tint: Rgb::ONE,
    };
    let mut rng = Rng::new(2, Domain::Test, 3, 0);
    for _ in 0..1000 {
        let wo = sample_cosine_hemisphere(rng.vec2());
        let s = mirror.sample(wo, rng.f32(), rng.vec2(), R).unwrap();
        assert!(s.delta && s.pdf == 1.0 && mirror.pdf(wo, s.wi, R) == 0.0);
        assert!((s.weight() - mirror.reflectance).abs().max_element() < 1e-6);
        let refl = glass.sample(wo, 0.0, Vec2::ZERO, R).unwrap();
        let refr = glass.sample(wo, 1.0 - 1e-7, Vec2::ZERO, R).unwrap();
        assert!(refl.wi.z > 0.0 && refr.wi.z < 0.0);
        assert!((refl.pdf + refr.pdf - 1.0).abs() < 1e-6);
        // Reverse: from the refracted direction the same lobe is picked with the same probability.
        let back = glass.sample(refr.wi, 1.0 - 1e-7, Vec2::ZERO, R).unwrap();
        assert!(
            (back.pdf - refr.pdf).abs() < 1e-4,
            "{} vs {}",
            back.pdf,
            refr.pdf
        );
        assert!((back.wi - wo).length() < 1e-4);
    }
}

/// The thin sheet against its optics: the reflected fraction is the sum over the light's
/// bounces between the two faces (R, then T·R·T, T·R³·T, …, summed term by term here from
/// Hecht's Fresnel equations), transmitted light goes straight through (wi = −wo), weights
/// are 1 in both transport modes (no η² on the way through: the two refractions cancel), from
/// either side, and the reverse choice has the same probability.
#[test]
fn thin_dielectric_sums_its_inner_reflections_and_passes_light_straight_through() {
    use super::ThinDielectric;
    let sheet = ThinDielectric {
        ior: 1.5,
        tint: Rgb::ONE,
        reflect_tint: Rgb::ONE,
    };
    let mut rng = Rng::new(4, Domain::Test, 5, 0);
    for wo in [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(0.6, 0.0, 0.8),
        Vec3::new(0.95, 0.1, 0.2).normalize(),
        Vec3::new(0.3, -0.2, -0.9).normalize(),
    ] {
        let r = fresnel_hecht(wo.z.abs() as f64, 1.5);
        let t = 1.0 - r;
        let mut series = r;
        let mut inner = t * t * r;
        for _ in 0..200 {
            series += inner;
            inner *= r * r;
        }
        let n = 200_000;
        let mut reflected = 0u32;
        for _ in 0..n {
            let (u, u2) = (rng.f32(), rng.vec2());
            for mode in [TransportMode::Radiance, TransportMode::Importance] {
                let s = sheet.sample(wo, u, u2, mode).unwrap();
                assert!(
                    s.delta && (s.weight().x - 1.0).abs() < 1e-5,
                    "{}",
                    s.weight()
                );
                if mode == R && s.wi.z * wo.z > 0.0 {
                    reflected += 1;
                    assert!((s.wi - Vec3::new(-wo.x, -wo.y, wo.z)).length() < 1e-6);
                } else if s.wi.z * wo.z < 0.0 {
                    assert!((s.wi + wo).length() < 1e-6);
                    let back = sheet.sample(s.wi, u, u2, mode).unwrap();
                    assert!((back.pdf - s.pdf).abs() < 1e-5);
                }
            }
        }
        let p = reflected as f64 / n as f64;
        let se = (series * (1.0 - series) / n as f64).sqrt();
        assert!(
            (p - series).abs() <= 4.0 * se + 1e-6,
            "wo {wo}: reflected {p}, series {series}"
        );
        assert!((sheet.reflectance(wo.z) as f64 - series).abs() < 1e-5);
    }
}
