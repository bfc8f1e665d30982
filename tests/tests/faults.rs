//! The farm through a fault-injecting TCP proxy (tests/src/proxy.rs): 50 ms added latency
//! each way, connections that stall for longer than the tile deadline, and connections reset
//! mid-transfer (during map shipping and during tiles). The job completes bit-identical to
//! the single-process render; the test prints how much longer it took than without faults.

use photonfarm_coordinator::client::{self, Budget};
use photonfarm_local as local;
use photonfarm_tests::proxy::{self, Faults};
use photonfarm_tests::*;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(150);

/// Runs the job on two workers, each behind its own proxy with `faults` (seeded apart);
/// returns the seconds it took and the proxies' fault counts (connections, stalls, resets).
async fn run(
    name: &str,
    b: &photonfarm_proto::convert::SceneBundle,
    budget: Budget,
    faults: Faults,
) -> (f64, [u64; 3], (u32, u32, Vec<photonfarm_core::Rgb>)) {
    let dir = temp_dir(name);
    let mut workers = Vec::new();
    let mut proxies = Vec::new();
    for i in 0..2u64 {
        let w = local::start_worker(1, None).await.unwrap();
        let p = proxy::start(
            w.addr,
            Faults {
                seed: faults.seed + 7919 * i,
                ..faults
            },
        )
        .await;
        workers.push(w);
        proxies.push(p);
    }
    let mut cfg = photonfarm_coordinator::CoordinatorConfig::new(
        dir.join("jobs.sqlite"),
        dir.join("out"),
        proxies.iter().map(|p| p.addr.to_string()).collect(),
        None,
    );
    cfg.tile_timeout = Duration::from_secs(1);
    cfg.health_interval = Duration::from_millis(250);
    cfg.max_worker_failures = 1000;
    let coord = local::start_coordinator(cfg).await.unwrap();
    let mut c = client::connect(&coord.addr.to_string(), None)
        .await
        .unwrap();
    let t0 = Instant::now();
    let job = client::submit_with(&mut c, b, 0, budget).await.unwrap();
    let end = tokio::time::timeout(LIMIT, client::wait(&mut c, &job.id, |_| {}))
        .await
        .expect("the job ends within the limit despite the faults")
        .unwrap();
    let seconds = t0.elapsed().as_secs_f64();
    assert_eq!(end.state, "done", "{}", end.error);
    let image = decode_exr(&client::fetch(&mut c, &job.id, "exr").await.unwrap(), &dir);
    let mut counts = [0u64; 3];
    for p in &proxies {
        counts[0] += p.counts.connections.load(Ordering::Relaxed);
        counts[1] += p.counts.stalls.load(Ordering::Relaxed);
        counts[2] += p.counts.resets.load(Ordering::Relaxed);
    }
    coord.stop().await;
    drop(proxies);
    for w in workers {
        w.stop().await;
    }
    (seconds, counts, image)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn latency_stalls_and_resets_still_give_the_identical_image() {
    let mut d = progressive_scene(24, "vcm");
    d.render.tile_size = 8;
    let b = bundle_of(&d);
    let iterations = 4;
    let expect = reference_iterations(&b, iterations);
    let budget = Budget {
        iterations,
        ..Default::default()
    };
    let (clean_s, clean_counts, clean) = run("faults-clean", &b, budget, Faults::none()).await;
    assert!(clean == expect, "without faults the image differs");
    assert_eq!(clean_counts[1] + clean_counts[2], 0);
    let faults = Faults {
        latency: Duration::from_millis(50),
        // Nine connections in ten fault once: every reconnection meets another fault.
        stall_probability: 0.45,
        stall: Duration::from_secs(2),
        reset_probability: 0.45,
        // Prepared data of this scene is ~30-60 kB per iteration, tiles ~1.5 kB: faults
        // strike while maps ship and while tiles come back.
        max_bytes_before_fault: 200_000,
        // A connection's fault strikes only once its bytes pass the drawn count, and a job
        // this small leaves many counts unreached (20261214 once struck no stall). This
        // seed's first worker proxy stalls its first connection after 2.5 kB and resets its
        // second after 3.6 kB, so both kinds strike in every run; the rest stay random.
        seed: 20261788,
    };
    let (faulty_s, counts, faulty) = run("faults-on", &b, budget, faults).await;
    println!(
        "faults: {} connections, {} stalls, {} resets; {faulty_s:.2} s against {clean_s:.2} s without faults ({:.1}x)",
        counts[0],
        counts[1],
        counts[2],
        faulty_s / clean_s
    );
    assert!(
        counts[1] >= 1 && counts[2] >= 1,
        "no faults struck: {counts:?}"
    );
    assert!(faulty == expect, "the image under faults differs");
}
