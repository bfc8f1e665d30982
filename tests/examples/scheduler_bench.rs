//! The coordinator's scheduler at scale, with simulated workers: each answers a tile after a
//! fixed delay with an all-zero tile and renders nothing. The workers run in a child process
//! (this example started with `--sim`), so the CPU time and peak memory this process reports
//! are the coordinator's alone.
//!
//! `cargo run --release -p photonfarm-tests --example scheduler_bench -- [WORKERS...]`
//! (default 16 64 256), with `DELAY_MS` (per tile, default 0: the coordinator's ceiling),
//! `CORES` (per simulated worker, default 1), `WIDTH`/`HEIGHT` (default 2048×1024, 32×32
//! tiles).

use photonfarm_coordinator::client;
use photonfarm_proto::v1::{self, worker_server::Worker, worker_server::WorkerServer};
use std::io::{BufRead, Write};
use std::time::{Duration, Instant};
use tokio_stream::StreamExt;
use tonic::{Request, Response, Status, Streaming};

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

struct SimWorker {
    delay: Duration,
    cores: u32,
}

#[tonic::async_trait]
impl Worker for SimWorker {
    async fn capacity(
        &self,
        _: Request<v1::CapacityRequest>,
    ) -> Result<Response<v1::CapacityReply>, Status> {
        Ok(Response::new(v1::CapacityReply {
            cores: self.cores,
            memory_bytes: 0,
            version: photonfarm_proto::VERSION.into(),
            wire_version: photonfarm_proto::WIRE_VERSION,
        }))
    }
    async fn has_scene(
        &self,
        _: Request<v1::SceneRef>,
    ) -> Result<Response<v1::HasSceneReply>, Status> {
        Ok(Response::new(v1::HasSceneReply { present: false }))
    }
    async fn put_scene(
        &self,
        r: Request<Streaming<v1::DataChunk>>,
    ) -> Result<Response<v1::PutSceneReply>, Status> {
        let mut s = r.into_inner();
        let mut hash = String::new();
        while let Some(c) = s.next().await {
            let c = c?;
            if hash.is_empty() {
                hash = c.hash;
            }
        }
        Ok(Response::new(v1::PutSceneReply { hash }))
    }
    async fn put_prepared(
        &self,
        r: Request<Streaming<v1::PreparedChunk>>,
    ) -> Result<Response<v1::PreparedAck>, Status> {
        let mut s = r.into_inner();
        let mut hash = String::new();
        while let Some(c) = s.next().await {
            if let Some(h) = c?.header {
                hash = h.hash;
            }
        }
        Ok(Response::new(v1::PreparedAck {
            hash,
            build_seconds: 0.0,
        }))
    }
    async fn render_tile(
        &self,
        r: Request<v1::TileRequest>,
    ) -> Result<Response<v1::TileReply>, Status> {
        let r = r.into_inner();
        if !self.delay.is_zero() {
            tokio::time::sleep(self.delay).await;
        }
        let n = (r.width * r.height) as usize;
        Ok(Response::new(v1::TileReply {
            sums: vec![0u8; n * 12].into(),
            weights: vec![0u8; n * 4].into(),
            stats: Some(v1::TileStats {
                samples: n as u64,
                seconds: self.delay.as_secs_f64(),
                ..Default::default()
            }),
        }))
    }
}

/// The child: `n` simulated workers on loopback; prints their addresses, one per line, then
/// serves until stdin closes.
async fn sim(n: usize) {
    let delay = Duration::from_millis(env_u64("DELAY_MS", 0));
    let cores = env_u64("CORES", 1) as u32;
    let mut out = std::io::stdout().lock();
    for _ in 0..n {
        let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        writeln!(out, "{}", l.local_addr().unwrap()).unwrap();
        let svc = WorkerServer::new(SimWorker { delay, cores });
        tokio::spawn(
            tonic::transport::Server::builder()
                .add_service(svc)
                .serve_with_incoming(photonfarm_proto::net::incoming(l)),
        );
    }
    out.flush().unwrap();
    drop(out);
    tokio::task::spawn_blocking(|| {
        let mut line = String::new();
        while std::io::stdin().read_line(&mut line).is_ok_and(|n| n > 0) {}
    })
    .await
    .unwrap();
}

/// This process's user+system CPU seconds and peak resident memory (MiB), from /proc.
fn cpu_and_peak() -> (f64, f64) {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap()
        .split_whitespace()
        .collect();
    let ticks = 100.0; // USER_HZ on Linux
    let cpu = (fields[11].parse::<f64>().unwrap() + fields[12].parse::<f64>().unwrap()) / ticks;
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let hwm = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(0.0);
    (cpu, hwm / 1024.0)
}

async fn bench(n: usize, width: u32, height: u32) {
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--sim", &n.to_string()])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let addrs: Vec<String> = (0..n).map(|_| lines.next().unwrap().unwrap()).collect();
    let dir = photonfarm_tests::temp_dir(&format!("sched-{n}"));
    let mut cfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("jobs.sqlite"),
        dir.join("out"),
        addrs,
        None,
    );
    cfg.health_interval = Duration::from_secs(1);
    let coord = photonfarm_local::start_coordinator(cfg).await.unwrap();
    let mut c = client::connect(&coord.addr.to_string(), None)
        .await
        .unwrap();
    // Wait until the health loop has seen every worker.
    let t0 = Instant::now();
    while client::workers(&mut c)
        .await
        .unwrap()
        .iter()
        .filter(|w| w.state == "up")
        .count()
        < n
    {
        assert!(t0.elapsed() < Duration::from_secs(60));
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    // Path tracing prepares nothing: the job is all scheduling.
    let mut d = photonfarm_tests::progressive_scene(8, "pt");
    d.camera.width = width;
    d.camera.height = height;
    d.render.tile_size = 32;
    d.render.spp = 1;
    let b = photonfarm_tests::bundle_of(&d);
    let (cpu0, _) = cpu_and_peak();
    let t0 = Instant::now();
    let job = client::submit(&mut c, &b, 0).await.unwrap();
    let end = client::wait(&mut c, &job.id, |_| {}).await.unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let (cpu1, peak) = cpu_and_peak();
    assert_eq!(end.state, "done", "{}", end.error);
    let phases: serde_json::Value = serde_json::from_str(&end.phase_seconds_json).unwrap();
    let render = phases["render"].as_f64().unwrap();
    let tiles = end.tiles_total as f64;
    println!(
        "{n:>4} workers: {tiles:.0} tiles in {render:.2} s tile phase ({:.0} tiles/s), job {wall:.2} s; coordinator {:.3} CPU-s ({:.0} µs per tile), peak RSS {peak:.0} MiB",
        tiles / render,
        cpu1 - cpu0,
        (cpu1 - cpu0) / tiles * 1e6,
    );
    drop(c);
    coord.stop().await;
    drop(child.stdin.take());
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::main]
async fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--sim") {
        return sim(args[1].parse().unwrap()).await;
    }
    let counts: Vec<usize> = if args.is_empty() {
        vec![16, 64, 256]
    } else {
        args.iter().map(|a| a.parse().unwrap()).collect()
    };
    let (w, h) = (
        env_u64("WIDTH", 2048) as u32,
        env_u64("HEIGHT", 1024) as u32,
    );
    println!(
        "simulated workers: {} ms per tile, {} cores each; image {w}x{h}, 32x32 tiles",
        env_u64("DELAY_MS", 0),
        env_u64("CORES", 1)
    );
    for n in counts {
        bench(n, w, h).await;
    }
}
