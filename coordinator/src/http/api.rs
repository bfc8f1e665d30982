//! The JSON API (docs/http.md): jobs, workers, submit, cancel, priority, images, metrics.
//! Handlers check the caller's role through the same `Inner` methods the gRPC service uses.

use super::session::Caller;
use super::{error, status_error, AppState};
use crate::jobs::{db_err, Submission};
use crate::service::parse_id;
use crate::*;
use axum::body::Bytes;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use photonfarm_proto::auth::Role;
use serde_json::{json, Value};

/// A job as the API shows it: the wire's fields, with the JSON-in-strings parsed.
pub(crate) fn job_json(inner: &Inner, r: &JobRow) -> Value {
    let i = inner.info(r);
    let parse = |s: &str, empty: Value| serde_json::from_str::<Value>(s).unwrap_or(empty);
    json!({
        "id": r.id,
        "name": i.name,
        "owner": i.owner,
        "priority": i.priority,
        "state": i.state,
        "error": i.error,
        "integrator": i.integrator,
        "tiles_done": i.tiles_done,
        "tiles_total": i.tiles_total,
        "iterations_done": i.iterations_done,
        "iterations_total": i.iterations_total,
        "time_budget_seconds": i.time_budget_seconds,
        "seconds_left": i.seconds_left,
        "radius": i.radius,
        "created_unix": i.created_unix,
        "updated_unix": i.updated_unix,
        "phase_seconds": parse(&i.phase_seconds_json, json!({})),
        "effects": parse(&i.effects_json, json!([])),
        "preview_version": inner.previews.version(r.id),
        "has_image": !r.output_exr.is_empty(),
    })
}

pub(crate) fn jobs_json(inner: &Inner) -> Result<Value, Status> {
    let rows = inner.db.list().map_err(db_err)?;
    Ok(Value::Array(
        rows.iter().rev().map(|r| job_json(inner, r)).collect(),
    ))
}

pub(crate) fn workers_json(inner: &Inner) -> Value {
    let running = inner.db.list().ok().and_then(|rows| {
        rows.iter()
            .find(|r| matches!(r.state, JobState::Preparing | JobState::Rendering))
            .map(|r| r.id)
    });
    Value::Array(
        inner
            .registry
            .list()
            .into_iter()
            .map(|w| {
                json!({
                    "address": w.address,
                    "state": w.state,
                    "cores": w.cores,
                    "tiles_done": w.tiles_done,
                    "failures": w.failures,
                    "last_seen_unix": w.last_seen_unix,
                    "version": w.version,
                    "joined": w.joined,
                    "error": w.error,
                    "current_job": if w.state == "up" { running } else { None },
                })
            })
            .collect(),
    )
}

fn id_of(s: &str) -> Result<i64, Response> {
    parse_id(s).map_err(status_error)
}

pub(crate) async fn jobs(State(st): State<AppState>, c: Caller) -> Response {
    if let Err(r) = c.may(Role::Viewer) {
        return r;
    }
    match jobs_json(&st.inner) {
        Ok(v) => Json(v).into_response(),
        Err(s) => status_error(s),
    }
}

/// The job a viewer asks for by the id in its path.
fn viewed_job(st: &AppState, c: &Caller, id: &str) -> Result<JobRow, Response> {
    c.may(Role::Viewer)?;
    st.inner.row(id_of(id)?).map_err(status_error)
}

pub(crate) async fn job(State(st): State<AppState>, c: Caller, Path(id): Path<String>) -> Response {
    match viewed_job(&st, &c, &id) {
        Ok(row) => Json(job_json(&st.inner, &row)).into_response(),
        Err(e) => e,
    }
}

