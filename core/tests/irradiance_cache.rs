//! The irradiance cache against independent truth: its gradients against finite differences
//! of brute-force gathers, its images against uncached final gathering, and the leak check.

mod common;
use common::*;
use glam::Vec3;
use photonfarm_core::geometry::Ray;
use photonfarm_core::integrators::pm::{build_irradiance_cache, gather_irradiance};
use photonfarm_core::photon::irradiance_cache::{IcSettings, IrradianceCache};
use photonfarm_core::photon::{PhotonMaps, PhotonSettings};
use photonfarm_core::scene::format::{PmDesc, SceneDesc};
use photonfarm_core::scene::Scene;
use photonfarm_core::shading::Shading;

/// A floor (rotated by `tilt_deg` about the z axis through the origin) under a uniform white
/// sky, with a black block at x ∈ [0.3, 1.3] standing on it: E on the floor is π times the
/// unoccluded projected solid angle, smooth, and falls toward the block. No photons are needed
/// (escaped gather rays see the sky), so a gather is exact up to its own sampling noise.
fn sky_scene(tilt_deg: f32) -> Scene {
    let src = format!(
        r#"{{
      "camera": {{ "eye": [0, 3, 3], "target": [0, 0, 0], "fov_deg": 40, "width": 8, "height": 8 }},
      "background": [1, 1, 1],
      "materials": {{ "w": {{ "diffuse": {{ "albedo": [0.5, 0.5, 0.5] }} }}, "black": {{ "diffuse": {{ "albedo": [0, 0, 0] }} }} }},
      "objects": [
        {{ "shape": {{ "quad": {{ "corners": [[-20, 0, 20], [20, 0, 20], [20, 0, -20], [-20, 0, -20]] }} }}, "material": "w",
           "transform": {{ "rotate": {{ "axis": [0, 0, 1], "angle_deg": {tilt_deg} }} }} }},
        {{ "shape": {{ "box": {{}} }}, "material": "black",
           "transform": {{ "scale": [0.5, 0.5, 2], "translate": [0.8, 0.5, 0] }} }}
      ],
      "lights": [ {{ "point": {{ "position": [0, -5, 0], "intensity": [1, 1, 1] }} }} ]
    }}"#
    );
    let desc: SceneDesc = serde_json::from_str(&src).unwrap();
    scene(&desc)
}

fn empty_maps() -> PhotonMaps {
    let s = sky_scene(0.0);
    let ps = PhotonSettings::from_desc(&PmDesc::default(), &s);
    PhotonMaps::build(Vec::new(), Vec::new(), ps, 64)
}

/// The floor's shading point at x (straight above, looking down).
fn floor_at<'a>(scene: &'a Scene, x: f32) -> Shading<'a> {
    let o = Vec3::new(x, 0.2, 0.0) + scene_offset(scene);
    let hit = scene
        .intersect(&Ray::new(o, -Vec3::Y))
        .expect("floor below");
    Shading::new(scene, &hit, Vec3::Y).expect("lit side")
}

/// Render space is camera-relative: world points move by −eye.
fn scene_offset(scene: &Scene) -> Vec3 {
    -scene.world_origin.as_vec3()
}

fn ic(rays: u32) -> IcSettings {
    IcSettings {
        enabled: true,
        rays,
        ..Default::default()
    }
}

