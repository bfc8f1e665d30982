//! Helpers of the binary's end-to-end tests: the binary, the bundled scene, child processes
//! that are killed on drop, free ports, fresh folders, the sweep's common flags, job status.
#![allow(dead_code)]

use std::path::Path;
use std::process::Command;

pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_photonfarm"))
}

pub fn scene() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/cornell-spheres.json")
}

/// Kills its child process when dropped, so a failing test leaves nothing running.
pub struct Proc(pub std::process::Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The binary with `args` as a background process, quiet, killed when dropped.
pub fn spawn_quiet(args: &[&str]) -> Proc {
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

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

pub fn wait_listening(port: u16) {
    let t0 = std::time::Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(t0.elapsed().as_secs() < 30, "port {port} never opened");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

/// Settings shared by the sweep tests' reference and grid: tiny and fast.
pub const SWEEP_COMMON: [&str; 10] = [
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

/// An empty folder for one test.
pub fn fresh_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("pf-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs a command of the binary, which must succeed; its stdout.
pub fn stdout_of(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `status --json` of one job, parsed.
pub fn job_status(cp: u16, id: &str) -> serde_json::Value {
    job_status_as(cp, id, None)
}

/// `status --json` of one job with a token file, parsed.
pub fn job_status_as(cp: u16, id: &str, token: Option<&Path>) -> serde_json::Value {
    let mut cmd = bin();
    cmd.args(["status", id, "--json", "--coordinator"])
        .arg(format!("127.0.0.1:{cp}"));
    if let Some(t) = token {
        cmd.arg("--token-file").arg(t);
    }
    serde_json::from_str(&stdout_of(&mut cmd)).unwrap()
}

pub fn poll_status(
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
