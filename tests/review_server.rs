//! `facefit review` against a running server, over plain HTTP: the guard (token, Host,
//! Origin, paths), saving (manual, atomic, backup, stale saves refused), the live refit,
//! the queue's order, the spoken clip, and the command's URL and Ctrl-C.

// The review tests' shared set-up, a module of each test that uses it (not a test of its own).
#[path = "common/review.rs"]
mod review_common;

use facefit::geometry::{PixelPoint, View};
use facefit::landmarks::file::{Observation, Source};
use facefit::landmarks::scheme::LandmarkId;
use facefit::review::http::{IDLE_TIMEOUT, QUEUE, WORKERS};
use facefit::review::store::{backup_path, etag_of};
use review_common::*;
use serde_json::json;
use std::io::{BufRead, Read};
use std::net::TcpStream;
use std::time::{Duration, Instant};

fn nasion() -> LandmarkId {
    LandmarkId::parse("nasion").unwrap()
}

#[test]
fn a_request_without_the_right_token_is_refused() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    for target in [
        "/".to_string(),
        "/api/s/0/state".to_string(),
        "/api/s/0/photo/front?token=wrongwrongwrongwrong".to_string(),
        format!("/api/s/0/state?token={}x", TOKEN),
    ] {
        let a = request(port, "GET", &target, &[], b"");
        assert_eq!(a.status, 403, "{target}: {}", a.text());
        assert!(a.text().contains("token"), "{}", a.text());
    }
    let a = request(
        port,
        "GET",
        "/api/s/0/state",
        &[("X-Facefit-Token", "nope")],
        b"",
    );
    assert_eq!(a.status, 403);
    assert_eq!(get(port, "/api/s/0/state").status, 200);
    server.stop();
}

#[test]
fn a_foreign_origin_or_host_is_refused_even_with_the_token() {
    let s = sample_subject();
    let before = std::fs::read(&s.landmarks).unwrap();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let target = format!("/api/s/0/state?token={TOKEN}");
    let a = request(
        port,
        "GET",
        &target,
        &[("Origin", "http://evil.example")],
        b"",
    );
    assert_eq!(a.status, 403);
    assert!(a.text().contains("Origin"), "{}", a.text());
    let a = request(port, "GET", &target, &[("Host", "evil.example")], b"");
    assert_eq!(a.status, 403);
    assert!(a.text().contains("Host"), "{}", a.text());
    // DNS rebinding: a foreign name that resolves to 127.0.0.1 arrives with our port.
    let host = format!("rebind.example:{port}");
    assert_eq!(
        request(port, "GET", &target, &[("Host", &host)], b"").status,
        403
    );
    // A cross-site edit changes nothing.
    let etag = etag_of(&before);
    let tag = format!("\"{etag}\"");
    let body =
        json!({"id": "nasion", "view": "front", "observation": {"hidden": true}}).to_string();
    let a = request(
        port,
        "POST",
        "/api/s/0/point",
        &[
            ("X-Facefit-Token", TOKEN),
            ("Origin", "http://evil.example"),
            ("Content-Type", "application/json"),
            ("If-Match", &tag),
        ],
        body.as_bytes(),
    );
    assert_eq!(a.status, 403);
    assert_eq!(std::fs::read(&s.landmarks).unwrap(), before);
    // The page's own origin is fine.
    let own = format!("http://127.0.0.1:{port}");
    assert_eq!(
        request(port, "GET", &target, &[("Origin", &own)], b"").status,
        200
    );
    server.stop();
}

#[test]
fn paths_outside_the_subject_are_refused() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    for path in [
        "/../../etc/passwd",
        "/etc/passwd",
        "/static/../../../../etc/passwd",
        "/api/s/0/photo/../../../../../etc/passwd",
        "/api/s/0/photo/..%2f..%2f..%2fetc%2fpasswd",
        "/api/s/0/render/%2e%2e%2f%2e%2e%2fetc%2fpasswd",
        "/api/s/0/photo/landmarks.json",
        "/api/s/1/photo/front",
        "/static/review.rs",
    ] {
        let a = get(port, path);
        assert!(matches!(a.status, 400 | 403 | 404), "{path}: {}", a.status);
        assert!(!a.text().contains("root:"), "{path} served /etc/passwd");
    }
    server.stop();
}

