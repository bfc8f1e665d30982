//! `auto`'s pilot against measured truth: the error it predicts for a candidate after N units
//! (iterations, or passes of the scene's spp) against the RMSE[0,1] that candidate's render of
//! N units actually has against the Mitsuba reference (its own noise removed).

mod common;

use common::{bundled, data_dir, scene};
use photonfarm_core::image_io::{read_exr, rmse_clamped};
use photonfarm_core::integrators::auto::{self, AutoDesc, Effort};
use photonfarm_core::integrators::{render_progressive, render_scene};
use photonfarm_core::scene::format::{IntegratorDesc, SceneDesc};
use photonfarm_core::scene::Scene;

/// The stated factor: each prediction within 2× of the measured error, either way.
const FACTOR: f64 = 2.0;
/// Pilot units per half, and units of the measured render.
const PILOT_UNITS: u32 = 3;
const UNITS: u32 = 8;

/// Bundled scene `file` at `res`², its integrator `auto` with the default candidates.
fn auto_scene(file: &str, res: u32) -> (SceneDesc, Scene) {
    let mut d = bundled(file, res);
    d.render.integrator = IntegratorDesc::new("auto", &AutoDesc::default());
    let s = scene(&d);
    (d, s)
}

fn check_scene(name: &str) {
    let (d, s) = auto_scene(&format!("{name}.json"), 128);
    let (mut cands, left_out) = auto::candidates(&d, &s, "test").unwrap();
    assert!(left_out.is_empty(), "{left_out:?}");
    let patches = auto::pilot_patches(128, 128);
    let ms: Vec<_> = cands
        .iter_mut()
        .map(|c| {
            // pm's pilot-sized maps, as a 1 s share would size them.
            auto::pilot_light_pass(&mut c.settings, 1.0);
            auto::measure(&s, c, &patches, Effort::Units(PILOT_UNITS))
        })
        .collect();
    let estimates = auto::estimates(&ms);
    let (_, _, reference) = read_exr(&data_dir().join(name).join("mitsuba-128.exr")).unwrap();
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(data_dir().join(name).join("mitsuba-128.exr.json")).unwrap(),
    )
    .unwrap();
    let reference_noise = json["stderr_rms"].as_f64().unwrap();
    let (mut report, mut ratios) = (Vec::new(), Vec::new());
    for (c, e) in cands.iter().zip(&estimates) {
        let pixels = if c.iterates {
            let p = render_progressive(&s, &c.settings, &|done, _| done >= UNITS);
            p.output.film.pixels()
        } else {
            // N passes of spp over one light pass of the pilot's size.
            let mut settings = c.settings.clone();
            settings.spp *= UNITS;
            render_scene(&s, &settings).0.film.pixels()
        };
        let measured2 = rmse_clamped(&pixels, &reference).powi(2) - reference_noise.powi(2);
        let predicted = e.mse_at(UNITS as f64, 1.0).sqrt();
        let measured = measured2.max(1e-12).sqrt();
        report.push(format!(
            "{}: predicted {predicted:.4} (bias {:.4}), measured {measured:.4}",
            c.name,
            e.bias2_at(UNITS as f64, 1.0).sqrt()
        ));
        ratios.push(predicted / measured);
    }
    let report = report.join("\n  ");
    eprintln!("{name}:\n  {report}");
    for r in ratios {
        assert!(
            (1.0 / FACTOR..=FACTOR).contains(&r),
            "{name}: a prediction {r:.2}× the measured error:\n  {report}"
        );
    }
}

#[test]
fn predicted_errors_match_the_measured_errors_on_cornell_box() {
    check_scene("cornell-box");
}

/// pm is the least well predicted here, 1.73× over (0.0145 for 0.0084 measured): its camera
/// passes vary more from pass to pass than their 8-pass mean's error implies. bpt's S-D-S
/// paths are seen as its missed tail (1.22× over), which no longer reads as bias in the
/// others (pm was 2.0× over while it did).
#[test]
fn predicted_errors_match_the_measured_errors_on_cornell_spheres() {
    check_scene("cornell-spheres");
}

