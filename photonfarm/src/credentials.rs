//! The credentials on the command line: users' tokens, the cluster token, TLS certificates.

use anyhow::{anyhow, Result};
use clap::Args;
use photonfarm_proto::auth::load_token;
use std::path::PathBuf;

const TOKEN_ENV: &str = "PHOTONFARM_TOKEN";
const CLUSTER_TOKEN_ENV: &str = "PHOTONFARM_CLUSTER_TOKEN";

/// The coordinator ↔ worker credential, apart from the users'.
#[derive(Args, Debug, Clone)]
pub struct ClusterTokenArgs {
    /// File holding the cluster token that the coordinator and its workers show each other
    /// and `--join` needs (else $PHOTONFARM_CLUSTER_TOKEN; neither: the --token-file token,
    /// which then is every user's and the cluster's credential at once).
    #[arg(long)]
    pub cluster_token_file: Option<PathBuf>,
}

impl ClusterTokenArgs {
    pub fn token(&self) -> Result<Option<String>> {
        load_token(self.cluster_token_file.as_deref(), CLUSTER_TOKEN_ENV).map_err(|e| anyhow!(e))
    }
}

#[derive(Args, Debug, Clone)]
pub struct TokenArgs {
    /// File holding the shared bearer token (else $PHOTONFARM_TOKEN; neither: no authentication).
    #[arg(long, global = true)]
    pub token_file: Option<PathBuf>,
}

impl TokenArgs {
    pub fn token(&self) -> Result<Option<String>> {
        load_token(self.token_file.as_deref(), TOKEN_ENV).map_err(|e| anyhow!(e))
    }
}

/// A server certificate: both flags or neither.
#[derive(Args, Debug, Clone)]
pub struct ServerTlsArgs {
    /// Serve over TLS with this certificate chain (PEM); needs --tls-key.
    #[arg(long, requires = "tls_key")]
    pub tls_cert: Option<PathBuf>,
    /// Private key (PEM) of --tls-cert.
    #[arg(long, requires = "tls_cert")]
    pub tls_key: Option<PathBuf>,
}

impl ServerTlsArgs {
    pub fn load(&self) -> Result<Option<photonfarm_proto::tls::ServerTls>> {
        match (&self.tls_cert, &self.tls_key) {
            (Some(c), Some(k)) => Ok(Some(
                photonfarm_proto::tls::ServerTls::load(c, k).map_err(|e| anyhow!(e))?,
            )),
            _ => Ok(None),
        }
    }
}