#[test]
fn only_the_photos_named_in_the_landmark_file_are_served_and_only_from_its_folder() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let a = get(server.port(), "/api/s/0/photo/front");
    assert_eq!(a.status, 200);
    assert_eq!(a.header("Content-Type"), Some("image/png"));
    assert!(a.body == std::fs::read(s.dir.path().join("front.png")).unwrap());
    server.stop();

    // A landmark file naming a photo outside its folder gets nothing served.
    let outer = tempfile::tempdir().unwrap();
    let inner = outer.path().join("subject");
    let path = sample_subject_in(&inner, 0.0);
    std::fs::write(outer.path().join("secret.png"), b"not yours").unwrap();
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace("\"front.png\"", "\"../secret.png\"");
    std::fs::write(&path, text).unwrap();
    let server = start(vec![path]);
    let a = get(server.port(), "/api/s/0/photo/front");
    assert_eq!(a.status, 403, "{}", a.text());
    assert!(a.text().contains("outside"), "{}", a.text());
    server.stop();
}

#[test]
fn a_save_writes_a_manual_point_atomically_and_keeps_the_previous_file() {
    let s = sample_subject();
    let original = std::fs::read(&s.landmarks).unwrap();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let state = get(port, "/api/s/0/state").json();
    let etag = state["etag"].as_str().unwrap().to_owned();
    assert_eq!(etag, etag_of(&original));
    let edit = json!({"id": "nasion", "view": "front", "observation": {"x": 401.25, "y": 360.5}});
    let a = post(port, "/api/s/0/point", &etag, &edit);
    assert_eq!(a.status, 200, "{}", a.text());
    let file = load(&s.landmarks);
    assert_eq!(
        file.observation(nasion(), View::Front),
        Some(&Observation::manual(PixelPoint::new(401.25, 360.5)))
    );
    assert_eq!(std::fs::read(backup_path(&s.landmarks)).unwrap(), original);
    let now = std::fs::read(&s.landmarks).unwrap();
    assert_eq!(a.json()["etag"], etag_of(&now));
    let names: Vec<String> = std::fs::read_dir(s.dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!names.iter().any(|n| n.ends_with(".tmp")), "{names:?}");

    // Hidden, by the operator.
    let etag = a.json()["etag"].as_str().unwrap().to_owned();
    let hide = json!({"id": "nasion", "view": "side", "observation": {"hidden": true}});
    assert_eq!(post(port, "/api/s/0/point", &etag, &hide).status, 200);
    assert_eq!(
        load(&s.landmarks).observation(nasion(), View::Side),
        Some(&Observation::hidden(Source::Manual))
    );
    server.stop();
}

#[test]
fn a_stale_save_from_a_second_tab_is_refused_with_a_message() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let first_tab = get(port, "/api/s/0/state").json()["etag"]
        .as_str()
        .unwrap()
        .to_owned();
    let second_tab = first_tab.clone();
    let edit = json!({"id": "nasion", "view": "front", "observation": {"x": 390.0, "y": 350.0}});
    assert_eq!(post(port, "/api/s/0/point", &first_tab, &edit).status, 200);
    let after_first = std::fs::read(&s.landmarks).unwrap();
    let other = json!({"id": "nasion", "view": "front", "observation": {"x": 420.0, "y": 370.0}});
    let a = post(port, "/api/s/0/point", &second_tab, &other);
    assert_eq!(a.status, 409, "{}", a.text());
    let message = a.json()["error"].as_str().unwrap().to_owned();
    assert!(
        message.contains("changed since this page loaded it"),
        "{message}"
    );
    assert!(message.contains("reload"), "{message}");
    assert_eq!(std::fs::read(&s.landmarks).unwrap(), after_first);

    // Without a version at all, nothing is written either.
    let a = request(
        port,
        "POST",
        "/api/s/0/point",
        &[
            ("X-Facefit-Token", TOKEN),
            ("Content-Type", "application/json"),
        ],
        other.to_string().as_bytes(),
    );
    assert_eq!(a.status, 428);
    assert_eq!(std::fs::read(&s.landmarks).unwrap(), after_first);
    server.stop();
}

