//! `GET /api/events`: server-sent events for the dashboard. `jobs` and `workers` carry the
//! whole lists when they change; `previews` maps running jobs to their image's version, so
//! the page fetches a preview only when it changed. Woken by the job database's and the
//! previews' change signals (coalesced over 200 ms); workers are re-read every 2 s, since a
//! heartbeat is not a database write.

use super::api::{jobs_json, workers_json};
use super::session::Caller;
use super::AppState;
use crate::*;
use axum::extract::State;
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use photonfarm_proto::auth::Role;
use serde_json::Value;
use std::convert::Infallible;

fn previews_json(inner: &Inner) -> Value {
    Value::Object(
        inner
            .previews
            .versions()
            .into_iter()
            .map(|(id, v)| (id.to_string(), Value::from(v)))
            .collect(),
    )
}

pub(crate) async fn stream(State(st): State<AppState>, c: Caller) -> Response {
    if let Err(r) = c.may(Role::Viewer) {
        return r;
    }
    let (tx, rx) = tokio::sync::mpsc::channel::<Result<Event, Infallible>>(8);
    let inner = st.inner.clone();
    tokio::spawn(async move {
        let mut jobs_changed = inner.db.subscribe();
        let mut previews_changed = inner.previews.subscribe();
        let mut last: [Option<String>; 3] = [None, None, None];
        loop {
            jobs_changed.borrow_and_update();
            previews_changed.borrow_and_update();
            let now = [
                ("jobs", jobs_json(&inner).unwrap_or(Value::Null)),
                ("workers", workers_json(&inner)),
                ("previews", previews_json(&inner)),
            ];
            for (slot, (name, value)) in last.iter_mut().zip(now) {
                let text = value.to_string();
                if slot.as_deref() != Some(&text) {
                    if tx
                        .send(Ok(Event::default().event(name).data(&text)))
                        .await
                        .is_err()
                    {
                        return;
                    }
                    *slot = Some(text);
                }
            }
            tokio::select! {
                _ = jobs_changed.changed() => {}
                _ = previews_changed.changed() => {}
                _ = tokio::time::sleep(Duration::from_secs(2)) => {}
                _ = tx.closed() => return,
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
    });
    Sse::new(tokio_stream::wrappers::ReceiverStream::new(rx))
        .keep_alive(KeepAlive::default())
        .into_response()
}