/// The translational gradient along x against a central difference of two brute-force gathers
/// (δ = 0.05; 65k rays each), and the rotational gradient about z against floors tilted by
/// ±2°. Five records with independent rays give the spread that sets the tolerance.
#[test]
fn gradients_match_finite_differences() {
    let maps = empty_maps();
    let flat = sky_scene(0.0);
    let x0 = -0.2;
    let d = 0.05;
    let brute = |scene: &Scene, x: f32| {
        let sh = floor_at(scene, x);
        gather_irradiance(&maps, scene, &sh, &ic(65536), 1).e[0]
    };
    let fd_t = (brute(&flat, x0 + d) - brute(&flat, x0 - d)) / (2.0 * d);
    let a = 2f32.to_radians();
    let (plus, minus) = (sky_scene(2.0), sky_scene(-2.0));
    let fd_r = (brute(&plus, x0) - brute(&minus, x0)) / (2.0 * a);
    let e0 = brute(&flat, x0);
    let sh = floor_at(&flat, x0);
    let recs: Vec<_> = (0..5)
        .map(|s| gather_irradiance(&maps, &flat, &sh, &ic(4096), 100 + s))
        .collect();
    let gt: Vec<f32> = recs.iter().map(|r| r.grad_t[0][0]).collect();
    let gr: Vec<f32> = recs.iter().map(|r| r.grad_r[0][2]).collect();
    let stats = |v: &[f32]| {
        let m = v.iter().sum::<f32>() / v.len() as f32;
        let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f32>() / (v.len() - 1) as f32).sqrt();
        (m, sd)
    };
    let (mt, st) = stats(&gt);
    let (mr, sr) = stats(&gr);
    eprintln!("E {e0}: ∂E/∂x fd {fd_t} vs {mt} ± {st}; ∂E/∂θz fd {fd_r} vs {mr} ± {sr}");
    // Both differences are large (the block takes a growing share of the sky toward +x).
    assert!(fd_t < -0.2 && fd_r.abs() > 0.2, "fd {fd_t} {fd_r}");
    // Within 10% of the difference plus 4 standard errors of the records' mean: the discrete
    // gradient formulas are first order in the cell size, not exact.
    for (name, fd, m, s) in [("translation", fd_t, mt, st), ("rotation", fd_r, mr, sr)] {
        assert!(
            (m - fd).abs() <= 0.1 * fd.abs() + 4.0 * s / 5f32.sqrt(),
            "{name}: gradient {m} ± {s} vs finite difference {fd}"
        );
    }
}

/// A floor and a back wall lit by a point light at grazing angle (0.05 above the floor, 1.5 in
/// front of the wall): the floor's indirect irradiance, from the wall, falls smoothly with the
/// distance to it. Records every 0.25 along the floor (gathered through the photon map), against
/// 16k-ray gathers between them: first-order interpolation must beat zeroth order.
#[test]
fn gradients_reduce_interpolation_error_under_a_grazing_point_light() {
    let src = r#"{
      "camera": { "eye": [0, 1.5, 2.5], "target": [0, 0, 0], "fov_deg": 50, "width": 16, "height": 16 },
      "render": { "spp": 1, "integrator": { "pm": { "photons": 400000, "caustic_photons": 0, "irradiance_cache": "off" } } },
      "materials": { "w": { "diffuse": { "albedo": [0.8, 0.8, 0.8] } } },
      "objects": [
        { "shape": { "quad": { "corners": [[-3, 0, 3], [3, 0, 3], [3, 0, -1], [-3, 0, -1]] } }, "material": "w" },
        { "shape": { "quad": { "corners": [[-3, 0, -1], [3, 0, -1], [3, 3, -1], [-3, 3, -1]] } }, "material": "w" }
      ],
      "lights": [ { "point": { "position": [0, 0.05, 0.5], "intensity": [5, 5, 5] } } ]
    }"#;
    let desc: SceneDesc = serde_json::from_str(src).unwrap();
    let s = scene(&desc);
    let (prepared, _) = photonfarm_core::integrators::prepare(&s, &settings(&desc, &s), 0);
    let Some(d) = prepared.data_as::<photonfarm_core::integrators::pm::PmData>() else {
        panic!("pm")
    };
    let maps = d.maps.as_ref().expect("maps");
    let at = |z: f32| {
        let o = Vec3::new(0.0, 0.2, z) + scene_offset(&s);
        let hit = s.intersect(&Ray::new(o, -Vec3::Y)).expect("floor");
        Shading::new(&s, &hit, Vec3::Y).expect("lit side")
    };
    let zs: Vec<f32> = (0..9).map(|i| -0.9 + 0.25 * i as f32).collect();
    let records: Vec<_> = zs
        .iter()
        .map(|&z| {
            let mut r = gather_irradiance(maps, &s, &at(z), &ic(4096), 11);
            r.r = 2.0 * 0.25 / ic(1).error;
            r
        })
        .collect();
    let err = |gradients: bool| {
        let cache =
            IrradianceCache::from_records(IcSettings { gradients, ..ic(1) }, records.clone());
        let mut se = 0.0f64;
        for i in 0..30 {
            let sh = at(-0.85 + 0.06 * i as f32);
            let truth = gather_irradiance(maps, &s, &sh, &ic(16384), 5).e[0];
            let got = cache.interpolate(sh.sp.p, sh.frame.z).expect("covered")[0];
            se += ((got - truth) as f64).powi(2);
        }
        (se / 30.0).sqrt()
    };
    let (with, without) = (err(true), err(false));
    eprintln!("grazing light: interpolation RMSE with gradients {with:.5}, without {without:.5}");
    assert!(with < 0.75 * without, "with {with} vs without {without}");
}

