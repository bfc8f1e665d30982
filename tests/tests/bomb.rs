//! A decompression bomb against a worker: a `PutPrepared` whose header and zstd frame both
//! announce 4 GiB, from about 128 KiB on the wire, is refused without the worker allocating
//! what it announces. Its own test binary, so the process's peak RSS is this test's.

use photonfarm_proto::{convert, v1};
use photonfarm_tests::*;

/// The process's peak resident set (VmHWM), bytes.
fn peak_rss() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let kb: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmHWM in /proc/self/status");
    kb * 1024
}

/// 4 GiB of zeros as one zstd frame, compressed a MiB at a time (never held whole).
fn bomb() -> (Vec<u8>, u64) {
    use std::io::Write;
    let raw: u64 = 4 << 30;
    let mut enc = zstd::stream::write::Encoder::new(Vec::new(), 1).unwrap();
    enc.set_pledged_src_size(Some(raw)).unwrap();
    let chunk = vec![0u8; 1 << 20];
    for _ in 0..raw / chunk.len() as u64 {
        enc.write_all(&chunk).unwrap();
    }
    (enc.finish().unwrap(), raw)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_4_gib_bomb_is_refused_without_the_allocation() {
    let w = photonfarm_local::start_worker(1, None).await.unwrap();
    let mut c = worker_client(w.addr).await;
    let scene_hash = put_scene(&mut c, &bundle_of(&small_scene(8)).encode()).await;

    let (blob, raw_bytes) = bomb();
    assert!(blob.len() < 1 << 20, "the bomb is {} bytes", blob.len());
    let before = peak_rss();
    let mut chunks: Vec<v1::PreparedChunk> = convert::chunks(&blob)
        .map(|d| v1::PreparedChunk {
            header: None,
            data: d.to_vec().into(),
        })
        .collect();
    chunks[0].header = Some(v1::PreparedHeader {
        job_id: "bomb".into(),
        scene_hash,
        iteration: 0,
        raw_bytes,
        compressed_bytes: blob.len() as u64,
        hash: convert::sha256_hex(&blob),
    });
    let e = c
        .put_prepared(tokio_stream::iter(chunks))
        .await
        .expect_err("a bomb is refused");
    assert_eq!(e.code(), tonic::Code::InvalidArgument, "{e}");
    assert!(e.message().contains("expand"), "{e}");
    let grown = peak_rss().saturating_sub(before);
    eprintln!(
        "bomb: {} bytes announcing {raw_bytes}; peak RSS grew by {} KiB",
        blob.len(),
        grown >> 10
    );
    assert!(
        grown < 64 << 20,
        "peak RSS grew by {} MiB for a {} KiB message",
        grown >> 20,
        blob.len() >> 10
    );
    w.stop().await;
}