#[test]
fn an_edit_the_file_layer_refuses_is_answered_with_its_message_and_not_written() {
    let s = sample_subject();
    let before = std::fs::read(&s.landmarks).unwrap();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let etag = etag_of(&before);
    let off = json!({"id": "nasion", "view": "front", "observation": {"x": 9000.0, "y": 10.0}});
    let a = post(port, "/api/s/0/point", &etag, &off);
    assert_eq!(a.status, 400);
    assert!(a.text().contains("nasion"), "{}", a.text());
    let unknown = json!({"id": "nosetip", "view": "front", "observation": null});
    assert_eq!(post(port, "/api/s/0/point", &etag, &unknown).status, 400);
    assert_eq!(std::fs::read(&s.landmarks).unwrap(), before);
    server.stop();
}

#[test]
fn the_face_is_refitted_and_rerendered_after_a_change() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let first = state_after_generation(port, 0, 0);
    assert_eq!(first["live"]["status"], "ready", "{first}");
    let names: Vec<String> = first["live"]["renders"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap().to_owned())
        .collect();
    assert_eq!(names, ["front", "side", "three_quarter", "happiness"]);
    let before = get(port, "/api/s/0/render/front.png");
    assert_eq!(before.status, 200);
    assert!(before.body.starts_with(b"\x89PNG"));
    assert_eq!(first["guide"]["basis"], "fit");

    // Move the nose tip 12 px down in the front photo: the front render changes.
    let g = first["live"]["generation"].as_u64().unwrap();
    let p = load(&s.landmarks)
        .seen(LandmarkId::parse("pronasale").unwrap(), View::Front)
        .unwrap();
    let edit =
        json!({"id": "pronasale", "view": "front", "observation": {"x": p.x, "y": p.y + 12.0}});
    let etag = first["etag"].as_str().unwrap();
    assert_eq!(post(port, "/api/s/0/point", etag, &edit).status, 200);
    let second = state_after_generation(port, 0, g);
    assert_eq!(second["live"]["status"], "ready", "{second}");
    let after = get(port, "/api/s/0/render/front.png");
    assert_eq!(after.status, 200);
    assert_ne!(after.body, before.body, "the front render did not change");
    server.stop();
}

#[test]
fn a_batch_folder_is_a_queue_with_the_least_confident_subject_first() {
    let dir = tempfile::tempdir().unwrap();
    // a's inferred point is confirmed by hand, so b (which still has one) is less trusted.
    let a = sample_subject_in(&dir.path().join("a"), 0.5);
    let b = sample_subject_in(&dir.path().join("b"), 0.0);
    let mut fa = load(&a);
    let pogonion = LandmarkId::parse("pogonion").unwrap();
    let p = fa.seen(pogonion, View::Front).unwrap();
    fa.set(pogonion, View::Front, Observation::manual(p));
    fa.save(&a).unwrap();
    std::fs::create_dir_all(dir.path().join("empty")).unwrap();
    std::fs::create_dir_all(dir.path().join("broken")).unwrap();
    std::fs::write(dir.path().join("broken/landmarks.json"), b"{").unwrap();
    let least = |p: &std::path::Path| facefit::review::store::least_trust(&load(p));
    let (queue, warnings) = facefit::review::queue(dir.path()).unwrap();
    assert!(least(&b) < least(&a), "{} {}", least(&b), least(&a));
    assert_eq!(queue, vec![b.clone(), a.clone()]);
    assert_eq!(warnings.len(), 1);
    assert!(warnings[0].contains("broken"), "{warnings:?}");

    let server = start(queue);
    let port = server.port();
    let q = get(port, "/api/queue").json();
    assert_eq!(q["subjects"].as_array().unwrap().len(), 2);
    assert_eq!(get(port, "/api/s/1/state").json()["index"], 1);
    assert_eq!(get(port, "/api/s/2/state").status, 404);
    server.stop();
}

#[test]
fn accepting_a_subject_is_saved_in_its_landmark_file() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let etag = get(port, "/api/s/0/state").json()["etag"]
        .as_str()
        .unwrap()
        .to_owned();
    let a = post(port, "/api/s/0/verdict", &etag, &json!({"accepted": true}));
    assert_eq!(a.status, 200, "{}", a.text());
    assert_eq!(a.json()["accepted"], true);
    assert_eq!(load(&s.landmarks).extra()["review"]["accepted"], true);
    server.stop();
}

/// Opens `n` connections that send nothing.
fn idle_connections(port: u16, n: usize) -> Vec<TcpStream> {
    (0..n)
        .map(|_| TcpStream::connect(("127.0.0.1", port)).unwrap())
        .collect()
}

