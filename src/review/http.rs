//! A minimal HTTP/1.1 server for the review page: a blocking accept feeds a few worker
//! threads through a bounded queue, one request per connection (`Connection: close`),
//! bodies only with `Content-Length`.
//!
//! Why not a server crate: tiny_http 0.12 lost the wake-up of its pool when a browser's
//! connections arrived together, and renders hung; the page needs very little of HTTP, so
//! std::net and a std channel (which cannot lose a wake-up) do it. Everything is bounded:
//! header and body size, the time a client may take, the threads and the queue (a
//! connection beyond them is answered 503 at once), so no client can exhaust the server.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{Ipv4Addr, Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// Largest request head (request line and headers) accepted: browsers send 1-2 KiB.
const MAX_HEAD_BYTES: usize = 16 * 1024;
/// Largest request body accepted: an edit is a few hundred bytes; 64 KiB leaves room for
/// anything legitimate and stops a runaway upload.
pub const MAX_BODY_BYTES: usize = 64 * 1024;
/// Connections served at once: a browser opens about six to one host, eight leave room
/// for a second tab, and a flood of connections cannot start a thread each.
pub const WORKERS: usize = 8;
/// Accepted connections waiting for a free worker; a connection beyond the workers and
/// this queue is answered 503 at once instead of waiting unseen.
pub const QUEUE: usize = 16;
/// How long a client may stay silent while sending its request: a local browser needs
/// milliseconds, this frees the worker held by an idle or stuck connection.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(5);
/// How long a client may take to read the answer (a render is a few hundred KiB).
const WRITE_TIMEOUT: Duration = Duration::from_secs(15);
/// How long the accept thread may spend writing a 503: it is under 200 bytes, so it fits
/// the socket's buffer; the bound only keeps the accept thread from ever stalling on it.
const REFUSAL_TIMEOUT: Duration = Duration::from_millis(100);
/// The first pause after a failed accept (e.g. out of file descriptors): it doubles on
/// every failure in a row up to [`ACCEPT_BACKOFF_MAX`], so a lasting failure costs nothing.
const ACCEPT_BACKOFF_FIRST: Duration = Duration::from_millis(5);
/// The longest pause between failed accepts: also the longest a stop waits for them.
const ACCEPT_BACKOFF_MAX: Duration = Duration::from_millis(500);
/// How long the stop path waits for its wake-up connection to the listener.
const WAKE_TIMEOUT: Duration = Duration::from_secs(1);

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
        503 => "Service Unavailable",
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
    refuse_duplicates(&headers)?;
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

/// Headers that must come once: given twice, which copy counts depends on the reader
/// (a proxy may take the last, this server the first), the ground of request smuggling and
/// of slipping a second `Host` past the Host check.
const SINGLE_HEADERS: [&str; 3] = ["Host", "Content-Length", "Transfer-Encoding"];

/// Refuses a request carrying any of [`SINGLE_HEADERS`] more than once.
fn refuse_duplicates(headers: &[(String, String)]) -> Result<(), ReadError> {
    for name in SINGLE_HEADERS {
        if headers
            .iter()
            .filter(|(k, _)| k.eq_ignore_ascii_case(name))
            .count()
            > 1
        {
            return Err((400, format!("the {name} header is given more than once")));
        }
    }
    Ok(())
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

fn serve_connection(stream: &TcpStream, handler: &(dyn Fn(&Request) -> Response + Sync)) {
    // A client that cannot be configured or answered has gone; nothing to report to it.
    let _ = stream.set_read_timeout(Some(IDLE_TIMEOUT));
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    let response = match read_request(stream) {
        Ok(request) => handler(&request),
        Err((status, message)) => plain(status, message),
    };
    let _ = write_response(stream, &response);
    let _ = stream.shutdown(Shutdown::Both);
}

/// An answer of the server itself (not of the handler), as plain text.
fn plain(status: u16, message: String) -> Response {
    Response {
        status,
        headers: vec![("Content-Type".into(), "text/plain; charset=utf-8".into())],
        body: message.into_bytes(),
    }
}

/// Answers a connection that neither a worker nor the queue can take: 503, retry soon.
fn refuse(stream: &TcpStream) {
    let mut busy = plain(503, "busy: too many connections; retry".into());
    busy.headers.push(("Retry-After".into(), "1".into()));
    // As in `serve_connection`: a client that cannot be answered has gone.
    let _ = stream.set_write_timeout(Some(REFUSAL_TIMEOUT));
    let _ = write_response(stream, &busy);
    let _ = stream.shutdown(Shutdown::Both);
}

/// Locks a mutex, recovering the data when another thread panicked while holding it (a
/// queue end or a list of sockets, consistent between statements).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The connection each worker is serving, so that stopping can shut them down rather than
/// wait for idle clients to time out.
struct Serving(Mutex<Vec<Option<TcpStream>>>);

impl Serving {
    /// Records that worker `slot` serves `stream`; false when the server is stopping (the
    /// connection is then dropped unserved). Checked after recording, under the same order
    /// as [`Serving::shut_all`], so a connection is either seen there or not served.
    fn enter(&self, slot: usize, stream: &TcpStream, stop: &AtomicBool) -> bool {
        lock(&self.0)[slot] = stream.try_clone().ok();
        !stop.load(Ordering::SeqCst)
    }

    /// Worker `slot` is done with its connection.
    fn leave(&self, slot: usize) {
        lock(&self.0)[slot] = None;
    }

    /// Shuts down every connection being served: blocked reads and writes return at once.
    fn shut_all(&self) {
        for s in lock(&self.0).iter().flatten() {
            let _ = s.shutdown(Shutdown::Both);
        }
    }
}

/// One worker: serves queued connections until the queue's sender is gone.
fn work(
    slot: usize,
    queue: &Mutex<Receiver<TcpStream>>,
    serving: &Serving,
    stop: &AtomicBool,
    handler: &(dyn Fn(&Request) -> Response + Sync),
) {
    loop {
        // The lock is released before serving: only the wait for a connection is shared.
        let next = lock(queue).recv();
        let Ok(stream) = next else {
            return;
        };
        if serving.enter(slot, &stream, stop) {
            // A handler that panics loses its connection, not the worker: the pool keeps
            // its size. The panic has been reported on stderr by the panic hook.
            let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                serve_connection(&stream, handler)
            }));
        }
        serving.leave(slot);
    }
}

