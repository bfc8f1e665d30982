//! The transport both services share: accepted connections with Nagle off, and why a
//! connection could not be made, in words a user can act on.

use tokio_stream::StreamExt;

/// Accepted connections with TCP_NODELAY: replies are small messages, and Nagle's algorithm
/// with delayed ACKs held each tile reply ~40 ms (measured: 55 ms round trips for 15 ms tiles).
pub fn incoming(
    listener: tokio::net::TcpListener,
) -> impl tokio_stream::Stream<Item = std::io::Result<tokio::net::TcpStream>> {
    tokio_stream::wrappers::TcpListenerStream::new(listener).map(|s| {
        let s = s?;
        s.set_nodelay(true)?;
        Ok(s)
    })
}

/// `addr` without a scheme, checked to be HOST:PORT.
pub fn host_port(addr: &str) -> Result<&str, String> {
    let bare = addr
        .trim_start_matches("http://")
        .trim_start_matches("https://")
        .trim_end_matches('/');
    match bare.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(bare),
        _ => Err(format!(
            "`{addr}` is not HOST:PORT (for example 127.0.0.1:7700 or farm.local:7700)"
        )),
    }
}

/// Connects `endpoint` (for `addr`, within `timeout`); a failure says why in words
/// ([`why_unreachable`]), the transport's error only when TCP itself got through.
pub async fn connect(
    endpoint: tonic::transport::Endpoint,
    addr: &str,
    what: &str,
    timeout: std::time::Duration,
) -> Result<tonic::transport::Channel, String> {
    match endpoint.connect_timeout(timeout).connect().await {
        Ok(ch) => Ok(ch),
        Err(e) => Err(why_unreachable(addr, what)
            .await
            .unwrap_or_else(|| format!("cannot reach the {what} at {addr}: {e}"))),
    }
}

/// Why `addr` (HOST:PORT) cannot be reached: a malformed address, an unknown host, nothing
/// listening, or no answer. `None` if a TCP connection does succeed (then the failure was
/// above TCP: TLS, HTTP/2).
pub async fn why_unreachable(addr: &str, what: &str) -> Option<String> {
    let bare = match host_port(addr) {
        Ok(b) => b,
        Err(e) => return Some(e),
    };
    let host = bare.rsplit_once(':').map_or(bare, |(h, _)| h);
    let addrs: Vec<_> = match tokio::net::lookup_host(bare).await {
        Ok(a) => a.collect(),
        Err(e) => return Some(format!("unknown host `{host}` in {addr}: {e}")),
    };
    let mut last = None;
    for a in addrs {
        match tokio::time::timeout(
            std::time::Duration::from_secs(5),
            tokio::net::TcpStream::connect(a),
        )
        .await
        {
            Ok(Ok(_)) => return None,
            Ok(Err(e)) if e.kind() == std::io::ErrorKind::ConnectionRefused => {
                last = Some(format!(
                    "nothing is listening at {addr} (connection refused): is the {what} running, on that port?"
                ));
            }
            Ok(Err(e)) => last = Some(format!("cannot connect to {addr}: {e}")),
            Err(_) => {
                last = Some(format!(
                    "no answer from {addr} within 5 s (wrong host, or a firewall in the way?)"
                ))
            }
        }
    }
    Some(last.unwrap_or_else(|| format!("{host} resolves to no address")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn each_reason_gets_its_own_message() {
        assert!(host_port("127.0.0.1")
            .unwrap_err()
            .contains("is not HOST:PORT"));
        assert!(host_port("127.0.0.1:99999").is_err());
        assert_eq!(host_port("http://a:1/").unwrap(), "a:1");
        let unknown = why_unreachable("no-such-host.invalid:7700", "coordinator")
            .await
            .unwrap();
        assert!(
            unknown.starts_with("unknown host `no-such-host.invalid`"),
            "{unknown}"
        );
        let port = {
            let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
            l.local_addr().unwrap().port()
        };
        let refused = why_unreachable(&format!("127.0.0.1:{port}"), "coordinator")
            .await
            .unwrap();
        assert!(refused.contains("connection refused"), "{refused}");
        let l = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let open = l.local_addr().unwrap().to_string();
        assert_eq!(why_unreachable(&open, "coordinator").await, None);
    }
}