/// How many of `conns` have been answered 503 within `within`, reading what each has sent.
fn refused_within(conns: &[TcpStream], want: usize, within: Duration) -> usize {
    let mut got: Vec<Vec<u8>> = vec![Vec::new(); conns.len()];
    let start = Instant::now();
    loop {
        for (mut c, bytes) in conns.iter().zip(&mut got) {
            c.set_read_timeout(Some(Duration::from_millis(5))).unwrap();
            let mut buf = [0u8; 512];
            if let Ok(n) = c.read(&mut buf) {
                bytes.extend_from_slice(&buf[..n]);
            }
        }
        let refused = got
            .iter()
            .filter(|b| b.starts_with(b"HTTP/1.1 503 Service Unavailable\r\n"))
            .count();
        if refused >= want || start.elapsed() > within {
            return refused;
        }
    }
}

#[test]
fn a_flood_of_idle_connections_is_refused_at_once_and_neither_blocks_serving_nor_stopping() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    // The first refit done, so that stopping below waits for no fit.
    state_after_generation(port, 0, 0);
    let extra = 4;
    let flood = idle_connections(port, WORKERS + QUEUE + extra);

    // The workers and the queue hold at most WORKERS + QUEUE; the rest are answered now,
    // long before an idle connection times out.
    let refused = refused_within(&flood, extra, IDLE_TIMEOUT / 2);
    assert!(refused >= extra, "{refused} of {} refused", flood.len());

    // Once the idle clients go, a normal request is served.
    drop(flood);
    let page = get(port, "/");
    assert_eq!(page.status, 200, "{}", page.text());

    // Stopping shuts idle connections down instead of waiting for them to time out.
    let flood = idle_connections(port, WORKERS + QUEUE + extra);
    refused_within(&flood, extra, IDLE_TIMEOUT / 2);
    let start = Instant::now();
    server.stop();
    assert!(
        start.elapsed() < IDLE_TIMEOUT,
        "stopping took {:?}",
        start.elapsed()
    );
    assert!(TcpStream::connect(("127.0.0.1", port)).is_err());
}

