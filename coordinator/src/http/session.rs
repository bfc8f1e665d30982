//! Who is asking, over HTTP: a bearer token (scripts, Prometheus) or a session cookie set by
//! the login form (browsers). A session is a random id in an HttpOnly, SameSite=Strict cookie
//! (Secure over TLS), never the token itself; it carries a CSRF token that every
//! state-changing request from a browser must echo in `x-csrf-token`, which a form on another
//! site cannot set. Every POST is also refused when the browser says it comes from another
//! site (`Sec-Fetch-Site`, `Origin`).

use super::{error, AppState};
use crate::*;
use axum::extract::{FromRequestParts, State};
use axum::http::{header, request::Parts, HeaderMap, Method, StatusCode};
use axum::response::{IntoResponse, Redirect, Response};
use photonfarm_proto::auth::{Principal, Role};
use subtle::ConstantTimeEq;

pub(crate) const COOKIE: &str = "pf_session";
/// A browser session lasts this long.
const SESSION_TTL: Duration = Duration::from_secs(12 * 3600);
/// At most this many live sessions; the oldest goes first.
const MAX_SESSIONS: usize = 10_000;

struct Session {
    principal: Principal,
    csrf: String,
    expires: Instant,
}

#[derive(Default)]
pub(crate) struct Sessions {
    map: Mutex<HashMap<String, Session>>,
}

fn random_hex() -> String {
    let mut b = [0u8; 32];
    getrandom::getrandom(&mut b).expect("the OS random source");
    b.iter().map(|x| format!("{x:02x}")).collect()
}

impl Sessions {
    fn create(&self, principal: Principal) -> (String, String) {
        let (id, csrf) = (random_hex(), random_hex());
        let mut map = lock(&self.map);
        let now = Instant::now();
        map.retain(|_, s| s.expires > now);
        if map.len() >= MAX_SESSIONS {
            if let Some(oldest) = map
                .iter()
                .min_by_key(|(_, s)| s.expires)
                .map(|(k, _)| k.clone())
            {
                map.remove(&oldest);
            }
        }
        map.insert(
            id.clone(),
            Session {
                principal,
                csrf: csrf.clone(),
                expires: now + SESSION_TTL,
            },
        );
        (id, csrf)
    }
    fn get(&self, id: &str) -> Option<(Principal, String)> {
        let map = lock(&self.map);
        let s = map.get(id).filter(|s| s.expires > Instant::now())?;
        Some((s.principal.clone(), s.csrf.clone()))
    }
    fn remove(&self, id: &str) {
        lock(&self.map).remove(id);
    }
}

fn cookie(headers: &HeaderMap, name: &str) -> Option<String> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|kv| kv.trim().split_once('='))
        .find(|(k, _)| *k == name)
        .map(|(_, v)| v.to_string())
}

/// Whether the browser says the request comes from another site.
fn cross_site(headers: &HeaderMap) -> bool {
    let fetch_site = headers
        .get("sec-fetch-site")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if fetch_site == "cross-site" || fetch_site == "same-site" {
        return true;
    }
    let host = headers.get(header::HOST).and_then(|v| v.to_str().ok());
    match headers.get(header::ORIGIN).and_then(|v| v.to_str().ok()) {
        None => false,
        Some(origin) => {
            let origin_host = origin.split_once("://").map_or(origin, |(_, h)| h);
            Some(origin_host) != host
        }
    }
}

/// An authenticated caller; how it authenticated decides what CSRF check applies.
pub(crate) struct Caller {
    pub principal: Principal,
    /// The session's CSRF token; `None` for a bearer token (no ambient credential to forge).
    pub csrf: Option<String>,
}

impl Caller {
    pub fn may(&self, need: Role) -> Result<(), Response> {
        self.principal
            .may(need)
            .map_err(|s| error(StatusCode::FORBIDDEN, s.message()))
    }
}

/// Why a request was refused before it reached a handler: pages send browsers to the login
/// form, everything else gets 401/403.
pub(crate) struct Refused(Response);

impl IntoResponse for Refused {
    fn into_response(self) -> Response {
        self.0
    }
}

fn wants_page(parts: &Parts) -> bool {
    let p = parts.uri.path();
    parts.method == Method::GET && !p.starts_with("/api/") && p != "/metrics"
}

impl FromRequestParts<AppState> for Caller {
    type Rejection = Refused;

