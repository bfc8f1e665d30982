//! `photonfarm sweep` end to end: error figures against known truth, integrators and
//! iterations as axes, the loopback farm reproducing the local reference.

mod common;
use common::*;
use std::path::Path;

/// `photonfarm sweep` of the test scene against `reference` into `out`, with the tiny common
/// settings and `grid`.
fn run_sweep(reference: &Path, out: &Path, grid: &[&str]) -> std::process::Output {
    bin()
        .args(["sweep", scene().to_str().unwrap(), "--reference"])
        .arg(reference)
        .arg("-o")
        .arg(out)
        .args(SWEEP_COMMON)
        .args(grid)
        .output()
        .unwrap()
}

/// Renders the reference of a sweep test (3000 global photons) to `out`, with `extra` flags.
fn render_sweep_reference(out: &Path, extra: &[&str]) {
    let r = bin()
        .args(["render", scene().to_str().unwrap(), "-q", "-o"])
        .arg(out)
        .args(["--photons", "3000"])
        .args(SWEEP_COMMON)
        .args(extra)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn sweep_runs_end_to_end_with_right_error_figures() {
    let dir = fresh_dir("sweep");
    // The reference is this renderer at one setting; the sweep includes that setting, whose
    // error must be exactly zero (determinism), and another, whose error must not.
    let reference = dir.join("ref.exr");
    render_sweep_reference(&reference, &[]);
    // Its terms, rendered alone with the same settings, sit beside it as the sweep expects.
    for term in ["caustic", "indirect"] {
        render_sweep_reference(&dir.join(format!("ref.{term}.exr")), &["--term", term]);
    }
    let out = dir.join("sweep");
    // `3k`: counts take suffixes.
    let s = run_sweep(&reference, &out, &["--photons", "3k,500", "--repeat", "2"]);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let (header, rows) = read_sweep_csv(&out);
    assert_eq!(rows.len(), 4, "2 configurations × 2 repeats");
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    for row in &rows {
        let rmse: f64 = row[col("rmse")].parse().unwrap();
        let caustic: f64 = row[col("caustic_rmse")].parse().unwrap();
        let indirect: f64 = row[col("indirect_rmse")].parse().unwrap();
        if row[col("photons")] == "3000" {
            assert_eq!(
                rmse, 0.0,
                "the reference's own settings must reproduce it exactly"
            );
            assert_eq!(
                (caustic, indirect),
                (0.0, 0.0),
                "terms at the reference's settings"
            );
        } else {
            assert!(rmse > 0.0);
            // 500 global photons change the indirect term; the caustic map is the same.
            assert!(indirect > 0.0);
            assert_eq!(caustic, 0.0);
        }
        assert!(row[col("total_s")].parse::<f64>().unwrap() > 0.0);
    }
    for f in [
        "sweep.md",
        "sweep.svg",
        "run000.exr",
        "run000-error.png",
        "run001.exr",
    ] {
        assert!(out.join(f).exists(), "missing {f}");
    }
    let svg = std::fs::read_to_string(out.join("sweep.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("Pareto"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--integrator` and `--iterations` are axes: the sweep's vcm × 2 iterations reproduces
/// `render --integrator vcm --iterations 2` exactly, the other three configurations do not.
#[test]
fn sweep_varies_integrators_and_iterations() {
    let dir = fresh_dir("sweep-integrators");
    let reference = dir.join("ref.exr");
    let r = bin()
        .args(["render", scene().to_str().unwrap(), "-q", "-o"])
        .arg(&reference)
        .args(["--integrator", "vcm", "--iterations", "2"])
        .args(&SWEEP_COMMON[..6])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let out = dir.join("sweep");
    let s = run_sweep(
        &reference,
        &out,
        &["--integrator", "pt,vcm", "--iterations", "1,2"],
    );
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let (header, rows) = read_sweep_csv(&out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let mut seen: Vec<(String, String)> = Vec::new();
    for row in &rows {
        let key = (
            row[col("integrator")].clone(),
            row[col("iterations")].clone(),
        );
        let rmse: f64 = row[col("rmse")].parse().unwrap();
        if key == ("vcm".to_string(), "2".to_string()) {
            assert_eq!(rmse, 0.0, "vcm × 2 must reproduce the reference exactly");
        } else {
            assert!(rmse > 0.0, "{key:?}");
        }
        seen.push(key);
    }
    assert_eq!(seen.len(), 4, "{seen:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_on_a_loopback_farm_reproduces_the_local_reference_exactly() {
    let dir = fresh_dir("sweep-farm");
    let reference = dir.join("ref.exr");
    render_sweep_reference(&reference, &[]);
    let out = dir.join("sweep");
    let s = run_sweep(
        &reference,
        &out,
        &["--photons", "3000,500", "--workers", "2"],
    );
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let (header, rows) = read_sweep_csv(&out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(rows.len(), 2);
    for row in &rows {
        let rmse: f64 = row[col("rmse")].parse().unwrap();
        // The farm's image is bit-identical to the local render at the reference's settings.
        if row[col("photons")] == "3000" {
            assert_eq!(rmse, 0.0);
        } else {
            assert!(rmse > 0.0);
        }
        assert!(row[col("total_s")].parse::<f64>().unwrap() > 0.0);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The sweep's CSV as (header, rows).
fn read_sweep_csv(out: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let split = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
    let mut lines = csv.lines();
    let header = split(lines.next().unwrap());
    (header, lines.map(split).collect())
}

#[test]
fn sweep_reports_a_known_perturbation_of_its_reference() {
    use photonfarm_core::image_io::{read_exr, write_exr};
    use photonfarm_core::Rgb;
    let dir = fresh_dir("sweep-perturbed");
    // The sweep at the reference's own settings renders the original exactly (determinism), so
    // against the original + δ its figures must be exactly those of −δ.
    let original = dir.join("original.exr");
    render_sweep_reference(&original, &[]);
    let (w, h, pixels) = read_exr(&original).unwrap();
    let delta = Rgb::new(0.05, 0.0, 0.02);
    let perturbed: Vec<Rgb> = pixels.iter().map(|p| *p + delta).collect();
    let reference = dir.join("perturbed.exr");
    write_exr(&reference, w, h, &perturbed).unwrap();
    // Settings beside it that name another scene: the sweep warns, and still measures.
    std::fs::write(
        dir.join("perturbed.exr.json"),
        r#"{"scene": "scenes/thin-wall.json"}"#,
    )
    .unwrap();
    let out = dir.join("sweep");
    let s = run_sweep(&reference, &out, &["--photons", "3000"]);
    let stderr = String::from_utf8_lossy(&s.stderr);
    assert!(s.status.success(), "{stderr}");
    assert!(
        stderr.contains("warning:") && stderr.contains("scenes/thin-wall.json"),
        "{stderr}"
    );
    let (header, rows) = read_sweep_csv(&out);
    let col = |name: &str| -> f64 {
        let i = header.iter().position(|h| h == name).unwrap();
        rows[0][i].parse().unwrap()
    };
    assert_eq!(rows.len(), 1);
    // RMSE = √((0.05² + 0 + 0.02²) / 3); bias is image − reference.
    let close = |name: &str, want: f64| {
        let got = col(name);
        assert!((got - want).abs() < 2e-6, "{name}: {got} vs {want}");
    };
    close("rmse", ((0.05f64.powi(2) + 0.02f64.powi(2)) / 3.0).sqrt());
    close("bias_r", -0.05);
    close("bias_g", 0.0);
    close("bias_b", -0.02);
    // relMSE: mean over pixels and channels of δ² / (reference² + 0.01).
    let rel: f64 = perturbed
        .iter()
        .flat_map(|p| p.to_array().into_iter().zip(delta.to_array()))
        .map(|(r, d)| f64::from(d).powi(2) / (f64::from(r).powi(2) + 0.01))
        .sum::<f64>()
        / (3 * perturbed.len()) as f64;
    close("rel_mse", rel);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--integrator …,auto --time S`: auto's row runs `render --integrator auto --time S` (its
/// image repeats from the winner and the iterations it ran, which the row records), after
/// the fixed-effort rows and before each candidate's own row for the same budget; sweep.md
/// compares auto with the best of those and with the fixed-effort rows' Pareto front.
/// Without a budget or other rows to take one from, auto is refused; so is `--time` without
/// auto.
#[test]
fn sweep_renders_auto_for_a_budget_and_compares_it_with_the_front() {
    use photonfarm_core::image_io::read_exr;
    let dir = fresh_dir("sweep-auto");
    let mut d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene()).unwrap()).unwrap();
    d["render"]["integrator"] = serde_json::json!({"auto": {"candidates": ["vcm", "bpt"]}});
    let file = dir.join("auto.json");
    std::fs::write(&file, serde_json::to_string(&d).unwrap()).unwrap();
    let size = ["--width", "16", "--height", "16"];
    let reference = dir.join("ref.exr");
    let r = bin()
        .args(["render", file.to_str().unwrap(), "-q", "-o"])
        .arg(&reference)
        .args(["--integrator", "pt", "--spp", "64"])
        .args(size)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let sweep = |out: &Path, grid: &[&str]| {
        bin()
            .args(["sweep", file.to_str().unwrap(), "--reference"])
            .arg(&reference)
            .arg("-o")
            .arg(out)
            .args(grid)
            .output()
            .unwrap()
    };
    let out = dir.join("sweep");
    let s = sweep(
        &out,
        &[
            "--integrator",
            "auto,pt",
            "--iterations",
            "1,2",
            "--time",
            "1",
        ],
    );
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let (header, rows) = read_sweep_csv(&out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let integrators: Vec<&str> = rows.iter().map(|r| r[col("integrator")].as_str()).collect();
    assert_eq!(integrators, ["pt", "pt", "auto", "vcm", "bpt"]);
    let budgets: Vec<f64> = rows
        .iter()
        .map(|r| r[col("time_budget_s")].parse().unwrap())
        .collect();
    assert_eq!(budgets, [0.0, 0.0, 1.0, 1.0, 1.0]);
    let auto = &rows[2];
    let winner = auto[col("chosen")].as_str();
    assert!(["vcm", "bpt"].contains(&winner), "{winner}");
    for (i, r) in rows.iter().enumerate().filter(|(i, _)| *i != 2) {
        assert!(r[col("chosen")].is_empty(), "row {i}");
    }
    let n = auto[col("iterations")].clone();
    assert!(n.parse::<u32>().unwrap() >= 1, "{n}");
    // The row's image is auto's: the winner at the iterations it ran repeats it.
    let again = dir.join("again.exr");
    let r = bin()
        .args(["render", file.to_str().unwrap(), "-q", "-o"])
        .arg(&again)
        .args(["--integrator", winner, "--iterations", &n])
        .args(size)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let row_image = read_exr(&out.join(format!("run{:03}.exr", 2))).unwrap().2;
    assert!(row_image == read_exr(&again).unwrap().2, "{winner} × {n}");
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("auto against the best choice in hindsight"),
        "{md}"
    );
    assert!(
        md.contains(&format!("auto (1.00 s) → {winner} × {n}")),
        "{md}"
    );
    // Its row names the best of the two candidates' own renders for the budget.
    let rmse = |i: usize| rows[i][col("rmse_clamped")].parse::<f64>().unwrap();
    let (best, other) = if rmse(3) <= rmse(4) { (3, 4) } else { (4, 3) };
    let named = |i: usize| md.contains(&format!("| {} 0.", integrators[i]));
    assert!(named(best) && !named(other), "{md}");
    // On the loopback farm auto's row is a job with a time budget, its choice and pilot the
    // coordinator's. Without --integrator the scene's own auto, with its candidates, is swept.
    let farm_out = dir.join("sweep-farm");
    let s = sweep(&farm_out, &["--time", "1", "--workers", "2"]);
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let (header, rows) = read_sweep_csv(&farm_out);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(rows.len(), 3, "auto, vcm, bpt");
    assert!(["vcm", "bpt"].contains(&rows[0][col("chosen")].as_str()));
    assert!(rows[0][col("pilot_s")].parse::<f64>().unwrap() > 0.0);
    // No budget: refused, saying how to give one; a budget without auto: refused.
    let s = sweep(&dir.join("no-budget"), &["--integrator", "auto"]);
    let stderr = String::from_utf8_lossy(&s.stderr);
    assert!(!s.status.success() && stderr.contains("--time"), "{stderr}");
    let s = sweep(&dir.join("no-auto"), &["--integrator", "pt", "--time", "1"]);
    let stderr = String::from_utf8_lossy(&s.stderr);
    assert!(
        !s.status.success() && stderr.contains("add auto"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
