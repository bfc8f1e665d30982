//! Shipping a job's scene and an iteration's prepared data to a worker.

use super::*;

/// Ships the scene (unless the worker has it) and the iteration's prepared data.
pub(super) async fn load_worker(
    client: &mut Client,
    addr: &str,
    c: &JobCommon,
    p: &IterationPayload,
) -> Result<(), String> {
    let has = client
        .has_scene(v1::SceneRef {
            hash: c.bundle_hash.clone(),
        })
        .await
        .map_err(|e| format!("{addr}: {}", e.message()))?;
    if !has.into_inner().present {
        let chunks: Vec<v1::DataChunk> = convert::chunks(&c.bundle)
            .enumerate()
            .map(|(i, d)| v1::DataChunk {
                hash: if i == 0 {
                    c.bundle_hash.clone()
                } else {
                    String::new()
                },
                total_bytes: if i == 0 { c.bundle.len() as u64 } else { 0 },
                data: d.to_vec().into(),
            })
            .collect();
        client
            .put_scene(tokio_stream::iter(chunks))
            .await
            .map_err(|e| format!("{addr}: scene: {}", e.message()))?;
        c.shipped.inc_by(c.bundle.len() as u64);
    }
    let mut chunks: Vec<v1::PreparedChunk> = convert::chunks(&p.prepared)
        .map(|d| v1::PreparedChunk {
            header: None,
            data: d.to_vec().into(),
        })
        .collect();
    if chunks.is_empty() {
        chunks.push(v1::PreparedChunk::default());
    }
    chunks[0].header = Some(p.header.clone());
    client
        .put_prepared(tokio_stream::iter(chunks))
        .await
        .map_err(|e| format!("{addr}: prepared data: {}", e.message()))?;
    c.shipped.inc_by(p.prepared.len() as u64);
    Ok(())
}

/// Whether a failed tile means the worker stopped answering (rather than refusing the tile).
pub(super) fn is_lost(status: Option<&Status>) -> bool {
    match status {
        None => true, // deadline
        Some(s) => matches!(
            s.code(),
            tonic::Code::Unavailable | tonic::Code::Cancelled | tonic::Code::Unknown
        ),
    }
}
