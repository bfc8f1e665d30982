//! The binary end to end: renders into folders that do not exist yet, writes stats
//! JSON with the documented keys, and rejects bad input with one line, never a panic.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_photonfarm"))
}

fn scene() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/cornell-spheres.json")
}

#[test]
fn render_writes_exr_png_and_stats() {
    let dir = std::env::temp_dir().join(format!("pf-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = bin()
        .args([
            "render",
            scene().to_str().unwrap(),
            "-q",
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "2",
        ])
        .args(["--photons", "5000", "--caustic-photons", "2000", "-o"])
        .arg(dir.join("a/img.exr"))
        .arg("--png")
        .arg(dir.join("b/img.png"))
        .arg("--stats-json")
        .arg(dir.join("c/stats.json"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (w, h, px) = photonfarm_core::image_io::read_exr(&dir.join("a/img.exr")).unwrap();
    assert_eq!((w, h), (16, 16));
    assert!(px.iter().all(|p| p.is_finite() && p.min_element() >= 0.0));
    assert!(std::fs::metadata(dir.join("b/img.png")).unwrap().len() > 0);
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("c/stats.json")).unwrap()).unwrap();
    for key in [
        "render_seconds",
        "rays",
        "rejected_samples",
        "effects",
        "mean_rgb",
    ] {
        assert!(stats.get(key).is_some(), "missing {key}");
    }
    assert_eq!(stats["rejected_samples"], 0);
    assert_eq!(stats["photons"]["caustic_stored"], 2000);
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(
        summary.contains("effect") && summary.contains("caustic map"),
        "{summary}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_fails_with_one_line_and_no_panic() {
    let dir = std::env::temp_dir().join(format!("pf-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{\n  \"camera\": 3\n}").unwrap();
    for args in [vec![bad.to_str().unwrap()], vec!["/no/such/scene.json"]] {
        let out = bin()
            .arg("render")
            .args(&args)
            .args(["-o", "/tmp/never.exr"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: ") && err.trim().lines().count() == 1,
            "{err}"
        );
        assert!(!err.contains("panicked"));
    }
    let out = bin()
        .arg("render")
        .arg(&bad)
        .args(["-o", "/tmp/never.exr"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.json:2:"));
    std::fs::remove_dir_all(&dir).ok();
}
