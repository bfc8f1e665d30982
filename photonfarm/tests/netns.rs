//! The farm across real network stacks: three network namespaces (hosts A, B, C) that this
//! test creates, joined by veth pairs A–B and A–C with addresses from 198.18.0.0/15, torn
//! down at the end. The coordinator runs on A, workers on B and C join it with `--join`.
//! Where `ip netns` is not permitted (no root, no iproute2) the test prints why and passes
//! without running.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_photonfarm");

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {}: {e}", args.join(" ")))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// The namespaces, deleted (with their veths and anything left in them) when dropped.
struct Net {
    names: [String; 3],
}

impl Drop for Net {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = ip(&["netns", "del", n]);
        }
    }
}

/// A process inside a namespace, killed when dropped.
struct Proc(std::process::Child);
impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Net {
    /// A: 198.18.1.1 (to B) and 198.18.2.1 (to C); B: 198.18.1.2; C: 198.18.2.2.
    fn create() -> Result<Net, String> {
        let id = std::process::id() % 100_000;
        let net = Net {
            names: [format!("pfA{id}"), format!("pfB{id}"), format!("pfC{id}")],
        };
        let [a, b, c] = &net.names;
        for n in &net.names {
            ip(&["netns", "add", n])?;
            ip(&["-n", n, "link", "set", "lo", "up"])?;
        }
        for (peer, veth_a, veth_p, subnet) in [
            (b, format!("pa{id}b"), format!("pb{id}a"), 1),
            (c, format!("pa{id}c"), format!("pc{id}a"), 2),
        ] {
            ip(&[
                "link", "add", &veth_a, "netns", a, "type", "veth", "peer", "name", &veth_p,
                "netns", peer,
            ])?;
            ip(&[
                "-n",
                a,
                "addr",
                "add",
                &format!("198.18.{subnet}.1/24"),
                "dev",
                &veth_a,
            ])?;
            ip(&[
                "-n",
                peer,
                "addr",
                "add",
                &format!("198.18.{subnet}.2/24"),
                "dev",
                &veth_p,
            ])?;
            ip(&["-n", a, "link", "set", &veth_a, "up"])?;
            ip(&["-n", peer, "link", "set", &veth_p, "up"])?;
        }
        Ok(net)
    }

    fn veth_of_b(&self) -> String {
        format!("pb{}a", std::process::id() % 100_000)
    }

    fn spawn(&self, host: usize, args: &[&str]) -> Proc {
        Proc(
            Command::new("ip")
                .args(["netns", "exec", &self.names[host], BIN])
                .args(args)
                .env("PHOTONFARM_LOG", "warn")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap(),
        )
    }

    fn run(&self, host: usize, args: &[&str]) -> std::process::Output {
        Command::new("ip")
            .args(["netns", "exec", &self.names[host], BIN])
            .args(args)
            .output()
            .unwrap()
    }
}

const COORD: &str = "198.18.1.1:7700";

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn workers(net: &Net) -> Vec<serde_json::Value> {
    json(&net.run(0, &["workers", "--json", "--coordinator", COORD]))
        .as_array()
        .unwrap()
        .clone()
}

fn wait_workers(net: &Net, what: &str, pred: impl Fn(&[serde_json::Value]) -> bool) {
    let t0 = Instant::now();
    loop {
        let ws = net.run(0, &["workers", "--json", "--coordinator", COORD]);
        if ws.status.success() {
            let v: serde_json::Value = serde_json::from_slice(&ws.stdout).unwrap();
            if pred(v.as_array().unwrap()) {
                return;
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "{what}: gave up");
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn state_of(ws: &[serde_json::Value], addr: &str) -> String {
    ws.iter()
        .find(|w| w["address"] == addr)
        .map_or("absent".into(), |w| {
            w["state"].as_str().unwrap().to_string()
        })
}

fn scene_file(dir: &Path, name: &str, render: serde_json::Value, res: u32) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/cornell-spheres.json");
    let mut desc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(src).unwrap()).unwrap();
    desc["camera"]["width"] = res.into();
    desc["camera"]["height"] = res.into();
    desc["render"] = render;
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string(&desc).unwrap()).unwrap();
    p
}

