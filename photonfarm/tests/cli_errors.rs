//! The command line's refusals: each before any work, in one line that says what to change.

mod common;
use common::*;
use std::path::Path;

fn fails_with(args: &[&str], expect: &str) -> std::time::Duration {
    let t0 = std::time::Instant::now();
    let o = bin()
        .args(args)
        .env_remove("PHOTONFARM_TOKEN")
        .output()
        .unwrap();
    let dt = t0.elapsed();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "`{}` succeeded", args.join(" "));
    assert!(
        err.contains(expect),
        "`{}`: expected `{expect}` in: {err}",
        args.join(" ")
    );
    assert!(!err.contains("panicked"), "{err}");
    dt
}

#[test]
fn outputs_and_sizes_are_checked_before_the_render() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let sss = root.join("scenes/subsurface.json");
    let sss = sss.to_str().unwrap();
    // The subsurface scene renders for many seconds: refusals must come first.
    let dt = fails_with(
        &["render", sss, "-o", "/proc/x.exr"],
        "cannot write /proc/x.exr",
    );
    assert!(dt.as_secs_f64() < 3.0, "refused only after {dt:?}");
    let dir = std::env::temp_dir().join(format!("pf-cli-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("plain-file");
    std::fs::write(&file, "x").unwrap();
    let inside = file.join("out.exr");
    fails_with(
        &["render", sss, "-o", inside.to_str().unwrap()],
        "is a file, not a folder",
    );
    let out = dir.join("big.exr");
    let dt = fails_with(
        &[
            "render",
            sss,
            "-o",
            out.to_str().unwrap(),
            "--width",
            "100000",
            "--height",
            "100000",
        ],
        "GiB available; lower --width/--height",
    );
    assert!(dt.as_secs_f64() < 3.0, "refused only after {dt:?}");
    // One duration syntax for render and submit: `1h30m` parses (the refusal is about --spp).
    fails_with(
        &[
            "render",
            sss,
            "-o",
            out.to_str().unwrap(),
            "--time",
            "1h30m",
            "--spp",
            "2",
        ],
        "--spp and --time",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn client_commands_say_why_the_coordinator_cannot_be_reached() {
    let s = scene();
    let s = s.to_str().unwrap();
    fails_with(&["submit", s, "-o", "x.exr"], "--wait");
    let port = free_port();
    fails_with(
        &["status", "--coordinator", &format!("127.0.0.1:{port}")],
        "connection refused",
    );
    fails_with(
        &["status", "--coordinator", "127.0.0.1"],
        "is not HOST:PORT",
    );
    fails_with(
        &["status", "--coordinator", "no-such-host.invalid:7700"],
        "unknown host `no-such-host.invalid`",
    );
    fails_with(
        &[
            "worker",
            "--listen",
            "127.0.0.1:0",
            "--join",
            "farm-without-port",
        ],
        "--join `farm-without-port` is not HOST:PORT",
    );
}

#[test]
fn auto_without_a_time_budget_is_refused() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let box_ = root.join("scenes/cornell-box.json");
    let box_ = box_.to_str().unwrap();
    fails_with(
        &["render", box_, "--integrator", "auto", "-o", "/tmp/x.exr"],
        "auto chooses an integrator for a time budget",
    );
    fails_with(
        &[
            "render",
            box_,
            "--integrator",
            "auto",
            "--time",
            "5",
            "--spp",
            "4",
            "-o",
            "/tmp/x.exr",
        ],
        "drop --spp",
    );
}