/// Accepts connections until `stop` is set, handing each to the workers or refusing it.
/// A failed accept pauses, doubling the pause while failures last, and is logged once
/// per run of failures.
fn accept_loop(listener: &TcpListener, queue: &SyncSender<TcpStream>, stop: &AtomicBool) {
    let mut backoff: Option<Duration> = None;
    while !stop.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((stream, _)) => {
                backoff = None;
                if stop.load(Ordering::SeqCst) {
                    break;
                }
                match queue.try_send(stream) {
                    Ok(()) => {}
                    Err(TrySendError::Full(stream)) => refuse(&stream),
                    Err(TrySendError::Disconnected(_)) => break,
                }
            }
            Err(e) => {
                let pause = match backoff {
                    None => {
                        eprintln!("facefit review: accept failed: {e} (retrying)");
                        ACCEPT_BACKOFF_FIRST
                    }
                    Some(p) => (p * 2).min(ACCEPT_BACKOFF_MAX),
                };
                backoff = Some(pause);
                std::thread::sleep(pause);
            }
        }
    }
}

/// A listening socket on 127.0.0.1, its accept thread and its workers.
pub struct Listener {
    port: u16,
    stop: Arc<AtomicBool>,
    accept: JoinHandle<()>,
    workers: Vec<JoinHandle<()>>,
    serving: Arc<Serving>,
}

impl Listener {
    /// Binds 127.0.0.1:`port` (0: a free port) and answers every request with `handler`
    /// on one of [`WORKERS`] threads, until `stop` is set and [`Listener::join`] called.
    ///
    /// # Errors
    /// The system's error when the port cannot be bound or a thread cannot be started.
    pub fn start<H>(port: u16, stop: Arc<AtomicBool>, handler: H) -> std::io::Result<Listener>
    where
        H: Fn(&Request) -> Response + Send + Sync + 'static,
    {
        let listener = TcpListener::bind(SocketAddr::from((Ipv4Addr::LOCALHOST, port)))?;
        let port = listener.local_addr()?.port();
        let handler = Arc::new(handler);
        let (tx, rx) = mpsc::sync_channel::<TcpStream>(QUEUE);
        let rx = Arc::new(Mutex::new(rx));
        let serving = Arc::new(Serving(Mutex::new(
            std::iter::repeat_with(|| None).take(WORKERS).collect(),
        )));
        let mut workers = Vec::with_capacity(WORKERS);
        for slot in 0..WORKERS {
            let (rx, serving, stop) = (Arc::clone(&rx), Arc::clone(&serving), Arc::clone(&stop));
            let handler = Arc::clone(&handler);
            workers.push(
                std::thread::Builder::new()
                    .name(format!("review-http-{slot}"))
                    .spawn(move || work(slot, &rx, &serving, &stop, &*handler))?,
            );
        }
        let accept = {
            let stop = Arc::clone(&stop);
            std::thread::Builder::new()
                .name("review-accept".into())
                .spawn(move || accept_loop(&listener, &tx, &stop))?
        };
        Ok(Listener {
            port,
            stop,
            accept,
            workers,
            serving,
        })
    }

    /// The bound port.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Stops serving and waits for the threads: sets the stop flag (if the caller has not),
    /// wakes the blocking accept with one connection of its own, shuts down the
    /// connections being served and drops the queued ones unserved.
    pub fn join(self) {
        self.stop.store(true, Ordering::SeqCst);
        // When the wake-up cannot connect, the accept loop is failing and sees the flag
        // after its pause.
        let _ = TcpStream::connect_timeout(
            &SocketAddr::from((Ipv4Addr::LOCALHOST, self.port)),
            WAKE_TIMEOUT,
        );
        // A panicked thread has nothing left to clean up.
        let _ = self.accept.join();
        self.serving.shut_all();
        for w in self.workers {
            let _ = w.join();
        }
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

    #[test]
    fn a_host_or_content_length_given_twice_is_refused() {
        let host = roundtrip(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nhost: evil.example\r\n\r\n");
        assert!(host.starts_with("HTTP/1.1 400"), "{host}");
        assert!(
            host.contains("Host header is given more than once"),
            "{host}"
        );
        let length =
            roundtrip(b"POST / HTTP/1.1\r\nContent-Length: 3\r\nContent-Length: 0\r\n\r\nabc");
        assert!(length.starts_with("HTTP/1.1 400"), "{length}");
    }
}
