//! The binary end to end: renders into folders that do not exist yet, writes stats
//! JSON with the documented keys, and rejects bad input with one line, never a panic.

mod common;
use common::*;
use std::path::Path;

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
    // The image is the scene's: its mean against Mitsuba's (128², 16384 spp, the mean does not
    // depend on the resolution) within 10% per channel (measured 1.5%; direct light alone is
    // more than 20% off), and the stats' mean is the file's.
    let m = photonfarm_core::image_io::mean(&px);
    let reference = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../core/tests/data/cornell-spheres/mitsuba-128.exr");
    let (_, _, ref_px) = photonfarm_core::image_io::read_exr(&reference).unwrap();
    let r = photonfarm_core::image_io::mean(&ref_px);
    for c in 0..3 {
        assert!(
            (m[c] / r[c] - 1.0).abs() < 0.1,
            "channel {c}: mean {} vs Mitsuba's {}",
            m[c],
            r[c]
        );
        let said = stats["mean_rgb"][c].as_f64().unwrap();
        assert!(
            (said - m[c]).abs() <= 1e-6 * m[c],
            "stats mean {said} vs {}",
            m[c]
        );
    }
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(
        summary.contains("effect") && summary.contains("caustic map"),
        "{summary}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn render_on_the_loopback_farm_writes_stats_json_with_the_job_figures() {
    let dir = fresh_dir("cli-farm-stats");
    let render = |extra: &[&str], name: &str| {
        let out = bin()
            .args(["render", scene().to_str().unwrap(), "-q", "-o"])
            .arg(dir.join(format!("{name}.exr")))
            .arg("--stats-json")
            .arg(dir.join(format!("stats/{name}.json")))
            .args(SWEEP_COMMON)
            .args(["--photons", "3000"])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read(dir.join(format!("stats/{name}.json"))).unwrap();
        serde_json::from_slice::<serde_json::Value>(&text).unwrap()
    };
    let local = render(&[], "local");
    let farm = render(&["--workers", "2"], "farm");
    // The farm's image is bit-identical, so its mean is the local render's to the last bit.
    assert_eq!(farm["mean_rgb"], local["mean_rgb"]);
    assert_eq!(farm["effects"], local["effects"]);
    for key in [
        "width",
        "height",
        "spp",
        "seed",
        "tiles",
        "rejected_samples",
    ] {
        assert_eq!(farm[key], local[key], "{key}");
    }
    assert_eq!(farm["farm"]["workers"], 2);
    for phase in ["prepare", "shoot", "ship", "render", "total"] {
        let t = farm["farm"]["phase_seconds"][phase].as_f64();
        assert!(t.is_some_and(|t| t >= 0.0), "phase {phase}: {farm}");
    }
    let _ = std::fs::remove_dir_all(&dir);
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

/// A Mitsuba XML file renders locally and on a loopback farm of two workers, bit-identically
/// (the bundle carries the imported scene, its mesh and its sky); a malformed one fails
/// with one line naming the file and the line, on both paths.
#[test]
fn mitsuba_xml_renders_locally_and_on_two_workers_identically() {
    let dir = std::env::temp_dir().join(format!("pf-cli-xml-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let xml = Path::new(env!("CARGO_MANIFEST_DIR")).join("../core/tests/data/sky/scene.xml");
    let render = |extra: &[&str], out: &str| {
        let o = bin()
            .arg("render")
            .arg(&xml)
            .args(["--spp", "2", "--width", "32", "--height", "32", "-q", "-o"])
            .arg(dir.join(out))
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read(dir.join(out)).unwrap()
    };
    let local = render(&[], "local.exr");
    // `-D NAME=VALUE` sets a `$NAME` (the Cornell box file's `$res` and `$spp` defaults).
    let cornell =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../core/tests/data/xml/cornell-box.xml");
    let o = bin()
        .arg("render")
        .arg(&cornell)
        .args(["-D", "res=12", "--define", "spp=1", "-q", "-o"])
        .arg(dir.join("defined.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, px) = photonfarm_core::image_io::read_exr(&dir.join("defined.exr")).unwrap();
    assert_eq!((w, h), (12, 12));
    // The farm renders the scene as defined, not the file's defaults.
    let o = bin()
        .arg("render")
        .arg(&cornell)
        .args([
            "-D",
            "res=12",
            "--define",
            "spp=1",
            "--workers",
            "2",
            "-q",
            "-o",
        ])
        .arg(dir.join("defined-farm.exr"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, _, farm_px) =
        photonfarm_core::image_io::read_exr(&dir.join("defined-farm.exr")).unwrap();
    assert_eq!(px, farm_px);
    let o = bin()
        .arg("render")
        .arg(&cornell)
        .args(["-D", "res", "-o", "/tmp/never.exr"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stderr).contains("expected NAME=VALUE"));
    let farm = render(&["--workers", "2"], "farm.exr");
    assert!(local == farm, "the farm's image differs from the local one");
    let bad = dir.join("bad.xml");
    std::fs::write(
        &bad,
        "<scene version=\"3.0.0\">\n  <shape type=\"sphere\">\n</scene>\n",
    )
    .unwrap();
    for extra in [&[][..], &["--workers", "2"][..]] {
        let o = bin()
            .arg("render")
            .arg(&bad)
            .args(["-o", "/tmp/never.exr"])
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.starts_with("error: ")
                && err.trim().lines().count() == 1
                && err.contains("bad.xml:3:"),
            "{err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Every plugin scene (a mesh found through `<path>`, an image on an area light, …) renders on
/// two workers exactly as locally: the bundle carries the files the import resolved.
#[test]
fn mitsuba_plugin_scenes_render_on_two_workers_as_locally() {
    let dir = std::env::temp_dir().join(format!("pf-cli-xml-plugins-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../core/tests/data/xml-plugins");
    let mut names: Vec<String> = std::fs::read_dir(&data)
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_suffix(".xml").map(str::to_string)
        })
        .collect();
    names.sort();
    assert!(names.len() >= 16, "plugin scenes: {names:?}");
    for name in &names {
        let render = |extra: &[&str], out: &str| {
            let o = bin()
                .arg("render")
                .arg(data.join(format!("{name}.xml")))
                .args(["--spp", "2", "--width", "24", "--height", "24", "-q", "-o"])
                .arg(dir.join(out))
                .args(extra)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            std::fs::read(dir.join(out)).unwrap()
        };
        let local = render(&[], &format!("{name}-local.exr"));
        let farm = render(&["--workers", "2"], &format!("{name}-farm.exr"));
        assert!(
            local == farm,
            "{name}: the farm's image differs from the local one"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `render x.glb` and `render x.gltf` (external buffer and texture, which the farm's bundle
/// must carry) give the same bytes locally and on two workers; a file the farm can only refuse
/// after upload (a JSON scene naming a mesh the .glb lacks) fails its job with that message.
#[test]
fn gltf_renders_locally_and_on_two_workers_identically() {
    let dir = std::env::temp_dir().join(format!("pf-cli-gltf-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../core/tests/data/gltf");
    let render = |scene: &Path, extra: &[&str], out: &str| {
        let o = bin()
            .arg("render")
            .arg(scene)
            .args(["--spp", "2", "--width", "24", "--height", "16", "-q", "-o"])
            .arg(dir.join(out))
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
            std::fs::read(dir.join(out)).ok(),
        )
    };
    let mut images = Vec::new();
    for file in ["scene.glb", "scene.gltf"] {
        for (k, extra) in [&[][..], &["--workers", "2"][..]].into_iter().enumerate() {
            let (code, err, img) = render(&data.join(file), extra, &format!("{file}-{k}.exr"));
            assert_eq!(code, Some(0), "{file} {extra:?}: {err}");
            images.push(img.unwrap());
        }
    }
    assert!(
        images.iter().all(|i| *i == images[0]),
        "the glTF images differ"
    );
    let bad = dir.join("bad.json");
    std::fs::copy(data.join("scene.glb"), dir.join("scene.glb")).unwrap();
    std::fs::write(
        &bad,
        r#"{"camera": {"eye": [0, 1, 3], "target": [0, 1, 0], "fov_deg": 40, "width": 8, "height": 8},
            "materials": {"m": {"diffuse": {"albedo": [0.5, 0.5, 0.5]}}},
            "objects": [{"shape": {"gltf": {"file": "scene.glb", "mesh": 99}}, "material": "m"}],
            "lights": [{"point": {"position": [0, 1, 1], "intensity": [1, 1, 1]}}]}"#,
    )
    .unwrap();
    for extra in [&[][..], &["--workers", "2"][..]] {
        let (code, err, _) = render(&bad, extra, "never.exr");
        assert_eq!(code, Some(1), "{err}");
        assert!(
            err.starts_with("error: ")
                && err.trim().lines().count() == 1
                && err.contains("scene.glb has no mesh 99"),
            "{extra:?}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `--time` runs ppm iterations until the budget is crossed and says how many; the same
/// number given as `--iterations` repeats the image bit for bit (the image depends only on
/// it). lt runs by iterations too.
/// `--integrator vcm` on a pm scene takes 1 spp per iteration (its cost grows with the square
/// of an iteration's spp), unless `--spp` is given.
#[test]
fn bidirectional_integrators_default_to_one_spp_per_iteration() {
    let dir = fresh_dir("cli-vcm-spp");
    for (extra, spp) in [(&[][..], 1), (&["--spp", "3"][..], 3)] {
        let json = dir.join("s.json");
        let out = bin()
            .args(["render", scene().to_str().unwrap(), "-q", "-o"])
            .arg(dir.join("x.exr"))
            .arg("--stats-json")
            .arg(&json)
            .args([
                "--width",
                "8",
                "--height",
                "8",
                "--integrator",
                "vcm",
                "--iterations",
                "2",
            ])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stats: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
        assert_eq!(stats["spp"], spp, "{extra:?}");
        assert_eq!(stats["iterations"], 2);
        assert_eq!(stats["integrator"], "vcm");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn progressive_time_budget_reports_iterations_that_repeat_the_image() {
    let dir = fresh_dir("cli-progressive");
    let small = ["--width", "16", "--height", "16", "--spp", "1"];
    let render = |extra: &[&str], name: &str| {
        let (exr, stats, _) =
            render_with_stats(&scene(), &dir, &[&small[..], extra].concat(), name);
        (exr, stats)
    };
    let ppm = ["--integrator", "ppm", "--photons", "2000"];
    let (timed, stats) = render(&[&ppm[..], &["--time", "1"]].concat(), "timed");
    let n = stats["iterations"].as_u64().unwrap();
    assert!(
        n >= 2,
        "a 1 s budget at 16² runs more than one iteration: {n}"
    );
    assert_eq!(stats["integrator"], "ppm");
    assert!(stats["ppm"]["radius"].as_f64().unwrap() > 0.0);
    let (again, _) = render(
        &[&ppm[..], &["--iterations", &n.to_string()]].concat(),
        "again",
    );
    assert_eq!(
        timed, again,
        "--iterations {n} must repeat the timed render"
    );
    let (_, lt) = render(&["--integrator", "lt", "--iterations", "3"], "lt");
    assert_eq!(lt["iterations"], 3);
    assert_eq!(lt["light_paths"]["paths"], 3 * 16 * 16);
    std::fs::remove_dir_all(&dir).ok();
}

/// `--integrator auto --time`: the summary and `--stats-json` say what won and what each
/// candidate was predicted to reach; the image repeats from the winner's recorded settings
/// (here both candidates iterate, so `--integrator W --iterations N`). A scene may ask for
/// auto itself, with its candidates.
#[test]
fn auto_reports_its_choice_and_repeats_from_the_recorded_settings() {
    let dir = fresh_dir("cli-auto");
    let mut d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene()).unwrap()).unwrap();
    d["render"]["integrator"] = serde_json::json!({"auto": {"candidates": ["vcm", "bpt"]}});
    let file = dir.join("auto.json");
    std::fs::write(&file, serde_json::to_string(&d).unwrap()).unwrap();
    let render = |extra: &[&str], name: &str| {
        render_with_stats(
            &file,
            &dir,
            &[&["--width", "24", "--height", "24"], extra].concat(),
            name,
        )
    };
    let (timed, stats, summary) = render(&["--time", "2"], "timed");
    let winner = stats["auto"]["winner"].as_str().expect("an auto report");
    assert!(["vcm", "bpt"].contains(&winner), "{winner}");
    assert_eq!(stats["integrator"], winner);
    assert!(
        summary.contains(&format!("auto       chose {winner}")),
        "{summary}"
    );
    let predictions = stats["auto"]["candidates"].as_array().unwrap();
    assert_eq!(predictions.len(), 2);
    for p in predictions {
        let rmse = p["rmse"].as_f64().unwrap();
        assert!(rmse.is_finite() && rmse > 0.0, "{p}");
    }
    assert_eq!(predictions[0]["integrator"], winner, "best first");
    let n = stats["iterations"].as_u64().unwrap().to_string();
    let (again, _, _) = render(&["--integrator", winner, "--iterations", &n], "again");
    assert_eq!(
        timed, again,
        "{winner} × {n} iterations must repeat auto's image"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `render SCENE -q -o DIR/NAME.exr --stats-json DIR/NAME.json ARGS`: the EXR's bytes, the
/// stats and the printed summary (`-q` hides only the progress bar).
fn render_with_stats(
    scene: &Path,
    dir: &Path,
    args: &[&str],
    name: &str,
) -> (Vec<u8>, serde_json::Value, String) {
    let stdout = stdout_of(
        bin()
            .args(["render", scene.to_str().unwrap(), "-q", "-o"])
            .arg(dir.join(format!("{name}.exr")))
            .arg("--stats-json")
            .arg(dir.join(format!("{name}.json")))
            .args(args),
    );
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(format!("{name}.json"))).unwrap()).unwrap();
    (
        std::fs::read(dir.join(format!("{name}.exr"))).unwrap(),
        stats,
        stdout,
    )
}
