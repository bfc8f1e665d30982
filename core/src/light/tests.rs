//! Lights against numeric integrals and their own sampling densities.
use super::*;
use crate::math::luminance;
use crate::rng::Domain;
use crate::scene::format::SpotFalloff;

/// A 4 × 3 image: one black texel, a bright one.
fn test_texels() -> Vec<Rgb> {
    (0..12)
        .map(|k| match k {
            5 => Rgb::ZERO,
            2 => Rgb::new(4.0, 3.0, 1.0),
            k => Rgb::new(0.2 + 0.05 * k as f32, 0.5, 0.9 - 0.04 * k as f32),
        })
        .collect()
}

/// A projector of the test image, 50° × 39° wide, turned.
fn test_projector() -> Light {
    let texels = test_texels();
    let tan_x = 25f32.to_radians().tan();
    let frame = Frame::from_z_turned(Vec3::new(0.2, -0.3, 0.9).normalize(), 0.6);
    Light::Projector(Box::new(
        Projector::new(
            Vec3::new(0.1, 0.2, 0.3),
            frame,
            (tan_x, tan_x * 0.75),
            Rgb::splat(2.0),
        )
        .with_image(4, 3, texels),
    ))
}

/// A spot of the same image (Mitsuba's `spot` with a `texture`): 35° cone, linear falloff
/// from 20°, turned.
fn test_textured_spot() -> Light {
    let frame = Frame::from_z_turned(Vec3::new(-0.3, 0.2, 0.8).normalize(), 1.1);
    let tan = 35f32.to_radians().tan();
    Light::Projector(Box::new(
        Projector::new(
            Vec3::new(0.2, -0.1, 0.3),
            frame,
            (tan, tan),
            Rgb::new(3.0, 2.0, 1.0),
        )
        .with_image(4, 3, test_texels())
        .with_profile(Profile::Spot {
            cos_total: 35f32.to_radians().cos(),
            cos_falloff_start: 20f32.to_radians().cos(),
            falloff: SpotFalloff::Linear,
        }),
    ))
}

/// ∫ I(ω) dω over the sphere by midpoint quadrature in (cos θ, φ).
fn integrate_intensity(light: &Light) -> Rgb {
    let (nt, np) = (2000, 64);
    let mut sum = Rgb::ZERO.as_dvec3();
    for i in 0..nt {
        let z = -1.0 + 2.0 * (i as f32 + 0.5) / nt as f32;
        for j in 0..np {
            let phi = 2.0 * PI * (j as f32 + 0.5) / np as f32;
            let r = (1.0 - z * z).sqrt();
            let w = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            sum += light.intensity(w).as_dvec3();
        }
    }
    (sum * (4.0 * PI as f64 / (nt * np) as f64)).as_vec3()
}

fn close(a: Rgb, b: Rgb, rel: f32) -> bool {
    (a - b).abs().max_element() <= rel * b.abs().max_element()
}

#[test]
fn point_and_spot_phi_match_numeric_integral() {
    let point = Light::Point {
        p: Vec3::ZERO,
        intensity: Rgb::new(1.0, 2.0, 3.0),
    };
    assert!(close(point.phi(), integrate_intensity(&point), 1e-4));
    for projector in [test_projector(), test_textured_spot()] {
        let num = integrate_intensity(&projector);
        assert!(
            close(projector.phi(), num, 1e-3),
            "projector phi {} vs numeric {num}",
            projector.phi()
        );
    }
    for (falloff, start) in [
        (SpotFalloff::Smoothstep, 25f32),
        (SpotFalloff::Linear, 25.0),
        (SpotFalloff::Linear, 0.0),
        (SpotFalloff::Linear, 40.0),
    ] {
        let spot = Light::Spot {
            p: Vec3::ZERO,
            frame: Frame::from_z(Vec3::new(0.3, 0.2, 0.9).normalize()),
            intensity: Rgb::splat(5.0),
            cos_total: 40f32.to_radians().cos(),
            cos_falloff_start: start.to_radians().cos(),
            falloff,
        };
        let num = integrate_intensity(&spot);
        assert!(
            close(spot.phi(), num, 2e-3),
            "{falloff:?} from {start}°: spot phi {} vs numeric {}",
            spot.phi(),
            num
        );
    }
}

