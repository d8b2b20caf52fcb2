//! `facefit review`: the operator's review page. facefit serves a small page on
//! 127.0.0.1 that shows a subject's two photos with every landmark as a draggable pin,
//! writes each correction straight into the landmark file as a `manual` point, and refits
//! and re-renders the face after every change, so the operator sees what a correction does
//! to the model. Pointed at a batch's output folder it serves a queue of subjects, the
//! least confident first.
//!
//! Why a local web page rather than a desktop GUI: the browser already gives zoom, pan,
//! dragging and keyboard handling on every platform, and the whole user interface is four
//! plain files in `templates/review/` (HTML, CSS, JS, an SVG icon) compiled into the
//! binary, with nothing downloaded at run time. The server ([`http`]) is plain std::net
//! with a few worker threads: an operator is one person and requests are small; saves are
//! serialised by one lock so each is a simple read-check-write, and the slow part,
//! refitting, runs on its own worker thread ([`live`]); the spoken clip of the fitted face
//! ([`speech`]) is rendered only when the page asks, and gives way to refits. A
//! re-detection ([`redetect`]) is a save too: it holds the same lock, so a drop that
//! arrives while one runs waits for it and is then refused as stale, never interleaved.
//!
//! Safety ([`security`]): the socket is bound to 127.0.0.1 only, every request needs the
//! random token printed in the URL, foreign `Host` and `Origin` headers are refused, and
//! files are only ever served by route name (a view's photo as named in the landmark file,
//! a render), never by a path taken from the request. Saving is in [`store`].

pub mod http;
pub mod live;
pub mod photos;
pub mod redetect;
mod routes;
pub mod security;
pub mod speech;
pub mod store;

use crate::anim::expression::ExpressionSet;
use crate::error::{Error, Result};
use crate::model::generic::bundled_generic;
use live::{refit, LiveConfig, LiveResult};
use security::Token;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// The name of a subject's landmark file in a batch output folder.
pub const LANDMARKS_FILE: &str = "landmarks.json";

/// How often the server and worker threads look at the stop flag: short enough that Ctrl-C
/// feels immediate, long enough to cost nothing while idle.
const POLL: Duration = Duration::from_millis(100);

/// Settings of a review session.
#[derive(Clone, Debug, Default)]
pub struct ReviewConfig {
    /// Port on 127.0.0.1; 0 (the default) takes a free one.
    pub port: u16,
    /// The session token; `None` (the default) draws a fresh random one.
    pub token: Option<Token>,
    /// The live refit and renders.
    pub live: LiveConfig,
    /// The detector the page's re-detections run (`facefit detect`'s defaults).
    pub detect: crate::detect::DetectConfig,
}

