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

/// Kills its child process when dropped, so a failing test leaves nothing running.
struct Proc(std::process::Child);
impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The binary with `args` as a background process, quiet, killed when dropped.
fn spawn_quiet(args: &[&str]) -> Proc {
    Proc(
        bin()
            .args(args)
            .env("PHOTONFARM_LOG", "warn")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    )
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn wait_listening(port: u16) {
    let t0 = std::time::Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(t0.elapsed().as_secs() < 30, "port {port} never opened");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

#[test]
fn real_processes_coordinator_two_workers_and_submit_wait() {
    let dir = std::env::temp_dir().join(format!("pf-procs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let token = dir.join("token");
    std::fs::write(&token, "s3cret-token\n").unwrap();
    let (w1, w2, cp) = (free_port(), free_port(), free_port());
    let token_arg = token.to_str().unwrap().to_string();
    let spawn = |args: &[&str]| spawn_quiet(&[args, &["--token-file", &token_arg]].concat());
    let _w1 = spawn(&[
        "worker",
        "--listen",
        &format!("127.0.0.1:{w1}"),
        "--threads",
        "1",
    ]);
    let _w2 = spawn(&[
        "worker",
        "--listen",
        &format!("127.0.0.1:{w2}"),
        "--threads",
        "1",
    ]);
    let db = dir.join("jobs.sqlite");
    let out_dir = dir.join("out");
    let _c = spawn(&[
        "coordinator",
        "--listen",
        &format!("127.0.0.1:{cp}"),
        "--workers",
        &format!("127.0.0.1:{w1},127.0.0.1:{w2}"),
        "--db",
        db.to_str().unwrap(),
        "--output-dir",
        out_dir.to_str().unwrap(),
    ]);
    for p in [w1, w2, cp] {
        wait_listening(p);
    }
    // A small scene file next to the test's temp folder.
    let mut desc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene()).unwrap()).unwrap();
    desc["camera"]["width"] = 24.into();
    desc["camera"]["height"] = 24.into();
    desc["render"] = serde_json::json!({ "spp": 2, "tile_size": 8,
        "integrator": { "pm": { "photons": 5000, "caustic_photons": 2000, "gather_rays": 2 } } });
    let scene_path = dir.join("scene.json");
    std::fs::write(&scene_path, serde_json::to_string(&desc).unwrap()).unwrap();
    let out = dir.join("result.exr");
    let submit = bin()
        .args([
            "submit",
            scene_path.to_str().unwrap(),
            "--wait",
            "-o",
            out.to_str().unwrap(),
        ])
        .args([
            "--coordinator",
            &format!("127.0.0.1:{cp}"),
            "--token-file",
            token.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        submit.status.success(),
        "submit failed: {}",
        String::from_utf8_lossy(&submit.stderr)
    );
    let id = String::from_utf8_lossy(&submit.stdout)
        .lines()
        .next()
        .unwrap()
        .trim()
        .to_string();
    assert!(id.parse::<u64>().is_ok(), "submit printed `{id}`");
    // Same image as a local render of the same file.
    let local = dir.join("local.exr");
    let r = bin()
        .args([
            "render",
            scene_path.to_str().unwrap(),
            "-q",
            "-o",
            local.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(r.status.success());
    assert_eq!(
        std::fs::read(&out).unwrap(),
        std::fs::read(&local).unwrap(),
        "farm EXR differs from local EXR"
    );
    // status --json is machine-readable.
    let st = bin()
        .args([
            "status",
            &id,
            "--json",
            "--coordinator",
            &format!("127.0.0.1:{cp}"),
            "--token-file",
            token.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["state"], "done");
    assert_eq!(v["tiles_done"], 9);
    // Without the token: refused.
    let st = bin()
        .args(["status", "--coordinator", &format!("127.0.0.1:{cp}")])
        .env_remove("PHOTONFARM_TOKEN")
        .output()
        .unwrap();
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("token"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Settings shared by the sweep tests' reference and grid: tiny and fast.
const SWEEP_COMMON: [&str; 10] = [
    "--width",
    "16",
    "--height",
    "16",
    "--spp",
    "2",
    "--gather-rays",
    "2",
    "--caustic-photons",
    "1000",
];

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

/// An empty folder for one test.
fn fresh_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pf-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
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
    let render = |extra: &[&str], name: &str| {
        let out = bin()
            .args(["render", scene().to_str().unwrap(), "-q", "-o"])
            .arg(dir.join(format!("{name}.exr")))
            .arg("--stats-json")
            .arg(dir.join(format!("{name}.json")))
            .args(["--width", "16", "--height", "16", "--spp", "1"])
            .args(extra)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stats: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join(format!("{name}.json"))).unwrap())
                .unwrap();
        (
            std::fs::read(dir.join(format!("{name}.exr"))).unwrap(),
            stats,
        )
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

/// `status --json` of one job, parsed.
fn job_status(cp: u16, id: &str) -> serde_json::Value {
    let st = bin()
        .args([
            "status",
            id,
            "--json",
            "--coordinator",
            &format!("127.0.0.1:{cp}"),
        ])
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    serde_json::from_slice(&st.stdout).unwrap()
}

fn poll_status(
    cp: u16,
    id: &str,
    what: &str,
    pred: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let t0 = std::time::Instant::now();
    loop {
        let v = job_status(cp, id);
        if pred(&v) {
            return v;
        }
        assert!(
            v["state"] != "done" && v["state"] != "failed",
            "{what}: job ended first: {v}"
        );
        assert!(t0.elapsed().as_secs() < 120, "{what}: gave up: {v}");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// `kill -9` of the coordinator mid-job and a restart on the same database: a one-shot pm job
/// renders only its missing tiles, a progressive job resumes after its last checkpointed
/// iteration, and both end with the image of an uninterrupted local render. The worker joins
/// by itself (`worker --join`) and registers again with the new coordinator.
#[test]
fn real_processes_kill_9_coordinator_resumes_from_checkpoints() {
    let dir = std::env::temp_dir().join(format!("pf-kill9-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (wp, cp) = (free_port(), free_port());
    let spawn = spawn_quiet;
    let db = dir.join("jobs.sqlite");
    let out_dir = dir.join("out");
    let coordinator = || {
        spawn(&[
            "coordinator",
            "--listen",
            &format!("127.0.0.1:{cp}"),
            "--db",
            db.to_str().unwrap(),
            "--output-dir",
            out_dir.to_str().unwrap(),
        ])
    };
    let mut coord = coordinator();
    wait_listening(cp);
    let _w = spawn(&[
        "worker",
        "--listen",
        &format!("127.0.0.1:{wp}"),
        "--threads",
        "1",
        "--join",
        &format!("127.0.0.1:{cp}"),
    ]);
    wait_listening(wp);
    let mut desc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(scene()).unwrap()).unwrap();
    desc["camera"]["width"] = 48.into();
    desc["camera"]["height"] = 48.into();
    desc["render"] = serde_json::json!({ "spp": 16, "tile_size": 8,
        "integrator": { "pm": { "photons": 20000, "caustic_photons": 5000, "gather_rays": 16 } } });
    let pm_path = dir.join("pm.json");
    std::fs::write(&pm_path, serde_json::to_string(&desc).unwrap()).unwrap();
    desc["camera"]["width"] = 24.into();
    desc["camera"]["height"] = 24.into();
    desc["render"] = serde_json::json!({ "spp": 1, "tile_size": 8, "integrator": { "vcm": {} } });
    let vcm_path = dir.join("vcm.json");
    std::fs::write(&vcm_path, serde_json::to_string(&desc).unwrap()).unwrap();
    let submit = |path: &Path, extra: &[&str]| -> String {
        let s = bin()
            .args(["submit", path.to_str().unwrap()])
            .args(extra)
            .args(["--coordinator", &format!("127.0.0.1:{cp}")])
            .output()
            .unwrap();
        assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
        String::from_utf8_lossy(&s.stdout).trim().to_string()
    };
    let iterations = 40;
    let pm_id = submit(&pm_path, &["--priority", "1"]);
    let vcm_id = submit(&vcm_path, &["--iterations", &iterations.to_string()]);

    // The pm job: killed with some of its 36 tiles stored.
    poll_status(cp, &pm_id, "pm tiles", |v| {
        v["tiles_done"].as_u64() >= Some(4)
    });
    let _ = coord.0.kill();
    let _ = coord.0.wait();
    coord = coordinator();
    wait_listening(cp);
    // The vcm job starts after the pm job; killed after some iterations.
    let seen = poll_status(cp, &vcm_id, "vcm iterations", |v| {
        v["state"] == "rendering" && v["iterations_done"].as_u64() >= Some(3)
    });
    let pm = job_status(cp, &pm_id);
    assert_eq!(pm["state"], "done", "{pm}");
    let resumed = pm["phase_seconds"]["tiles_resumed"].as_u64().unwrap();
    assert!(
        (4..36).contains(&resumed),
        "pm resumed {resumed} tiles: {pm}"
    );
    let _ = coord.0.kill();
    let _ = coord.0.wait();
    let _coord = coordinator();
    wait_listening(cp);
    let w = bin()
        .args([
            "watch",
            &vcm_id,
            "--coordinator",
            &format!("127.0.0.1:{cp}"),
        ])
        .output()
        .unwrap();
    assert!(w.status.success(), "{}", String::from_utf8_lossy(&w.stderr));
    let vcm = job_status(cp, &vcm_id);
    assert_eq!(vcm["iterations_done"], iterations);
    let from = vcm["phase_seconds"]["resumed_from_iteration"]
        .as_u64()
        .unwrap();
    assert!(
        from >= seen["iterations_done"].as_u64().unwrap() && from < iterations as u64,
        "resumed from iteration {from}: {vcm}"
    );
    // Both images equal uninterrupted local renders.
    for (id, path, extra) in [
        (&pm_id, &pm_path, vec![]),
        (
            &vcm_id,
            &vcm_path,
            vec!["--iterations".to_string(), iterations.to_string()],
        ),
    ] {
        let farm = dir.join(format!("farm-{id}.exr"));
        let f = bin()
            .args(["fetch", id, "-o", farm.to_str().unwrap()])
            .args(["--coordinator", &format!("127.0.0.1:{cp}")])
            .output()
            .unwrap();
        assert!(f.status.success(), "{}", String::from_utf8_lossy(&f.stderr));
        let local = dir.join(format!("local-{id}.exr"));
        let r = bin()
            .args([
                "render",
                path.to_str().unwrap(),
                "-q",
                "-o",
                local.to_str().unwrap(),
            ])
            .args(&extra)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert!(
            std::fs::read(&farm).unwrap() == std::fs::read(&local).unwrap(),
            "job {id}: the image after kill -9 and resume differs from an uninterrupted render"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