/// First-order interpolation beats zeroth order: over the floor between records, the cache
/// with gradients is closer to brute-force gathers than the same records without them.
#[test]
fn gradients_reduce_interpolation_error() {
    let maps = empty_maps();
    let flat = sky_scene(0.0);
    let spacing = 0.25;
    let xs: Vec<f32> = (0..8).map(|i| -1.6 + spacing * i as f32).collect();
    let records: Vec<_> = xs
        .iter()
        .map(|&x| {
            let mut r = gather_irradiance(&maps, &flat, &floor_at(&flat, x), &ic(4096), 7);
            // Valid across the gap to the next record.
            r.r = 2.0 * spacing / ic(1).error;
            r
        })
        .collect();
    let err = |gradients: bool| {
        let s = IcSettings { gradients, ..ic(1) };
        let cache = IrradianceCache::from_records(s, records.clone());
        let mut se = 0.0f64;
        let mut n = 0;
        for i in 0..28 {
            let x = -1.5 + 0.05 * i as f32;
            let sh = floor_at(&flat, x);
            let truth = gather_irradiance(&maps, &flat, &sh, &ic(16384), 3).e[0];
            let got = cache.interpolate(sh.sp.p, sh.frame.z).expect("covered")[0];
            se += ((got - truth) as f64).powi(2);
            n += 1;
        }
        (se / n as f64).sqrt()
    };
    let (with, without) = (err(true), err(false));
    eprintln!("interpolation RMSE: with gradients {with:.4}, without {without:.4}");
    // Measured: 0.0094 against 0.0164 (1.74×); part of both is the records' and the truth's
    // own noise (4096 and 16384 rays), which gradients cannot remove.
    assert!(with < 0.75 * without, "with {with} vs without {without}");
}

