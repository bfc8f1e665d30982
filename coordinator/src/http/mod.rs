//! The dashboard and the JSON API over HTTP (axum, on the coordinator's runtime), with
//! `/metrics` for Prometheus. Everything but `/healthz` needs a credential (session::Caller);
//! roles are the job service's. The page's assets are compiled into the binary: a farm's
//! machines may have no internet, and there is no build step.

mod api;
mod events;
mod session;

use crate::*;
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use photonfarm_proto::auth::Credentials;

#[derive(Clone)]
pub(crate) struct AppState {
    pub inner: Arc<Inner>,
    pub creds: Arc<Credentials>,
    pub sessions: Arc<session::Sessions>,
    /// Served over TLS (cookies are then Secure).
    pub tls: bool,
}

/// A JSON error body with its status.
pub(crate) fn error(status: StatusCode, message: &str) -> Response {
    (status, axum::Json(serde_json::json!({ "error": message }))).into_response()
}

/// A job service refusal as HTTP.
pub(crate) fn status_error(s: Status) -> Response {
    use tonic::Code;
    let code = match s.code() {
        Code::NotFound => StatusCode::NOT_FOUND,
        Code::PermissionDenied => StatusCode::FORBIDDEN,
        Code::Unauthenticated => StatusCode::UNAUTHORIZED,
        Code::InvalidArgument => StatusCode::BAD_REQUEST,
        Code::FailedPrecondition => StatusCode::CONFLICT,
        Code::ResourceExhausted => StatusCode::PAYLOAD_TOO_LARGE,
        _ => StatusCode::INTERNAL_SERVER_ERROR,
    };
    error(code, s.message())
}

const INDEX: &str = include_str!("../../assets/index.html");
const APP_JS: &str = include_str!("../../assets/app.js");
const STYLE: &str = include_str!("../../assets/style.css");

fn asset(kind: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, kind),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

fn router(st: AppState) -> Router {
    let limit = st.inner.cfg.limits.bundle.max_bytes + (1 << 16);
    Router::new()
        .route("/healthz", get(|| async { "ok\n" }))
        .route("/login", get(session::login_page).post(session::login))
        .route("/logout", post(session::logout))
        .route(
            "/",
            get(|_: session::Caller| async { asset("text/html; charset=utf-8", INDEX) }),
        )
        .route(
            "/app.js",
            get(|_: session::Caller| async { asset("text/javascript; charset=utf-8", APP_JS) }),
        )
        .route(
            "/style.css",
            get(|_: session::Caller| async { asset("text/css; charset=utf-8", STYLE) }),
        )
        .route("/api/session", get(session::whoami))
        .route("/api/jobs", get(api::jobs).post(api::submit))
        .route("/api/jobs/{id}", get(api::job))
        .route("/api/jobs/{id}/cancel", post(api::cancel))
        .route("/api/jobs/{id}/priority", post(api::priority))
        .route("/api/jobs/{id}/image.{format}", get(api::image))
        .route("/api/jobs/{id}/preview.png", get(api::preview))
        .route("/api/workers", get(api::workers))
        .route("/api/events", get(events::stream))
        .route("/metrics", get(api::metrics))
        .layer(axum::extract::DefaultBodyLimit::max(limit))
        .with_state(st)
}

/// Accepts TLS connections: handshakes run beside the accept loop, so a slow client holds
/// up only itself.
struct TlsListener {
    rx: tokio::sync::mpsc::Receiver<(
        tokio_rustls::server::TlsStream<tokio::net::TcpStream>,
        std::net::SocketAddr,
    )>,
    local: std::net::SocketAddr,
}

impl TlsListener {
    fn new(
        l: tokio::net::TcpListener,
        tls: &photonfarm_proto::tls::ServerTls,
    ) -> Result<Self, String> {
        use rustls_pki_types::pem::PemObject;
        use rustls_pki_types::{CertificateDer, PrivateKeyDer};
        let certs = CertificateDer::pem_slice_iter(&tls.cert_pem)
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| format!("TLS certificate: {e}"))?;
        let key =
            PrivateKeyDer::from_pem_slice(&tls.key_pem).map_err(|e| format!("TLS key: {e}"))?;
        // The provider tonic's gRPC server uses (tonic/tls-ring), so both ports offer the same.
        #[allow(deprecated)]
        let provider = Arc::new(tokio_rustls::rustls::crypto::ring::default_provider());
        let mut config = tokio_rustls::rustls::ServerConfig::builder_with_provider(provider)
            .with_safe_default_protocol_versions()
            .map_err(|e| format!("TLS: {e}"))?
            .with_no_client_auth()
            .with_single_cert(certs, key)
            .map_err(|e| format!("TLS: {e}"))?;
        config.alpn_protocols = vec![b"http/1.1".to_vec()];
        let acceptor = tokio_rustls::TlsAcceptor::from(Arc::new(config));
        let local = l.local_addr().map_err(|e| e.to_string())?;
        let (tx, rx) = tokio::sync::mpsc::channel(64);
        tokio::spawn(async move {
            loop {
                let Ok((tcp, peer)) = l.accept().await else {
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                };
                let (acceptor, tx) = (acceptor.clone(), tx.clone());
                tokio::spawn(async move {
                    let hs = tokio::time::timeout(Duration::from_secs(10), acceptor.accept(tcp));
                    if let Ok(Ok(s)) = hs.await {
                        let _ = tx.send((s, peer)).await;
                    }
                });
            }
        });
        Ok(TlsListener { rx, local })
    }
}

impl axum::serve::Listener for TlsListener {
    type Io = tokio_rustls::server::TlsStream<tokio::net::TcpStream>;
    type Addr = std::net::SocketAddr;
    async fn accept(&mut self) -> (Self::Io, Self::Addr) {
        match self.rx.recv().await {
            Some(c) => c,
            // The accept loop never ends while the listener lives.
            None => std::future::pending().await,
        }
    }
    fn local_addr(&self) -> std::io::Result<Self::Addr> {
        Ok(self.local)
    }
}

/// Serves the dashboard, the API and the metrics on `listener` until `shutdown`.
pub(crate) async fn serve(
    inner: Arc<Inner>,
    creds: Arc<Credentials>,
    listener: tokio::net::TcpListener,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> Result<(), String> {
    let tls = inner.cfg.tls.clone();
    let st = AppState {
        inner,
        creds,
        sessions: Arc::default(),
        tls: tls.is_some(),
    };
    let app = router(st);
    match tls {
        Some(t) => axum::serve(TlsListener::new(listener, &t)?, app)
            .with_graceful_shutdown(shutdown)
            .await
            .map_err(|e| e.to_string()),
        None => axum::serve(listener, app)
            .with_graceful_shutdown(shutdown)
            .await
            .map_err(|e| e.to_string()),
    }
}
