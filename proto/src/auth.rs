//! Bearer-token authentication for every RPC but health. Workers take one cluster token
//! ([`RequireToken`]); the coordinator takes users' tokens with roles and the cluster's
//! ([`Authenticate`], [`Credentials`]). Comparisons are constant-time; the client side adds
//! the header.

use std::sync::Arc;
use subtle::ConstantTimeEq;
use tonic::{metadata::MetadataValue, Request, Status};

/// The request's bearer token ("" when there is none).
fn bearer(req: &Request<()>) -> &str {
    req.metadata()
        .get("authorization")
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .unwrap_or("")
}

/// Server-side check. `None` disables authentication (local, in-process farms only).
#[derive(Clone)]
pub struct RequireToken(pub Option<Arc<str>>);

impl tonic::service::Interceptor for RequireToken {
    fn call(&mut self, req: Request<()>) -> Result<Request<()>, Status> {
        let Some(token) = &self.0 else { return Ok(req) };
        let given = bearer(&req);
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

/// What a credential lets its holder do. Users are viewers, submitters or admins (each may do
/// what the one before may); the cluster credential is for coordinator ↔ worker traffic and
/// worker registration only, and no user credential is accepted there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Role {
    /// status, watch, fetch, workers, the dashboard's read-only views.
    Viewer,
    /// and submit, and cancel their own jobs.
    Submitter,
    /// and everything: anyone's jobs, priorities, workers.
    Admin,
    /// Worker registration (`--join`) and the workers' RPCs; no user RPC.
    Cluster,
}

impl Role {
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Submitter => "submitter",
            Role::Admin => "admin",
            Role::Cluster => "cluster",
        }
    }
    pub fn parse(s: &str) -> Option<Role> {
        match s {
            "viewer" => Some(Role::Viewer),
            "submitter" => Some(Role::Submitter),
            "admin" => Some(Role::Admin),
            _ => None,
        }
    }
    /// Whether a holder of `self` may do what needs `need` (the cluster role is apart).
    pub fn allows(self, need: Role) -> bool {
        match (self, need) {
            (Role::Cluster, n) => n == Role::Cluster,
            (_, Role::Cluster) => false,
            (have, n) => have >= n,
        }
    }
}

/// Who made a request: a user's name and role, or the cluster.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Principal {
    pub name: Arc<str>,
    pub role: Role,
}

impl Principal {
    /// Whoever calls a server without authentication configured (an in-process farm).
    pub fn anonymous() -> Principal {
        Principal {
            name: Arc::from(""),
            role: Role::Admin,
        }
    }
    pub fn may(&self, need: Role) -> Result<(), Status> {
        if self.role.allows(need) {
            Ok(())
        } else {
            Err(Status::permission_denied(format!(
                "{} `{}` may not do this: it needs the {} role",
                self.role.as_str(),
                self.name,
                need.as_str()
            )))
        }
    }
}

/// Every credential a server accepts, kept as SHA-256 digests so no token stays in memory
/// longer than parsing takes, and compared in constant time.
#[derive(Clone, Debug, Default)]
pub struct Credentials {
    entries: Vec<([u8; 32], Principal)>,
}

fn digest(token: &str) -> [u8; 32] {
    use sha2::Digest;
    sha2::Sha256::digest(token.as_bytes()).into()
}

impl Credentials {
    /// No credentials: every caller is [`Principal::anonymous`].
    pub fn open() -> Credentials {
        Credentials::default()
    }
    pub fn is_open(&self) -> bool {
        self.entries.is_empty()
    }
    pub fn add(&mut self, token: &str, name: &str, role: Role) -> Result<(), String> {
        if token.is_empty() {
            return Err(format!("the token of `{name}` is empty"));
        }
        let d = digest(token);
        if self.entries.iter().any(|(e, _)| *e == d) {
            return Err(format!(
                "the token of `{name}` is also another credential's"
            ));
        }
        self.entries.push((
            d,
            Principal {
                name: Arc::from(name),
                role,
            },
        ));
        Ok(())
    }
    /// The principal a bearer token names: every entry is compared, so the time taken does
    /// not tell which one matched or how much of a digest did.
    pub fn check(&self, token: &str) -> Option<Principal> {
        if self.is_open() {
            return Some(Principal::anonymous());
        }
        let d = digest(token);
        let mut found = None;
        for (e, p) in &self.entries {
            if bool::from(e.ct_eq(&d)) {
                found = Some(p.clone());
            }
        }
        found
    }
    /// Parses a users file: one `name role token` per line (`#` starts a comment), role one of
    /// viewer, submitter, admin.
    pub fn parse_users(&mut self, text: &str, file: &str) -> Result<(), String> {
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let at = format!("{file}:{}", i + 1);
            let f: Vec<&str> = line.split_whitespace().collect();
            let [name, role, token] = f[..] else {
                return Err(format!(
                    "{at}: expected `name role token`, found {} fields",
                    f.len()
                ));
            };
            let role = Role::parse(role).ok_or_else(|| {
                format!("{at}: role `{role}` is not one of viewer, submitter, admin")
            })?;
            if token.len() < 16 {
                return Err(format!(
                    "{at}: the token of `{name}` is {} characters: use 16 or more (e.g. `openssl rand -hex 32`)",
                    token.len()
                ));
            }
            self.add(token, name, role)
                .map_err(|e| format!("{at}: {e}"))?;
        }
        Ok(())
    }
}

/// Server-side check by role: the caller's [`Principal`] goes into the request's extensions
/// for the handler to ask [`principal`]. Refuses unknown tokens.
#[derive(Clone)]
pub struct Authenticate(pub Arc<Credentials>);

impl tonic::service::Interceptor for Authenticate {
    fn call(&mut self, mut req: Request<()>) -> Result<Request<()>, Status> {
        match self.0.check(bearer(&req)) {
            Some(p) => {
                req.extensions_mut().insert(p);
                Ok(req)
            }
            None => {
                log_refusal(&req);
                Err(Status::unauthenticated("missing or wrong bearer token"))
            }
        }
    }
}

/// The caller of a request that passed [`Authenticate`].
pub fn caller<T>(req: &Request<T>) -> Result<Principal, Status> {
    req.extensions()
        .get::<Principal>()
        .cloned()
        .ok_or_else(|| Status::internal("request not authenticated"))
}

/// The caller of a request that passed [`Authenticate`], allowed `need`.
pub fn principal<T>(req: &Request<T>, need: Role) -> Result<Principal, Status> {
    let p = caller(req)?;
    p.may(need)?;
    Ok(p)
}
