//! Shared set-up of the review tests: the bundled sample subject written into a temporary
//! folder with a detector-like mix of sources, a server on a free port, and a plain HTTP
//! client (raw TCP, so requests go out exactly as written, `../` and all).
#![allow(dead_code)]

use facefit::geometry::View;
use facefit::landmarks::file::{LandmarkFile, Observation, Source};
use facefit::landmarks::scheme::{LandmarkId, Midline};
use facefit::review::security::Token;
use facefit::review::{ReviewConfig, ReviewServer};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The fixed token of the in-process test servers.
pub const TOKEN: &str = "reviewtesttoken0123456789";

/// How long a test waits for a refit: a fit takes under a second here; the machine is
/// shared with other builds.
pub const FIT_WAIT: Duration = Duration::from_secs(90);

/// The golden-ratio step spreads the made-up confidences evenly over their range.
const SPREAD: f64 = 0.618_033_988_749_895;

/// A subject in a temporary folder.
pub struct Subject {
    pub dir: tempfile::TempDir,
    pub landmarks: PathBuf,
}

/// The sample subject (photos and landmark file) with every sixth point manual, pogonion's
/// front point inferred and the rest auto with confidences spread over [0.30, 0.98], as a
/// detector would leave it. `offset` shifts the confidences, for queues.
pub fn sample_subject_in(dir: &Path, offset: f64) -> PathBuf {
    let mut file = facefit::sample::sample_landmarks().unwrap();
    std::fs::create_dir_all(dir).unwrap();
    for f in ["front.png", "side.png"] {
        std::fs::copy(facefit::sample::sample_dir().join(f), dir.join(f)).unwrap();
    }
    let seen: Vec<(LandmarkId, View, facefit::geometry::PixelPoint)> = View::ALL
        .into_iter()
        .flat_map(|v| {
            file.observations_in(v)
                .filter_map(move |(id, o)| o.position().map(|p| (id, v, p)))
                .collect::<Vec<_>>()
        })
        .collect();
    for (i, (id, view, p)) in seen.into_iter().enumerate() {
        let obs = if i % 6 == 0 {
            Observation::manual(p)
        } else if id == LandmarkId::Midline(Midline::Pogonion) && view == View::Front {
            Observation::seen(p, Source::Inferred)
        } else {
            let c = 0.30 + 0.68 * ((i as f64 * SPREAD + offset).fract());
            Observation::auto(p, (c * 100.0).round() / 100.0)
        };
        file.set(id, view, obs);
    }
    let path = dir.join("landmarks.json");
    file.save(&path).unwrap();
    path
}

/// [`sample_subject_in`] a fresh temporary folder.
pub fn sample_subject() -> Subject {
    let dir = tempfile::tempdir().unwrap();
    let landmarks = sample_subject_in(dir.path(), 0.0);
    Subject { dir, landmarks }
}

/// A server on a free port with [`TOKEN`].
pub fn start(subjects: Vec<PathBuf>) -> ReviewServer {
    ReviewServer::start(
        subjects,
        ReviewConfig {
            token: Some(Token::from_text(TOKEN).unwrap()),
            ..ReviewConfig::default()
        },
    )
    .unwrap()
}

/// An HTTP answer.
#[derive(Debug)]
pub struct Answer {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Answer {
    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| panic!("{e}: {}", self.text()))
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }
}

/// Sends one request as written (`target` verbatim) with `Host: 127.0.0.1:port` unless
/// `headers` names another Host, and reads the answer.
pub fn request(
    port: u16,
    method: &str,
    target: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> Answer {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let mut head = format!("{method} {target} HTTP/1.1\r\n");
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("Host")) {
        head.push_str(&format!("Host: 127.0.0.1:{port}\r\n"));
    }
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    head.push_str(&format!(
        "Content-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    ));
    s.write_all(head.as_bytes()).unwrap();
    s.write_all(body).unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).unwrap();
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no header end in {:?}", String::from_utf8_lossy(&raw)));
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|c| c.parse().ok())
        .unwrap();
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_owned(), v.trim().to_owned()))
        .collect();
    Answer {
        status,
        headers,
        body: raw[split + 4..].to_vec(),
    }
}

/// GET with the token in the query.
pub fn get(port: u16, path: &str) -> Answer {
    let sep = if path.contains('?') { '&' } else { '?' };
    request(port, "GET", &format!("{path}{sep}token={TOKEN}"), &[], b"")
}

/// POSTs a JSON edit with the token header and `If-Match: etag`.
pub fn post(port: u16, path: &str, etag: &str, body: &serde_json::Value) -> Answer {
    let tag = format!("\"{etag}\"");
    request(
        port,
        "POST",
        path,
        &[
            ("X-Facefit-Token", TOKEN),
            ("Content-Type", "application/json"),
            ("If-Match", &tag),
        ],
        body.to_string().as_bytes(),
    )
}

/// The subject's state once its refit generation is past `after`.
pub fn state_after_generation(port: u16, index: usize, after: u64) -> serde_json::Value {
    let start = Instant::now();
    loop {
        let s = get(port, &format!("/api/s/{index}/state")).json();
        let g = s["live"]["generation"].as_u64().unwrap();
        if g > after && s["live"]["status"] != "fitting" {
            return s;
        }
        assert!(
            start.elapsed() < FIT_WAIT,
            "no refit within {FIT_WAIT:?}: {s}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The loaded landmark file.
pub fn load(path: &Path) -> LandmarkFile {
    LandmarkFile::load(path).unwrap()
}
