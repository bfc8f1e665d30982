//! A fault-injecting TCP proxy for the farm's fault tests (this machine's kernel has no
//! netem): every byte is delayed by a fixed latency each way, and each accepted connection,
//! by a seeded draw, either runs clean, stalls (stops forwarding for a while, then goes on)
//! or is reset (RST) after a random number of bytes. Bounded: the proxy stops when dropped.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

#[derive(Clone, Copy, Debug)]
pub struct Faults {
    /// Added to every chunk, each way.
    pub latency: Duration,
    /// Chance that a connection stalls once, for `stall`, after a random byte count.
    pub stall_probability: f64,
    pub stall: Duration,
    /// Chance that a connection is reset after a random byte count.
    pub reset_probability: f64,
    /// Faults strike after a byte count drawn uniformly below this (both ways together).
    pub max_bytes_before_fault: u64,
    pub seed: u64,
}

impl Faults {
    pub fn none() -> Faults {
        Faults {
            latency: Duration::ZERO,
            stall_probability: 0.0,
            stall: Duration::ZERO,
            reset_probability: 0.0,
            max_bytes_before_fault: 1,
            seed: 0,
        }
    }
}

/// What the proxy did, for the test's report.
#[derive(Default, Debug)]
pub struct FaultCounts {
    pub connections: AtomicU64,
    pub stalls: AtomicU64,
    pub resets: AtomicU64,
}

pub struct Proxy {
    pub addr: SocketAddr,
    pub counts: Arc<FaultCounts>,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for Proxy {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// SplitMix64: the proxy's seeded draws.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn uniform(state: &mut u64) -> f64 {
    (splitmix(state) >> 11) as f64 / (1u64 << 53) as f64
}

#[derive(Clone, Copy)]
enum Fate {
    Clean,
    Stall(u64),
    Reset(u64),
}

/// Starts a proxy on 127.0.0.1 forwarding to `target`.
pub async fn start(target: SocketAddr, faults: Faults) -> Proxy {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let counts = Arc::new(FaultCounts::default());
    let c2 = counts.clone();
    let task = tokio::spawn(async move {
        let mut rng = faults.seed;
        let mut conns = tokio::task::JoinSet::new();
        loop {
            let Ok((client, _)) = listener.accept().await else {
                return;
            };
            c2.connections.fetch_add(1, Ordering::Relaxed);
            let draw = uniform(&mut rng);
            let at = (uniform(&mut rng) * faults.max_bytes_before_fault as f64) as u64;
            let fate = if draw < faults.reset_probability {
                Fate::Reset(at)
            } else if draw < faults.reset_probability + faults.stall_probability {
                Fate::Stall(at)
            } else {
                Fate::Clean
            };
            let counts = c2.clone();
            conns.spawn(async move {
                if let Ok(server) = TcpStream::connect(target).await {
                    relay(client, server, faults, fate, counts).await;
                }
            });
            while conns.try_join_next().is_some() {}
        }
    });
    Proxy { addr, counts, task }
}

/// Relays both ways with the latency, and applies the connection's fate once its byte count
/// (both ways) passes the drawn threshold.
async fn relay(
    client: TcpStream,
    server: TcpStream,
    f: Faults,
    fate: Fate,
    counts: Arc<FaultCounts>,
) {
    for s in [&client, &server] {
        let _ = s.set_nodelay(true);
        if let Fate::Reset(_) = fate {
            // Closing then sends RST, not FIN.
            let _ = s.set_zero_linger();
        }
    }
    let bytes = Arc::new(AtomicU64::new(0));
    let (stall_tx, stall_rx) = tokio::sync::watch::channel(false);
    let (cr, cw) = client.into_split();
    let (sr, sw) = server.into_split();
    let mut tasks = tokio::task::JoinSet::new();
    for (from, to) in [(cr, sw), (sr, cw)] {
        let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
        tasks.spawn(read_side(from, tx, bytes.clone()));
        tasks.spawn(write_side(to, rx, f.latency, stall_rx.clone()));
    }
    let threshold = match fate {
        Fate::Clean => u64::MAX,
        Fate::Stall(n) | Fate::Reset(n) => n,
    };
    loop {
        tokio::select! {
            r = tasks.join_next() => if r.is_none() { return },
            _ = tokio::time::sleep(Duration::from_millis(1)), if bytes.load(Ordering::Relaxed) < threshold => {}
            _ = std::future::ready(()), if bytes.load(Ordering::Relaxed) >= threshold => {
                match fate {
                    Fate::Reset(_) => {
                        counts.resets.fetch_add(1, Ordering::Relaxed);
                        // Every half dropped at once: the sockets close with RST.
                        tasks.abort_all();
                        while tasks.join_next().await.is_some() {}
                        return;
                    }
                    Fate::Stall(_) => {
                        counts.stalls.fetch_add(1, Ordering::Relaxed);
                        let _ = stall_tx.send(true);
                        tokio::time::sleep(f.stall).await;
                        let _ = stall_tx.send(false);
                        while tasks.join_next().await.is_some() {}
                        return;
                    }
                    Fate::Clean => unreachable!("a clean connection has no threshold"),
                }
            }
        }
    }
}

type Chunk = (tokio::time::Instant, Vec<u8>);

/// Reads chunks, stamped with the time they arrived.
async fn read_side(
    mut from: tokio::net::tcp::OwnedReadHalf,
    tx: tokio::sync::mpsc::UnboundedSender<Chunk>,
    bytes: Arc<AtomicU64>,
) {
    let mut buf = vec![0u8; 64 << 10];
    loop {
        match from.read(&mut buf).await {
            Ok(0) | Err(_) => return,
            Ok(n) => {
                bytes.fetch_add(n as u64, Ordering::Relaxed);
                if tx
                    .send((tokio::time::Instant::now(), buf[..n].to_vec()))
                    .is_err()
                {
                    return;
                }
            }
        }
    }
}

/// Writes each chunk `latency` after it arrived, in order; pauses while `stalled` is true.
async fn write_side(
    mut to: tokio::net::tcp::OwnedWriteHalf,
    mut rx: tokio::sync::mpsc::UnboundedReceiver<Chunk>,
    latency: Duration,
    mut stalled: tokio::sync::watch::Receiver<bool>,
) {
    while let Some((at, data)) = rx.recv().await {
        tokio::time::sleep_until(at + latency).await;
        while *stalled.borrow() {
            if stalled.changed().await.is_err() {
                return;
            }
        }
        if to.write_all(&data).await.is_err() {
            return;
        }
    }
    let _ = to.shutdown().await;
}
