//! A whole farm in one process over loopback (ephemeral ports): N workers and a
//! coordinator, the same code paths as on separate machines. Used by
//! `photonfarm render --workers N` and the end-to-end tests.

use photonfarm_coordinator::CoordinatorConfig;
use photonfarm_worker::WorkerConfig;
use std::net::SocketAddr;
use std::path::Path;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

enum Runner {
    /// A task on the caller's runtime.
    Task(JoinHandle<Result<(), String>>),
    /// A server on a runtime of its own, so that a kill drops every connection at once.
    Thread(std::thread::JoinHandle<()>, std::sync::mpsc::Sender<()>),
}

pub struct Handle {
    pub addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    runner: Runner,
}

impl Handle {
    /// Stops the server (graceful: in-flight requests finish, new ones are refused) and waits.
    pub async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        match self.runner {
            Runner::Task(t) => {
                let _ = t.await;
            }
            Runner::Thread(t, _kill) => {
                let _ = tokio::task::spawn_blocking(move || t.join()).await;
            }
        }
    }

    /// Ends the server at once, as a crash would: for a worker on its own runtime, every
    /// open connection and in-flight request is dropped.
    pub fn kill(self) {
        match self.runner {
            Runner::Task(t) => t.abort(),
            Runner::Thread(t, kill) => {
                let _ = kill.send(());
                let _ = t.join();
            }
        }
    }
}

async fn bind() -> Result<tokio::net::TcpListener, String> {
    tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .map_err(|e| format!("cannot bind loopback: {e}"))
}

/// Starts a worker on a loopback port, on a runtime (thread) of its own.
pub async fn start_worker(threads: usize, token: Option<String>) -> Result<Handle, String> {
    start_worker_at("127.0.0.1:0", threads, token).await
}

/// Starts a worker on the given address, on a runtime (thread) of its own.
pub async fn start_worker_at(
    addr: &str,
    threads: usize,
    token: Option<String>,
) -> Result<Handle, String> {
    start_worker_with(addr, move |_| WorkerConfig::new(threads, token)).await
}

/// Starts a loopback worker that registers itself with the coordinator at `coordinator`.
pub async fn start_joining_worker(
    coordinator: &str,
    threads: usize,
    token: Option<String>,
) -> Result<Handle, String> {
    let coordinator = coordinator.to_string();
    start_worker_with("127.0.0.1:0", move |addr| {
        let mut cfg = WorkerConfig::new(threads, token);
        cfg.join = Some(photonfarm_worker::JoinConfig {
            coordinator,
            advertise: addr.to_string(),
            tls: None,
        });
        cfg
    })
    .await
}

/// Starts a worker on `addr` with the configuration `cfg` makes for the bound address, on a
/// runtime (thread) of its own.
pub async fn start_worker_with(
    addr: &str,
    cfg: impl FnOnce(SocketAddr) -> WorkerConfig + Send + 'static,
) -> Result<Handle, String> {
    let std_listener =
        std::net::TcpListener::bind(addr).map_err(|e| format!("cannot bind {addr}: {e}"))?;
    std_listener
        .set_nonblocking(true)
        .map_err(|e| e.to_string())?;
    let addr = std_listener.local_addr().map_err(|e| e.to_string())?;
    let (tx, rx) = oneshot::channel::<()>();
    let (kill_tx, kill_rx) = std::sync::mpsc::channel::<()>();
    let thread = std::thread::Builder::new()
        .name(format!("pf-local-worker-{}", addr.port()))
        .spawn(move || {
            let rt = match tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
            {
                Ok(rt) => rt,
                Err(_) => return,
            };
            let server = rt.spawn(async move {
                let l =
                    tokio::net::TcpListener::from_std(std_listener).map_err(|e| e.to_string())?;
                photonfarm_worker::serve(l, cfg(addr), async {
                    let _ = rx.await;
                })
                .await
            });
            // Either a graceful end (the server returns) or a kill (drop the runtime now).
            loop {
                if server.is_finished() || kill_rx.try_recv().is_ok() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            rt.shutdown_timeout(std::time::Duration::ZERO);
        })
        .map_err(|e| e.to_string())?;
    Ok(Handle {
        addr,
        stop: Some(tx),
        runner: Runner::Thread(thread, kill_tx),
    })
}

pub async fn start_coordinator(cfg: CoordinatorConfig) -> Result<Handle, String> {
    start_coordinator_on(bind().await?, cfg)
}

pub fn start_coordinator_on(
    l: tokio::net::TcpListener,
    cfg: CoordinatorConfig,
) -> Result<Handle, String> {
    let addr = l.local_addr().map_err(|e| e.to_string())?;
    let (tx, rx) = oneshot::channel();
    let task = tokio::spawn(photonfarm_coordinator::serve(l, cfg, async {
        let _ = rx.await;
    }));
    Ok(Handle {
        addr,
        stop: Some(tx),
        runner: Runner::Task(task),
    })
}

/// A loopback coordinator with its dashboard, JSON API and metrics on a second loopback
/// port; returns the handle and the HTTP address.
pub async fn start_coordinator_with_http(
    cfg: CoordinatorConfig,
) -> Result<(Handle, SocketAddr), String> {
    let bind = || async {
        tokio::net::TcpListener::bind("127.0.0.1:0")
            .await
            .map_err(|e| e.to_string())
    };
    let (l, h) = (bind().await?, bind().await?);
    let (addr, http) = (
        l.local_addr().map_err(|e| e.to_string())?,
        h.local_addr().map_err(|e| e.to_string())?,
    );
    let (tx, rx) = oneshot::channel();
    let task = tokio::spawn(photonfarm_coordinator::serve_with_http(
        l,
        Some(h),
        cfg,
        async {
            let _ = rx.await;
        },
    ));
    let handle = Handle {
        addr,
        stop: Some(tx),
        runner: Runner::Task(task),
    };
    Ok((handle, http))
}

pub struct LocalFarm {
    pub coordinator: Handle,
    pub workers: Vec<Handle>,
}

impl LocalFarm {
    /// `workers` workers of `threads` threads each, a coordinator with its database and
    /// outputs under `dir`.
    pub async fn start(
        workers: usize,
        threads: usize,
        token: Option<String>,
        dir: &Path,
    ) -> Result<LocalFarm, String> {
        let mut ws = Vec::new();
        for _ in 0..workers {
            ws.push(start_worker(threads, token.clone()).await?);
        }
        let cfg = CoordinatorConfig::new(
            dir.join("jobs.sqlite"),
            dir.join("out"),
            ws.iter().map(|w| w.addr.to_string()).collect(),
            token,
        );
        let coordinator = start_coordinator(cfg).await?;
        Ok(LocalFarm {
            coordinator,
            workers: ws,
        })
    }

    /// A coordinator with no fixed workers under `dir`, and `workers` workers of `threads`
    /// threads that join it by themselves.
    pub async fn start_joining(
        workers: usize,
        threads: usize,
        token: Option<String>,
        dir: &Path,
    ) -> Result<LocalFarm, String> {
        let cfg = CoordinatorConfig::new(
            dir.join("jobs.sqlite"),
            dir.join("out"),
            Vec::new(),
            token.clone(),
        );
        let coordinator = start_coordinator(cfg).await?;
        let mut ws = Vec::new();
        for _ in 0..workers {
            ws.push(
                start_joining_worker(&coordinator.addr.to_string(), threads, token.clone()).await?,
            );
        }
        Ok(LocalFarm {
            coordinator,
            workers: ws,
        })
    }

    pub async fn stop(self) {
        self.coordinator.stop().await;
        for w in self.workers {
            w.stop().await;
        }
    }
}
