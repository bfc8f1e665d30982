//! Credentials by role, on gRPC and on HTTP: each role is refused what it may not do, a
//! user's credential is refused by a worker and for registration, the cluster credential
//! opens nothing of the users', and the dashboard's cookie needs its CSRF token and the
//! same site. `/metrics` parses as Prometheus text and its counters move when a job runs.

use photonfarm_coordinator::{client, CoordinatorConfig};
use photonfarm_proto::v1;
use photonfarm_tests::http::{request, Reply};
use photonfarm_tests::*;
use std::net::SocketAddr;
use tonic::Code;

const ADMIN: &str = "admin-token-0123456789";
const SAM: &str = "sam-submitter-token-0123";
const SUE: &str = "sue-submitter-token-0123";
const VIEWER: &str = "viewer-token-0123456789";
const CLUSTER: &str = "cluster-token-0123456789";

struct Farm {
    grpc: String,
    http: SocketAddr,
    worker: String,
    _handles: (photonfarm_local::Handle, photonfarm_local::Handle),
}

async fn farm(name: &str) -> Farm {
    let dir = temp_dir(name);
    let w = photonfarm_local::start_worker(1, Some(CLUSTER.into()))
        .await
        .unwrap();
    let mut cfg = CoordinatorConfig::new(
        dir.join("jobs.sqlite"),
        dir.join("out"),
        vec![w.addr.to_string()],
        None,
    );
    let users = format!(
        "ada admin {ADMIN}\nsam submitter {SAM}\nsue submitter {SUE}\nvic viewer {VIEWER}\n"
    );
    cfg.users.parse_users(&users, "users").unwrap();
    cfg.cluster_token = Some(CLUSTER.into());
    let (c, http) = photonfarm_local::start_coordinator_with_http(cfg)
        .await
        .unwrap();
    Farm {
        grpc: c.addr.to_string(),
        http,
        worker: w.addr.to_string(),
        _handles: (c, w),
    }
}

/// A job that stays running long enough to be cancelled: many small iterations.
fn long_job() -> Vec<u8> {
    let mut d = progressive_scene(16, "ppm");
    d.render.iterations = 100_000;
    bundle_of(&d).encode()
}