fn local_render(path: &Path, out: &Path, extra: &[&str]) {
    let r = Command::new(BIN)
        .args([
            "render",
            path.to_str().unwrap(),
            "-q",
            "-o",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn farm_across_namespaces_joins_survives_a_cut_link_and_reuses_the_worker() {
    let net = match Net::create() {
        Ok(n) => n,
        Err(e) => {
            println!("skipped: network namespaces are not available here ({e})");
            return;
        }
    };
    let dir = std::env::temp_dir().join(format!("pf-netns-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("jobs.sqlite");
    let out_dir = dir.join("out");
    let _coord = net.spawn(
        0,
        &[
            "coordinator",
            "--listen",
            "0.0.0.0:7700",
            "--db",
            db.to_str().unwrap(),
            "--output-dir",
            out_dir.to_str().unwrap(),
            "--tile-timeout",
            "2",
        ],
    );
    let (wb, wc) = ("198.18.1.2:7701", "198.18.2.2:7701");
    let _b = net.spawn(
        1,
        &[
            "worker",
            "--listen",
            wb,
            "--threads",
            "1",
            "--join",
            "198.18.1.1:7700",
        ],
    );
    let _c = net.spawn(
        2,
        &[
            "worker",
            "--listen",
            wc,
            "--threads",
            "1",
            "--join",
            "198.18.2.1:7700",
        ],
    );
    wait_workers(&net, "both workers join", |ws| {
        state_of(ws, wb) == "up" && state_of(ws, wc) == "up"
    });

    // A one-shot pm job from A, waited on: the image equals a local render.
    let pm = scene_file(
        &dir,
        "pm.json",
        serde_json::json!({ "spp": 2, "tile_size": 8,
            "integrator": { "pm": { "photons": 5000, "caustic_photons": 2000, "gather_rays": 2 } } }),
        32,
    );
    let farm_pm = dir.join("farm-pm.exr");
    let s = net.run(
        0,
        &[
            "submit",
            pm.to_str().unwrap(),
            "--wait",
            "-o",
            farm_pm.to_str().unwrap(),
            "--coordinator",
            COORD,
        ],
    );
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let local_pm = dir.join("local-pm.exr");
    local_render(&pm, &local_pm, &[]);
    assert!(
        std::fs::read(&farm_pm).unwrap() == std::fs::read(&local_pm).unwrap(),
        "pm across namespaces differs"
    );

    // A progressive job; B's link is cut mid-job: the job ends on C, bit-identical.
    let iterations = "30";
    let vcm = scene_file(
        &dir,
        "vcm.json",
        serde_json::json!({ "spp": 1, "tile_size": 8, "integrator": { "vcm": {} } }),
        32,
    );
    let s = net.run(
        0,
        &[
            "submit",
            vcm.to_str().unwrap(),
            "--iterations",
            iterations,
            "--coordinator",
            COORD,
        ],
    );
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let id = String::from_utf8_lossy(&s.stdout).trim().to_string();
    let t0 = Instant::now();
    loop {
        let v = json(&net.run(0, &["status", &id, "--json", "--coordinator", COORD]));
        if v["iterations_done"].as_u64() >= Some(2) {
            break;
        }
        assert!(
            v["state"] != "done" && t0.elapsed() < Duration::from_secs(60),
            "{v}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    ip(&["-n", &net.names[1], "link", "set", &net.veth_of_b(), "down"]).unwrap();
    wait_workers(&net, "B is lost after its link is cut", |ws| {
        state_of(ws, wb) == "lost"
    });
    let w = net.run(0, &["watch", &id, "--coordinator", COORD]);
    assert!(w.status.success(), "{}", String::from_utf8_lossy(&w.stderr));
    let farm_vcm = dir.join("farm-vcm.exr");
    let f = net.run(
        0,
        &[
            "fetch",
            &id,
            "-o",
            farm_vcm.to_str().unwrap(),
            "--coordinator",
            COORD,
        ],
    );
    assert!(f.status.success(), "{}", String::from_utf8_lossy(&f.stderr));
    let local_vcm = dir.join("local-vcm.exr");
    local_render(&vcm, &local_vcm, &["--iterations", iterations]);
    assert!(
        std::fs::read(&farm_vcm).unwrap() == std::fs::read(&local_vcm).unwrap(),
        "the job with a cut link differs from the local render"
    );

    // The link restored: B is up again and renders tiles of the next job.
    ip(&["-n", &net.names[1], "link", "set", &net.veth_of_b(), "up"]).unwrap();
    wait_workers(&net, "B is up again", |ws| state_of(ws, wb) == "up");
    let s = net.run(
        0,
        &[
            "submit",
            pm.to_str().unwrap(),
            "--wait",
            "--coordinator",
            COORD,
        ],
    );
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let id = String::from_utf8_lossy(&s.stdout).trim().to_string();
    let v = json(&net.run(0, &["status", &id, "--json", "--coordinator", COORD]));
    let by = &v["phase_seconds"]["tiles_by_worker"];
    assert!(
        by[wb].as_u64().unwrap_or(0) > 0,
        "B rendered nothing after it came back: {v}"
    );
    let ws = workers(&net);
    assert!(ws.iter().all(|w| w["joined"] == true), "{ws:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
