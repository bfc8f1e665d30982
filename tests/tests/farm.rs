//! The farm end to end on 127.0.0.1 with ephemeral ports, bounded in time.

use photonfarm_coordinator::client;
use photonfarm_local::LocalFarm;
use photonfarm_tests::*;
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(120);

/// The farm tests run one at a time, so that the ones asserting how tiles spread over the
/// workers (every worker took part; a kill landed mid-job) do not depend on what 16 other
/// farms are doing on two cores.
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

async fn render_on_farm(workers: usize, name: &str) {
    render_desc_on_farm(workers, name, small_scene(32)).await;
}

async fn render_desc_on_farm(
    workers: usize,
    name: &str,
    mut desc: photonfarm_core::scene::format::SceneDesc,
) {
    desc.render.spp = desc.render.spp.max(FARM_SPP);
    render_bundle_on_farm(workers, name, bundle_of(&desc)).await;
}

/// Light tracing on the farm: its tiles carry no work (the image is the coordinator's light
/// pass), so which worker takes them is the order in which the workers loaded; only the
/// image is compared.
async fn render_light_tracing_on_farm(name: &str, desc: photonfarm_core::scene::format::SceneDesc) {
    farm_against_single_process(2, name, bundle_of(&desc), false).await;
}

/// Samples per pixel of the farm-versus-single-process scenes: enough work per tile that a
/// worker loading the data later than another still finds tiles left. At 2 spp the 16 tiles
/// were sometimes all done before the second worker had loaded: run back to back, the farm
/// tests failed in 1 of 6 runs before this session's changes and in 4 of 6 after them; at 16
/// spp (and one test at a time) in 0 of 14.
const FARM_SPP: u32 = 16;

async fn render_bundle_on_farm(
    workers: usize,
    name: &str,
    b: photonfarm_proto::convert::SceneBundle,
) {
    farm_against_single_process(workers, name, b, true).await;
}

/// The farm's image against the single-process render; with `every_worker`, also that each
/// worker rendered a tile.
async fn farm_against_single_process(
    workers: usize,
    name: &str,
    b: photonfarm_proto::convert::SceneBundle,
    every_worker: bool,
) {
    let dir = temp_dir(name);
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
    // Every worker took part: each one's lanes start together, so each takes a tile first.
    let phases: serde_json::Value = serde_json::from_str(&end.phase_seconds_json).unwrap();
    let by_worker = phases["tiles_by_worker"].as_object().unwrap();
    for w in farm.workers.iter().filter(|_| every_worker) {
        let n = by_worker.get(&w.addr.to_string()).and_then(|n| n.as_u64());
        assert!(
            n.unwrap_or(0) >= 1,
            "worker {} rendered no tile: {phases}",
            w.addr
        );
    }
    let total: u64 = by_worker.values().filter_map(|n| n.as_u64()).sum();
    assert_eq!(total, 16, "{phases}");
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
    let _serial = SERIAL.lock().await;
    render_on_farm(1, "one").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn two_workers_match_single_process() {
    let _serial = SERIAL.lock().await;
    render_on_farm(2, "two").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn three_workers_match_single_process() {
    let _serial = SERIAL.lock().await;
    render_on_farm(3, "three").await;
}

/// A second integrator runs on the farm through the same prepared-data path.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn path_tracing_on_two_workers_matches_single_process() {
    let _serial = SERIAL.lock().await;
    let mut d = small_scene(32);
    d.render.integrator = photonfarm_core::scene::format::IntegratorDesc::named("pt").unwrap();
    // Enough samples that the job outlasts the workers' lanes starting: at 16 spp its 16
    // tiles took 26 ms and one worker could take them all before the other's lanes asked.
    d.render.spp = 512;
    render_desc_on_farm(2, "pt-two", d).await;
}

/// Light tracing's image is its light pass, run on the coordinator; the farm's assembled image
/// is the single-process one.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn light_tracing_on_two_workers_matches_single_process() {
    let _serial = SERIAL.lock().await;
    let mut d = small_scene(32);
    d.render.integrator = photonfarm_core::scene::format::IntegratorDesc::named("lt").unwrap();
    render_light_tracing_on_farm("lt-two", d).await;
}