#[test]
fn area_phi_matches_numeric_integral() {
    // Unit square emitter: ∫_A ∫_H L cosθ dω dA by quadrature over θ.
    let prims = [Primitive {
        shape: Shape::Triangle {
            p: [Vec3::ZERO, Vec3::X, Vec3::Y],
            n: None,
        },
        object: 0,
        uv: crate::geometry::NO_UV,
    }];
    for two_sided in [false, true] {
        let light = Light::Area(AreaLight {
            texture: None,
            radiance: Rgb::new(2.0, 1.0, 0.5),
            two_sided,
            prims: vec![0],
            distr: Distribution1D::new(&[0.5]),
            area: 0.5,
        });
        let Light::Area(a) = &light else {
            unreachable!()
        };
        let n = 4000;
        let mut sum = Rgb::ZERO;
        for i in 0..n {
            let theta = PI * (i as f32 + 0.5) / n as f32; // over the full sphere of directions
            let w = Vec3::new(theta.sin(), 0.0, theta.cos());
            let band = 2.0 * PI * theta.sin() * (PI / n as f32);
            sum += a.le(Vec3::Z, w, Vec2::ZERO) * theta.cos().abs() * band;
        }
        let num = sum * a.area;
        assert!(
            close(light.phi(), num, 1e-3),
            "two_sided={two_sided}: {} vs {}",
            light.phi(),
            num
        );
        // Emission leaves the front side only, unless two-sided.
        let mut rng = Rng::new(0, Domain::Test, 0, 0);
        for _ in 0..100 {
            let e = light.sample_le(&mut rng, &prims).unwrap();
            assert!(two_sided || e.ray.d.z > 0.0);
        }
    }
}

fn lights() -> (Vec<Light>, Vec<Primitive>) {
    let tri = |p: [Vec3; 3]| Primitive {
        shape: Shape::Triangle { p, n: None },
        object: 0,
        uv: crate::geometry::NO_UV,
    };
    // Two triangles of areas 0.5 and 2, so that picking by area matters.
    let prims = vec![
        tri([Vec3::ZERO, Vec3::X, Vec3::Y]),
        tri([
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(2.0, 0.0, 1.0),
            Vec3::new(0.0, 2.0, 1.0),
        ]),
    ];
    let area = |two_sided| {
        Light::Area(AreaLight {
            texture: None,
            radiance: Rgb::new(2.0, 1.0, 0.5),
            two_sided,
            prims: vec![0, 1],
            distr: Distribution1D::new(&[0.5, 2.0]),
            area: 2.5,
        })
    };
    let lights = vec![
        Light::Point {
            p: Vec3::new(0.1, 0.2, 0.3),
            intensity: Rgb::new(1.0, 2.0, 3.0),
        },
        Light::Spot {
            p: Vec3::ZERO,
            frame: Frame::from_z(Vec3::new(0.3, 0.2, 0.9).normalize()),
            intensity: Rgb::splat(5.0),
            cos_total: 40f32.to_radians().cos(),
            cos_falloff_start: 25f32.to_radians().cos(),
            falloff: SpotFalloff::Linear,
        },
        test_projector(),
        test_textured_spot(),
        area(false),
        area(true),
        Light::Directional {
            w: Vec3::new(0.0, -0.6, -0.8),
            irradiance: Rgb::splat(3.0),
            center: Vec3::ZERO,
            radius: 2.0,
        },
        Light::Environment {
            map: std::sync::Arc::new(test_env()),
            center: Vec3::new(0.5, 0.0, 0.0),
            radius: 2.0,
        },
    ];
    (lights, prims)
}

/// A 12 × 6 sky: a gradient and a black band, its zenith turned onto +z, where the
/// quadrature of `emission_densities_match_quadrature_and_sampling` has its pole (a
/// latitude-longitude density grows as 1 / sin θ toward the map's poles, which a grid
/// misaligned with them integrates with a 0.4% error; envmap.rs tests rotated maps).
fn test_env() -> EnvMap {
    let (w, h) = (12, 6);
    let texels = (0..w * h)
        .map(|k| match (k % w, k / w) {
            (_, 5) => Rgb::ZERO,
            (i, j) => Rgb::new(0.3 + 0.1 * i as f32, 0.6, 1.0 - 0.15 * j as f32),
        })
        .collect();
    let rot = glam::Mat3::from_rotation_z(0.4) * glam::Mat3::from_rotation_x(PI / 2.0);
    EnvMap::image(w, h, texels, Rgb::splat(0.8), rot)
}

