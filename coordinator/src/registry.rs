//! The workers the coordinator knows: those of `--workers` and those that registered
//! themselves (`worker --join`). A health loop asks every one for its capacity; a worker that
//! does not answer, or misses a tile deadline, is `lost` and used again once it answers; one of
//! another build (version or wire format) is `refused`. Jobs take the `up` ones, including
//! workers that come up while a job runs.

use crate::*;
use photonfarm_proto::{VERSION, WIRE_VERSION};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum WorkerState {
    Up,
    Lost,
    Refused,
}

impl WorkerState {
    fn as_str(self) -> &'static str {
        match self {
            WorkerState::Up => "up",
            WorkerState::Lost => "lost",
            WorkerState::Refused => "refused",
        }
    }
}

pub(crate) struct Entry {
    pub state: WorkerState,
    pub joined: bool,
    pub cores: u32,
    pub version: String,
    pub tiles_done: u64,
    pub failures: u64,
    /// Unix time of the last answer (health check, registration or tile).
    pub last_seen: f64,
    pub error: String,
    /// Bumped each time the worker goes from lost to up: a job reloads it then (a worker
    /// that came back may have restarted and lost the job).
    pub epoch: u64,
    pub client: Option<Client>,
}

#[derive(Default)]
pub(crate) struct Registry {
    workers: Mutex<BTreeMap<String, Entry>>,
    /// Notified when a worker comes up, so a waiting job starts at once.
    pub up: tokio::sync::Notify,
}

/// Why a worker of `version` and `wire` may not work for this coordinator, if it may not.
pub(crate) fn build_mismatch(version: &str, wire: u32) -> Option<String> {
    (version != VERSION || wire != WIRE_VERSION).then(|| {
        format!(
            "worker is photonfarm {version} (wire format {wire}), the coordinator {VERSION} (wire format {WIRE_VERSION}): run the same build on every machine"
        )
    })
}

impl Registry {
    pub fn new(fixed: &[String]) -> Registry {
        let r = Registry::default();
        for a in fixed {
            r.add(a, false);
        }
        r
    }

    fn add(&self, addr: &str, joined: bool) {
        lock(&self.workers)
            .entry(addr.to_string())
            .or_insert_with(|| Entry {
                state: WorkerState::Lost,
                joined,
                cores: 0,
                version: String::new(),
                tiles_done: 0,
                failures: 0,
                last_seen: 0.0,
                error: "not checked yet".into(),
                epoch: 0,
                client: None,
            });
    }

    /// The workers a job may use now: address, client, cores, epoch.
    pub fn up_workers(&self) -> Vec<(String, Client, u32, u64)> {
        lock(&self.workers)
            .iter()
            .filter(|(_, e)| e.state == WorkerState::Up)
            .filter_map(|(a, e)| Some((a.clone(), e.client.clone()?, e.cores, e.epoch)))
            .collect()
    }

    pub fn is_up(&self, addr: &str, epoch: u64) -> bool {
        lock(&self.workers)
            .get(addr)
            .is_some_and(|e| e.state == WorkerState::Up && e.epoch == epoch)
    }

    /// Every address, with the client of those that are up, for the health loop.
    fn addresses(&self) -> Vec<(String, Option<Client>)> {
        lock(&self.workers)
            .iter()
            .map(|(a, e)| {
                let c = e.client.clone().filter(|_| e.state == WorkerState::Up);
                (a.clone(), c)
            })
            .collect()
    }

    pub fn tile_done(&self, addr: &str) {
        if let Some(e) = lock(&self.workers).get_mut(addr) {
            e.tiles_done += 1;
            e.last_seen = db::now();
        }
    }

    /// A failed tile; `lost` when the worker stopped answering (deadline, connection).
    pub fn tile_failed(&self, addr: &str, lost: bool, error: &str) {
        if let Some(e) = lock(&self.workers).get_mut(addr) {
            e.failures += 1;
            if lost && e.state == WorkerState::Up {
                tracing::warn!(worker = addr, "marked lost: {error}");
                e.state = WorkerState::Lost;
                e.error = error.to_string();
            }
        }
    }