    async fn from_request_parts(parts: &mut Parts, st: &AppState) -> Result<Self, Refused> {
        let h = &parts.headers;
        let unauthenticated = |what: &str| {
            if wants_page(parts) {
                Refused(Redirect::to("/login").into_response())
            } else {
                Refused(error(StatusCode::UNAUTHORIZED, what))
            }
        };
        let state_changing = parts.method != Method::GET && parts.method != Method::HEAD;
        if state_changing && cross_site(h) {
            return Err(Refused(error(
                StatusCode::FORBIDDEN,
                "cross-site request refused",
            )));
        }
        let bearer = h
            .get(header::AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "));
        let caller = if let Some(token) = bearer {
            match st.creds.check(token) {
                Some(principal) => Caller {
                    principal,
                    csrf: None,
                },
                None => return Err(unauthenticated("wrong bearer token")),
            }
        } else if st.creds.is_open() {
            Caller {
                principal: Principal::anonymous(),
                csrf: None,
            }
        } else {
            let Some((principal, csrf)) = cookie(h, COOKIE).and_then(|id| st.sessions.get(&id))
            else {
                return Err(unauthenticated("log in, or send a bearer token"));
            };
            if state_changing {
                let given = h
                    .get("x-csrf-token")
                    .and_then(|v| v.to_str().ok())
                    .unwrap_or("");
                if !bool::from(given.as_bytes().ct_eq(csrf.as_bytes())) {
                    return Err(Refused(error(
                        StatusCode::FORBIDDEN,
                        "missing or wrong x-csrf-token",
                    )));
                }
            }
            Caller {
                principal,
                csrf: Some(csrf),
            }
        };
        // The cluster credential is for workers, not for people.
        if caller.principal.role == Role::Cluster {
            return Err(Refused(error(
                StatusCode::FORBIDDEN,
                "the cluster credential does not open the dashboard",
            )));
        }
        Ok(caller)
    }
}

const LOGIN_PAGE: &str = include_str!("../../assets/login.html");

pub(crate) async fn login_page() -> Response {
    page(StatusCode::OK, "")
}

fn page(status: StatusCode, message: &str) -> Response {
    let html = LOGIN_PAGE.replace("{{message}}", message);
    (
        status,
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        html,
    )
        .into_response()
}

#[derive(serde::Deserialize)]
pub(crate) struct LoginForm {
    token: String,
}

pub(crate) async fn login(
    State(st): State<AppState>,
    headers: HeaderMap,
    axum::Form(form): axum::Form<LoginForm>,
) -> Response {
    if cross_site(&headers) {
        return error(StatusCode::FORBIDDEN, "cross-site request refused");
    }
    let Some(principal) = st.creds.check(form.token.trim()) else {
        tracing::warn!("dashboard: a login with a wrong token was refused");
        // Slows guessing; the comparison itself is constant-time.
        tokio::time::sleep(Duration::from_millis(300)).await;
        return page(
            StatusCode::UNAUTHORIZED,
            "That token is not one this coordinator accepts.",
        );
    };
    if principal.role == Role::Cluster {
        return page(
            StatusCode::FORBIDDEN,
            "The cluster credential does not open the dashboard.",
        );
    }
    tracing::info!(
        "dashboard: `{}` ({}) logged in",
        principal.name,
        principal.role.as_str()
    );
    let (id, _) = st.sessions.create(principal);
    let secure = if st.tls { "; Secure" } else { "" };
    let set = format!(
        "{COOKIE}={id}; HttpOnly; SameSite=Strict; Path=/; Max-Age={}{secure}",
        SESSION_TTL.as_secs()
    );
    (
        StatusCode::SEE_OTHER,
        [
            (header::SET_COOKIE, set),
            (header::LOCATION, "/".to_string()),
        ],
    )
        .into_response()
}

pub(crate) async fn logout(
    State(st): State<AppState>,
    caller: Caller,
    headers: HeaderMap,
) -> Response {
    if caller.csrf.is_some() {
        if let Some(id) = cookie(&headers, COOKIE) {
            st.sessions.remove(&id);
        }
    }
    let set = format!("{COOKIE}=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0");
    (StatusCode::NO_CONTENT, [(header::SET_COOKIE, set)]).into_response()
}

/// Who the page is logged in as, and the CSRF token its scripts send back.
pub(crate) async fn whoami(caller: Caller) -> Response {
    axum::Json(serde_json::json!({
        "name": &*caller.principal.name,
        "role": caller.principal.role.as_str(),
        "csrf": caller.csrf,
    }))
    .into_response()
}