/// An environment's power is the mean flux its emitted rays carry: each ray's beta
/// (Le / (pdf_pos pdf_dir)) averages to π R² ∫ Le dω, what `phi` says.
#[test]
fn environment_phi_is_the_mean_photon_flux() {
    let (lights, prims) = lights();
    let l = lights.last().unwrap();
    let mut rng = Rng::new(0, Domain::Test, 8, 0);
    let n = 400_000;
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let x = luminance(l.sample_le(&mut rng, &prims).unwrap().beta) as f64;
        sum += x;
        sum2 += x * x;
    }
    let mean = sum / n as f64;
    let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
    let phi = luminance(l.phi()) as f64;
    assert!((mean - phi).abs() <= 4.0 * se, "{mean} ± {se} vs phi {phi}");
}

/// The emitted radiance (or intensity, or irradiance) of a sampled ray, computed from
/// the light's parameters, not from `sample_le`.
fn emitted(l: &Light, e: &EmissionSample) -> Rgb {
    match l {
        Light::Point { .. } | Light::Spot { .. } | Light::Projector(_) => l.intensity(e.ray.d),
        Light::Area(a) => a.le(e.p.ng, e.ray.d, e.uv) * e.p.ng.dot(e.ray.d).abs(),
        Light::Directional { irradiance, .. } => *irradiance,
        Light::Environment { map, .. } => map.le(-e.ray.d),
    }
}

/// `pdf_le` against quadrature and against what `sample_le` does:
/// - ∫ pdf_dir dω = 1 over the sphere, by midpoint quadrature in (cos θ, φ): each kink
///   (the cosine at the horizon, the cone's edge) costs at most one band, h = 5e-4 in cos θ;
/// - the densities reported with each sample equal `pdf_le` of the sampled ray;
/// - sampled directions follow pdf_dir: the mean of g/pdf_dir over samples estimates
///   ∫ g dω over pdf_dir's support (a smooth g), within 4σ of the samples' spread;
/// - beta = Le |cos| / (pdf_pos pdf_dir), with Le from the light's parameters.
#[test]
fn emission_densities_match_quadrature_and_sampling() {
    let (lights, prims) = lights();
    let axis = Vec3::new(0.2, -0.5, 0.8).normalize();
    let g = |w: Vec3| (1.0 + w.dot(axis)).powi(2) as f64;
    let (nt, np) = (4000, 128);
    for l in &lights {
        let n_area = Vec3::Z; // every area-light triangle faces +z
        let dir_pdf = |w: Vec3| l.pdf_le(&Ray::new(Vec3::ZERO, w), n_area).1;
        let (mut pdf_int, mut g_int) = (0.0f64, 0.0f64);
        for i in 0..nt {
            let z = -1.0 + 2.0 * (i as f64 + 0.5) / nt as f64;
            for j in 0..np {
                let phi = 2.0 * std::f64::consts::PI * (j as f64 + 0.5) / np as f64;
                let r = (1.0 - z * z).sqrt();
                let w = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
                let d = dir_pdf(w) as f64;
                pdf_int += d;
                g_int += if d > 0.0 { g(w) } else { 0.0 };
            }
        }
        let dw = 4.0 * std::f64::consts::PI / (nt * np) as f64;
        let (pdf_int, g_int) = (pdf_int * dw, g_int * dw);
        let delta_dir = matches!(l, Light::Directional { .. });
        if !delta_dir {
            assert!((pdf_int - 1.0).abs() < 2e-3, "{l:?}: ∫pdf_dir = {pdf_int}");
        }
        let mut rng = Rng::new(0, Domain::Test, 4, 0);
        let n = 200_000;
        let (mut sum, mut sum2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let e = l.sample_le(&mut rng, &prims).unwrap();
            let (pos, dir) = l.pdf_le(&e.ray, e.p.ng);
            // 1e-4: pdf_le renormalises the ray's direction, and near the cone's edge the
            // falloff's slope (~1/(cos_falloff − cos_total) ≈ 7) amplifies that rounding.
            assert!(
                (pos - e.pdf_pos).abs() <= 1e-4 * pos && (dir - e.pdf_dir).abs() <= 1e-4 * dir,
                "{l:?}: pdf_le ({pos}, {dir}) vs sampled ({}, {})",
                e.pdf_pos,
                e.pdf_dir
            );
            assert_eq!(
                (e.delta_pos, e.delta_dir),
                (l.is_delta() && !delta_dir, delta_dir)
            );
            let beta = emitted(l, &e) / (e.pdf_pos * e.pdf_dir);
            assert!(
                (beta - e.beta).abs().max_element() <= 1e-4 * beta.max_element(),
                "{l:?}"
            );
            let x = g(e.ray.d) / e.pdf_dir as f64;
            sum += x;
            sum2 += x * x;
        }
        if !delta_dir {
            let mean = sum / n as f64;
            let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
            assert!(
                (mean - g_int).abs() <= 4.0 * se + 1e-3 * g_int,
                "{l:?}: {mean} ± {se} vs {g_int}"
            );
        }
    }
}