    /// Records a health check's outcome.
    fn checked(&self, addr: &str, result: Result<(Client, v1::CapacityReply), String>) {
        let mut map = lock(&self.workers);
        let Some(e) = map.get_mut(addr) else { return };
        match result {
            Ok((client, cap)) => {
                e.last_seen = db::now();
                e.cores = cap.cores.max(1);
                e.version = cap.version.clone();
                if let Some(why) = build_mismatch(&cap.version, cap.wire_version) {
                    if e.state != WorkerState::Refused {
                        tracing::warn!(worker = addr, "refused: {why}");
                    }
                    e.state = WorkerState::Refused;
                    e.error = why;
                    e.client = None;
                    return;
                }
                if e.state != WorkerState::Up {
                    tracing::info!(worker = addr, cores = e.cores, "up");
                    e.state = WorkerState::Up;
                    e.epoch += 1;
                    e.error.clear();
                    self.up.notify_waiters();
                }
                e.client = Some(client);
            }
            Err(err) => {
                if e.state == WorkerState::Up {
                    tracing::warn!(worker = addr, "lost: {err}");
                }
                // The next check connects afresh.
                e.client = None;
                if e.state != WorkerState::Refused {
                    e.state = WorkerState::Lost;
                }
                e.error = err;
            }
        }
    }

    /// A worker's registration: refused if of another build; else it is checked at once
    /// (the coordinator must reach it at the address it gave) and kept in the list.
    pub async fn register(
        &self,
        cfg: &CoordinatorConfig,
        r: &v1::RegisterRequest,
    ) -> Result<(), Status> {
        if let Some(why) = build_mismatch(&r.version, r.wire_version) {
            tracing::warn!(worker = %r.address, "registration refused: {why}");
            return Err(Status::failed_precondition(why));
        }
        if r.address.trim().is_empty() {
            return Err(Status::invalid_argument("registration without an address"));
        }
        if let Some(e) = lock(&self.workers)
            .get_mut(&r.address)
            .filter(|e| e.state == WorkerState::Up)
        {
            e.last_seen = db::now();
            return Ok(());
        }
        let check = check_on(cfg, &r.address, None).await;
        if let Err(e) = &check {
            return Err(Status::unavailable(format!(
                "the coordinator cannot reach this worker at {}: {e} (pass --advertise with an address it can reach)",
                r.address
            )));
        }
        self.add(&r.address, true);
        self.checked(&r.address, check);
        Ok(())
    }

    pub fn list(&self) -> Vec<v1::WorkerInfo> {
        lock(&self.workers)
            .iter()
            .map(|(a, e)| v1::WorkerInfo {
                address: a.clone(),
                state: e.state.as_str().to_string(),
                cores: e.cores,
                tiles_done: e.tiles_done,
                failures: e.failures,
                last_seen_unix: e.last_seen,
                version: e.version.clone(),
                joined: e.joined,
                error: e.error.clone(),
            })
            .collect()
    }
}

/// Asks a worker its capacity within a few seconds, on its open channel if it has one, else
/// on a new connection.
async fn check_on(
    cfg: &CoordinatorConfig,
    addr: &str,
    open: Option<Client>,
) -> Result<(Client, v1::CapacityReply), String> {
    let mut client = match open {
        Some(c) => c,
        None => {
            let ch = photonfarm_proto::tls::endpoint(addr, cfg.worker_tls.as_ref())?
                .connect_timeout(Duration::from_secs(2))
                .tcp_nodelay(true)
                .connect()
                .await
                .map_err(|e| format!("{addr}: {e}"))?;
            WorkerClient::with_interceptor(ch, SendToken::new(cfg.cluster_token())?)
                .max_decoding_message_size(MAX_MESSAGE_BYTES)
                .max_encoding_message_size(MAX_MESSAGE_BYTES)
        }
    };
    let cap = tokio::time::timeout(
        Duration::from_secs(3),
        client.capacity(v1::CapacityRequest {}),
    )
    .await
    .map_err(|_| format!("{addr}: no answer"))?
    .map_err(|e| format!("{addr}: {}", e.message()))?;
    Ok((client, cap.into_inner()))
}

/// Checks every worker every `cfg.health_interval`, forever; joined workers that have been
/// lost for longer than `cfg.forget_after` are dropped from the list.
pub(crate) async fn health_loop(inner: Arc<Inner>) {
    loop {
        let addrs = inner.registry.addresses();
        let mut set = tokio::task::JoinSet::new();
        for (a, open) in addrs {
            let inner = inner.clone();
            set.spawn(async move {
                let r = check_on(&inner.cfg, &a, open).await;
                inner.registry.checked(&a, r);
            });
        }
        while set.join_next().await.is_some() {}
        let forget = inner.cfg.forget_after.as_secs_f64();
        lock(&inner.registry.workers).retain(|_, e| {
            !(e.joined && e.state != WorkerState::Up && db::now() - e.last_seen > forget)
        });
        tokio::time::sleep(inner.cfg.health_interval).await;
    }
}
