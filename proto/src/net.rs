//! The transport both services share: accepted connections with Nagle off.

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