/// pm's pilot reads the part of its light pass's variance that the caustic map adds (what
/// a budget's bigger pass shrinks no further than the scene's caustic count allows): against
/// the caustic term alone rendered over two independent maps of the pilot's size at 4× a
/// pilot unit's samples, within the stated factor. On cornell-spheres the caustics are a
/// small part of the pass's variance (the global map and the cache are most of it), so
/// reading all of it, or none, fails.
#[test]
fn the_pilot_reads_the_caustic_maps_part_of_the_light_pass_variance() {
    use photonfarm_core::integrators::pm::{PmSettings, Terms};
    let (d, s) = auto_scene("cornell-spheres.json", 128);
    let (cands, _) = auto::candidates(&d, &s, "test").unwrap();
    let mut c = cands.into_iter().find(|c| c.name == "pm").unwrap();
    let growth = auto::pilot_light_pass(&mut c.settings, 1.0);
    let m = auto::measure(
        &s,
        &c,
        &auto::pilot_patches(128, 128),
        Effort::Units(PILOT_UNITS),
    )
    .with_caustic_growth(growth);
    let e = auto::estimates(&[m]).remove(0);
    let [a, b] = [11u64, 12].map(|seed| {
        let mut settings = c.settings.clone();
        settings.seed = seed;
        settings.spp *= 4;
        settings.update_integrator::<PmSettings>(|p| p.terms = Terms::CAUSTIC);
        render_scene(&s, &settings).0.film.pixels()
    });
    // Var of one map's term: half the mean square difference of two (values below 1 here).
    let truth = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (0..3).map(|k| ((x[k] - y[k]) as f64).powi(2)).sum::<f64>() / 3.0)
        .sum::<f64>()
        / (2.0 * a.len() as f64);
    let (read, all) = (e.caustic_pass_variance, e.light_pass_variance);
    eprintln!("caustic map's variance: pilot {read:.3e}, truth {truth:.3e}; the pass's {all:.3e}");
    assert!(
        (truth / FACTOR..=truth * FACTOR).contains(&read),
        "the pilot read {read:.3e} for {truth:.3e} (the whole pass {all:.3e})"
    );
    assert!(
        all > FACTOR * truth,
        "the caustics are most of the pass here: {all:.3e}"
    );
}

/// A pilot of one unit reads one merge radius: the bias decay comes from the schedule the
/// settings state (γ = 1 − α for r² ∝ i^(α−1)), not 0 (a bias that never shrinks).
#[test]
fn a_one_unit_pilot_takes_the_radius_schedule_from_the_settings() {
    let (d, s) = auto_scene("cornell-box.json", 32);
    let (cands, _) = auto::candidates(&d, &s, "test").unwrap();
    let patches = auto::pilot_patches(32, 32);
    for name in ["ppm", "vcm"] {
        let mut c = cands.iter().find(|c| c.name == name).unwrap().clone();
        auto::pilot_light_pass(&mut c.settings, 0.1);
        let m = auto::measure(&s, &c, &patches, Effort::Units(1));
        let e = auto::estimates(&[m]).remove(0);
        // Both default to α = 0.75 (docs/scene-format.md).
        assert!(
            (e.bias_decay - 0.25).abs() < 1e-4,
            "{name}: bias decay {} from a one-unit pilot",
            e.bias_decay
        );
    }
}

/// With translucent objects only pm renders their diffusion profile; the others converge to
/// another image (the profile's local limit), so they are left out, and with one candidate
/// left no pilot runs: the whole budget is pm's. Without translucent objects every candidate
/// stays.
#[test]
fn a_translucent_scene_leaves_the_candidates_without_the_profile_out() {
    let (d, s) = auto_scene("subsurface.json", 32);
    let (cands, left_out) = auto::candidates(&d, &s, "test").unwrap();
    let names: Vec<&str> = cands.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["pm"]);
    let out: Vec<&str> = left_out.iter().map(|l| l.integrator.as_str()).collect();
    assert_eq!(out, ["vcm", "bpt", "pt", "ppm"]);
    assert!(left_out
        .iter()
        .all(|l| l.reason == auto::NO_SUBSURFACE_PROFILE));
    let t0 = std::time::Instant::now();
    let (report, winner) = auto::choose(&s, &d, "test", 30.0, t0, 1.0).unwrap();
    assert_eq!(report.winner, "pm");
    assert_eq!(winner.render.integrator.name(), "pm");
    assert!(report.candidates.is_empty() && report.pilot_seconds == 0.0);
    assert!(t0.elapsed().as_secs_f64() < 5.0, "no pilot should have run");

    let (d, s) = auto_scene("cornell-spheres.json", 32);
    let (cands, left_out) = auto::candidates(&d, &s, "test").unwrap();
    assert_eq!(cands.len(), 5);
    assert!(left_out.is_empty(), "{left_out:?}");
    // ppm's pilot runs the scene's spp per iteration, its render (if it wins) 1, as
    // `render --integrator ppm --time` would; the others render what their pilot ran.
    assert!(d.render.spp > 1);
    for c in &cands {
        let render_spp = if c.name == "ppm" { 1 } else { c.settings.spp };
        assert_eq!(c.desc.render.spp, render_spp, "{}", c.name);
    }
    let ppm = cands.iter().find(|c| c.name == "ppm").unwrap();
    assert_eq!(ppm.settings.spp, d.render.spp);
}
