//! Progressive jobs and elastic workers on a loopback farm, bounded in time: every image is
//! compared bit for bit with the single-process render of the same number of iterations.

use photonfarm_coordinator::client::{self, Budget};
use photonfarm_local::{self as local, LocalFarm};
use photonfarm_proto::v1;
use photonfarm_tests::*;
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(120);

async fn connect(farm: &LocalFarm) -> client::Client {
    client::connect(&farm.coordinator.addr.to_string(), None)
        .await
        .unwrap()
}

async fn get(c: &mut client::Client, id: &str) -> v1::JobInfo {
    c.get(v1::JobRef { id: id.to_string() })
        .await
        .unwrap()
        .into_inner()
}

/// Polls until `pred` holds (bounded).
async fn wait_until(
    c: &mut client::Client,
    id: &str,
    pred: impl Fn(&v1::JobInfo) -> bool,
) -> v1::JobInfo {
    let t0 = Instant::now();
    loop {
        let j = get(c, id).await;
        if pred(&j) {
            return j;
        }
        assert!(
            t0.elapsed() < LIMIT && j.state != "failed",
            "gave up waiting: {j:?}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

async fn finish(c: &mut client::Client, id: &str) -> v1::JobInfo {
    let end = tokio::time::timeout(LIMIT, client::wait(c, id, |_| {}))
        .await
        .expect("job within the limit")
        .unwrap();
    assert_eq!(end.state, "done", "{}", end.error);
    end
}

fn phases(j: &v1::JobInfo) -> serde_json::Value {
    serde_json::from_str(&j.phase_seconds_json).unwrap()
}

async fn progressive_on_farm(integrator: &str, workers: usize, iterations: u32) {
    let name = format!("prog-{integrator}-{workers}");
    let dir = temp_dir(&name);
    let b = bundle_of(&progressive_scene(16, integrator));
    let expect = reference_iterations(&b, iterations);
    let farm = LocalFarm::start(workers, 1, None, &dir).await.unwrap();
    let mut c = connect(&farm).await;
    let budget = Budget {
        iterations,
        ..Default::default()
    };
    let job = client::submit_with(&mut c, &b, 0, budget).await.unwrap();
    assert_eq!(job.state, "queued", "{}", job.error);
    let end = finish(&mut c, &job.id).await;
    assert_eq!(
        (end.iterations_done, end.iterations_total),
        (iterations, iterations)
    );
    assert_eq!(end.integrator, integrator);
    let p = phases(&end);
    assert_eq!(p["iterations"], iterations);
    // Light tracing's tiles add nothing (its image is the light pass's), so they take no time.
    let u = p["utilisation"].as_f64().unwrap();
    assert!(
        (u > 0.0 || integrator == "lt") && u <= 1.0 + 1e-9,
        "utilisation {u}: {p}"
    );
    assert_eq!(
        p["wire_bytes"].as_array().unwrap().len(),
        iterations as usize
    );
    let got = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    assert!(
        got == expect,
        "{integrator}: {iterations} iterations on {workers} workers differ from the single-process render"
    );
    farm.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn vcm_iterations_on_one_two_and_three_workers_match_single_process() {
    for workers in 1..=3 {
        progressive_on_farm("vcm", workers, 3).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn every_integrator_iterates_on_the_farm_as_on_one_machine() {
    for integrator in ["pm", "pt", "lt", "ppm", "bpt", "bpm"] {
        progressive_on_farm(integrator, 2, 2).await;
    }
}

/// A time budget runs whole iterations until it is crossed; the image is that many
/// iterations' single-process render.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn time_budget_stops_after_the_iteration_that_crosses_it() {
    let dir = temp_dir("prog-time");
    let b = bundle_of(&progressive_scene(16, "ppm"));
    let farm = LocalFarm::start(2, 1, None, &dir).await.unwrap();
    let mut c = connect(&farm).await;
    let budget = Budget {
        time_seconds: 1.5,
        ..Default::default()
    };
    let t0 = Instant::now();
    let job = client::submit_with(&mut c, &b, 0, budget).await.unwrap();
    let running = wait_until(&mut c, &job.id, |j| j.iterations_done >= 1).await;
    assert_eq!(running.time_budget_seconds, 1.5);
    assert_eq!(
        running.iterations_total, 0,
        "a time budget has no iteration count"
    );
    let end = finish(&mut c, &job.id).await;
    assert!(t0.elapsed() >= Duration::from_secs_f64(1.5));
    assert_eq!(end.seconds_left, 0.0);
    let n = end.iterations_done;
    assert!(n >= 2, "only {n} iterations in 1.5 s");
    // It stops after the iteration that crosses the budget: the job's own clock ends past 1.5 s
    // by less than one iteration and the next one's pipelined light pass (two mean iterations),
    // plus scheduling slack. A runner that ignored the budget, or checked it late, overshoots.
    let phases: serde_json::Value = serde_json::from_str(&end.phase_seconds_json).unwrap();
    let total = phases["total"].as_f64().expect("the job's total seconds");
    let per_iteration = total / n as f64;
    let overshoot = total - 1.5;
    assert!(
        (0.0..=2.0 * per_iteration + 0.25).contains(&overshoot),
        "{n} iterations in {total:.3} s: {overshoot:.3} s past the budget, {per_iteration:.3} s per iteration"
    );
    let got = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    assert!(got == reference_iterations(&b, n), "{n} iterations differ");
    // Both budgets at once is a client error.
    let both = Budget {
        iterations: 3,
        time_seconds: 2.0,
    };
    let e = client::submit_with(&mut c, &b, 0, both).await.unwrap_err();
    assert!(e.contains("not both"), "{e}");
    farm.stop().await;
}

/// A time budget for pm (which does not iterate) is spent as `render --time` spends it: the
/// coordinator's pilot plans spp and gather rays, and the job renders one iteration of that
/// plan, its stored scene rewritten so a resumed job renders the same. The budget is kept.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_pm_time_budget_plans_spp_and_renders_once() {
    let dir = temp_dir("prog-pm-time");
    let d = progressive_scene(16, "pm");
    let b = bundle_of(&d);
    let farm = LocalFarm::start(2, 1, None, &dir).await.unwrap();
    let mut c = connect(&farm).await;
    let seconds = 3.0;
    let budget = Budget {
        time_seconds: seconds,
        ..Default::default()
    };
    let t0 = Instant::now();
    let job = client::submit_with(&mut c, &b, 0, budget).await.unwrap();
    let end = finish(&mut c, &job.id).await;
    let wall = t0.elapsed().as_secs_f64();
    assert_eq!(
        (
            end.state.as_str(),
            end.iterations_done,
            end.iterations_total
        ),
        ("done", 1, 1)
    );
    // Spent, not overshot: the plan fills the budget (the pilot predicts the render within a
    // factor of two on these scenes) and leaves no iterations running past it.
    assert!(
        (0.4 * seconds..=1.5 * seconds + 1.0).contains(&wall),
        "a {seconds} s budget took {wall:.2} s"
    );
    let phases: serde_json::Value = serde_json::from_str(&end.phase_seconds_json).unwrap();
    let spp = phases["budget"]["spp"]
        .as_u64()
        .unwrap_or_else(|| panic!("no plan in {phases}"));
    assert!(
        spp > d.render.spp as u64,
        "the plan kept the scene's {} spp in {seconds} s on a 16² image: {phases}",
        d.render.spp
    );
    // The plan's light pass is the job's first iteration: its image is that of the planned
    // scene prepared afresh (what a resumed job would render), bit for bit.
    let mut planned = d.clone();
    planned.render.spp = spp as u32;
    let gather = phases["budget"]["gather_rays"].as_u64().unwrap() as u32;
    let photons = phases["budget"]["photons"].as_u64().unwrap() as u32;
    planned
        .render
        .integrator
        .update::<photonfarm_core::scene::format::PmDesc>(|pm| {
            pm.gather_rays = gather;
            pm.photons = photons;
            pm.ic_rays = photonfarm_core::integrators::budget::ic_rays_for(seconds, pm.ic_rays);
        });
    let got = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    assert!(
        got == reference_render(&bundle_of(&planned)),
        "the farm's image is not the plan's"
    );
    farm.stop().await;
}

/// `auto` on the farm: the coordinator's pilot chooses, the job's stored scene becomes the
/// winner's (so a resumed job renders it), an iterating winner spends the rest of the budget
/// on iterations, and the image is the winner's for that many iterations, bit for bit. Without
/// a time budget the job is refused with the reason.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn auto_chooses_on_the_farm_and_renders_the_winner() {
    use photonfarm_core::integrators::auto::{self, AutoDesc};
    use photonfarm_core::scene::format::IntegratorDesc;
    let dir = temp_dir("prog-auto");
    let mut d = progressive_scene(16, "pm");
    let candidates = AutoDesc {
        candidates: vec!["vcm".into(), "bpt".into()],
        ..Default::default()
    };
    d.render.integrator = IntegratorDesc::new("auto", &candidates);
    let b = bundle_of(&d);
    let farm = LocalFarm::start(2, 1, None, &dir).await.unwrap();
    let mut c = connect(&farm).await;
    let refused = client::submit(&mut c, &b, 0).await.unwrap();
    assert_eq!(refused.state, "failed");
    assert!(refused.error.contains("time budget"), "{}", refused.error);
    let budget = Budget {
        time_seconds: 2.0,
        ..Default::default()
    };
    let job = client::submit_with(&mut c, &b, 0, budget).await.unwrap();
    assert_eq!(job.state, "queued", "{}", job.error);
    let end = finish(&mut c, &job.id).await;
    let phases: serde_json::Value = serde_json::from_str(&end.phase_seconds_json).unwrap();
    let report = &phases["budget"]["auto"];
    let winner = report["winner"]
        .as_str()
        .unwrap_or_else(|| panic!("no auto report in {phases}"));
    assert!(["vcm", "bpt"].contains(&winner), "{winner}");
    assert_eq!(end.integrator, winner);
    assert_eq!(report["candidates"].as_array().map(Vec::len), Some(2));
    let n = end.iterations_done;
    assert!(n >= 1);
    let chosen = auto::switched(&d, winner).unwrap();
    let got = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    assert!(
        got == reference_iterations(&bundle_of(&chosen), n),
        "the farm's image is not {winner}'s for {n} iterations"
    );
    farm.stop().await;
}

/// A running job's image can be fetched (the estimate after its last completed iteration);
/// a cancelled one keeps its iterations: state cancelled, image fetchable.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn fetch_during_a_run_and_cancel_keep_the_iterations_done() {
    let dir = temp_dir("prog-cancel");
    let b = bundle_of(&progressive_scene(16, "vcm"));
    let farm = LocalFarm::start(1, 1, None, &dir).await.unwrap();
    let mut c = connect(&farm).await;
    let budget = Budget {
        iterations: 100_000,
        ..Default::default()
    };
    let job = client::submit_with(&mut c, &b, 0, budget).await.unwrap();
    let before = wait_until(&mut c, &job.id, |j| j.iterations_done >= 2).await;
    assert!(before.radius > 0.0, "vcm reports its merge radius");
    let mid = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    let after = get(&mut c, &job.id).await;
    // The in-memory image is updated just before the store records its iteration count.
    let matched = (before.iterations_done..=after.iterations_done + 1)
        .any(|n| reference_iterations(&b, n) == mid);
    assert!(
        matched,
        "the image fetched mid-run is no iteration count's image ({}..={})",
        before.iterations_done, after.iterations_done
    );
    c.cancel(v1::JobRef { id: job.id.clone() }).await.unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "cancelled");
    let n = end.iterations_done;
    assert!(n >= 2);
    let kept = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    assert!(
        kept == reference_iterations(&b, n),
        "the cancelled job's image is not its {n} iterations"
    );
    farm.stop().await;
}

/// Workers that join by themselves; one joining mid-job is used for the job's later
/// iterations; the list shows them. The job runs until cancelled, so the late worker's
/// first tile does not race the job's end.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn joined_workers_and_one_joining_mid_job_give_the_same_image() {
    let dir = temp_dir("prog-join");
    let b = bundle_of(&progressive_scene(16, "vcm"));
    let farm = LocalFarm::start_joining(1, 1, None, &dir).await.unwrap();
    let addr = farm.coordinator.addr.to_string();
    let mut c = connect(&farm).await;
    let budget = Budget {
        iterations: 100_000,
        ..Default::default()
    };
    let job = client::submit_with(&mut c, &b, 0, budget).await.unwrap();
    wait_until(&mut c, &job.id, |j| j.iterations_done >= 2).await;
    let late = local::start_joining_worker(&addr, 1, None).await.unwrap();
    let late_addr = late.addr.to_string();
    let t0 = Instant::now();
    let late_info = loop {
        let ws = client::workers(&mut c).await.unwrap();
        if let Some(w) = ws
            .iter()
            .find(|w| w.address == late_addr && w.tiles_done > 0)
        {
            break w.clone();
        }
        assert!(t0.elapsed() < LIMIT, "the late worker got no tile: {ws:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    // One more whole iteration with both workers before stopping.
    let seen = get(&mut c, &job.id).await.iterations_done;
    wait_until(&mut c, &job.id, |j| j.iterations_done >= seen + 2).await;
    c.cancel(v1::JobRef { id: job.id.clone() }).await.unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "cancelled", "{}", end.error);
    let n = end.iterations_done;
    let got = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    assert!(
        got == reference_iterations(&b, n),
        "image of {n} iterations with a worker joining mid-job differs"
    );
    let ws = client::workers(&mut c).await.unwrap();
    assert_eq!(ws.len(), 2, "{ws:?}");
    for w in &ws {
        assert!(w.joined && w.state == "up" && w.cores == 1, "{w:?}");
        assert_eq!(w.version, photonfarm_proto::VERSION);
    }
    assert!(late_info.joined, "{late_info:?}");
    late.stop().await;
    farm.stop().await;
}

/// A worker killed mid-job: it is marked lost, its tiles go back to the queue, the job ends
/// on the other bit for bit; restarted on the same address it is used again.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_killed_worker_is_lost_and_used_again_when_it_comes_back() {
    let dir = temp_dir("prog-kill");
    let mut d = progressive_scene(24, "vcm");
    d.render.tile_size = 4;
    let b = bundle_of(&d);
    let farm = LocalFarm::start(2, 1, None, &dir).await.unwrap();
    let mut c = connect(&farm).await;
    // Long enough for the loss and the return to be seen (health checks every 2 s).
    let budget = Budget {
        time_seconds: 8.0,
        ..Default::default()
    };
    let job = client::submit_with(&mut c, &b, 0, budget).await.unwrap();
    wait_until(&mut c, &job.id, |j| {
        j.iterations_done >= 1 && j.tiles_done >= 4
    })
    .await;
    let mut workers = farm.workers;
    let victim = workers.remove(1);
    let victim_addr = victim.addr.to_string();
    victim.kill();
    let lost = {
        let t0 = Instant::now();
        loop {
            let ws = client::workers(&mut c).await.unwrap();
            let w = ws
                .iter()
                .find(|w| w.address == victim_addr)
                .unwrap()
                .clone();
            if w.state == "lost" {
                break w;
            }
            assert!(t0.elapsed() < LIMIT, "never marked lost: {w:?}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    assert!(!lost.error.is_empty());
    // Back on the same address: used again for the iterations left.
    let back = local::start_worker_at(&victim_addr, 1, None).await.unwrap();
    let (tiles_when_up, done_when_up) = {
        let t0 = Instant::now();
        loop {
            let ws = client::workers(&mut c).await.unwrap();
            let w = ws.iter().find(|w| w.address == victim_addr).unwrap();
            if w.state == "up" {
                break (w.tiles_done, get(&mut c, &job.id).await.iterations_done);
            }
            assert!(t0.elapsed() < LIMIT, "never up again: {w:?}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    };
    let n = finish(&mut c, &job.id).await.iterations_done;
    let got = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    assert!(
        got == reference_iterations(&b, n),
        "image of {n} iterations after a lost worker differs"
    );
    let ws = client::workers(&mut c).await.unwrap();
    let w = ws.iter().find(|w| w.address == victim_addr).unwrap();
    assert_eq!(w.state, "up", "{w:?}");
    assert!(
        done_when_up + 2 <= n,
        "the job ended before the worker came back"
    );
    assert!(
        w.tiles_done > tiles_when_up,
        "the worker that came back rendered nothing: {w:?}"
    );
    back.stop().await;
    for w in workers {
        w.stop().await;
    }
    farm.coordinator.stop().await;
}

/// A worker of another build is refused with a message on both sides: its registration
/// fails (and `serve` returns the reason), and a fixed worker of that build is `refused`.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_worker_of_another_build_is_refused_on_both_sides() {
    let dir = temp_dir("prog-version");
    let coord = local::start_coordinator(photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("jobs.sqlite"),
        dir.join("out"),
        Vec::new(),
        None,
    ))
    .await
    .unwrap();
    let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let mut cfg = photonfarm_worker::WorkerConfig::new(1, None);
    cfg.wire_version = photonfarm_proto::WIRE_VERSION + 1;
    cfg.join = Some(photonfarm_worker::JoinConfig {
        coordinator: coord.addr.to_string(),
        advertise: l.local_addr().unwrap().to_string(),
        tls: None,
    });
    let r = tokio::time::timeout(
        Duration::from_secs(30),
        photonfarm_worker::serve(l, cfg, std::future::pending()),
    )
    .await
    .expect("the refused worker stops");
    let e = r.unwrap_err();
    assert!(e.contains("refused") && e.contains("wire format"), "{e}");
    let mut c = client::connect(&coord.addr.to_string(), None)
        .await
        .unwrap();
    assert!(client::workers(&mut c).await.unwrap().is_empty());
    coord.stop().await;

    // The same build mismatch on a fixed worker: listed as refused, never given a tile.
    let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let waddr = l.local_addr().unwrap().to_string();
    let mut cfg = photonfarm_worker::WorkerConfig::new(1, None);
    cfg.version = "0.0.0-elsewhere".into();
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(photonfarm_worker::serve(l, cfg, async {
        let _ = stop_rx.await;
    }));
    let mut ccfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("jobs2.sqlite"),
        dir.join("out"),
        vec![waddr.clone()],
        None,
    );
    ccfg.no_worker_timeout = Duration::from_secs(2);
    let coord = local::start_coordinator(ccfg).await.unwrap();
    let mut c = client::connect(&coord.addr.to_string(), None)
        .await
        .unwrap();
    let t0 = Instant::now();
    let w = loop {
        let ws = client::workers(&mut c).await.unwrap();
        if ws[0].state == "refused" {
            break ws[0].clone();
        }
        assert!(t0.elapsed() < LIMIT);
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert!(w.error.contains("0.0.0-elsewhere"), "{w:?}");
    let job = client::submit(&mut c, &bundle_of(&small_scene(8)), 0)
        .await
        .unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "failed");
    assert!(end.error.contains("refused"), "{}", end.error);
    coord.stop().await;
    let _ = stop_tx.send(());
    let _ = server.await;
}

/// A full store fails the job that writes to it with a message, and the coordinator keeps
/// serving.
#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn a_full_job_database_fails_the_job_with_a_message_not_a_panic() {
    let dir = temp_dir("prog-full");
    let w = local::start_worker(1, None).await.unwrap();
    let mut cfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("jobs.sqlite"),
        dir.join("out"),
        vec![w.addr.to_string()],
        None,
    );
    // Room for the bundle, not for a 64x64 film's checkpoint (229 KiB).
    cfg.db_max_bytes = Some(160 << 10);
    let coord = local::start_coordinator(cfg).await.unwrap();
    let mut c = client::connect(&coord.addr.to_string(), None)
        .await
        .unwrap();
    let b = bundle_of(&progressive_scene(64, "ppm"));
    let budget = Budget {
        iterations: 2,
        ..Default::default()
    };
    let job = client::submit_with(&mut c, &b, 0, budget).await.unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(end.state, "failed");
    assert!(
        end.error.contains("checkpoint") && end.error.contains("full"),
        "{}",
        end.error
    );
    // Still serving.
    let jobs = c.list(v1::ListRequest {}).await.unwrap().into_inner().jobs;
    assert_eq!(jobs.len(), 1);
    coord.stop().await;
    w.stop().await;
}