#[test]
fn the_command_prints_a_local_url_and_stops_cleanly_on_ctrl_c() {
    let s = sample_subject();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_facefit"))
        .arg("review")
        .arg(&s.landmarks)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_owned();
    let rest = url.strip_prefix("http://127.0.0.1:").unwrap();
    let (port, query) = rest.split_once('/').unwrap();
    let port: u16 = port.parse().unwrap();
    let token = query.strip_prefix("?token=").unwrap();
    assert_eq!(token.len(), 64, "{token}");
    let page = request(port, "GET", &format!("/?token={token}"), &[], b"");
    assert_eq!(page.status, 200);
    assert!(page.text().contains("facefit review"));
    assert!(page.header("Content-Security-Policy").is_some());

    let status = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let start = Instant::now();
    let code = loop {
        if let Some(code) = child.try_wait().unwrap() {
            break code;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "did not stop on SIGINT"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(code.success(), "{code:?}");
    let mut tail = String::new();
    std::io::Read::read_to_string(&mut out, &mut tail).unwrap();
    assert!(tail.contains("stopped"), "{tail}");
    assert!(std::net::TcpStream::connect(("127.0.0.1", port)).is_err());
}

#[test]
fn a_missing_target_is_a_usage_error_naming_it() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_facefit"))
        .args(["review", "/nonexistent/landmarks.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/landmarks.json"), "{err}");
}

/// Every manual observation of a file, by point and view.
fn manual_of(path: &std::path::Path) -> Vec<(LandmarkId, View, Observation)> {
    load(path).manual_points()
}

#[test]
fn a_redetection_keeps_every_manual_point_saves_the_rest_with_a_backup_and_refits() {
    let s = sample_subject();
    let before = std::fs::read(&s.landmarks).unwrap();
    let manual = manual_of(&s.landmarks);
    assert!(manual.len() > 5, "{manual:?}");
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let first = state_after_generation(port, 0, 0);
    let g = first["live"]["generation"].as_u64().unwrap();
    let a = post(port, "/api/s/0/redetect", &etag_of(&before), &json!({}));
    assert_eq!(a.status, 200, "{}", a.text());
    let answer = a.json();
    let moved = answer["redetect"]["moved"].as_array().unwrap().clone();
    assert!(!moved.is_empty(), "{answer}");
    // Manual points never move, and the answer lists exactly what changed in the file.
    assert_eq!(manual_of(&s.landmarks), manual);
    let old = facefit::landmarks::file::LandmarkFile::from_json_str(
        std::str::from_utf8(&before).unwrap(),
        &s.landmarks,
    )
    .unwrap();
    let now = load(&s.landmarks);
    let changed = View::ALL
        .into_iter()
        .flat_map(|v| LandmarkId::all().map(move |id| (id, v)))
        .filter(|(id, v)| old.observation(*id, *v) != now.observation(*id, *v))
        .count();
    assert_eq!(moved.len(), changed);
    for m in &moved {
        assert_ne!(m["before"]["source"], "manual", "{m}");
    }
    assert_eq!(std::fs::read(backup_path(&s.landmarks)).unwrap(), before);
    assert_eq!(
        answer["etag"],
        etag_of(&std::fs::read(&s.landmarks).unwrap())
    );
    let refitted = state_after_generation(port, 0, g);
    assert_eq!(refitted["live"]["status"], "ready", "{refitted}");
    server.stop();
}

#[test]
fn a_redetection_is_refused_without_the_token_from_a_foreign_origin_or_on_an_old_version() {
    let s = sample_subject();
    let before = std::fs::read(&s.landmarks).unwrap();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let tag = format!("\"{}\"", etag_of(&before));
    let json_type = ("Content-Type", "application/json");
    for (headers, status) in [
        (vec![json_type, ("If-Match", tag.as_str())], 403),
        (
            vec![
                ("X-Facefit-Token", TOKEN),
                ("Origin", "http://evil.example"),
                json_type,
                ("If-Match", tag.as_str()),
            ],
            403,
        ),
        (vec![("X-Facefit-Token", TOKEN), json_type], 428),
    ] {
        for route in ["/api/s/0/redetect", "/api/s/0/points"] {
            let a = request(port, "POST", route, &headers, b"{\"points\": []}");
            assert_eq!(a.status, status, "{route} {headers:?}: {}", a.text());
        }
    }
    let a = post(
        port,
        "/api/s/0/redetect",
        "0123456789abcdef01234567",
        &json!({}),
    );
    assert_eq!(a.status, 409, "{}", a.text());
    assert!(a.text().contains("another tab"), "{}", a.text());
    let a = post(
        port,
        "/api/s/0/redetect",
        &etag_of(&before),
        &json!({"turn": "sideways"}),
    );
    assert_eq!(a.status, 400, "{}", a.text());
    assert_eq!(std::fs::read(&s.landmarks).unwrap(), before);
    assert!(!backup_path(&s.landmarks).exists());
    server.stop();
}

#[test]
fn one_batch_undoes_a_whole_redetection_and_redoes_it() {
    let s = sample_subject();
    let before = load(&s.landmarks);
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let etag = get(port, "/api/s/0/state").json()["etag"]
        .as_str()
        .unwrap()
        .to_owned();
    let a = post(port, "/api/s/0/redetect", &etag, &json!({})).json();
    let detected = load(&s.landmarks);
    let moved = a["redetect"]["moved"].as_array().unwrap();
    let batch = |side: &str| {
        json!({
            "points": moved.iter().map(|m| json!({
                "id": m["id"], "view": m["view"], "observation": m[side]
            })).collect::<Vec<_>>(),
            "facing": a["redetect"][format!("facing_{side}")],
        })
    };
    let undone = post(
        port,
        "/api/s/0/points",
        a["etag"].as_str().unwrap(),
        &batch("before"),
    );
    assert_eq!(undone.status, 200, "{}", undone.text());
    assert_eq!(load(&s.landmarks).points, before.points);
    assert_eq!(load(&s.landmarks).views, before.views);
    let redone = post(
        port,
        "/api/s/0/points",
        undone.json()["etag"].as_str().unwrap(),
        &batch("after"),
    );
    assert_eq!(redone.status, 200, "{}", redone.text());
    assert_eq!(load(&s.landmarks).points, detected.points);
    // A batch that names a field of the view other than its facing is refused.
    let etag = redone.json()["etag"].as_str().unwrap().to_owned();
    let bad = json!({"points": [], "facing": {"image": "../x.png"}});
    assert_eq!(post(port, "/api/s/0/points", &etag, &bad).status, 400);
    server.stop();
}

#[test]
fn flipping_the_side_turns_its_facing_by_hand_renames_its_manual_points_and_undoes() {
    let s = sample_subject();
    let before = load(&s.landmarks);
    let facing = before.facing();
    let manual_side: Vec<_> = manual_of(&s.landmarks)
        .into_iter()
        .filter(|(id, v, _)| *v == View::Side && id.side().is_some())
        .collect();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let etag = get(port, "/api/s/0/state").json()["etag"]
        .as_str()
        .unwrap()
        .to_owned();
    let a = post(port, "/api/s/0/redetect", &etag, &json!({"turn": "flip"}));
    if a.status == 422 {
        // No silhouette read the other way round: said so, and nothing written.
        assert!(a.text().contains("every point is kept"), "{}", a.text());
        assert_eq!(load(&s.landmarks), before);
        server.stop();
        return;
    }
    assert_eq!(a.status, 200, "{}", a.text());
    let a = a.json();
    let now = load(&s.landmarks);
    assert_ne!(now.facing(), facing);
    assert_eq!(a["views"]["side"]["facing_source"], "manual");
    for (id, _, o) in &manual_side {
        assert_eq!(now.observation(id.mirrored(), View::Side), Some(o), "{id}");
    }
    // The turn is undone as one batch, facing included.
    let moved = a["redetect"]["moved"].as_array().unwrap();
    let undo = json!({
        "points": moved.iter().map(|m| json!({"id": m["id"], "view": m["view"], "observation": m["before"]})).collect::<Vec<_>>(),
        "facing": a["redetect"]["facing_before"],
    });
    let u = post(port, "/api/s/0/points", a["etag"].as_str().unwrap(), &undo);
    assert_eq!(u.status, 200, "{}", u.text());
    assert_eq!(load(&s.landmarks), before);
    server.stop();
}

#[test]
fn a_drop_saved_with_a_redetection_keeps_the_dropped_point_moves_the_rest_and_refits() {
    let s = sample_subject();
    let before = std::fs::read(&s.landmarks).unwrap();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let g = state_after_generation(port, 0, 0)["live"]["generation"]
        .as_u64()
        .unwrap();
    let drop = json!({"id": "nasion", "view": "side", "observation": {"x": 231.5, "y": 352.25, "source": "manual"},
                      "then": "redetect"});
    let a = post(port, "/api/s/0/point", &etag_of(&before), &drop);
    assert_eq!(a.status, 200, "{}", a.text());
    let answer = a.json();
    let moved = answer["redetect"]["moved"].as_array().unwrap();
    assert!(!moved.is_empty(), "{answer}");
    assert!(
        moved
            .iter()
            .all(|m| m["id"] != "nasion" || m["view"] != "side"),
        "{answer}"
    );
    let now = load(&s.landmarks);
    assert_eq!(
        now.observation(nasion(), View::Side),
        Some(&Observation::manual(PixelPoint::new(231.5, 352.25)))
    );
    // Two saves, each with its backup: the backup is the file with the drop alone.
    let backup = load(&backup_path(&s.landmarks));
    assert_eq!(
        backup.observation(nasion(), View::Side),
        now.observation(nasion(), View::Side)
    );
    assert_ne!(std::fs::read(backup_path(&s.landmarks)).unwrap(), before);
    assert_eq!(
        answer["etag"],
        etag_of(&std::fs::read(&s.landmarks).unwrap())
    );
    let refitted = state_after_generation(port, 0, g);
    assert_eq!(refitted["live"]["status"], "ready", "{refitted}");
    server.stop();
}

#[test]
fn a_redetection_that_finds_no_face_keeps_every_point_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("landmarks.json");
    // A grey wall in both photos, with points an earlier session left.
    for f in ["front.png", "side.png"] {
        image::RgbImage::from_pixel(200, 250, image::Rgb([128, 128, 128]))
            .save(dir.path().join(f))
            .unwrap();
    }
    let text = json!({
        "format": "facefit-landmarks", "version": 1, "scheme": "facefit-22", "subject": "wall",
        "views": {
            "front": {"image": "front.png", "width": 200, "height": 250},
            "side": {"image": "side.png", "width": 200, "height": 250, "facing": "left"}
        },
        "points": {
            "pronasale": {"front": {"x": 100.0, "y": 120.0, "source": "auto", "confidence": 0.2},
                          "side": {"x": 40.0, "y": 120.0, "source": "manual"}},
            "nasion": {"front": {"x": 100.0, "y": 90.0, "source": "auto", "confidence": 0.3}}
        }
    });
    std::fs::write(&path, text.to_string()).unwrap();
    let before = std::fs::read(&path).unwrap();
    let server = start(vec![path.clone()]);
    let port = server.port();
    let a = post(port, "/api/s/0/redetect", &etag_of(&before), &json!({}));
    assert_eq!(a.status, 422, "{}", a.text());
    assert!(
        a.text().contains("no face") && a.text().contains("every point is kept"),
        "{}",
        a.text()
    );
    assert_eq!(std::fs::read(&path).unwrap(), before);
    // A drop re-detected there is saved all the same, and the answer says why nothing else
    // moved.
    let drop = json!({"id": "nasion", "view": "side", "observation": {"x": 45.0, "y": 95.0, "source": "manual"},
                      "then": "redetect"});
    let a = post(port, "/api/s/0/point", &etag_of(&before), &drop);
    assert_eq!(a.status, 200, "{}", a.text());
    let error = a.json()["redetect_error"]
        .as_str()
        .unwrap_or_default()
        .to_owned();
    assert!(error.contains("no face"), "{}", a.text());
    assert_eq!(
        load(&path).observation(nasion(), View::Side),
        Some(&Observation::manual(PixelPoint::new(45.0, 95.0)))
    );
    server.stop();
}

