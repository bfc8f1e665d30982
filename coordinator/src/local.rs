//! A whole farm in one process over loopback (ephemeral ports): N workers and a
//! coordinator, the same code paths as on separate machines. Used by
//! `photonfarm render --workers N` and the end-to-end tests.

use crate::CoordinatorConfig;
use photonfarm_worker::WorkerConfig;
use std::net::SocketAddr;
use std::path::Path;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

pub struct Handle {
    pub addr: SocketAddr,
    stop: Option<oneshot::Sender<()>>,
    task: JoinHandle<Result<(), String>>,
}

impl Handle {
    /// Stops the server (graceful: in-flight requests finish, new ones are refused) and waits.
    pub async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        let _ = self.task.await;
    }
    /// Aborts the server task at once, as a crash would.
    pub fn kill(self) {
        self.task.abort();
    }
}

async fn bind() -> Result<tokio::net::TcpListener, String> {
    tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .map_err(|e| format!("cannot bind loopback: {e}"))
}

pub async fn start_worker(threads: usize, token: Option<String>) -> Result<Handle, String> {
    start_worker_on(bind().await?, threads, token)
}

pub fn start_worker_on(
    l: tokio::net::TcpListener,
    threads: usize,
    token: Option<String>,
) -> Result<Handle, String> {
    let addr = l.local_addr().map_err(|e| e.to_string())?;
    let (tx, rx) = oneshot::channel();
    let task = tokio::spawn(photonfarm_worker::serve(
        l,
        WorkerConfig::new(threads, token),
        async {
            let _ = rx.await;
        },
    ));
    Ok(Handle {
        addr,
        stop: Some(tx),
        task,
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
    let task = tokio::spawn(crate::serve(l, cfg, async {
        let _ = rx.await;
    }));
    Ok(Handle {
        addr,
        stop: Some(tx),
        task,
    })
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

    pub async fn stop(self) {
        self.coordinator.stop().await;
        for w in self.workers {
            w.stop().await;
        }
    }
}
