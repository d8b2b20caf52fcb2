//! A minimal HTTP/1.1 server for the review page: one thread per connection, one request
//! per connection (`Connection: close`), bodies only with `Content-Length`.
//!
//! Why not a server crate: tiny_http 0.12 (tried first) hands each connection to a thread
//! pool whose wake-up can be lost when two connections arrive together; a browser opens
//! several kept-alive connections at once, and the one left queued was never served, so
//! renders hung until the browser gave up. The review server needs very little of HTTP,
//! and serving one request per connection on localhost costs nothing measurable, so a few
//! lines of std::net do it with no such failure mode. Everything read from the socket is
//! bounded: header size, body size and the time a client may take.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Largest request head (request line and headers) accepted: browsers send 1-2 KiB.
const MAX_HEAD_BYTES: usize = 16 * 1024;
/// Largest request body accepted: an edit is a few hundred bytes; 64 KiB leaves room for
/// anything legitimate and stops a runaway upload.
pub const MAX_BODY_BYTES: usize = 64 * 1024;
/// How long a client may take to send its request or read the answer; a local browser
/// needs milliseconds, this only frees the thread of a stuck client.
const CLIENT_TIMEOUT: Duration = Duration::from_secs(15);
/// How long the accept loop sleeps when no connection is waiting: short enough that a page
/// load does not feel it, long enough to cost nothing while idle.
const ACCEPT_POLL: Duration = Duration::from_millis(5);

/// One request as received.
#[derive(Clone, Debug, Default)]
pub struct Request {
    /// `GET`, `POST`, ...
    pub method: String,
    /// The request target exactly as sent (path and query).
    pub target: String,
    /// Header names and values, in order.
    pub headers: Vec<(String, String)>,
    /// The body.
    pub body: Vec<u8>,
}

impl Request {
    /// The first header named `name` (case-insensitive).
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// One answer.
#[derive(Clone, Debug)]
pub struct Response {
    /// HTTP status code.
    pub status: u16,
    /// Header names and values (`Content-Length` and `Connection` are added).
    pub headers: Vec<(String, String)>,
    /// The body.
    pub body: Vec<u8>,
}

fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        400 => "Bad Request",
        403 => "Forbidden",
        404 => "Not Found",
        405 => "Method Not Allowed",
        409 => "Conflict",
        411 => "Length Required",
        413 => "Payload Too Large",
        415 => "Unsupported Media Type",
        422 => "Unprocessable Content",
        428 => "Precondition Required",
        431 => "Request Header Fields Too Large",
        500 => "Internal Server Error",
        _ => "",
    }
}

/// Why a request could not be read: answered with this status and message.
type ReadError = (u16, String);

fn read_request(stream: &TcpStream) -> Result<Request, ReadError> {
    let mut reader = BufReader::new(stream);
    let mut head = Vec::new();
    loop {
        let before = head.len();
        let n = reader
            .by_ref()
            .take((MAX_HEAD_BYTES + 1 - head.len()) as u64)
            .read_until(b'\n', &mut head)
            .map_err(|e| (400, format!("cannot read the request: {e}")))?;
        if n == 0 {
            return Err((400, "connection closed before the request ended".into()));
        }
        if head.len() > MAX_HEAD_BYTES {
            return Err((431, format!("request head over {MAX_HEAD_BYTES} bytes")));
        }
        let line = &head[before..];
        if line == b"\r\n" || line == b"\n" {
            break;
        }
    }
    let text = String::from_utf8(head).map_err(|_| (400, "request head is not UTF-8".into()))?;
    let mut lines = text.lines();
    let first = lines.next().unwrap_or_default();
    let mut parts = first.split(' ');
    let (Some(method), Some(target), Some(version)) = (parts.next(), parts.next(), parts.next())
    else {
        return Err((400, format!("malformed request line '{first}'")));
    };
    if !version.starts_with("HTTP/1.") {
        return Err((400, format!("unsupported protocol '{version}'")));
    }
    let headers: Vec<(String, String)> = lines
        .filter(|l| !l.is_empty())
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_owned(), v.trim().to_owned()))
        .collect();
    let mut request = Request {
        method: method.to_owned(),
        target: target.to_owned(),
        headers,
        body: Vec::new(),
    };
    if request.header("Transfer-Encoding").is_some() {
        return Err((411, "send the body with a Content-Length".into()));
    }
    let length = match request.header("Content-Length") {
        None => 0,
        Some(v) => v
            .parse::<usize>()
            .map_err(|_| (400, format!("bad Content-Length '{v}'")))?,
    };
    if length > MAX_BODY_BYTES {
        return Err((413, format!("body over {MAX_BODY_BYTES} bytes refused")));
    }
    request.body.resize(length, 0);
    reader
        .read_exact(&mut request.body)
        .map_err(|e| (400, format!("cannot read the body: {e}")))?;
    Ok(request)
}

