//! Bearer-token authentication for every RPC but health: the server side compares in
//! constant time; the client side adds the header.

use std::sync::Arc;
use subtle::ConstantTimeEq;
use tonic::{metadata::MetadataValue, Request, Status};

/// Server-side check. `None` disables authentication (local, in-process farms only).
#[derive(Clone)]
pub struct RequireToken(pub Option<Arc<str>>);

impl tonic::service::Interceptor for RequireToken {
    fn call(&mut self, req: Request<()>) -> Result<Request<()>, Status> {
        let Some(token) = &self.0 else { return Ok(req) };
        let given = req
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        let given = given.strip_prefix("Bearer ").unwrap_or("");
        // Compare equal-length digests' worth of bytes without early exit.
        let ok = given.len() == token.len() && bool::from(given.as_bytes().ct_eq(token.as_bytes()));
        if ok {
            Ok(req)
        } else {
            log_refusal(&req);
            Err(Status::unauthenticated("missing or wrong bearer token"))
        }
    }
}

/// A refused request is logged (at most once a second, with the count since the last line),
/// so a misconfigured worker or client shows in the server's log without flooding it.
fn log_refusal(req: &Request<()>) {
    use std::sync::atomic::{AtomicU64, Ordering};
    static LAST_SECOND: AtomicU64 = AtomicU64::new(0);
    static SINCE: AtomicU64 = AtomicU64::new(0);
    let refused = SINCE.fetch_add(1, Ordering::Relaxed) + 1;
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    if LAST_SECOND.swap(now, Ordering::Relaxed) != now {
        SINCE.store(0, Ordering::Relaxed);
        let peer = req
            .remote_addr()
            .map_or_else(|| "an unknown peer".to_string(), |a| a.to_string());
        tracing::warn!(
            "refused a request from {peer}: missing or wrong bearer token ({refused} refused since the last such line)"
        );
    }
}

/// Client-side: adds `authorization: Bearer <token>` to every request.
#[derive(Clone)]
pub struct SendToken(pub Option<MetadataValue<tonic::metadata::Ascii>>);

impl SendToken {
    pub fn new(token: Option<&str>) -> Result<SendToken, String> {
        match token {
            None => Ok(SendToken(None)),
            Some(t) => format!("Bearer {t}")
                .parse()
                .map(|v| SendToken(Some(v)))
                .map_err(|_| "the token must be printable ASCII".to_string()),
        }
    }
}

impl tonic::service::Interceptor for SendToken {
    fn call(&mut self, mut req: Request<()>) -> Result<Request<()>, Status> {
        if let Some(v) = &self.0 {
            req.metadata_mut().insert("authorization", v.clone());
        }
        Ok(req)
    }
}

/// Reads a token from a file (trimmed) or, failing that, from an environment variable.
pub fn load_token(file: Option<&std::path::Path>, env: &str) -> Result<Option<String>, String> {
    if let Some(f) = file {
        let t = std::fs::read_to_string(f)
            .map_err(|e| format!("cannot read token file {}: {e}", f.display()))?;
        let t = t.trim().to_string();
        if t.is_empty() {
            return Err(format!("token file {} is empty", f.display()));
        }
        return Ok(Some(t));
    }
    Ok(std::env::var(env)
        .ok()
        .map(|t| t.trim().to_string())
        .filter(|t| !t.is_empty()))
}
