//! The farm end to end on 127.0.0.1 with ephemeral ports, bounded in time.

use photonfarm_coordinator::client;
use photonfarm_coordinator::local::LocalFarm;
use photonfarm_tests::*;
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(120);

async fn render_on_farm(workers: usize, name: &str) {
    let dir = temp_dir(name);
    let b = bundle_of(&small_scene(32));
    let expect = reference_render(&b);
    let farm = LocalFarm::start(workers, 1, Some("secret".into()), &dir)
        .await
        .unwrap();
    let mut c = client::connect(&farm.coordinator.addr.to_string(), Some("secret"))
        .await
        .unwrap();
    let job = client::submit(&mut c, &b, 0).await.unwrap();
    assert_eq!(job.state, "queued", "{}", job.error);
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "done", "{}", end.error);
    assert_eq!(end.tiles_done, 16);
    let exr = client::fetch(&mut c, &job.id, "exr").await.unwrap();
    let got = decode_exr(&exr, &dir);
    assert_eq!(
        got, expect,
        "farm image with {workers} workers differs from the single-process render"
    );
    farm.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn one_worker_matches_single_process() {
    render_on_farm(1, "one").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn two_workers_match_single_process() {
    render_on_farm(2, "two").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn three_workers_match_single_process() {
    render_on_farm(3, "three").await;
}
