//! `facefit review landmarks.json` (or a batch output folder): serves the operator's review
//! page on 127.0.0.1, prints its URL and serves until Ctrl-C.

use crate::error::{Error, Result};
use crate::review::live::LiveConfig;
use crate::review::{queue, ReviewConfig, ReviewServer};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

/// Flags of `facefit review`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  facefit review photos/s001/landmarks.json\n  facefit review out/batch --port 8765\n\nPrints a URL with a one-time token; open it in a browser on this machine. Every change\nis saved at once as a manual point (the previous file kept as landmarks.json.bak) and\nthe face is refitted and re-rendered. A folder is reviewed as a queue, the least\nconfident subject first. Ctrl-C stops."
)]
pub struct ReviewArgs {
    /// A landmark file, or a folder holding one per subject folder (a batch's output).
    target: PathBuf,
    /// Port on 127.0.0.1 (0 takes a free one).
    #[arg(long, default_value_t = 0)]
    port: u16,
    /// Texture atlas size of the live refit, texels.
    #[arg(long, default_value_t = crate::review::live::LIVE_TEXTURE_SIZE)]
    texture_size: u32,
    /// The expression rendered beside the neutral views.
    #[arg(long, default_value = "happiness")]
    expression: String,
}

/// Validated settings of `facefit review`.
#[derive(Debug)]
pub struct ReviewSettings {
    /// The landmark files, in queue order.
    pub subjects: Vec<PathBuf>,
    /// Files left out of the queue, and why.
    pub warnings: Vec<String>,
    /// The server's settings.
    pub config: ReviewConfig,
}

impl ReviewArgs {
    /// Checks the flags and finds the subjects.
    ///
    /// # Errors
    /// [`Error::Setting`] for a missing target, an empty folder, a bad texture size or an
    /// unknown expression.
    pub fn settings(self) -> Result<ReviewSettings> {
        let mut live = LiveConfig::default();
        live.fit.texture.size = super::fit::checked_texture_size(self.texture_size)?;
        crate::anim::expression::ExpressionSet::bundled()?.get(&self.expression)?;
        live.expression = self.expression;
        let (subjects, warnings) = queue(&self.target)?;
        Ok(ReviewSettings {
            subjects,
            warnings,
            config: ReviewConfig {
                port: self.port,
                token: None,
                live,
                detect: crate::detect::DetectConfig::default(),
            },
        })
    }
}

/// Runs `facefit review` until Ctrl-C.
///
/// # Errors
/// As [`ReviewServer::start`]; [`Error::Setting`] when the Ctrl-C handler cannot be set.
pub fn run(s: ReviewSettings) -> Result<()> {
    for w in &s.warnings {
        eprintln!("facefit: warning: {w}");
    }
    let count = s.subjects.len();
    let server = ReviewServer::start(s.subjects, s.config)?;
    let stop = server.stop_flag();
    ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
        .map_err(|e| Error::Setting(format!("cannot catch Ctrl-C: {e}")))?;
    println!("facefit review: {count} subject(s); open {}", server.url());
    println!("facefit review: Ctrl-C to stop");
    // The URL is what a script or a test waits for; do not leave it in a buffer.
    let _ = std::io::stdout().flush();
    server.wait();
    println!("facefit review: stopped");
    Ok(())
}
