//! Client side of the job service, used by the CLI and the tests: bundle a scene
//! file with its assets, submit it, watch it, fetch the result.

use photonfarm_core::scene::format::SceneDesc;
use photonfarm_proto::auth::SendToken;
use photonfarm_proto::convert::{check_asset_path, SceneBundle};
use photonfarm_proto::v1::{self, coordinator_client::CoordinatorClient};
use photonfarm_proto::{CHUNK_BYTES, MAX_MESSAGE_BYTES};
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;
use tokio_stream::StreamExt;
use tonic::service::interceptor::InterceptedService;
use tonic::transport::Channel;

pub type Client = CoordinatorClient<InterceptedService<Channel, SendToken>>;

pub async fn connect(addr: &str, token: Option<&str>) -> Result<Client, String> {
    connect_tls(addr, token, None).await
}

/// Connects over TLS when `tls` is given (the CA to trust and the server name).
pub async fn connect_tls(
    addr: &str,
    token: Option<&str>,
    tls: Option<&photonfarm_proto::tls::ClientTls>,
) -> Result<Client, String> {
    let ep = photonfarm_proto::tls::endpoint(addr, tls)?;
    let ch =
        photonfarm_proto::net::connect(ep, addr, "coordinator", Duration::from_secs(5)).await?;
    Ok(
        CoordinatorClient::with_interceptor(ch, SendToken::new(token)?)
            .max_decoding_message_size(MAX_MESSAGE_BYTES)
            .max_encoding_message_size(MAX_MESSAGE_BYTES),
    )
}

/// Bundles a parsed scene (as it will render, overrides applied) with the files it names
/// (meshes, environment maps), read relative to `dir`. Asset paths must stay inside `dir`.
pub fn bundle(desc: &SceneDesc, name: &str, dir: &Path) -> Result<SceneBundle, String> {
    let mut assets = BTreeMap::new();
    for (field, file) in desc.asset_files() {
        check_asset_path(file).map_err(|e| format!("{field}: {e}"))?;
        let data = std::fs::read(dir.join(file))
            .map_err(|e| format!("{field}: cannot read {file}: {e}"))?;
        // A glTF file's external buffers and images travel with it.
        let lower = file.to_ascii_lowercase();
        if lower.ends_with(".gltf") || lower.ends_with(".glb") {
            let extra = photonfarm_core::scene::gltf::external_files(file, &data)
                .map_err(|e| format!("{field}: {file}: {e}"))?;
            for x in extra {
                check_asset_path(&x).map_err(|e| format!("{field}: {file} names {x}: {e}"))?;
                let d = std::fs::read(dir.join(&x))
                    .map_err(|e| format!("{field}: {file} names {x}, which cannot be read: {e}"))?;
                assets.insert(x, d);
            }
        }
        assets.insert(file.to_string(), data);
    }
    let scene_json = serde_json::to_string_pretty(desc).map_err(|e| e.to_string())?;
    Ok(SceneBundle {
        scene_name: name.to_string(),
        scene_json,
        assets,
    })
}

/// Reads and parses a scene file, applies `edit` (the command line's flags) and bundles it.
pub fn bundle_file(
    path: &Path,
    edit: impl FnOnce(&mut SceneDesc) -> Result<(), String>,
) -> Result<SceneBundle, String> {
    let name = path.display().to_string();
    let loaded = photonfarm_core::scene::load_file(path).map_err(|e| e.to_string())?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let mut desc = loaded.desc;
    edit(&mut desc)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    bundle(&desc, &name, &dir)
}

/// A job's budget: the scene's iterations (default), `iterations`, or wall seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Budget {
    pub iterations: u32,
    pub time_seconds: f64,
}

pub async fn submit_bytes(
    client: &mut Client,
    name: &str,
    priority: i32,
    data: Vec<u8>,
) -> Result<v1::JobInfo, String> {
    submit_bytes_with(client, name, priority, Budget::default(), data).await
}

pub async fn submit_bytes_with(
    client: &mut Client,
    name: &str,
    priority: i32,
    budget: Budget,
    data: Vec<u8>,
) -> Result<v1::JobInfo, String> {
    let mut chunks: Vec<v1::SubmitChunk> = data
        .chunks(CHUNK_BYTES)
        .map(|c| v1::SubmitChunk {
            data: c.to_vec().into(),
            ..Default::default()
        })
        .collect();
    if chunks.is_empty() {
        chunks.push(v1::SubmitChunk::default());
    }
    chunks[0].priority = priority;
    chunks[0].name = name.to_string();
    chunks[0].iterations = budget.iterations;
    chunks[0].time_seconds = budget.time_seconds;
    client
        .submit(tokio_stream::iter(chunks))
        .await
        .map(|r| r.into_inner())
        .map_err(|e| e.message().to_string())
}

pub async fn submit(
    client: &mut Client,
    b: &SceneBundle,
    priority: i32,
) -> Result<v1::JobInfo, String> {
    submit_bytes(client, &b.scene_name, priority, b.encode()).await
}

/// Submits with a budget (iterations or time) instead of the scene's iterations.
pub async fn submit_with(
    client: &mut Client,
    b: &SceneBundle,
    priority: i32,
    budget: Budget,
) -> Result<v1::JobInfo, String> {
    submit_bytes_with(client, &b.scene_name, priority, budget, b.encode()).await
}

/// The workers the coordinator knows.
pub async fn workers(client: &mut Client) -> Result<Vec<v1::WorkerInfo>, String> {
    client
        .workers(v1::WorkersRequest {})
        .await
        .map(|r| r.into_inner().workers)
        .map_err(|e| e.message().to_string())
}

/// Follows a job until it ends, calling `on_event` for each change.
pub async fn wait(
    client: &mut Client,
    id: &str,
    mut on_event: impl FnMut(&v1::JobInfo),
) -> Result<v1::JobInfo, String> {
    let mut stream = client
        .watch(v1::JobRef { id: id.to_string() })
        .await
        .map_err(|e| e.message().to_string())?
        .into_inner();
    let mut last = None;
    while let Some(ev) = stream.next().await {
        let ev = ev.map_err(|e| e.message().to_string())?;
        on_event(&ev);
        last = Some(ev);
    }
    // The stream ends with the terminal state; ask once more in case it was cut short.
    match last {
        Some(l) if matches!(l.state.as_str(), "done" | "failed" | "cancelled") => Ok(l),
        _ => client
            .get(v1::JobRef { id: id.to_string() })
            .await
            .map(|r| r.into_inner())
            .map_err(|e| e.message().to_string()),
    }
}

pub async fn fetch(client: &mut Client, id: &str, format: &str) -> Result<Vec<u8>, String> {
    let mut s = client
        .fetch(v1::FetchRequest {
            id: id.to_string(),
            format: format.to_string(),
        })
        .await
        .map_err(|e| e.message().to_string())?
        .into_inner();
    let mut out = Vec::new();
    while let Some(c) = s.next().await {
        out.extend_from_slice(&c.map_err(|e| e.message().to_string())?.data);
    }
    Ok(out)
}