/// The subjects a review target holds, the least confident first (ties by path), and a
/// warning for every landmark file that could not be read (it is left out of the queue).
///
/// A file is a queue of one. A folder contributes its own `landmarks.json` and that of
/// every immediate subfolder (a batch output folder has one folder per subject).
///
/// # Errors
/// [`Error::Io`] when the folder cannot be listed; [`Error::Setting`] when the target does
/// not exist or holds no readable landmark file.
pub fn queue(target: &Path) -> Result<(Vec<PathBuf>, Vec<String>)> {
    let candidates = if target.is_file() {
        vec![target.to_path_buf()]
    } else if target.is_dir() {
        let mut found = Vec::new();
        let own = target.join(LANDMARKS_FILE);
        if own.is_file() {
            found.push(own);
        }
        let mut subdirs: Vec<PathBuf> = std::fs::read_dir(target)
            .map_err(|e| Error::io(target, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        subdirs.sort();
        found.extend(
            subdirs
                .into_iter()
                .map(|d| d.join(LANDMARKS_FILE))
                .filter(|p| p.is_file()),
        );
        found
    } else {
        return Err(Error::Setting(format!(
            "{}: no such landmark file or folder",
            target.display()
        )));
    };
    let mut rated = Vec::new();
    let mut warnings = Vec::new();
    for path in candidates {
        match store::load(&path) {
            Ok(l) => rated.push((store::least_trust(&l.file), path)),
            Err(e) => warnings.push(format!("left out of the queue: {e}")),
        }
    }
    if rated.is_empty() {
        return Err(Error::Setting(format!(
            "{}: no readable {LANDMARKS_FILE} to review{}",
            target.display(),
            warnings
                .first()
                .map(|w| format!(" ({w})"))
                .unwrap_or_default()
        )));
    }
    rated.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    Ok((rated.into_iter().map(|(_, p)| p).collect(), warnings))
}

/// The live state of one subject.
#[derive(Debug, Default)]
struct LiveState {
    /// Refits asked for so far.
    requested: u64,
    /// The `requested` count the latest finished refit started from.
    done: u64,
    /// Finished refits, successful or not: the page reloads renders when it changes.
    generation: u64,
    /// The latest successful refit.
    result: Option<Arc<LiveResult>>,
    /// Why the latest refit failed, if it did.
    error: Option<String>,
}

/// One subject of the queue.
#[derive(Debug)]
struct Subject {
    path: PathBuf,
    live: Mutex<LiveState>,
}

/// What the request thread and the worker share.
struct Shared {
    subjects: Vec<Subject>,
    token: Token,
    port: u16,
    live: LiveConfig,
    detect: crate::detect::DetectConfig,
    /// The generic face: the fitter's start, the detector's prior.
    generic: Arc<crate::model::FaceModel>,
    refits: Mutex<mpsc::Sender<usize>>,
    /// Held across a save's read-check-write, so two requests cannot interleave them.
    saving: Mutex<()>,
    /// The decoded photos of the latest subjects, shared by refits and re-detections.
    photos: photos::PhotoCache,
    /// The latest subjects' fitted faces and spoken clips.
    clips: speech::ClipCache,
    /// Set while the worker refits: a clip being rendered waits between frames.
    fitting: AtomicBool,
}

/// Locks a mutex, recovering the data when another thread panicked while holding it (the
/// state is plain counters and results, always consistent between statements).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    /// Asks the worker to refit subject `index`.
    fn request_refit(&self, index: usize) {
        if let Some(s) = self.subjects.get(index) {
            lock(&s.live).requested += 1;
            // The worker only hangs up when the server stops; a lost request is moot then.
            let _ = lock(&self.refits).send(index);
        }
    }

    /// Returns once no refit runs: a clip calls it before every frame, so a refit never
    /// shares the cores with more than one frame of it.
    fn wait_for_refit(&self) {
        while self.fitting.load(Ordering::SeqCst) {
            std::thread::sleep(CLIP_YIELD);
        }
    }
}

/// How often a clip waiting for a refit looks again: a refit takes a few hundred
/// milliseconds, so this costs the clip little and the refit nothing.
const CLIP_YIELD: Duration = Duration::from_millis(5);

/// Marks a refit as running for as long as it lives, even if the refit panics.
struct Fitting<'a>(&'a AtomicBool);

impl<'a> Fitting<'a> {
    fn start(flag: &'a AtomicBool) -> Fitting<'a> {
        flag.store(true, Ordering::SeqCst);
        Fitting(flag)
    }
}

impl Drop for Fitting<'_> {
    fn drop(&mut self) {
        self.0.store(false, Ordering::SeqCst);
    }
}

/// A running review server.
pub struct ReviewServer {
    url: String,
    port: u16,
    stop: Arc<AtomicBool>,
    listener: Option<http::Listener>,
    worker: Option<JoinHandle<()>>,
}