/// Counts uses of records, at the pixel centres' first hits, that leak: the record lies behind
/// an occluder as seen from the point (across thin-wall's partition), or on a surface turned
/// more than 60° from the point's (past a room corner). Records made with `ablate` applied.
fn leaks(name: &str, ablate: impl Fn(&mut IcSettings)) -> (usize, usize) {
    let mut desc = bundled(&format!("{name}.json"), 64);
    pm(&mut desc).irradiance_cache = photonfarm_core::scene::format::Toggle::On;
    pm(&mut desc).photons = 50_000;
    let s = scene(&desc);
    let (prepared, _) = photonfarm_core::integrators::prepare(&s, &settings(&desc, &s), 0);
    let Some(d) = prepared.data_as::<photonfarm_core::integrators::pm::PmData>() else {
        panic!("pm")
    };
    let maps = d.maps.as_ref().unwrap();
    let mut ic = maps.cache.as_ref().expect("cache on").settings;
    ablate(&mut ic);
    let (cache, _) = build_irradiance_cache(&s, maps, ic, 0, 0, 63);
    let (mut uses, mut bad) = (0, 0);
    for y in 0..64 {
        for x in 0..64 {
            let ray = s
                .camera
                .generate_ray(x, y, glam::Vec2::splat(0.5), glam::Vec2::splat(0.5));
            let Some(hit) = s.intersect(&ray) else {
                continue;
            };
            let Some(sh) = Shading::new(&s, &hit, -ray.d) else {
                continue;
            };
            if !sh.material.is_lambertian() {
                continue;
            }
            let (p, n) = (sh.sp.p, sh.frame.z);
            cache.valid(p, n, |i, _| {
                uses += 1;
                let r = &cache.records[i as usize];
                let (q, nq) = (Vec3::from_array(r.p), Vec3::from_array(r.n));
                let o = p + n * 1e-3;
                let to = q + nq * 1e-3 - o;
                let blocked = s
                    .intersect(&Ray::new(o, to.normalize()))
                    .is_some_and(|h| h.t < to.length() * 0.999);
                if blocked || n.dot(nq) < 0.5 {
                    bad += 1;
                }
            });
        }
    }
    (uses, bad)
}

/// With every safeguard no use leaks; without neighbour clamping, records beside thin-wall's
/// partition reach across it; without the normal test, records on the boxes' tops reach over
/// their edges (the gather never saw the side faces, so its nearest hit does not bound them).
#[test]
fn no_record_is_used_across_the_partition_or_past_a_corner() {
    let mut without = [0usize; 2];
    for name in ["thin-wall", "cornell-box"] {
        let (uses, bad) = leaks(name, |_| {});
        let (_, bad_normal) = leaks(name, |s| s.normal_test = false);
        let (_, bad_clamp) = leaks(name, |s| s.neighbour_clamping = false);
        eprintln!("{name}: {uses} uses, {bad} leak; without the normal test {bad_normal}, without neighbour clamping {bad_clamp}");
        assert_eq!(bad, 0, "{name}: {bad} of {uses} record uses leak");
        without[0] += bad_normal;
        without[1] += bad_clamp;
    }
    assert!(without[0] > 0, "the check does not see leaks past corners");
    assert!(
        without[1] > 0,
        "the check does not see leaks across the partition"
    );
}

/// 8×8 block means of `seeds` renders at 64²: their mean and standard error per block.
fn blocks(desc: &SceneDesc, spp: u32, seeds: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let per: Vec<Vec<Vec3>> = (0..seeds)
        .map(|k| {
            let mut d = desc.clone();
            d.render.seed = 500 + k;
            let px = render_pipeline(&d, spp).0.film.pixels();
            assert!(px.iter().all(|p| p.is_finite() && p.min_element() >= 0.0));
            let mut b = vec![Vec3::ZERO; 64];
            for (i, p) in px.iter().enumerate() {
                let (x, y) = (i % 64, i / 64);
                b[(y / 8) * 8 + x / 8] += *p / 64.0;
            }
            b
        })
        .collect();
    let k = seeds as f32;
    let mean: Vec<Vec3> = (0..64)
        .map(|b| per.iter().map(|r| r[b]).sum::<Vec3>() / k)
        .collect();
    let se = (0..64)
        .map(|b| {
            let var = per.iter().map(|r| (r[b] - mean[b]).powf(2.0)).sum::<Vec3>() / (k - 1.0);
            (var / k).powf(0.5)
        })
        .collect();
    (mean, se)
}