/// An environment map travels in the bundle beside the scene; vcm's light paths start on the
/// sky's disk, tiles light by it, and two workers give the single-process image.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn environment_map_on_two_workers_matches_single_process() {
    let _serial = SERIAL.lock().await;
    let dir = root().join("core/tests/data/sky");
    let src = std::fs::read_to_string(dir.join("scene.json")).unwrap();
    let mut d = photonfarm_core::scene::parse(&src, "scene.json").unwrap();
    d.camera.width = 32;
    d.camera.height = 32;
    d.render.tile_size = 8;
    d.render.spp = FARM_SPP;
    d.render.integrator = photonfarm_core::scene::format::IntegratorDesc::named("vcm").unwrap();
    let b = bundle_in(&d, &dir);
    assert!(b.assets.contains_key("sky.exr"));
    render_bundle_on_farm(2, "env-two", b).await;
}

/// The irradiance cache's records are computed once on the coordinator and shipped; tiles on
/// two workers read them and give the single-process image.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn irradiance_cache_on_two_workers_matches_single_process() {
    let _serial = SERIAL.lock().await;
    let mut d = small_scene(32);
    if let Some(mut p) = d.render.integrator.pm_mut() {
        p.irradiance_cache = photonfarm_core::scene::format::Toggle::On;
    }
    render_desc_on_farm(2, "ic-two", d).await;
}

/// The subsurface point clouds are computed once on the coordinator and shipped with the
/// photon maps; the hierarchy rebuilt on two workers gives the single-process image.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn subsurface_on_two_workers_matches_single_process() {
    let _serial = SERIAL.lock().await;
    let src = std::fs::read_to_string(root().join("scenes/subsurface.json")).unwrap();
    let mut d = photonfarm_core::scene::parse(&src, "subsurface.json").unwrap();
    d.camera.width = 32;
    d.camera.height = 32;
    d.render.tile_size = 8;
    if let Some(mut p) = d.render.integrator.pm_mut() {
        p.photons = 20_000;
        p.subsurface_points = 4_000;
    }
    render_desc_on_farm(2, "ss-two", d).await;
}

