//! Bytes on the wire per photon, and the time to ship and rebuild a 1M-photon map on
//! loopback: `cargo run --release -p photonfarm-tests --example ship_map`.

use photonfarm_core::integrators::{prepare, RenderSettings};
use photonfarm_core::scene::{build, parse};
use photonfarm_proto::convert;
use photonfarm_proto::v1;
use photonfarm_tests::{pm, put_scene, worker_client};
use std::time::Instant;

#[tokio::main]
async fn main() {
    let mut desc = photonfarm_tests::small_scene(64);
    pm(&mut desc).photons = 1_000_000;
    pm(&mut desc).caustic_photons = 0;
    let b = photonfarm_tests::bundle_of(&desc);
    let d = parse(&b.scene_json, "s").unwrap();
    let scene = build(&d, "s", &b).unwrap();
    let settings = RenderSettings::from_desc(&d.render, &scene, "s").unwrap();
    let (prepared, report) = prepare(&scene, &settings, 0);
    let n = report
        .get::<photonfarm_core::integrators::pm::PmReport>()
        .map_or(0, |p| p.global_stored + p.caustic_stored) as usize;
    let t = Instant::now();
    let (blob, raw_bytes) = convert::encode_prepared(&prepared);
    let encode_s = t.elapsed().as_secs_f64();
    println!("photons {n} (+ precomputed), raw {raw_bytes} bytes, zstd-3 {} bytes = {:.2} bytes/photon, encode {:.3} s",
        blob.len(), blob.len() as f64 / n as f64, encode_s);

    let w = photonfarm_local::start_worker(2, None).await.unwrap();
    let mut c = worker_client(w.addr).await;
    let hash = put_scene(&mut c, &b.encode()).await;
    for run in 0..3 {
        let t = Instant::now();
        let mut chunks: Vec<v1::PreparedChunk> = convert::chunks(&blob)
            .map(|d| v1::PreparedChunk {
                header: None,
                data: d.to_vec().into(),
            })
            .collect();
        chunks[0].header = Some(v1::PreparedHeader {
            job_id: format!("bench-{run}"),
            scene_hash: hash.clone(),
            iteration: 0,
            raw_bytes,
            compressed_bytes: blob.len() as u64,
            hash: convert::sha256_hex(&blob),
        });
        let ack = c
            .put_prepared(tokio_stream::iter(chunks))
            .await
            .unwrap()
            .into_inner();
        println!(
            "run {run}: ship + decode + kD-tree {:.3} s (worker-side build {:.3} s)",
            t.elapsed().as_secs_f64(),
            ack.build_seconds
        );
    }
    w.stop().await;
}
