//! The coordinator's Prometheus metrics (prometheus-client): counters moved where things
//! happen, gauges of the queue and the workers read off the database and the registry at
//! each scrape, so they cannot drift from what `status` shows.

use crate::*;
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{exponential_buckets, Histogram};
use prometheus_client::registry::Registry as MetricRegistry;

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub(crate) struct StateLabel {
    pub state: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub(crate) struct WorkerLabel {
    pub worker: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub(crate) struct PhaseLabel {
    pub phase: String,
}

type PhaseHistograms = Family<PhaseLabel, Histogram, fn() -> Histogram>;

fn phase_histogram() -> Histogram {
    // 10 ms to about 5.8 h, doubling.
    Histogram::new(exponential_buckets(0.01, 2.0, 21))
}

pub(crate) struct Metrics {
    registry: MetricRegistry,
    pub submitted: Counter,
    pub tiles: Counter,
    pub iterations: Counter,
    pub bytes_shipped: Counter,
    pub worker_tiles: Family<WorkerLabel, Counter>,
    pub worker_failures: Family<WorkerLabel, Counter>,
    pub phase_seconds: PhaseHistograms,
    jobs: Family<StateLabel, Gauge>,
    workers: Family<StateLabel, Gauge>,
    queue_depth: Gauge,
}

impl Metrics {
    pub fn new() -> Metrics {
        let mut m = Metrics {
            registry: MetricRegistry::with_prefix("photonfarm"),
            submitted: Counter::default(),
            tiles: Counter::default(),
            iterations: Counter::default(),
            bytes_shipped: Counter::default(),
            worker_tiles: Family::default(),
            worker_failures: Family::default(),
            phase_seconds: PhaseHistograms::new_with_constructor(phase_histogram),
            jobs: Family::default(),
            workers: Family::default(),
            queue_depth: Gauge::default(),
        };
        let r = &mut m.registry;
        r.register("jobs_submitted", "Jobs submitted", m.submitted.clone());
        r.register("tiles", "Tiles rendered and kept", m.tiles.clone());
        r.register("iterations", "Iterations completed", m.iterations.clone());
        r.register(
            "shipped_bytes",
            "Bytes of scenes and prepared data shipped to workers",
            m.bytes_shipped.clone(),
        );
        r.register(
            "worker_tiles",
            "Tiles rendered, by worker",
            m.worker_tiles.clone(),
        );
        r.register(
            "worker_failures",
            "Tiles failed, by worker",
            m.worker_failures.clone(),
        );
        r.register(
            "job_phase_seconds",
            "Seconds per phase of finished jobs",
            m.phase_seconds.clone(),
        );
        r.register("jobs", "Jobs by state", m.jobs.clone());
        r.register("workers", "Workers by state", m.workers.clone());
        r.register("queue_depth", "Jobs queued", m.queue_depth.clone());
        m
    }

    /// A finished job's phase seconds, from its phase JSON.
    pub fn observe_phases(&self, phases: &serde_json::Value) {
        for phase in ["prepare", "ship", "render", "total"] {
            let v = phases.get(phase).and_then(|v| v.as_f64());
            if let Some(s) = v.filter(|s| s.is_finite() && *s >= 0.0) {
                self.phase_seconds
                    .get_or_create(&PhaseLabel {
                        phase: phase.to_string(),
                    })
                    .observe(s);
            }
        }
    }
}

impl Inner {
    /// A tile came back from `worker` (`fresh`: the first copy, the one kept).
    pub(crate) fn count_tile(&self, worker: &str, fresh: bool) {
        if fresh {
            self.metrics.tiles.inc();
        }
        self.metrics
            .worker_tiles
            .get_or_create(&WorkerLabel {
                worker: worker.to_string(),
            })
            .inc();
    }

    /// The text exposition (OpenMetrics), gauges refreshed first.
    pub(crate) fn metrics_text(&self) -> Result<String, String> {
        let m = &self.metrics;
        let rows = self.db.list().map_err(|e| e.to_string())?;
        let mut jobs: BTreeMap<&str, i64> = [
            "queued",
            "preparing",
            "rendering",
            "done",
            "failed",
            "cancelled",
        ]
        .into_iter()
        .map(|s| (s, 0))
        .collect();
        for r in &rows {
            *jobs.entry(r.state.as_str()).or_default() += 1;
        }
        for (state, n) in &jobs {
            m.jobs
                .get_or_create(&StateLabel {
                    state: state.to_string(),
                })
                .set(*n);
        }
        m.queue_depth.set(jobs["queued"]);
        let mut workers: BTreeMap<String, i64> = ["up", "lost", "refused"]
            .into_iter()
            .map(|s| (s.to_string(), 0))
            .collect();
        for w in self.registry.list() {
            *workers.entry(w.state).or_default() += 1;
        }
        for (state, n) in workers {
            m.workers.get_or_create(&StateLabel { state }).set(n);
        }
        let mut text = String::new();
        prometheus_client::encoding::text::encode(&mut text, &m.registry)
            .map_err(|e| e.to_string())?;
        Ok(text)
    }
}