/// With gradients and a small error bound, the cached image is the uncached final-gather image
/// within noise: every 8×8 block within 5σ and the mean z² within 5 standard errors of 1,
/// σ from 6 seeds of each (the seeds' photon maps are shared by both, so σ overstates the
/// difference's noise a little: the test is conservative only there).
#[test]
fn cached_image_matches_uncached_final_gathering() {
    for name in ["cornell-box", "thin-wall", "cornell-spheres"] {
        let mut desc = bundled(&format!("{name}.json"), 64);
        pm(&mut desc).photons = 100_000;
        pm(&mut desc).caustic_photons = 20_000;
        pm(&mut desc).irradiance_cache = photonfarm_core::scene::format::Toggle::Off;
        let (u, su) = blocks(&desc, 16, 6);
        pm(&mut desc).irradiance_cache = photonfarm_core::scene::format::Toggle::On;
        pm(&mut desc).ic_error = 0.1;
        let (c, sc) = blocks(&desc, 16, 6);
        let (mut z2, mut worst) = (0.0f32, (0.0f32, 0usize));
        for b in 0..64 {
            let sigma = (su[b].powf(2.0) + sc[b].powf(2.0))
                .powf(0.5)
                .max(Vec3::splat(1e-6));
            let z = ((c[b] - u[b]).abs() / sigma).to_array();
            for zc in z {
                z2 += zc * zc;
                if zc > worst.0 {
                    worst = (zc, b);
                }
            }
        }
        let mean_z2 = z2 / 192.0;
        eprintln!(
            "{name}: mean z² {mean_z2:.2}, worst z {:.2} at block {} ({} vs {})",
            worst.0, worst.1, c[worst.1], u[worst.1]
        );
        assert!(
            worst.0 < 5.0,
            "{name}: block {} off by {:.1}σ",
            worst.1,
            worst.0
        );
        assert!(
            mean_z2 < 1.0 + 5.0 * (2.0f32 / 192.0).sqrt(),
            "{name}: mean z² {mean_z2}"
        );
    }
}

/// A budgeted pre-pass (`PhotonSettings::ic_budget_seconds`) records the rays it chose, and
/// the unbudgeted pre-pass with that count gives the same records bit for bit (what makes a
/// `--time` render repeatable from its recorded settings). A budget no probe fits keeps the
/// probe's 32 rays; an ample one stops at the rays asked for.
#[test]
fn a_budgeted_pre_pass_is_repeated_by_its_recorded_rays() {
    use photonfarm_core::integrators::pm::{PmData, PmSettings};
    let mut desc = bundled("cornell-box.json", 48);
    pm(&mut desc).irradiance_cache = photonfarm_core::scene::format::Toggle::On;
    pm(&mut desc).photons = 20_000;
    pm(&mut desc).ic_rays = 96;
    let s = scene(&desc);
    let run = |budget: Option<f32>, rays: Option<u32>| {
        let mut st = settings(&desc, &s);
        st.update_integrator::<PmSettings>(|pm| {
            pm.photons.ic_budget_seconds = budget;
            if let Some(r) = rays {
                pm.photons.ic.rays = r;
            }
        });
        let (prepared, report) = photonfarm_core::integrators::prepare(&s, &st, 0);
        let pm = prepared.settings.integrator_as::<PmSettings>().unwrap();
        assert_eq!(pm.photons.ic_budget_seconds, None, "the budget is spent");
        let rays = pm.photons.ic.rays;
        let d = prepared.data_as::<PmData>().unwrap();
        let records: Vec<[f32; 3]> = d.records.iter().map(|r| r.p).collect();
        let figures = report
            .get::<photonfarm_core::integrators::pm::PmReport>()
            .and_then(|r| r.irradiance_cache.clone())
            .expect("the cache ran");
        (rays, records, figures)
    };
    let (tiny, tiny_records, tiny_report) = run(Some(1e-9), None);
    assert_eq!(tiny, 32, "no budget fits more than the probe");
    assert_eq!(tiny_report.budget.as_ref().unwrap().probe_rays, 32);
    assert_eq!(tiny_records, run(None, Some(32)).1);
    let (ample, ample_records, _) = run(Some(1e6), None);
    assert_eq!(ample, 96, "an ample budget stops at the rays asked for");
    assert_eq!(ample_records, run(None, Some(96)).1);
    assert!(!ample_records.is_empty());
}