/// Points on an area light are uniform by area across its triangles: the mean of
/// h(p) / pdf_point over samples estimates ∫ h dA, which for a linear h is Σ A_i h(centroid_i).
#[test]
fn area_light_points_follow_pdf_point() {
    let (lights, prims) = lights();
    let Some(Light::Area(a)) = lights.iter().find(|l| matches!(l, Light::Area(_))) else {
        unreachable!()
    };
    let h = |p: Vec3| 1.0 + p.x as f64 + 2.0 * p.y as f64 + 3.0 * p.z as f64;
    let exact = 0.5 * h(Vec3::new(1.0, 1.0, 0.0) / 3.0) + 2.0 * h(Vec3::new(2.0, 2.0, 3.0) / 3.0);
    let mut rng = Rng::new(0, Domain::Test, 5, 0);
    let n = 200_000;
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    for _ in 0..n {
        let p = a.sample_point(&prims, rng.f32(), rng.vec2()).unwrap().0;
        let x = h(p.p) / a.pdf_point() as f64;
        sum += x;
        sum2 += x * x;
    }
    let mean = sum / n as f64;
    let se = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
    assert!((mean - exact).abs() <= 4.0 * se, "{mean} ± {se} vs {exact}");
}

#[test]
fn directional_phi_is_irradiance_times_disk() {
    let l = Light::Directional {
        w: -Vec3::Y,
        irradiance: Rgb::splat(3.0),
        center: Vec3::ZERO,
        radius: 2.0,
    };
    // Numeric: the emitting disk's area by quadrature, times E.
    let n = 1000;
    let mut inside = 0usize;
    for i in 0..n {
        for j in 0..n {
            let x = -2.0 + 4.0 * (i as f32 + 0.5) / n as f32;
            let y = -2.0 + 4.0 * (j as f32 + 0.5) / n as f32;
            inside += (x * x + y * y <= 4.0) as usize;
        }
    }
    let area = 16.0 * inside as f32 / (n * n) as f32;
    assert!(close(l.phi(), Rgb::splat(3.0 * area), 1e-3));
    // Sampled origins lie on the disk behind the scene.
    let mut rng = Rng::new(0, Domain::Test, 1, 0);
    for _ in 0..100 {
        let e = l.sample_le(&mut rng, &[]).unwrap();
        assert!((e.ray.o.y - 2.0).abs() < 1e-5 && e.ray.o.x.hypot(e.ray.o.z) <= 2.0 + 1e-5);
    }
}

#[test]
fn spot_emission_follows_falloff() {
    let spot = Light::Spot {
        p: Vec3::ZERO,
        frame: Frame::from_z(Vec3::Z),
        intensity: Rgb::ONE,
        cos_total: 30f32.to_radians().cos(),
        cos_falloff_start: 10f32.to_radians().cos(),
        falloff: SpotFalloff::Smoothstep,
    };
    // The fraction of photons inside the falloff-free core equals its share of phi.
    let mut rng = Rng::new(0, Domain::Test, 2, 0);
    let n = 200_000;
    let core = (0..n)
        .filter(|_| spot.sample_le(&mut rng, &[]).unwrap().ray.d.z >= 10f32.to_radians().cos())
        .count();
    let share = 2.0 * PI * (1.0 - 10f32.to_radians().cos()) / spot.phi().x;
    assert!((core as f32 / n as f32 - share).abs() < 0.01);
}