async fn as_user(f: &Farm, token: &str) -> client::Client {
    client::connect(&f.grpc, Some(token)).await.unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_role_is_refused_what_it_may_not_do_on_grpc() {
    let f = farm("roles-grpc").await;
    let (mut ada, mut sam, mut sue, mut vic) = (
        as_user(&f, ADMIN).await,
        as_user(&f, SAM).await,
        as_user(&f, SUE).await,
        as_user(&f, VIEWER).await,
    );
    // Viewers read, nothing more.
    vic.list(v1::ListRequest {}).await.unwrap();
    let e = client::submit_bytes(&mut vic, "x", 0, long_job())
        .await
        .unwrap_err();
    assert!(e.contains("needs the submitter role"), "{e}");
    let running = client::submit_bytes(&mut sam, "long", 0, long_job())
        .await
        .unwrap();
    let queued = client::submit_bytes(&mut sam, "queued", 0, long_job())
        .await
        .unwrap();
    assert_eq!(running.owner, "sam");
    let job = |id: &str| v1::JobRef { id: id.into() };
    let code = |r: Result<tonic::Response<v1::JobInfo>, tonic::Status>| r.unwrap_err().code();
    assert_eq!(
        code(vic.cancel(job(&queued.id)).await),
        Code::PermissionDenied
    );
    // A submitter cancels only their own jobs and sets no priorities.
    assert_eq!(
        code(sue.cancel(job(&queued.id)).await),
        Code::PermissionDenied
    );
    let prio = |id: &str| v1::PriorityRequest {
        id: id.into(),
        priority: 5,
    };
    assert_eq!(
        code(sam.set_priority(prio(&queued.id)).await),
        Code::PermissionDenied
    );
    assert_eq!(
        code(vic.set_priority(prio(&queued.id)).await),
        Code::PermissionDenied
    );
    // Admins do both; owners cancel their own.
    let moved = ada
        .set_priority(prio(&queued.id))
        .await
        .unwrap()
        .into_inner();
    assert_eq!(moved.priority, 5);
    let c = sam.cancel(job(&queued.id)).await.unwrap().into_inner();
    assert_eq!(c.state, "cancelled");
    ada.cancel(job(&running.id)).await.unwrap();
    // No user registers workers, not even an admin: that is the cluster's credential.
    let reg = v1::RegisterRequest {
        address: "127.0.0.1:1".into(),
        cores: 1,
        version: photonfarm_proto::VERSION.into(),
        wire_version: photonfarm_proto::WIRE_VERSION,
    };
    let e = ada.register(reg.clone()).await.unwrap_err();
    assert_eq!(e.code(), Code::PermissionDenied, "{e:?}");
    // The cluster credential registers a worker (the coordinator connects back to it).
    let mut cluster = as_user(&f, CLUSTER).await;
    let extra = photonfarm_local::start_worker(1, Some(CLUSTER.into()))
        .await
        .unwrap();
    let joined = cluster
        .register(v1::RegisterRequest {
            address: extra.addr.to_string(),
            ..reg
        })
        .await;
    assert!(joined.is_ok(), "{joined:?}");
    // The cluster credential is no user's.
    let e = cluster.list(v1::ListRequest {}).await.unwrap_err();
    assert_eq!(e.code(), Code::PermissionDenied);
    // Without a token, nothing.
    let mut anon = client::connect(&f.grpc, None).await.unwrap();
    let e = anon.list(v1::ListRequest {}).await.unwrap_err();
    assert_eq!(e.code(), Code::Unauthenticated);
    // A worker takes only the cluster credential: an admin's token is refused there.
    for (token, ok) in [(ADMIN, false), (SAM, false), (CLUSTER, true)] {
        let ch = tonic::transport::Channel::from_shared(format!("http://{}", f.worker))
            .unwrap()
            .connect()
            .await
            .unwrap();
        let send = photonfarm_proto::auth::SendToken::new(Some(token)).unwrap();
        let mut w = v1::worker_client::WorkerClient::with_interceptor(ch, send);
        let r = w.capacity(v1::CapacityRequest {}).await;
        match ok {
            true => assert!(r.is_ok(), "{r:?}"),
            false => assert_eq!(r.unwrap_err().code(), Code::Unauthenticated, "{token}"),
        }
    }
}

fn bearer(t: &str) -> String {
    format!("Bearer {t}")
}

fn get(f: &Farm, path: &str, headers: &[(&str, &str)]) -> Reply {
    request(f.http, "GET", path, headers, b"")
}

fn post(f: &Farm, path: &str, headers: &[(&str, &str)], body: &str) -> Reply {
    request(f.http, "POST", path, headers, body.as_bytes())
}

/// Logs in through the form; returns the session cookie (`name=value`) and its CSRF token.
fn login(f: &Farm, token: &str) -> (String, String) {
    let r = post(
        f,
        "/login",
        &[("Content-Type", "application/x-www-form-urlencoded")],
        &format!("token={token}"),
    );
    assert_eq!(r.status, 303, "{}", r.text());
    assert_eq!(r.header("location"), Some("/"));
    let set = r
        .header("set-cookie")
        .expect("a session cookie")
        .to_string();
    for attr in ["HttpOnly", "SameSite=Strict", "Path=/"] {
        assert!(set.contains(attr), "{set}");
    }
    assert!(
        !set.contains(token),
        "the cookie must not be the token: {set}"
    );
    let cookie = set.split(';').next().unwrap().to_string();
    let s = get(f, "/api/session", &[("Cookie", &cookie)]).json();
    (
        cookie,
        s["csrf"].as_str().expect("a CSRF token").to_string(),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_http_side_refuses_without_credentials_by_role_and_across_sites() {
    let f = farm("roles-http").await;
    let mut sam = as_user(&f, SAM).await;
    let j = client::submit_bytes(&mut sam, "long", 0, long_job())
        .await
        .unwrap();
    let other = client::submit_bytes(&mut sam, "queued", 0, long_job())
        .await
        .unwrap();
    let (id, queued) = (j.id.clone(), other.id.clone());
    let f = std::sync::Arc::new(f);
    let f2 = f.clone();
    tokio::task::spawn_blocking(move || {
        let f = &*f2;
        assert_eq!(get(f, "/healthz", &[]).status, 200);
        // Pages send a browser to the login form; everything else is 401.
        for page in ["/", "/app.js", "/style.css"] {
            let r = get(f, page, &[]);
            assert_eq!(
                (r.status, r.header("location")),
                (303, Some("/login")),
                "{page}"
            );
        }
        let paths = [
            "/api/session".to_string(),
            "/api/jobs".into(),
            format!("/api/jobs/{id}"),
            format!("/api/jobs/{id}/image.png"),
            format!("/api/jobs/{id}/preview.png"),
            "/api/workers".into(),
            "/api/events".into(),
            "/metrics".into(),
        ];
        for p in &paths {
            assert_eq!(get(f, p, &[]).status, 401, "{p}");
            assert_eq!(
                get(
                    f,
                    p,
                    &[("Authorization", &bearer("wrong-token-0123456789"))]
                )
                .status,
                401,
                "{p}"
            );
            // The cluster credential opens none of it.
            assert_eq!(
                get(f, p, &[("Authorization", &bearer(CLUSTER))]).status,
                403,
                "{p}"
            );
        }
        for p in [
            "/api/jobs".to_string(),
            format!("/api/jobs/{queued}/cancel"),
            format!("/api/jobs/{queued}/priority"),
        ] {
            assert_eq!(post(f, &p, &[], "{}").status, 401, "{p}");
        }
        // Roles by bearer token.
        let json = ("Content-Type", "application/json");
        let (vic, sue, sam_h) = (bearer(VIEWER), bearer(SUE), bearer(SAM));
        assert_eq!(get(f, "/api/jobs", &[("Authorization", &vic)]).status, 200);
        let scene = String::from_utf8(bundle_of(&small_scene(8)).scene_json.into_bytes()).unwrap();
        assert_eq!(
            post(f, "/api/jobs", &[("Authorization", &vic), json], &scene).status,
            403
        );
        let cancel = format!("/api/jobs/{queued}/cancel");
        assert_eq!(post(f, &cancel, &[("Authorization", &vic)], "").status, 403);
        assert_eq!(post(f, &cancel, &[("Authorization", &sue)], "").status, 403);
        let prio = format!("/api/jobs/{queued}/priority");
        assert_eq!(
            post(
                f,
                &prio,
                &[("Authorization", &sam_h), json],
                r#"{"priority":3}"#
            )
            .status,
            403
        );
        let r = post(
            f,
            &prio,
            &[("Authorization", &bearer(ADMIN)), json],
            r#"{"priority":3}"#,
        );
        assert_eq!(
            (r.status, r.json()["priority"].as_i64()),
            (200, Some(3)),
            "{}",
            r.text()
        );
        // A wrong token at the login form is refused, and no page shows a token.
        let r = post(
            f,
            "/login",
            &[("Content-Type", "application/x-www-form-urlencoded")],
            "token=nope-nope-nope-nope",
        );
        assert_eq!(r.status, 401);
        assert!(r.header("set-cookie").is_none());
        // A browser session: CSRF token and same site required on every POST.
        let (cookie, csrf) = login(f, SAM);
        let c = ("Cookie", cookie.as_str());
        let page = get(f, "/", &[c]);
        assert_eq!(page.status, 200);
        for t in [ADMIN, SAM, SUE, VIEWER, CLUSTER] {
            assert!(!page.text().contains(t));
            assert!(!get(f, "/app.js", &[c]).text().contains(t));
        }
        assert_eq!(post(f, &cancel, &[c], "").status, 403, "no CSRF token");
        assert_eq!(
            post(f, &cancel, &[c, ("x-csrf-token", "0000")], "").status,
            403,
            "wrong CSRF token"
        );
        let x = ("x-csrf-token", csrf.as_str());
        assert_eq!(
            post(f, &cancel, &[c, x, ("Origin", "http://evil.example")], "").status,
            403,
            "other origin"
        );
        assert_eq!(
            post(f, &cancel, &[c, x, ("Sec-Fetch-Site", "cross-site")], "").status,
            403,
            "cross-site"
        );
        assert_eq!(
            get(f, &format!("/api/jobs/{queued}"), &[c]).json()["state"],
            "queued",
            "nothing was cancelled yet"
        );
        let r = post(
            f,
            &cancel,
            &[
                c,
                x,
                ("Origin", &format!("http://{}", f.http)),
                ("Sec-Fetch-Site", "same-origin"),
            ],
            "",
        );
        assert_eq!(
            (r.status, r.json()["state"].as_str()),
            (200, Some("cancelled")),
            "{}",
            r.text()
        );
        // After logging out the cookie opens nothing.
        assert_eq!(post(f, "/logout", &[c, x], "").status, 204);
        assert_eq!(get(f, "/api/jobs", &[c]).status, 401);
    })
    .await
    .unwrap();
    let mut ada = as_user(&f, ADMIN).await;
    ada.cancel(v1::JobRef { id: j.id.clone() }).await.unwrap();
}

/// The samples of `name` in a scrape, by their labels rendered `k=v,…`.
fn samples(text: &str, name: &str) -> std::collections::BTreeMap<String, f64> {
    let lines = text.lines().map(|l| Ok(l.to_string()));
    let scrape = prometheus_parse::Scrape::parse(lines).expect("Prometheus text format");
    scrape
        .samples
        .iter()
        .filter(|s| s.metric == name)
        .map(|s| {
            let v = match s.value {
                prometheus_parse::Value::Counter(v)
                | prometheus_parse::Value::Gauge(v)
                | prometheus_parse::Value::Untyped(v) => v,
                _ => f64::NAN,
            };
            let mut labels: Vec<String> =
                s.labels.iter().map(|(k, v)| format!("{k}={v}")).collect();
            labels.sort();
            (labels.join(","), v)
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_parse_and_move_when_a_job_runs_submitted_over_http() {
    let f = farm("roles-metrics").await;
    let scrape = |f: &Farm| get(f, "/metrics", &[("Authorization", &bearer(VIEWER))]).text();
    let f = std::sync::Arc::new(f);
    let f2 = f.clone();
    let (before, after, job) = tokio::task::spawn_blocking(move || {
        let f = &*f2;
        let before = scrape(f);
        let mut d = small_scene(16);
        d.render.tile_size = 8;
        let scene = serde_json::to_string(&d).unwrap();
        let r = post(
            f,
            "/api/jobs?name=metrics&priority=1",
            &[
                ("Authorization", &bearer(SAM)),
                ("Content-Type", "application/json"),
            ],
            &scene,
        );
        assert_eq!(r.status, 201, "{}", r.text());
        let id = r.json()["id"].as_i64().unwrap();
        let t0 = std::time::Instant::now();
        let job = loop {
            let j = get(
                f,
                &format!("/api/jobs/{id}"),
                &[("Authorization", &bearer(VIEWER))],
            )
            .json();
            if j["state"] == "done" || j["state"] == "failed" || t0.elapsed().as_secs() > 120 {
                break j;
            }
            std::thread::sleep(std::time::Duration::from_millis(100));
        };
        (before, scrape(f), job)
    })
    .await
    .unwrap();
    assert_eq!(job["state"], "done", "{job}");
    assert_eq!(job["owner"], "sam");
    assert_eq!(job["tiles_total"], 4);
    let counter = |t: &str, n: &str| samples(t, n).values().sum::<f64>();
    assert_eq!(counter(&before, "photonfarm_tiles_total"), 0.0);
    assert_eq!(counter(&after, "photonfarm_tiles_total"), 4.0);
    assert_eq!(counter(&after, "photonfarm_jobs_submitted_total"), 1.0);
    assert_eq!(counter(&after, "photonfarm_iterations_total"), 1.0);
    assert!(counter(&after, "photonfarm_shipped_bytes_total") > 1000.0);
    // Per worker, every tile answered counts (a straggler's duplicate too), as `workers` shows.
    let by_worker = samples(&after, "photonfarm_worker_tiles_total");
    let answered = by_worker.get(&format!("worker={}", f.worker)).copied();
    assert!(answered.is_some_and(|n| n >= 4.0), "{by_worker:?}");
    let f3 = f.clone();
    let listed = tokio::task::spawn_blocking(move || {
        get(&f3, "/api/workers", &[("Authorization", &bearer(VIEWER))]).json()
    })
    .await
    .unwrap();
    assert_eq!(answered, listed[0]["tiles_done"].as_f64(), "{listed}");
    let jobs = samples(&after, "photonfarm_jobs");
    assert_eq!(jobs.get("state=done"), Some(&1.0), "{jobs:?}");
    assert_eq!(
        samples(&after, "photonfarm_queue_depth").get(""),
        Some(&0.0)
    );
    assert_eq!(
        samples(&after, "photonfarm_workers").get("state=up"),
        Some(&1.0)
    );
    let total = samples(&after, "photonfarm_job_phase_seconds_count");
    assert_eq!(total.get("phase=total"), Some(&1.0), "{total:?}");
}

/// One HTTP/1.1 request over TLS to `addr`, trusting `ca_pem` for `localhost`; the raw reply.
async fn https(addr: SocketAddr, ca_pem: &str, request: &str) -> Result<String, String> {
    use rustls_pki_types::pem::PemObject;
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    use tokio_rustls::rustls;
    let mut roots = rustls::RootCertStore::empty();
    for c in rustls_pki_types::CertificateDer::pem_slice_iter(ca_pem.as_bytes()) {
        roots.add(c.unwrap()).unwrap();
    }
    #[allow(deprecated)]
    let provider = std::sync::Arc::new(rustls::crypto::ring::default_provider());
    let config = rustls::ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .unwrap()
        .with_root_certificates(roots)
        .with_no_client_auth();
    let connector = tokio_rustls::TlsConnector::from(std::sync::Arc::new(config));
    let tcp = tokio::net::TcpStream::connect(addr).await.unwrap();
    let name = rustls_pki_types::ServerName::try_from("localhost").unwrap();
    let mut s = connector
        .connect(name, tcp)
        .await
        .map_err(|e| e.to_string())?;
    s.write_all(request.as_bytes()).await.unwrap();
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out).await;
    Ok(String::from_utf8_lossy(&out).into_owned())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_tls_the_dashboard_is_served_over_tls_with_secure_cookies() {
    let dir = temp_dir("roles-tls");
    let (ca, cert, key) = test_certificates();
    let mut cfg = CoordinatorConfig::new(
        dir.join("jobs.sqlite"),
        dir.join("out"),
        Vec::new(),
        Some(ADMIN.into()),
    );
    cfg.tls = Some(photonfarm_proto::tls::ServerTls {
        cert_pem: cert.into_bytes(),
        key_pem: key.into_bytes(),
    });
    let (_c, http) = photonfarm_local::start_coordinator_with_http(cfg)
        .await
        .unwrap();
    let health = https(
        http,
        &ca,
        "GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n",
    )
    .await
    .unwrap();
    assert!(health.starts_with("HTTP/1.1 200"), "{health}");
    let body = format!("token={ADMIN}");
    let login = format!(
        "POST /login HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\nContent-Type: application/x-www-form-urlencoded\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    let r = https(http, &ca, &login).await.unwrap();
    assert!(r.starts_with("HTTP/1.1 303"), "{r}");
    let cookie = r
        .lines()
        .find(|l| l.to_ascii_lowercase().starts_with("set-cookie:"))
        .expect("a session cookie");
    assert!(cookie.contains("; Secure"), "{cookie}");
    // Plain HTTP gets no page from a TLS port.
    let plain = tokio::task::spawn_blocking(move || {
        std::panic::catch_unwind(|| request(http, "GET", "/healthz", &[], b"").status).ok()
    })
    .await
    .unwrap();
    assert_ne!(plain, Some(200));
}
