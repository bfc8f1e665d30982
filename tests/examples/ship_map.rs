//! Bytes on the wire per photon, and the time to ship and rebuild a 1M-photon map on
//! loopback: `cargo run --release -p photonfarm-tests --example ship_map`.

use photonfarm_core::photon::{shoot_maps, PhotonSettings};
use photonfarm_core::scene::{build, parse};
use photonfarm_proto::convert;
use photonfarm_proto::v1;
use std::time::Instant;

#[tokio::main]
async fn main() {
    let mut desc = photonfarm_tests::small_scene(64);
    desc.render.photons = 1_000_000;
    desc.render.caustic_photons = 0;
    let b = photonfarm_tests::bundle_of(&desc);
    let scene = build(&parse(&b.scene_json, "s").unwrap(), "s", &b).unwrap();
    let ps = PhotonSettings::from_scene(&scene);
    let pass = shoot_maps(&scene, &ps, 0);
    let n = pass.global.len();
    let t = Instant::now();
    let blob = convert::encode_maps(&[&pass.global, &pass.caustic]);
    let encode_s = t.elapsed().as_secs_f64();
    println!("photons {n}, raw {} bytes (20/photon), zstd-3 {} bytes = {:.2} bytes/photon, encode {:.3} s",
        n * 20, blob.len(), blob.len() as f64 / n as f64, encode_s);

    let w = photonfarm_coordinator::local::start_worker(2, None)
        .await
        .unwrap();
    let ch = tonic::transport::Channel::from_shared(format!("http://{}", w.addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut c = v1::worker_client::WorkerClient::new(ch)
        .max_decoding_message_size(photonfarm_proto::MAX_MESSAGE_BYTES);
    let bundle = b.encode();
    let hash = convert::sha256_hex(&bundle);
    let chunks: Vec<v1::DataChunk> = convert::chunks(&bundle)
        .enumerate()
        .map(|(i, d)| v1::DataChunk {
            hash: if i == 0 { hash.clone() } else { String::new() },
            total_bytes: if i == 0 { bundle.len() as u64 } else { 0 },
            data: d.to_vec().into(),
        })
        .collect();
    c.put_scene(tokio_stream::iter(chunks)).await.unwrap();
    for run in 0..3 {
        let t = Instant::now();
        let mut chunks: Vec<v1::MapChunk> = convert::chunks(&blob)
            .map(|d| v1::MapChunk {
                header: None,
                data: d.to_vec().into(),
            })
            .collect();
        chunks[0].header = Some(v1::MapHeader {
            job_id: format!("bench-{run}"),
            scene_hash: hash.clone(),
            settings: Some(convert::settings_to_wire(&ps)),
            max_depth: 8,
            global_photons: n as u64,
            caustic_photons: 0,
            precomputed_photons: 0,
            compressed_bytes: blob.len() as u64,
            maps_hash: convert::sha256_hex(&blob),
        });
        let ack = c
            .put_maps(tokio_stream::iter(chunks))
            .await
            .unwrap()
            .into_inner();
        println!(
            "run {run}: ship + decode + kD-tree + precompute {:.3} s (worker-side build {:.3} s)",
            t.elapsed().as_secs_f64(),
            ack.build_seconds
        );
    }
    w.stop().await;
}