pub(crate) async fn workers(State(st): State<AppState>, c: Caller) -> Response {
    match c.may(Role::Viewer) {
        Ok(()) => Json(workers_json(&st.inner)).into_response(),
        Err(r) => r,
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SubmitQuery {
    name: Option<String>,
    #[serde(default)]
    priority: i32,
    #[serde(default)]
    iterations: u32,
    /// Seconds of a time budget.
    #[serde(default)]
    time: f64,
}

/// `POST /api/jobs`: a self-contained scene as JSON, or an encoded bundle (scene and assets,
/// as `photonfarm submit` sends) as `application/octet-stream`.
pub(crate) async fn submit(
    State(st): State<AppState>,
    c: Caller,
    Query(q): Query<SubmitQuery>,
    headers: HeaderMap,
    body: Bytes,
) -> Response {
    if let Err(r) = c.may(Role::Submitter) {
        return r;
    }
    let kind = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let bundle = if kind.starts_with("application/json") {
        let Ok(scene_json) = String::from_utf8(body.to_vec()) else {
            return error(StatusCode::BAD_REQUEST, "the scene is not UTF-8");
        };
        photonfarm_proto::convert::SceneBundle {
            scene_name: q.name.clone().unwrap_or_else(|| "scene.json".into()),
            scene_json,
            assets: Default::default(),
        }
        .encode()
    } else if kind.starts_with("application/octet-stream") {
        body.to_vec()
    } else {
        return error(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "send a scene as application/json or a bundle as application/octet-stream",
        );
    };
    let job = Submission {
        priority: q.priority,
        name: q.name.unwrap_or_default(),
        bundle,
        iterations: q.iterations,
        time_seconds: q.time,
    };
    match st.inner.submit(&c.principal, job).await {
        Ok(row) => (StatusCode::CREATED, Json(job_json(&st.inner, &row))).into_response(),
        Err(s) => status_error(s),
    }
}

pub(crate) async fn cancel(
    State(st): State<AppState>,
    c: Caller,
    Path(id): Path<String>,
) -> Response {
    let r = id_of(&id).and_then(|id| st.inner.cancel(&c.principal, id).map_err(status_error));
    match r {
        Ok(row) => Json(job_json(&st.inner, &row)).into_response(),
        Err(e) => e,
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PriorityBody {
    priority: i32,
}

pub(crate) async fn priority(
    State(st): State<AppState>,
    c: Caller,
    Path(id): Path<String>,
    Json(b): Json<PriorityBody>,
) -> Response {
    let r = id_of(&id).and_then(|id| {
        st.inner
            .set_priority(&c.principal, id, b.priority)
            .map_err(status_error)
    });
    match r {
        Ok(row) => Json(job_json(&st.inner, &row)).into_response(),
        Err(e) => e,
    }
}

/// `GET /api/jobs/ID/image.exr|png`: as `photonfarm fetch`.
pub(crate) async fn image(
    State(st): State<AppState>,
    c: Caller,
    Path((id, format)): Path<(String, String)>,
) -> Response {
    let row = match viewed_job(&st, &c, &id) {
        Ok(r) => r,
        Err(e) => return e,
    };
    let png = match format.as_str() {
        "png" => true,
        "exr" => false,
        _ => return error(StatusCode::NOT_FOUND, "images are .exr or .png"),
    };
    match st.inner.image(&row, png).await {
        Ok(bytes) => {
            let kind = if png { "image/png" } else { "image/x-exr" };
            let disposition = format!("inline; filename=\"job-{}.{format}\"", row.id);
            (
                [
                    (header::CONTENT_TYPE, kind.to_string()),
                    (header::CONTENT_DISPOSITION, disposition),
                    (header::CACHE_CONTROL, "no-store".to_string()),
                ],
                bytes,
            )
                .into_response()
        }
        Err(s) => status_error(s),
    }
}

/// `GET /api/jobs/ID/preview.png`: the running job's image as it builds (tile by tile in its
/// first iteration); 404 once it has ended (its image is then `image.png`).
pub(crate) async fn preview(
    State(st): State<AppState>,
    c: Caller,
    Path(id): Path<String>,
) -> Response {
    if let Err(r) = c.may(Role::Viewer) {
        return r;
    }
    let id = match id_of(&id) {
        Ok(id) => id,
        Err(e) => return e,
    };
    let inner = st.inner.clone();
    let png = tokio::task::spawn_blocking(move || inner.previews.png(id)).await;
    match png {
        Ok(Some(Ok((version, bytes)))) => (
            [
                (header::CONTENT_TYPE, "image/png".to_string()),
                (header::CACHE_CONTROL, "no-store".to_string()),
                (
                    header::HeaderName::from_static("x-preview-version"),
                    version.to_string(),
                ),
            ],
            bytes,
        )
            .into_response(),
        Ok(Some(Err(e))) => error(StatusCode::INTERNAL_SERVER_ERROR, &e),
        Ok(None) => error(StatusCode::NOT_FOUND, "no preview: the job is not running"),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, &e.to_string()),
    }
}

/// `GET /metrics`: the Prometheus (OpenMetrics) text exposition; viewers may scrape.
pub(crate) async fn metrics(State(st): State<AppState>, c: Caller) -> Response {
    if let Err(r) = c.may(Role::Viewer) {
        return r;
    }
    match st.inner.metrics_text() {
        Ok(text) => (
            [(
                header::CONTENT_TYPE,
                "application/openmetrics-text; version=1.0.0; charset=utf-8",
            )],
            text,
        )
            .into_response(),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, &e),
    }
}