fn write_response(mut stream: &TcpStream, r: &Response) -> std::io::Result<()> {
    let mut head = format!("HTTP/1.1 {} {}\r\n", r.status, reason(r.status));
    for (k, v) in &r.headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str(&format!(
        "Content-Length: {}\r\nConnection: close\r\n\r\n",
        r.body.len()
    ));
    stream.write_all(head.as_bytes())?;
    stream.write_all(&r.body)?;
    stream.flush()
}

fn serve_connection(stream: TcpStream, handler: &(dyn Fn(&Request) -> Response + Sync)) {
    // A client that cannot be configured or answered has gone; nothing to report to it.
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(CLIENT_TIMEOUT));
    let _ = stream.set_write_timeout(Some(CLIENT_TIMEOUT));
    let response = match read_request(&stream) {
        Ok(request) => handler(&request),
        Err((status, message)) => Response {
            status,
            headers: vec![("Content-Type".into(), "text/plain; charset=utf-8".into())],
            body: message.into_bytes(),
        },
    };
    let _ = write_response(&stream, &response);
    let _ = stream.shutdown(std::net::Shutdown::Both);
}

/// A listening socket on 127.0.0.1 and its accept thread.
pub struct Listener {
    port: u16,
    thread: JoinHandle<()>,
}

impl Listener {
    /// Binds 127.0.0.1:`port` (0: a free port) and answers every request with `handler`
    /// on a thread of its own, until `stop` is set.
    ///
    /// # Errors
    /// The system's error when the port cannot be bound.
    pub fn start<H>(port: u16, stop: Arc<AtomicBool>, handler: H) -> std::io::Result<Listener>
    where
        H: Fn(&Request) -> Response + Send + Sync + 'static,
    {
        let listener = TcpListener::bind(SocketAddr::from((Ipv4Addr::LOCALHOST, port)))?;
        listener.set_nonblocking(true)?;
        let port = listener.local_addr()?.port();
        let handler = Arc::new(handler);
        let thread = std::thread::spawn(move || {
            while !stop.load(Ordering::SeqCst) {
                match listener.accept() {
                    Ok((stream, _)) => {
                        let h = Arc::clone(&handler);
                        std::thread::spawn(move || serve_connection(stream, &*h));
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        std::thread::sleep(ACCEPT_POLL)
                    }
                    Err(e) => {
                        eprintln!("facefit review: accept failed: {e}");
                        std::thread::sleep(ACCEPT_POLL);
                    }
                }
            }
        });
        Ok(Listener { port, thread })
    }

    /// The bound port.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Waits for the accept loop to end (after the stop flag is set).
    pub fn join(self) {
        // A panicked accept thread has nothing left to clean up.
        let _ = self.thread.join();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(raw: &[u8]) -> String {
        let stop = Arc::new(AtomicBool::new(false));
        let l = Listener::start(0, Arc::clone(&stop), |r: &Request| Response {
            status: 200,
            headers: vec![],
            body: format!("{} {} {}", r.method, r.target, r.body.len()).into_bytes(),
        })
        .unwrap();
        let mut s = TcpStream::connect(("127.0.0.1", l.port())).unwrap();
        s.write_all(raw).unwrap();
        let mut out = String::new();
        s.read_to_string(&mut out).unwrap();
        stop.store(true, Ordering::SeqCst);
        l.join();
        out
    }

    #[test]
    fn a_request_is_answered_once_with_a_length_and_the_connection_closed() {
        let out = roundtrip(b"POST /a?b=1 HTTP/1.1\r\nHost: x\r\nContent-Length: 3\r\n\r\nabc");
        assert!(out.starts_with("HTTP/1.1 200 OK\r\n"), "{out}");
        assert!(out.contains("Content-Length: 13\r\n"), "{out}");
        assert!(out.contains("Connection: close\r\n"), "{out}");
        assert!(out.ends_with("POST /a?b=1 3"), "{out}");
    }

    #[test]
    fn oversized_or_chunked_bodies_and_garbage_are_refused() {
        let big = format!(
            "POST / HTTP/1.1\r\nContent-Length: {}\r\n\r\n",
            MAX_BODY_BYTES + 1
        );
        assert!(roundtrip(big.as_bytes()).starts_with("HTTP/1.1 413"));
        let chunked = b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n";
        assert!(roundtrip(chunked).starts_with("HTTP/1.1 411"));
        assert!(roundtrip(b"nonsense\r\n\r\n").starts_with("HTTP/1.1 400"));
    }
}