#[test]
fn the_points_list_puts_hidden_points_after_seen_ones_and_offers_missing_points_at_their_prior() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let state = get(port, "/api/s/0/state").json();
    let etag = state["etag"].as_str().unwrap().to_owned();
    // Remove the front nose tip: the page offers it again near where it was.
    let nose = LandmarkId::parse("pronasale").unwrap();
    let was = load(&s.landmarks).seen(nose, View::Front).unwrap();
    let gone = json!({"id": "pronasale", "view": "front", "observation": null});
    let a = post(port, "/api/s/0/point", &etag, &gone);
    assert_eq!(a.status, 200, "{}", a.text());
    let hide = json!({"id": "nasion", "view": "front", "observation": {"hidden": true}});
    let a = post(
        port,
        "/api/s/0/point",
        a.json()["etag"].as_str().unwrap(),
        &hide,
    )
    .json();
    let hidden: Vec<bool> = a["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["hidden"].as_bool().unwrap())
        .collect();
    let first_hidden = hidden.iter().position(|h| *h).unwrap();
    assert!(hidden[first_hidden..].iter().all(|h| *h), "{hidden:?}");
    let offered = a["missing"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["id"] == "pronasale" && m["view"] == "front")
        .unwrap_or_else(|| panic!("{}", a["missing"]))
        .clone();
    let at = PixelPoint::new(
        offered["x"].as_f64().unwrap(),
        offered["y"].as_f64().unwrap(),
    );
    // The sample's photos are 1000 px high; the generic face through the other 34 points
    // puts the nose tip within 3% of that.
    assert!(at.distance(was) < 30.0, "{at:?} vs {was:?}");
    assert!(!a["missing"]
        .as_array()
        .unwrap()
        .iter()
        .any(|m| m["id"] == "nasion" && m["view"] == "front"));
    server.stop();
}

