//! The dashboard end to end, in a real headless Chromium: a coordinator with `--http`, users
//! and a cluster token, and a worker, as processes. The browser logs in through the form, a
//! job submitted from the CLI appears on the page, its image fills in tile by tile (pixels
//! read from the page at two moments), a second job is cancelled from the page and
//! `photonfarm status` sees it cancelled. No token appears in a page or a log.
//!
//! Without Chromium the test says so and passes, unless $PHOTONFARM_REQUIRE_BROWSER is set
//! (.ci/run sets it and installs Debian's chromium). With $PHOTONFARM_SCREENSHOTS set to a
//! folder, it writes the screenshots docs/farm.md shows there.

mod browser;
mod common;
use common::*;
use std::time::Duration;

const ADMIN: &str = "ada-admin-token-5f1c0e2b";
const SUBMITTER: &str = "sam-submitter-token-93ab7";
const CLUSTER: &str = "cluster-token-c01d4e55aa";

/// Fraction of the job page's image that is not black, read through a canvas.
const LIT_FRACTION: &str = r#"(() => {
  const img = document.querySelector('#job-image');
  if (!img || !img.complete || !img.naturalWidth) return null;
  const c = document.createElement('canvas');
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext('2d');
  g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let lit = 0;
  for (let i = 0; i < d.length; i += 4) if (d[i] + d[i + 1] + d[i + 2] > 0) lit++;
  return { lit: lit / (d.length / 4), src: img.getAttribute('src') };
})()"#;