async fn wait_for(
    c: &mut client::Client,
    id: &str,
    pred: impl Fn(&photonfarm_proto::v1::JobInfo) -> bool,
) {
    let t0 = std::time::Instant::now();
    loop {
        let j = c
            .get(photonfarm_proto::v1::JobRef { id: id.into() })
            .await
            .unwrap()
            .into_inner();
        if pred(&j) {
            return;
        }
        assert!(
            t0.elapsed() < LIMIT,
            "timed out waiting; job is {} ({}/{})",
            j.state,
            j.tiles_done,
            j.tiles_total
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

fn bigger_scene() -> photonfarm_core::scene::format::SceneDesc {
    let mut d = small_scene(48);
    d.render.spp = 6;
    d.render.tile_size = 4;
    d
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn killed_worker_mid_job_still_gives_identical_image() {
    let _serial = SERIAL.lock().await;
    let dir = temp_dir("kill");
    let b = bundle_of(&bigger_scene());
    let expect = reference_render(&b);
    let mut farm = LocalFarm::start(2, 1, None, &dir).await.unwrap();
    let mut c = client::connect(&farm.coordinator.addr.to_string(), None)
        .await
        .unwrap();
    let job = client::submit(&mut c, &b, 0).await.unwrap();
    // Kill as soon as the job runs: the whole job takes about 0.2 s, and waiting for 10 tiles
    // let the kill land after the last one under load.
    wait_for(&mut c, &job.id, |j| j.tiles_done >= 1).await;
    // Crash one worker: its server task is aborted, connections drop mid-request.
    farm.workers.remove(0).kill();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "done", "{}", end.error);
    let phases: serde_json::Value = serde_json::from_str(&end.phase_seconds_json).unwrap();
    assert!(
        phases["tile_failures"].as_u64().unwrap() >= 1,
        "the kill must have cost tiles: {phases}"
    );
    let got = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    assert_eq!(got, expect);
    farm.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn no_workers_fails_with_a_clear_message() {
    let _serial = SERIAL.lock().await;
    let dir = temp_dir("noworkers");
    let mut cfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("db"),
        dir.join("out"),
        vec!["127.0.0.1:9".into()],
        None,
    );
    cfg.no_worker_timeout = Duration::from_millis(500);
    let coord = photonfarm_local::start_coordinator(cfg).await.unwrap();
    let mut c = client::connect(&coord.addr.to_string(), None)
        .await
        .unwrap();
    let job = client::submit(&mut c, &bundle_of(&small_scene(8)), 0)
        .await
        .unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "failed");
    assert!(
        end.error.contains("no workers available") && end.error.contains("127.0.0.1:9"),
        "{}",
        end.error
    );
    coord.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn coordinator_restart_completes_running_and_queued_jobs() {
    let _serial = SERIAL.lock().await;
    let dir = temp_dir("restart");
    let w = photonfarm_local::start_worker(1, None).await.unwrap();
    let cfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("jobs.sqlite"),
        dir.join("out"),
        vec![w.addr.to_string()],
        None,
    );
    let first = photonfarm_local::start_coordinator(cfg.clone())
        .await
        .unwrap();
    let b1 = bundle_of(&bigger_scene());
    let mut small = small_scene(16);
    small.render.seed = 7;
    let b2 = bundle_of(&small);
    let (e1, e2) = (reference_render(&b1), reference_render(&b2));
    let mut c = client::connect(&first.addr.to_string(), None)
        .await
        .unwrap();
    let j1 = client::submit(&mut c, &b1, 5).await.unwrap();
    let j2 = client::submit(&mut c, &b2, 0).await.unwrap();
    wait_for(&mut c, &j1.id, |j| {
        j.state == "rendering" && j.tiles_done >= 2
    })
    .await;
    let j2_now = c
        .get(photonfarm_proto::v1::JobRef { id: j2.id.clone() })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(j2_now.state, "queued", "the lower-priority job waits");
    drop(c);
    first.stop().await;

    // A new coordinator on the same database picks both up: the interrupted one restarts.
    let second = photonfarm_local::start_coordinator(cfg).await.unwrap();
    let mut c = client::connect(&second.addr.to_string(), None)
        .await
        .unwrap();
    for (id, expect) in [(&j1.id, &e1), (&j2.id, &e2)] {
        let end = tokio::time::timeout(LIMIT, client::wait(&mut c, id, |_| {}))
            .await
            .unwrap()
            .unwrap();
        assert_eq!(end.state, "done", "{}", end.error);
        assert_eq!(
            &decode_exr(&client::fetch(&mut c, id, "exr").await.unwrap(), &dir),
            expect
        );
    }
    let jobs = c
        .list(photonfarm_proto::v1::ListRequest {})
        .await
        .unwrap()
        .into_inner()
        .jobs;
    assert_eq!(jobs.len(), 2, "nothing lost, nothing duplicated");
    drop(c);
    second.stop().await;
    w.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn auth_rejects_missing_and_wrong_tokens_but_not_health() {
    let _serial = SERIAL.lock().await;
    let dir = temp_dir("auth");
    let farm = LocalFarm::start(1, 1, Some("right-token".into()), &dir)
        .await
        .unwrap();
    let addr = farm.coordinator.addr.to_string();
    for token in [None, Some("wrong-token")] {
        let mut c = client::connect(&addr, token).await.unwrap();
        let e = c
            .list(photonfarm_proto::v1::ListRequest {})
            .await
            .unwrap_err();
        assert_eq!(e.code(), tonic::Code::Unauthenticated, "token {token:?}");
    }
    // Workers too.
    let ch = tonic::transport::Channel::from_shared(format!("http://{}", farm.workers[0].addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut w = photonfarm_proto::v1::worker_client::WorkerClient::new(ch.clone());
    let e = w
        .capacity(photonfarm_proto::v1::CapacityRequest {})
        .await
        .unwrap_err();
    assert_eq!(e.code(), tonic::Code::Unauthenticated);
    // Health needs no token.
    let mut h = tonic_health::pb::health_client::HealthClient::new(ch);
    let r = h
        .check(tonic_health::pb::HealthCheckRequest {
            service: String::new(),
        })
        .await
        .unwrap();
    assert_eq!(
        r.into_inner().status,
        tonic_health::pb::health_check_response::ServingStatus::Serving as i32
    );
    let mut c = client::connect(&addr, Some("right-token")).await.unwrap();
    assert!(c.list(photonfarm_proto::v1::ListRequest {}).await.is_ok());
    farm.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn bad_input_is_rejected_and_the_coordinator_keeps_serving() {
    let _serial = SERIAL.lock().await;
    use photonfarm_proto::convert::SceneBundle;
    let dir = temp_dir("bad");
    let mut ws = vec![photonfarm_local::start_worker(1, None).await.unwrap()];
    let mut cfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("db"),
        dir.join("out"),
        vec![ws[0].addr.to_string()],
        None,
    );
    cfg.limits.bundle.max_bytes = 1 << 20;
    cfg.limits.max_pixels = 1 << 20;
    let coord = photonfarm_local::start_coordinator(cfg).await.unwrap();
    let mut c = client::connect(&coord.addr.to_string(), None)
        .await
        .unwrap();
    let good = bundle_of(&small_scene(8));

    // Malformed scene: a failed job carrying the parser's message (file, line, field).
    let mut bad = good.clone();
    bad.scene_json = bad.scene_json.replacen("\"camera\"", "\"camra\"", 1);
    let j = client::submit(&mut c, &bad, 0).await.unwrap();
    assert_eq!(j.state, "failed");
    assert!(
        j.error.contains("camra") && j.error.contains("test-scene.json:"),
        "{}",
        j.error
    );

    // Missing asset.
    let mut bad = good.clone();
    let mut desc = photonfarm_core::scene::parse(&bad.scene_json, "x").unwrap();
    desc.objects.push(
        serde_json::from_str(
            r#"{ "shape": { "mesh": { "file": "missing.obj" } }, "material": "white" }"#,
        )
        .unwrap(),
    );
    bad.scene_json = serde_json::to_string(&desc).unwrap();
    let j = client::submit(&mut c, &bad, 0).await.unwrap();
    assert_eq!(j.state, "failed");
    assert!(
        j.error.contains("missing.obj") && j.error.contains("not in the bundle"),
        "{}",
        j.error
    );

    // glTF assets that only the coordinator's build can judge (a client that imports the file
    // itself refuses them before submitting; another client may not): a file requiring an
    // extension photonfarm lacks, and a texture that is not an image.
    let gltf_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../core/tests/data/gltf");
    let gltf_json = std::fs::read_to_string(gltf_dir.join("scene.gltf")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&gltf_json).unwrap();
    v["extensionsRequired"] = serde_json::json!(["KHR_draco_mesh_compression"]);
    let required = serde_json::to_vec(&v).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&gltf_json).unwrap();
    v["images"][0]["uri"] = "scene.bin".into();
    let not_an_image = serde_json::to_vec(&v).unwrap();
    for (gltf, want) in [
        (
            required,
            "requires the extension KHR_draco_mesh_compression",
        ),
        (not_an_image, "m.gltf image 0"),
    ] {
        let mut bad = good.clone();
        let mut desc = photonfarm_core::scene::parse(&bad.scene_json, "x").unwrap();
        desc.objects.push(
            serde_json::from_str(
                r#"{ "shape": { "gltf": { "file": "m.gltf", "mesh": 0 } }, "material": "white" }"#,
            )
            .unwrap(),
        );
        desc.materials.insert(
            "textured".into(),
            serde_json::from_str(
                r#"{"plastic": {"diffuse": {"texture": "m.gltf", "image": 0}, "roughness": 1}}"#,
            )
            .unwrap(),
        );
        bad.scene_json = serde_json::to_string(&desc).unwrap();
        bad.assets.insert("m.gltf".into(), gltf);
        bad.assets.insert(
            "scene.bin".into(),
            std::fs::read(gltf_dir.join("scene.bin")).unwrap(),
        );
        let j = client::submit(&mut c, &bad, 0).await.unwrap();
        assert_eq!(j.state, "failed");
        assert!(
            j.error.contains(want) && !j.error.contains('\n'),
            "{}",
            j.error
        );
    }

    // A `..` asset path: rejected before a job exists.
    let mut bad = good.clone();
    bad.assets
        .insert("../escape.obj".into(), b"v 0 0 0".to_vec());
    let e = client::submit(&mut c, &bad, 0).await.unwrap_err();
    assert!(
        e.contains("../escape.obj") && e.contains("inside the bundle"),
        "{e}"
    );

    // Oversize bundle.
    let mut bad = good.clone();
    bad.assets.insert("big.bin".into(), vec![0u8; 2 << 20]);
    let e = client::submit(&mut c, &bad, 0).await.unwrap_err();
    assert!(e.contains("limit"), "{e}");

    // Absurd resolution.
    let mut desc = small_scene(8);
    desc.camera.width = 100_000;
    desc.camera.height = 100_000;
    let j = client::submit(&mut c, &bundle_of(&desc), 0).await.unwrap();
    assert_eq!(j.state, "failed");
    assert!(
        j.error.contains("resolution") && j.error.contains("limit"),
        "{}",
        j.error
    );

    // Not a bundle at all.
    let e = client::submit_bytes(&mut c, "junk", 0, b"\xff\xff\xff".to_vec())
        .await
        .unwrap_err();
    assert!(e.contains("bundle"), "{e}");

    // And a good job still renders.
    let j = client::submit(&mut c, &good, 0).await.unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &j.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "done", "{}", end.error);
    let _ = SceneBundle::decode(&good.encode(), &Default::default()).unwrap();
    drop(c);
    coord.stop().await;
    ws.remove(0).stop().await;
}

/// A one-worker farm running a long job, with a second job queued behind it.
async fn long_job_and_a_queued_one(
    name: &str,
) -> (
    LocalFarm,
    client::Client,
    photonfarm_proto::v1::JobInfo,
    photonfarm_proto::v1::JobInfo,
) {
    let farm = LocalFarm::start(1, 1, None, &temp_dir(name)).await.unwrap();
    let mut c = client::connect(&farm.coordinator.addr.to_string(), None)
        .await
        .unwrap();
    let mut d = bigger_scene();
    d.render.spp = 64;
    let long = client::submit(&mut c, &bundle_of(&d), 0).await.unwrap();
    let queued = client::submit(&mut c, &bundle_of(&small_scene(8)), 0)
        .await
        .unwrap();
    (farm, c, long, queued)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn cancel_stops_a_job() {
    let _serial = SERIAL.lock().await;
    let (farm, mut c, j1, j2) = long_job_and_a_queued_one("cancel").await;
    // Cancel the queued one, then the running one.
    let r = c
        .cancel(photonfarm_proto::v1::JobRef { id: j2.id.clone() })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(r.state, "cancelled");
    wait_for(&mut c, &j1.id, |j| j.state == "rendering").await;
    c.cancel(photonfarm_proto::v1::JobRef { id: j1.id.clone() })
        .await
        .unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &j1.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "cancelled");
    drop(c);
    farm.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn job_waits_for_workers_and_uses_one_that_comes_up() {
    let _serial = SERIAL.lock().await;
    let dir = temp_dir("comeback");
    let b = bundle_of(&bigger_scene());
    let expect = reference_render(&b);
    let first = photonfarm_local::start_worker(1, None).await.unwrap();
    // A second address with nothing listening yet.
    let spare = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let spare_addr = spare.local_addr().unwrap().to_string();
    drop(spare);
    let cfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("db"),
        dir.join("out"),
        vec![first.addr.to_string(), spare_addr.clone()],
        None,
    );
    let coord = photonfarm_local::start_coordinator(cfg).await.unwrap();
    let mut c = client::connect(&coord.addr.to_string(), None)
        .await
        .unwrap();
    let job = client::submit(&mut c, &b, 0).await.unwrap();
    wait_for(&mut c, &job.id, |j| j.tiles_done >= 5).await;
    first.kill();
    // With no worker left the job waits, then picks up the worker that appears.
    tokio::time::sleep(Duration::from_millis(700)).await;
    let j = c
        .get(photonfarm_proto::v1::JobRef { id: job.id.clone() })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(
        j.state, "rendering",
        "the job waits for workers: {}",
        j.error
    );
    let second = photonfarm_local::start_worker_at(&spare_addr, 1, None)
        .await
        .unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "done", "{}", end.error);
    assert_eq!(
        decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir),
        expect
    );
    drop(c);
    coord.stop().await;
    second.stop().await;
}

/// A CA and a certificate it signed for `localhost`, all PEM: (ca, cert, key).
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn tls_on_both_services() {
    let _serial = SERIAL.lock().await;
    use photonfarm_proto::tls::{ClientTls, ServerTls};
    let dir = temp_dir("tls");
    let (ca, cert, key) = test_certificates();
    let server = ServerTls {
        cert_pem: cert.into_bytes(),
        key_pem: key.into_bytes(),
    };
    let client_tls = ClientTls {
        ca_pem: ca.into_bytes(),
        domain: Some("localhost".into()),
    };
    let mut cfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("db"),
        dir.join("out"),
        Vec::new(),
        Some("t".into()),
    );
    cfg.tls = Some(server.clone());
    cfg.worker_tls = Some(client_tls.clone());
    let coord = photonfarm_local::start_coordinator(cfg).await.unwrap();
    let addr = coord.addr.to_string();
    // A TLS worker on this runtime that joins the TLS coordinator with the token; the
    // coordinator connects back to it over TLS.
    let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let waddr = l.local_addr().unwrap();
    let mut wcfg = photonfarm_worker::WorkerConfig::new(1, Some("t".into()));
    wcfg.tls = Some(server);
    wcfg.join = Some(photonfarm_worker::JoinConfig {
        coordinator: addr.clone(),
        advertise: waddr.to_string(),
        tls: Some(client_tls.clone()),
    });
    let (wstop, wrx) = tokio::sync::oneshot::channel::<()>();
    let wtask = tokio::spawn(photonfarm_worker::serve(l, wcfg, async {
        let _ = wrx.await;
    }));
    // Plain-text clients cannot talk to a TLS coordinator.
    if let Ok(mut plain) = client::connect(&addr, Some("t")).await {
        assert!(plain
            .list(photonfarm_proto::v1::ListRequest {})
            .await
            .is_err());
    }
    let mut c = client::connect_tls(&addr, Some("t"), Some(&client_tls))
        .await
        .unwrap();
    let b = bundle_of(&small_scene(16));
    let expect = reference_render(&b);
    let job = client::submit(&mut c, &b, 0).await.unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "done", "{}", end.error);
    assert_eq!(
        decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir),
        expect
    );
    drop(c);
    coord.stop().await;
    let _ = wstop.send(());
    let _ = wtask.await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn watch_sees_a_change_as_soon_as_it_is_written() {
    let _serial = SERIAL.lock().await;
    let (farm, mut c, j1, j2) = long_job_and_a_queued_one("watch").await;
    wait_for(&mut c, &j1.id, |j| j.state == "rendering").await;
    let (tx, mut events) = tokio::sync::mpsc::unbounded_channel();
    let (mut w, id) = (c.clone(), j2.id.clone());
    let watcher = tokio::spawn(async move {
        client::wait(&mut w, &id, move |e| {
            let _ = tx.send(e.state.clone());
        })
        .await
    });
    assert_eq!(events.recv().await.unwrap(), "queued");
    let t0 = std::time::Instant::now();
    c.cancel(photonfarm_proto::v1::JobRef { id: j2.id.clone() })
        .await
        .unwrap();
    let end = tokio::time::timeout(LIMIT, watcher)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    let dt = t0.elapsed();
    assert_eq!(end.state, "cancelled");
    // The watcher's safety-net re-read comes after 5 s; sooner means the write notified it.
    assert!(dt < Duration::from_secs(2), "watch took {dt:?}");
    c.cancel(photonfarm_proto::v1::JobRef { id: j1.id.clone() })
        .await
        .unwrap();
    drop(c);
    farm.stop().await;
}
