//! Optional TLS (rustls) for both services: PEM files on the command line.

use tonic::transport::{Certificate, ClientTlsConfig, Identity, ServerTlsConfig};

/// A server's certificate chain and private key, PEM.
#[derive(Clone, Debug)]
pub struct ServerTls {
    pub cert_pem: Vec<u8>,
    pub key_pem: Vec<u8>,
}

/// What a client trusts: a CA certificate (PEM) and the name the server's certificate must carry.
#[derive(Clone, Debug)]
pub struct ClientTls {
    pub ca_pem: Vec<u8>,
    /// Defaults to the host part of the address when `None`.
    pub domain: Option<String>,
}

impl ServerTls {
    pub fn load(cert: &std::path::Path, key: &std::path::Path) -> Result<ServerTls, String> {
        let read = |p: &std::path::Path| {
            std::fs::read(p).map_err(|e| format!("cannot read {}: {e}", p.display()))
        };
        Ok(ServerTls {
            cert_pem: read(cert)?,
            key_pem: read(key)?,
        })
    }
    pub fn config(&self) -> ServerTlsConfig {
        ServerTlsConfig::new().identity(Identity::from_pem(&self.cert_pem, &self.key_pem))
    }
}

impl ClientTls {
    pub fn load(ca: &std::path::Path, domain: Option<String>) -> Result<ClientTls, String> {
        Ok(ClientTls {
            ca_pem: std::fs::read(ca).map_err(|e| format!("cannot read {}: {e}", ca.display()))?,
            domain,
        })
    }
    /// The URL scheme and TLS settings for connecting to `addr` (`host:port`).
    pub fn config(&self, addr: &str) -> ClientTlsConfig {
        let host = addr
            .rsplit_once(':')
            .map_or(addr, |(h, _)| h)
            .trim_start_matches('[')
            .trim_end_matches(']');
        ClientTlsConfig::new()
            .ca_certificate(Certificate::from_pem(&self.ca_pem))
            .domain_name(self.domain.clone().unwrap_or_else(|| host.to_string()))
    }
}

/// An endpoint for `addr`, over TLS when `tls` is given.
pub fn endpoint(addr: &str, tls: Option<&ClientTls>) -> Result<tonic::transport::Endpoint, String> {
    let bare = crate::net::host_port(addr)?;
    let scheme = if tls.is_some() { "https" } else { "http" };
    let ep = tonic::transport::Channel::from_shared(format!("{scheme}://{bare}"))
        .map_err(|e| format!("{addr}: {e}"))?;
    match tls {
        Some(t) => ep
            .tls_config(t.config(bare))
            .map_err(|e| format!("{addr}: TLS: {e}")),
        None => Ok(ep),
    }
}
