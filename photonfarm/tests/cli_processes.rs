//! The farm as separate processes: a coordinator, two workers and `submit --wait`; a
//! coordinator killed with SIGKILL resumes its jobs from checkpoints.

mod common;
use common::*;
use std::path::Path;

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
    // The coordinator logs to a file, as under systemd or nohup.
    let log = dir.join("coordinator.log");
    let _c = Proc(
        bin()
            .args(["coordinator", "--listen", &format!("127.0.0.1:{cp}")])
            .args(["--workers", &format!("127.0.0.1:{w1},127.0.0.1:{w2}")])
            .arg("--db")
            .arg(&db)
            .arg("--output-dir")
            .arg(&out_dir)
            .args(["--token-file", &token_arg])
            .env("PHOTONFARM_LOG", "info")
            .stdout(std::process::Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap(),
    );
    for p in [w1, w2, cp] {
        wait_listening(p);
    }
    let coordinator = format!("127.0.0.1:{cp}");
    let farm_args = [
        "--coordinator",
        coordinator.as_str(),
        "--token-file",
        token_arg.as_str(),
    ];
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
    // Into a pipe, --wait's progress is lines on stderr (the bar would be invisible); stdout
    // stays the job id alone, for scripts.
    assert_eq!(String::from_utf8_lossy(&submit.stdout).trim(), id);
    let progress = String::from_utf8_lossy(&submit.stderr);
    assert!(
        progress.contains(&format!("job {id} done: tiles 9/9")),
        "{progress}"
    );
    // The coordinator's log names the job's events, in plain text.
    let logged = std::fs::read_to_string(&log).unwrap();
    for event in [
        "submitted: ",
        "started: ",
        "tiles 5/9",
        "tiles 9/9",
        "done in ",
    ] {
        assert!(logged.contains(event), "no `{event}` in the log:\n{logged}");
    }
    assert!(
        !logged.contains('\x1b'),
        "colour codes in a log file:\n{logged}"
    );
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
    // The scene flags of `render` edit a submitted scene too: the farm's image is the
    // local render's with the same flags; a flag of another integrator is refused.
    let flags = [
        "--integrator",
        "pt",
        "--spp",
        "3",
        "--width",
        "16",
        "--height",
        "12",
    ];
    let edited = dir.join("edited.exr");
    let submit_edited = bin()
        .args(["submit", scene_path.to_str().unwrap(), "--wait", "-o"])
        .arg(&edited)
        .args(flags)
        .args(farm_args)
        .output()
        .unwrap();
    assert!(
        submit_edited.status.success(),
        "submit with flags failed: {}",
        String::from_utf8_lossy(&submit_edited.stderr)
    );
    let local_edited = dir.join("local-edited.exr");
    let r = bin()
        .args(["render", scene_path.to_str().unwrap(), "-q", "-o"])
        .arg(&local_edited)
        .args(flags)
        .output()
        .unwrap();
    assert!(r.status.success());
    let (farm_px, local_px) = (
        std::fs::read(&edited).unwrap(),
        std::fs::read(&local_edited).unwrap(),
    );
    assert_eq!(
        farm_px, local_px,
        "submit --integrator pt … differs from render with the same flags"
    );
    assert_ne!(
        farm_px,
        std::fs::read(&out).unwrap(),
        "the flags changed nothing"
    );
    let refused = bin()
        .args([
            "submit",
            scene_path.to_str().unwrap(),
            "--integrator",
            "vcm",
            "--k",
            "3",
        ])
        .args(farm_args)
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("--k is a setting of pm"),
        "{}",
        String::from_utf8_lossy(&refused.stderr)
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
    assert_eq!(v["tiles_done"], 9, "{v}");
    // A malformed scene fails its job with the parser's message, the file named once.
    let mut bad = desc.clone();
    bad["objects"][0]["material"] = "nope".into();
    let bad_path = dir.join("broken.json");
    std::fs::write(&bad_path, serde_json::to_string(&bad).unwrap()).unwrap();
    let failed = bin()
        .args(["submit", bad_path.to_str().unwrap()])
        .args(farm_args)
        .output()
        .unwrap();
    assert!(!failed.status.success());
    let msg = String::from_utf8_lossy(&failed.stderr);
    assert!(msg.contains("unknown material `nope`"), "{msg}");
    let table = bin()
        .args([
            "status",
            "--coordinator",
            &format!("127.0.0.1:{cp}"),
            "--token-file",
            &token_arg,
        ])
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&table.stdout);
    let row = table
        .lines()
        .find(|l| l.contains("nope"))
        .unwrap_or_else(|| panic!("{table}"));
    assert_eq!(row.matches("broken.json").count(), 1, "{row}");
    // A finished job cannot be cancelled; the error says its state.
    let c = bin()
        .args([
            "cancel",
            &id,
            "--coordinator",
            &format!("127.0.0.1:{cp}"),
            "--token-file",
            &token_arg,
        ])
        .output()
        .unwrap();
    assert!(!c.status.success(), "cancel of a done job exited 0");
    assert!(
        String::from_utf8_lossy(&c.stderr).contains("is already done: nothing to cancel"),
        "{}",
        String::from_utf8_lossy(&c.stderr)
    );
    // A worker joining with a wrong token stops with an error instead of retrying forever.
    let wrong = dir.join("wrong-token");
    std::fs::write(&wrong, "not-the-token\n").unwrap();
    let mut joiner = std::process::Command::new(env!("CARGO_BIN_EXE_photonfarm"))
        .args([
            "worker",
            "--listen",
            "127.0.0.1:0",
            "--join",
            &format!("127.0.0.1:{cp}"),
        ])
        .arg("--token-file")
        .arg(&wrong)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(st) = joiner.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed().as_secs() > 20 {
            let _ = joiner.kill();
            panic!("a worker with a wrong token was still running after 20 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut joiner.stderr.take().unwrap(), &mut err).unwrap();
    assert!(!status.success());
    assert!(err.contains("refused this worker's token"), "{err}");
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