/// The frames of a GIF, composed, as RGBA images.
fn gif_frames(gif: &[u8]) -> Vec<image::RgbaImage> {
    use image::AnimationDecoder;
    image::codecs::gif::GifDecoder::new(std::io::Cursor::new(gif))
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap()
        .into_iter()
        .map(|f| f.into_buffer())
        .collect()
}

/// The largest mean difference from the first frame, over the frames, within the box of
/// `frames`' picture spanning the shares `x` and `y` of its width and height.
fn largest_change_in(frames: &[image::RgbaImage], x: (f64, f64), y: (f64, f64)) -> f64 {
    let (w, h) = frames[0].dimensions();
    let span = |(a, b): (f64, f64), n: u32| (a * f64::from(n)) as u32..(b * f64::from(n)) as u32;
    let (xs, ys) = (span(x, w), span(y, h));
    let pixels = f64::from(xs.len() as u32 * ys.len() as u32);
    frames
        .iter()
        .map(|f| {
            let mut sum = 0.0;
            for v in ys.clone() {
                for u in xs.clone() {
                    let (p, q) = (frames[0].get_pixel(u, v).0, f.get_pixel(u, v).0);
                    sum += (0..3).map(|c| f64::from(p[c].abs_diff(q[c]))).sum::<f64>() / 3.0;
                }
            }
            sum / pixels
        })
        .fold(0.0, f64::max)
}