impl ReviewServer {
    /// Binds 127.0.0.1, starts serving `subjects` (landmark files, in queue order) and
    /// starts the first subject's refit.
    ///
    /// # Errors
    /// [`Error::Setting`] when the port is taken, there are no subjects, the expression is
    /// unknown or no token can be drawn; errors of the bundled model and expressions.
    pub fn start(subjects: Vec<PathBuf>, config: ReviewConfig) -> Result<ReviewServer> {
        if subjects.is_empty() {
            return Err(Error::Setting("nothing to review".into()));
        }
        let generic = Arc::new(bundled_generic()?);
        let expressions = ExpressionSet::bundled()?;
        expressions.get(&config.live.expression)?;
        let clips = speech::ClipCache::new()?;
        let token = match config.token {
            Some(t) => t,
            None => Token::generate()?,
        };
        let (tx, rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let subjects: Vec<Subject> = subjects
            .into_iter()
            .map(|path| Subject {
                path,
                live: Mutex::new(LiveState::default()),
            })
            .collect();
        // The guard needs the port, known only once bound: requests in the instant between
        // binding and filling this cell are told to retry.
        let shared_cell: Arc<std::sync::OnceLock<Arc<Shared>>> =
            Arc::new(std::sync::OnceLock::new());
        let listener = {
            let cell = Arc::clone(&shared_cell);
            http::Listener::start(config.port, Arc::clone(&stop), move |request| {
                match cell.get() {
                    Some(shared) => routes::handle(shared, request),
                    None => routes::not_ready(),
                }
            })
            .map_err(|e| {
                Error::Setting(format!("cannot listen on 127.0.0.1:{}: {e}", config.port))
            })?
        };
        let port = listener.port();
        let shared = Arc::new(Shared {
            subjects,
            token,
            port,
            live: config.live,
            detect: config.detect,
            generic: Arc::clone(&generic),
            refits: Mutex::new(tx),
            saving: Mutex::new(()),
            photos: photos::PhotoCache::new(),
            clips,
            fitting: AtomicBool::new(false),
        });
        let _ = shared_cell.set(Arc::clone(&shared));
        let worker = {
            let (shared, stop) = (Arc::clone(&shared), Arc::clone(&stop));
            std::thread::spawn(move || refit_worker(&shared, &rx, &stop, &generic, &expressions))
        };
        shared.request_refit(0);
        Ok(ReviewServer {
            url: format!("http://127.0.0.1:{port}/?token={}", shared.token.as_str()),
            port,
            stop,
            listener: Some(listener),
            worker: Some(worker),
        })
    }

    /// The page's URL, token included.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The port bound on 127.0.0.1.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// A flag that stops the server when set (for a Ctrl-C handler).
    pub fn stop_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.stop)
    }

    /// Blocks until the stop flag is set, then stops.
    pub fn wait(self) {
        while !self.stop.load(Ordering::SeqCst) {
            std::thread::sleep(POLL);
        }
        self.stop();
    }

    /// Stops serving and waits for the threads (a refit in progress finishes first).
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(l) = self.listener.take() {
            l.join();
        }
        if let Some(w) = self.worker.take() {
            // A panicked worker has nothing left to clean up.
            let _ = w.join();
        }
    }
}

/// Refits subjects as asked, coalescing requests that queued up during a fit.
fn refit_worker(
    shared: &Shared,
    rx: &mpsc::Receiver<usize>,
    stop: &AtomicBool,
    generic: &crate::model::FaceModel,
    expressions: &ExpressionSet,
) {
    while !stop.load(Ordering::SeqCst) {
        let first = match rx.recv_timeout(POLL) {
            Ok(i) => i,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let mut pending = BTreeSet::from([first]);
        pending.extend(rx.try_iter());
        for index in pending {
            let Some(subject) = shared.subjects.get(index) else {
                continue;
            };
            let target = lock(&subject.live).requested;
            let outcome = {
                let _running = Fitting::start(&shared.fitting);
                refit(
                    generic,
                    expressions,
                    &subject.path,
                    &shared.live,
                    &shared.photos,
                )
            };
            let mut live = lock(&subject.live);
            live.done = target;
            live.generation += 1;
            match outcome {
                Ok((r, face)) => {
                    live.result = Some(Arc::new(r));
                    live.error = None;
                    // Under the live lock, so whoever sees this result finds its face.
                    shared.clips.offer(index, Arc::new(face));
                }
                Err(e) => live.error = Some(e.to_string()),
            }
        }
    }
}