#[test]
fn the_dashboard_shows_the_farm_live_in_a_real_browser() {
    let Some(chromium) = browser::find() else {
        let msg = "SKIPPED the_dashboard_shows_the_farm_live_in_a_real_browser: no Chromium \
                   (install Debian's `chromium`, or set PHOTONFARM_CHROMIUM)";
        assert!(
            std::env::var_os("PHOTONFARM_REQUIRE_BROWSER").is_none(),
            "{msg}"
        );
        eprintln!("{msg}");
        return;
    };
    let dir = fresh_dir("dashboard");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let users = write(
        "users",
        &format!("ada admin {ADMIN}\nsam submitter {SUBMITTER}\n"),
    );
    let cluster = write("cluster", CLUSTER);
    let sam = write("sam", SUBMITTER);
    let (wp, cp, hp) = (free_port(), free_port(), free_port());
    let log = |name: &str| std::fs::File::create(dir.join(name)).unwrap();
    let _worker = Proc(
        bin()
            .args(["worker", "--threads", "1", "--listen"])
            .arg(format!("127.0.0.1:{wp}"))
            .arg("--cluster-token-file")
            .arg(&cluster)
            .stderr(log("worker.log"))
            .spawn()
            .unwrap(),
    );
    let _coordinator = Proc(
        bin()
            .args(["coordinator", "--listen"])
            .arg(format!("127.0.0.1:{cp}"))
            .arg("--http")
            .arg(format!("127.0.0.1:{hp}"))
            .arg("--workers")
            .arg(format!("127.0.0.1:{wp}"))
            .arg("--users")
            .arg(&users)
            .arg("--cluster-token-file")
            .arg(&cluster)
            .arg("--db")
            .arg(dir.join("jobs.sqlite"))
            .arg("--output-dir")
            .arg(dir.join("out"))
            .env("PHOTONFARM_LOG", "info")
            .stderr(log("coordinator.log"))
            .spawn()
            .unwrap(),
    );
    for p in [wp, cp, hp] {
        wait_listening(p);
    }
    let base = format!("http://127.0.0.1:{hp}");
    let mut b = browser::Browser::launch(&chromium, dir.join("chromium-profile")).unwrap();
    let long = Duration::from_secs(90);

    // Log in through the form, typing the token.
    b.goto(&format!("{base}/")).unwrap();
    b.wait_for("location.pathname === '/login'", long).unwrap();
    b.eval("document.querySelector('#token').focus()").unwrap();
    b.call("Input.insertText", serde_json::json!({ "text": ADMIN }))
        .unwrap();
    b.eval("document.querySelector('#login button').click()")
        .unwrap();
    b.wait_for(
        "location.pathname === '/' && document.querySelector('#who')?.textContent.includes('ada')",
        long,
    )
    .unwrap();
    b.wait_for("document.querySelector('#live.on')", long)
        .unwrap();

    // Two jobs from the CLI: the first renders for a while, the second waits behind it.
    let submit = |spp: &str| {
        let mut cmd = bin();
        cmd.arg("submit")
            .arg(scene().with_file_name("cornell-box.json"))
            .args(["--spp", spp, "--coordinator"])
            .arg(format!("127.0.0.1:{cp}"))
            .arg("--token-file")
            .arg(&sam);
        stdout_of(&mut cmd).trim().to_string()
    };
    let first = submit("64");
    let second = submit("4");
    b.wait_for(
        &format!("document.querySelector('tr[data-job-row=\"{first}\"]')"),
        long,
    )
    .unwrap();
    b.wait_for(
        &format!("document.querySelector('tr[data-job-row=\"{second}\"] .state.queued')"),
        long,
    )
    .unwrap();

    let shots = std::env::var_os("PHOTONFARM_SCREENSHOTS").map(std::path::PathBuf::from);
    if let Some(d) = &shots {
        b.screenshot(&d.join("dashboard-jobs.png")).unwrap();
    }

    // The first job's page: its image fills in as tiles finish.
    b.eval(&format!("location.hash = '#/job/{first}'")).unwrap();
    let early = b
        .wait_for(
            &format!("(() => {{ const f = {LIT_FRACTION}; return f && f.lit > 0 ? f : null; }})()"),
            long,
        )
        .unwrap();
    let a = early["lit"].as_f64().unwrap();
    assert!(
        early["src"].as_str().unwrap().contains("preview.png"),
        "the running job shows its preview: {early}"
    );
    assert!(
        a < 0.9,
        "the first reading should catch the image part-done: {early}"
    );
    let later = b
        .wait_for(&format!("(() => {{ const f = {LIT_FRACTION}; return f && f.lit > {a} + 0.05 ? f : null; }})()"), long)
        .unwrap();
    assert!(later["lit"].as_f64().unwrap() > a, "{early} then {later}");
    let job_state = b
        .eval("document.querySelector('#job-state').textContent")
        .unwrap();
    assert_eq!(job_state, "rendering", "the page shows the job's state");
    if let Some(d) = &shots {
        b.screenshot(&d.join("dashboard-job.png")).unwrap();
    }

    // A page of another site posts a cancel form at the dashboard: refused (the browser
    // withholds the SameSite=Strict cookie, and the server refuses cross-site POSTs).
    let forged = format!(
        "data:text/html,<form method=post action='{base}/api/jobs/{second}/cancel'></form>\
         <script>document.forms[0].submit()</script>"
    );
    b.goto(&forged).unwrap();
    b.wait_for(&format!("location.href.startsWith('{base}')"), long)
        .unwrap();
    let refused = b.eval("document.body.innerText").unwrap();
    assert!(refused.as_str().unwrap().contains("error"), "{refused}");
    let state = job_status_as(cp, &second, Some(&sam))["state"].clone();
    assert_ne!(state, "cancelled", "the forged cancel did nothing");
    b.goto(&format!("{base}/")).unwrap();

    // Cancel the second job from the jobs page; the CLI sees it cancelled.
    b.eval("location.hash = '#/'").unwrap();
    let button = format!("button[data-action=cancel][data-job=\"{second}\"]");
    b.wait_for(&format!("document.querySelector('{button}')"), long)
        .unwrap();
    b.eval(&format!("document.querySelector('{button}').click()"))
        .unwrap();
    b.wait_for(
        &format!("document.querySelector('tr[data-job-row=\"{second}\"] .state.cancelled')"),
        long,
    )
    .unwrap();
    assert_eq!(job_status_as(cp, &second, Some(&sam))["state"], "cancelled");

    // The workers page.
    b.eval("location.hash = '#/workers'").unwrap();
    b.wait_for(
        &format!("document.querySelector('tr[data-worker=\"127.0.0.1:{wp}\"] .state.up')"),
        long,
    )
    .unwrap();
    if let Some(d) = &shots {
        b.screenshot(&d.join("dashboard-workers.png")).unwrap();
    }

    // A sweep's CSV opened on the sweep page becomes its Pareto plot: one dot per run.
    let csv = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../docs/accuracy/cornell-gather.csv"),
    )
    .unwrap();
    let runs = csv.lines().count() - 1;
    b.eval("location.hash = '#/sweep'").unwrap();
    b.wait_for("document.querySelector('#sweep-file')", long)
        .unwrap();
    let load = format!(
        "(() => {{ const dt = new DataTransfer(); dt.items.add(new File([{}], 'sweep.csv', {{ type: 'text/csv' }}));
           const i = document.querySelector('#sweep-file'); i.files = dt.files;
           i.dispatchEvent(new Event('change', {{ bubbles: true }})); return true; }})()",
        serde_json::to_string(&csv).unwrap()
    );
    b.eval(&load).unwrap();
    let dots = b
        .wait_for("document.querySelectorAll('#pareto circle').length", long)
        .unwrap();
    assert_eq!(
        dots.as_u64(),
        Some(runs as u64),
        "one dot per run of the CSV"
    );
    let front = b
        .eval("document.querySelector('#pareto path').getAttribute('d').split('L').length")
        .unwrap();
    assert!(
        (1..=runs as u64).contains(&front.as_u64().unwrap()),
        "{front}"
    );
    if let Some(d) = &shots {
        b.screenshot(&d.join("dashboard-sweep.png")).unwrap();
    }

    // No credential in the page or in either log.
    let html = b.eval("document.documentElement.outerHTML").unwrap();
    let cookies = b.eval("document.cookie").unwrap();
    assert_eq!(
        cookies, "",
        "the session cookie is HttpOnly: scripts do not see it"
    );
    drop(b);
    drop(_coordinator);
    drop(_worker);
    let logs =
        ["coordinator.log", "worker.log"].map(|f| std::fs::read_to_string(dir.join(f)).unwrap());
    assert!(logs[0].contains("logged in"), "{}", logs[0]);
    for t in [ADMIN, SUBMITTER, CLUSTER] {
        assert!(!html.as_str().unwrap().contains(t), "a token in the page");
        for l in &logs {
            assert!(!l.contains(t), "a token in a log:\n{l}");
        }
    }
}