/// Whether the state says the subject's clip is rendered.
fn speech_cached(state: &serde_json::Value) -> bool {
    state["live"]["speech_cached"].as_bool().unwrap()
}

#[test]
fn the_speech_clip_is_rendered_when_asked_once_per_fit_and_moves_the_mouth() {
    let s = sample_subject();
    let server = start(vec![s.landmarks.clone()]);
    let port = server.port();
    let first = state_after_generation(port, 0, 0);
    assert_eq!(first["live"]["status"], "ready", "{first}");
    assert!(!speech_cached(&first), "the fit rendered no clip");

    let clip = get(port, "/api/s/0/speech.gif");
    assert_eq!(clip.status, 200, "{}", clip.text());
    assert_eq!(clip.header("Content-Type"), Some("image/gif"));
    let timing = clip.header("Server-Timing").unwrap_or_default().to_owned();
    assert!(timing.contains("rendered"), "{timing}");
    println!("first request: {timing}, {} KiB", clip.body.len() / 1024);
    let frames = gif_frames(&clip.body);
    assert!(frames.len() > 25, "{} frames", frames.len());
    assert!(frames.iter().all(|f| f.dimensions() == (240, 300)));
    // The lips and jaw move; the forehead and hair above the brows stay (but for the
    // palette's noise: each frame has its own).
    let mouth = largest_change_in(&frames, (0.35, 0.65), (0.62, 0.82));
    let forehead = largest_change_in(&frames, (0.3, 0.7), (0.08, 0.25));
    assert!(
        mouth > 10.0 && forehead < 3.0,
        "mouth {mouth:.1}, forehead {forehead:.1}"
    );

    let again = get(port, "/api/s/0/speech.gif");
    assert!(again.header("Server-Timing").unwrap().contains("cached"));
    assert!(again.body == clip.body, "the same fit speaks the same clip");
    assert!(speech_cached(&get(port, "/api/s/0/state").json()));

    // A change refits without a clip; the next request renders the new fit's.
    let g = first["live"]["generation"].as_u64().unwrap();
    let p = load(&s.landmarks)
        .seen(LandmarkId::parse("stomion").unwrap(), View::Front)
        .unwrap();
    let edit =
        json!({"id": "stomion", "view": "front", "observation": {"x": p.x, "y": p.y + 10.0}});
    let etag = first["etag"].as_str().unwrap();
    assert_eq!(post(port, "/api/s/0/point", etag, &edit).status, 200);
    let second = state_after_generation(port, 0, g);
    assert_eq!(second["live"]["status"], "ready", "{second}");
    assert!(!speech_cached(&second), "the refit rendered no clip");
    let refitted = get(port, "/api/s/0/speech.gif");
    assert!(refitted
        .header("Server-Timing")
        .unwrap()
        .contains("rendered"));
    assert!(
        refitted.body != clip.body,
        "the new fit speaks its own clip"
    );
    server.stop();
}

#[test]
fn a_subject_without_a_fitted_face_is_refused_the_speech_clip_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let opened = sample_subject_in(&dir.path().join("a"), 0.0);
    let unopened = sample_subject_in(&dir.path().join("b"), 0.5);
    // Two points cannot be fitted.
    let broken = sample_subject_in(&dir.path().join("c"), 0.9);
    let mut file = load(&broken);
    let keep: Vec<LandmarkId> = file.points.keys().take(2).copied().collect();
    file.points.retain(|id, _| keep.contains(id));
    file.save(&broken).unwrap();
    let server = start(vec![opened, unopened, broken]);
    let port = server.port();

    let never = get(port, "/api/s/1/speech.gif");
    assert_eq!(never.status, 409);
    let why = never.json()["error"].as_str().unwrap().to_owned();
    assert!(why.contains("no fitted face"), "{why}");
    // The refusal started the fit: once it is done the clip is there.
    state_after_generation(port, 1, 0);
    assert_eq!(get(port, "/api/s/1/speech.gif").status, 200);

    let failed = state_after_generation(port, 2, 0);
    assert_eq!(failed["live"]["status"], "failed", "{failed}");
    let refused = get(port, "/api/s/2/speech.gif");
    assert_eq!(refused.status, 409);
    let why = refused.json()["error"].as_str().unwrap().to_owned();
    assert!(why.contains("the fit failed"), "{why}");
    server.stop();
}
